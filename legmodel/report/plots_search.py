"""Figures of the global search: the local optima per configuration and the design landscapes.

Like ``plots``, they take data and draw; they never solve or write files.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.colors import LogNorm

from .plots import FIGURE_WIDTH_IN

__all__ = ["plot_basins", "basins_caption", "plot_landscape", "plot_levels", "KIND_STYLE"]

#: Marker and colour per kind of start.
KIND_STYLE = {"paper": ("o", "#4c4c4c"), "design": ("s", "#1f77b4"), "motion": ("^", "#ff7f0e"),
              "seed": ("D", "#2ca02c")}


def _style(kind: str) -> tuple[str, str]:
    return KIND_STYLE["seed"] if kind.startswith("from") else KIND_STYLE.get(kind, ("o", "grey"))


def plot_basins(table: pd.DataFrame) -> plt.Figure:
    """Every converged coarse optimum per configuration, as % above the configuration's best
    (objective and E_total): the ones compared on the middle mesh ringed, the reported one starred."""
    configs = sorted(table.config.unique(), key=str)
    fig, axes = plt.subplots(1, 2, figsize=(FIGURE_WIDTH_IN, 3.8), layout="constrained")
    rng = np.random.default_rng(0)
    for ax, col, label in ((axes[0], "objective", "objective above the best start [%]"),
                           (axes[1], "E_total", "E_total above the lowest start [%]")):
        for x, c in enumerate(configs):
            g = table[(table.config == c) & table.converged]
            best = g[col].min()
            jitter = rng.uniform(-0.2, 0.2, len(g))
            for (_, r), dx in zip(g.iterrows(), jitter, strict=True):
                marker, colour = _style(r["kind"])
                y = 100 * (r[col] / best - 1)
                ax.plot(x + dx, y, marker, color=colour, ms=6, alpha=0.85, mec="none")
                if pd.notna(r["middle_objective"]) or pd.notna(r["refined_objective"]):
                    ax.plot(x + dx, y, "o", ms=11, mfc="none", mec="black", mew=1.0)
                if r["chosen"]:
                    ax.plot(x + dx, y, "*", ms=15, color="gold", mec="black", mew=0.8)
        ax.set_xticks(range(len(configs)), [f"config {c}" for c in configs])
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    kinds = _drawn_kinds(table)  # only the kinds drawn
    handles = [plt.Line2D([], [], ls="", marker=m, color=c, label=k if k != "seed" else "from another config")
               for k, (m, c) in KIND_STYLE.items() if k in kinds]
    handles += [plt.Line2D([], [], ls="", marker="o", mfc="none", mec="black", ms=10, label="refined further"),
                plt.Line2D([], [], ls="", marker="*", color="gold", mec="black", ms=14, label="reported")]
    fig.legend(handles=handles, loc="outside lower center", ncol=6, fontsize=9, frameon=False)
    return fig


#: What each kind of start is, in the caption's words.
KIND_WORDS = {"paper": "Table III's design on the motion of stage (c), the paper's own pipeline",
              "design": "other starting designs on that motion",
              "motion": "the motion retimed task by task with a drawn design",
              "seed": "another configuration's best coarse optimum where it is a point of this one"}


def _drawn_kinds(table: pd.DataFrame) -> set[str]:
    return {"seed" if k.startswith("from") else k for k in table[table.converged].kind}


def basins_caption(table: pd.DataFrame) -> str:
    """Figure 1's caption, naming only the kinds of start ``plot_basins`` draws."""
    kinds = _drawn_kinds(table)
    named = "; ".join(f"*{'from another config' if k == 'seed' else k}*, {KIND_WORDS[k]}" for k in KIND_WORDS
                      if k in kinds)
    return ("**Figure 1.** Every converged start of the search on the coarse mesh, one column per configuration, "
            f"marked by the kind of start: {named}. Left: its objective, in per cent above the configuration's best "
            "start. Right: the same starts' E_total, in per cent above the lowest E_total among them; an optimum can "
            "be best in objective and not in energy when it is faster. Click to enlarge. The table below counts them, "
            "one column per configuration.")


def plot_landscape(data: dict, paper: tuple[float, float | None] | None = None) -> plt.Figure:
    """The optimal objective over the held muscle's (k, n), with our result and the paper's
    Table III design marked; unconverged points crossed out."""
    k, n = np.array(data["k"]), np.array(data["n"])
    f = np.full((k.size, n.size), np.nan)
    bad = []
    for p in data["points"]:
        i, j = int(np.argmin(abs(np.log(k / p["k"])))), int(np.argmin(abs(np.log(n / p["n"]))))
        if p["converged"]:
            f[i, j] = p["objective"]
        else:
            bad.append((p["n"], p["k"]))
    fig, ax = plt.subplots(figsize=(5.6, 5.0), layout="constrained")
    finite = f[np.isfinite(f)]
    # relative to the best cell, capped at 3x: the far corners (objective ~20x) would flatten the rest
    rel = f / finite.min() if finite.size else f
    norm = LogNorm(vmin=1.0, vmax=min(3.0, np.nanmax(rel))) if finite.size and np.nanmax(rel) > 1 else None
    mesh = ax.pcolormesh(_edges(n), _edges(k), rel, norm=norm, cmap="viridis_r", shading="flat")
    bar = fig.colorbar(mesh, ax=ax, extend="max", label="optimal objective / best cell (coarse mesh)")
    ticks = [t for t in (1.0, 1.1, 1.25, 1.5, 2.0, 3.0) if norm is None or t <= norm.vmax]
    bar.set_ticks(ticks, labels=[f"{t:g}" for t in ticks])
    bar.minorticks_off()
    if bad:
        ax.plot(*zip(*bad, strict=True), "x", color="red", ms=8, label="not converged")
    ours = data["result_design"][data["muscle"]]
    if paper is not None:  # a hollow square under the star: both stay visible where they coincide
        nk = paper[1] if paper[1] is not None else n[-1]
        ax.plot(nk, paper[0], "s", ms=17, mfc="none", mec="magenta", mew=2.5, label="paper, Table III")
    ax.plot(ours[1], ours[0], "*", ms=14, color="white", mec="black", label="our result", zorder=5)
    best = int(np.nanargmin(f)) if finite.size else None
    if best is not None:
        i, j = np.unravel_index(best, f.shape)
        ax.plot(n[j], k[i], "o", ms=12, mfc="none", mec="red", mew=2, label="best grid point")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(f"n of {data['muscle']} [rad/m]")
    ax.set_ylabel(f"k of {data['muscle']} [N/m]")
    ax.set_title(f"config {data['config']}: {data['muscle']} held, the rest re-optimised", fontsize=10)
    fig.legend(loc="outside lower center", ncol=4, fontsize=8, frameon=False)
    return fig


def _edges(v: np.ndarray) -> np.ndarray:
    """Cell edges of a log grid, not necessarily even: geometric midpoints, the ends mirrored."""
    mid = np.sqrt(v[:-1] * v[1:])
    return np.concatenate([[v[0] ** 2 / mid[0]], mid, [v[-1] ** 2 / mid[-1]]])


def plot_levels(records: dict[str, list[dict]], first: int, level: int) -> plt.Figure:
    """Every start carried to the ranking level: its objective on the first mesh against the one on
    ``level`` segments, both in % above the configuration's best there; one panel per configuration,
    Kendall's tau of the two rankings in its title, the start behind the reported result starred."""
    from ..search.index import kendall_tau

    configs = sorted(records, key=str)
    cols = min(3, len(configs))  # at most three panels a row: drawn at the column's width
    rows = -(-len(configs) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(FIGURE_WIDTH_IN, 2.5 * rows + 0.3), layout="constrained",
                             squeeze=False)
    for ax in axes.flat[len(configs):]:
        ax.set_visible(False)
    for ax, c in zip(axes.flat, configs, strict=False):
        pairs = []
        for r in records[c]:
            a, b = (r.get("levels", {}).get(str(n), {}) for n in (first, level))
            if a.get("converged") and b.get("converged") and str(level) in r.get("levels", {}):
                pairs.append((a["objective"], b["objective"], bool(r.get("chosen")), r.get("kind", "")))
        if not pairs:
            ax.set_title(f"config {c}: none carried", fontsize=10)
            continue
        x0, y0 = min(p[0] for p in pairs), min(p[1] for p in pairs)
        for xa, yb, chosen, kind in pairs:
            marker, colour = _style(kind)
            ax.plot(100 * (xa / x0 - 1), 100 * (yb / y0 - 1), marker, color=colour, ms=6, alpha=0.85, mec="none")
            if chosen:
                ax.plot(100 * (xa / x0 - 1), 100 * (yb / y0 - 1), "*", ms=15, color="gold", mec="black", mew=0.8)
        tau = kendall_tau([p[0] for p in pairs], [p[1] for p in pairs])
        ax.set_title(f"config {c}: tau = {'n/a' if tau is None else f'{tau:.2f}'} ({len(pairs)})", fontsize=10)
        ax.set_xlabel(f"on {first} segments [%]", fontsize=9)
        ax.grid(alpha=0.3)
    for row in axes:
        row[0].set_ylabel(f"on {level} segments [%]", fontsize=9)
    return fig
