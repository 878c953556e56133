"""The book's studies: each computes from the reproduction's results or its run specifications,
caches its answer as JSON beside them, says its cost, and declares itself to the book as a
``protocol.Study`` (``STUDY``; the book's registry lists them). ``common``, ``protocol`` and
``unknowns`` (the paper's unknowns that the sensitivity varies) serve them; ``power_mean`` is a
reading of results that the fidelity chapter computes in its notebook.

The modules are exported, not their functions: they share names (``jobs``, ``study``, ``table``,
``answer``, ``from_setting``).
"""

from . import (calibration, common, holds, landscape, mechanism, power_mean, prediction, pretension, protocol, radii,
               robustness, sensitivity, sweep, unknowns)
from .protocol import SEARCH, Setting, Study, needed, ordered

__all__ = ["calibration", "common", "holds", "landscape", "mechanism", "power_mean", "prediction", "pretension",
           "protocol", "radii", "robustness", "sensitivity", "sweep", "unknowns", "SEARCH", "Setting", "Study",
           "needed", "ordered"]
