"""Figures of the chapter beyond the paper (``notebooks/beyond.ipynb``)."""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from .pretension import muscle_power

__all__ = ["plot_startup"]

#: how many of the first tasks the start-up figure shows
STARTUP_TASKS = 2


def plot_startup(zero: Mapping[str, xr.Dataset], periodic: Mapping[str, xr.Dataset]) -> plt.Figure:
    """The muscles' summed electrical power over the first tasks, without and with pretension, one
    panel per configuration: where the paper's Fig. 7 shows a peak at the start."""
    configs = [c for c in zero if c in periodic]
    fig, axes = plt.subplots(len(configs), 1, figsize=(9.0, 1.9 * max(len(configs), 1) + 0.6), squeeze=False,
                             layout="constrained")
    for ax, c in zip(axes[:, 0], configs, strict=True):
        for ds, label, style in ((zero[c], "without pretension", {"color": "0.55", "ls": "--"}),
                                 (periodic[c], "with periodic pretension", {"color": "C3", "ls": "-"})):
            t, p = muscle_power(ds)
            end = float(np.sum(ds.T_task.values[:STARTUP_TASKS]))
            shown = t <= end + 1e-12
            ax.plot(t[shown], p[shown], lw=1.2, label=label, **style)
            ax.axvline(float(ds.T_task.values[0]), lw=0.7, zorder=0, **{**style, "ls": ":"})
        ax.set_ylabel(f"config {c}\nMA power [W]", fontsize=9)
    axes[0, 0].legend(loc="upper right", fontsize=9, frameon=False)
    axes[-1, 0].set_xlabel("time [s] (dotted: the end of the first task)")
    return fig
