"""Figures, tables, the animation, the paper's schematics and what every chapter shows first.

The chapters call each by its module (``plots.plot_power``, ``tables.table_iv``): ``plots`` (the
leg, the configurations and the results), ``plots_search``, ``plots_fidelity`` and ``plots_beyond``
(their chapters' figures), ``animation``, ``diagrams`` (Figs. 1, 2, 4, 5 drawn by code), ``tables``
(Tables III and IV beside the paper's), ``explore`` (the sliders), ``page`` (each page's header) and
``provenance`` (where each optimum came from: the archive or this build's search).
"""

from . import animation, diagrams, explore, page, plots, plots_beyond, plots_fidelity, plots_search, provenance, tables

__all__ = ["animation", "diagrams", "explore", "page", "plots", "plots_beyond", "plots_fidelity", "plots_search",
           "provenance", "tables"]
