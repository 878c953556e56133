"""Figures of the fidelity chapter: the tornado chart of the unknowns and the map of the strongest two."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from ..studies.sensitivity import good, grid_good, grid_values, reach, value_text
from .plots import FIGURE_WIDTH_IN

__all__ = ["plot_tornado", "tornado_caption", "plot_map", "plot_fits", "plot_transfer"]

_COLOURS = ("#1f77b4", "#d95f02")


def _te_axes(ax: plt.Axes) -> None:
    """The (T_total, E_total) plane, both axes logarithmic with plainly labelled 1-2-5 ticks."""
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        axis.set_minor_locator(LogLocator(subs=(3.0, 4.0, 6.0, 7.0, 8.0, 9.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("T_total [s]")
    ax.set_ylabel("E_total [J]")
    ax.margins(0.08, 0.12)


def plot_tornado(data: dict, paper: bool = True) -> plt.Figure:
    """One bar per alternative reading, from ours (ratio 1) to its E_total (left) and T_total
    (right) as ratios to ours on a log axis; unknowns ordered by reach, the paper's ratio dashed,
    unconverged searches hatched."""
    ours = next(p for p in data["points"] if not p["changes"])
    names = sorted({u["name"] for u in data["unknowns"]}, key=lambda n: reach(data, n))
    rows = [p for n in names for p in data["points"] if list(p["changes"]) == [n]]
    labels = [f"{n}: {value_text(v)}" for p in rows for n, v in p["changes"].items()]
    fig, axes = plt.subplots(1, 2, figsize=(FIGURE_WIDTH_IN, 0.3 * len(rows) + 1.4), layout="constrained", sharey=True)
    for ax, q, unit, colour in zip(axes, ("E_total", "T_total"), ("J", "s"), _COLOURS, strict=True):
        r = np.log10([p[q] / ours[q] for p in rows])
        for y, (p, x) in enumerate(zip(rows, r, strict=True)):
            ax.barh(y, x, height=0.7, color=colour if good(p) else "white", edgecolor=colour,
                    hatch=None if good(p) else "//" if p["converged"] else "xx")
        shade = [i for i, n in enumerate(names) if i % 2]  # alternate unknowns on a light band
        for i in shade:
            ys = [y for y, p in enumerate(rows) if list(p["changes"]) == [names[i]]]
            if ys:
                ax.axhspan(min(ys) - 0.5, max(ys) + 0.5, color="0.93", zorder=0)
        if paper:
            pr = np.log10(data["paper"][0 if q == "E_total" else 1] / ours[q])
            ax.axvline(pr, color="magenta", ls="--", lw=1.2)
            ax.text(pr, len(rows) - 0.3, f"the paper\nx {10**pr:.2f}", color="magenta", fontsize=8, va="bottom",
                    ha="center")
        ax.axvline(0, color="k", lw=0.8)
        pr = np.log10(data["paper"][0 if q == "E_total" else 1] / ours[q]) if paper else 0.0
        lo, hi = min(r.min(), 0.0, pr), max(r.max(), pr)  # the paper's line always on the axes
        ticks = [t for t in (0.1, 0.2, 0.5, 1, 2, 5, 10) if lo - 0.15 <= np.log10(t) <= hi + 0.15]
        ax.set_xticks(np.log10(ticks), [f"x {t:g}" for t in ticks])
        ax.set_xlim(lo - 0.1, hi + 0.1)
        ax.set_xlabel(f"{q} against ours ({ours[q]:.4g} {unit})")
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(range(len(rows)), labels, fontsize=8.5)
    axes[0].set_ylim(-0.6, len(rows) + (0.9 if paper else -0.4))
    return fig


def tornado_caption(data: dict, paper: bool = True, number: int = 1) -> str:
    """Figure ``number``'s caption, naming only what ``plot_tornado`` draws for ``data``: the paper's
    line where ``paper``, and each kind of hollow bar that occurs."""
    ours = next(p for p in data["points"] if not p["changes"])
    rows = [p for p in data["points"] if len(p["changes"]) == 1]
    unconverged = sum(not p["converged"] for p in rows)
    failed = sum(p["converged"] and not good(p) for p in rows)
    text = (f"**Figure {number}.** The tornado chart of config 0: E_total (left) and T_total (right) of every "
            "alternative reading, as a ratio to ours, on a log axis. One row per alternative, named by the unknown "
            "and its value; the grey bands group an unknown's alternatives.")
    if paper:
        e, t = (data["paper"][i] / ours[q] for i, q in enumerate(("E_total", "T_total")))
        text += f" The dashed magenta lines mark the paper's baseline: x {e:.2f} our E_total, x {t:.2f} our T_total."
    hollow = [f"{n} did not converge (hatched)" for n in (unconverged,) if n]
    hollow += [f"{n} converged and failed a check of the verification (cross-hatched)" for n in (failed,) if n]
    if hollow:
        text += " The hollow bars are searches shown, not dropped: " + "; ".join(hollow) + "."
    return text + " Click to enlarge. The table below holds the same numbers, with the alternatives in words."


def plot_map(data: dict, paper: bool = True, fit: dict | None = None) -> plt.Figure:
    """The 2-D map as a warped grid in the (T_total, E_total) plane: each solid line holds the first
    unknown at one value and runs over the second, each dotted line the reverse (its extremes
    labelled at the far end); our reading a black circle, the paper's point a star."""
    a, b = data["pair"]
    E, T = grid_values(data, "E_total"), grid_values(data, "T_total")
    ok = grid_values(data, "converged").astype(bool)
    fig, ax = plt.subplots(figsize=(6.4, 4.8), layout="constrained")
    cmap = plt.get_cmap("viridis")
    for i, x in enumerate(data["grid"][a]):
        ax.plot(T[i], E[i], "-", color=cmap(i / max(1, len(data["grid"][a]) - 1)), lw=1.6,
                label=f"{a} = {x:.3g}")
    for j in range(E.shape[1]):
        ax.plot(T[:, j], E[:, j], ":", color="0.45", lw=1.0)
    for j in (0, E.shape[1] - 1):  # the extremes only: the lines between them bunch up
        ax.annotate(f"{b} = {data['grid'][b][j]:.3g}", (T[-1, j], E[-1, j]), fontsize=7.5, color="0.3",
                    xytext=(0, 6), textcoords="offset points", ha="center", va="bottom")
    bad = ok & ~grid_good(data)
    if bad.any():
        ax.plot(T[bad], E[bad], "o", mfc="none", mec="red", ms=10, label="failed a check")
    if (~ok).any():
        ax.plot(T[~ok], E[~ok], "x", color="red", ms=8, label="not converged")
    ours = next(p for p in data["points"] if not p["changes"])
    ax.plot(ours["T_total"], ours["E_total"], "o", color="k", ms=7, label="our reading")
    if paper:
        ax.plot(*data["paper"][::-1], "*", color="magenta", ms=14, label="the paper (config 0)")
    if fit is not None:  # the calibration's evaluations, numbered
        pts = fit["evaluations"]
        ax.plot([p["T_total"] for p in pts], [p["E_total"] for p in pts], "D", color="0.2", mfc="white", ms=6,
                label="the fit's evaluations")
        for k, p in enumerate(pts):
            ax.annotate(str(k), (p["T_total"], p["E_total"]), fontsize=7, xytext=(5, 3), textcoords="offset points")
    _te_axes(ax)
    fig.legend(fontsize=7.5, loc="outside lower center", ncols=3)
    ax.grid(alpha=0.3, which="both")
    return fig


_FIT_MARKERS = {"integral": ("D", "#1f77b4"), "sum": ("s", "#d95f02")}


def plot_fits(fits: dict[str, dict], ours: dict | None = None, paper: bool = True) -> plt.Figure:
    """Every search of each fit in the (T_total, E_total) plane, numbered in order (probes as p1-p4),
    with the target's ±10 % box around the paper's point; a red ring marks a search that failed a
    check, so that a reader sees where the fit could not go."""
    from ..studies.calibration import READING_WORDS, TARGET_WITHIN, evaluations

    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH_IN, 5.0), layout="constrained")
    target = next(iter(fits.values()))["target"]
    if paper:
        lo, hi = 1 / (1 + TARGET_WITHIN), 1 + TARGET_WITHIN  # the fit's test: |ln(x / x*)| <= ln 1.1
        ax.fill_between([target[1] * lo, target[1] * hi], target[0] * lo, target[0] * hi, color="magenta",
                        alpha=0.12, lw=0, label=f"within {100 * TARGET_WITHIN:.0f} % of the paper")
        ax.plot(target[1], target[0], "*", color="magenta", ms=14, label="the paper (config 0)")
    if ours is not None:
        ax.plot(ours["T_total"], ours["E_total"], "o", color="k", ms=7, label="our reading")
    for name, fit in fits.items():
        marker, colour = _FIT_MARKERS.get(name, ("o", "0.3"))
        pts = fit.get("probes", []) + fit["evaluations"]
        rows = evaluations(fit)
        ax.plot([p["T_total"] for p in pts], [p["E_total"] for p in pts], marker, color=colour, mfc="white", ms=6,
                ls="none", label=READING_WORDS[name])
        bad = [p for p in pts if not good(p)]
        if bad:
            ax.plot([p["T_total"] for p in bad], [p["E_total"] for p in bad], "o", mfc="none", mec="red", ms=11,
                    ls="none", label="failed a check" if name == list(fits)[-1] else None)
        for p, row in zip(pts, rows, strict=True):
            tag = row["evaluation"].replace("probe ", "p")
            ax.annotate(tag, (p["T_total"], p["E_total"]), fontsize=7, color=colour, xytext=(5, 3),
                        textcoords="offset points")
        best = fit["best"]
        ax.plot(best["T_total"], best["E_total"], marker, color=colour, ms=9, ls="none")
    _te_axes(ax)
    ax.grid(alpha=0.3, which="both")
    fig.legend(fontsize=7.5, loc="outside lower center", ncols=2)
    return fig


def plot_transfer(ds, muscle: str) -> plt.Figure:
    """The power a muscle's spring delivers to the ankle and the knee over a result, with the
    stretches where the two have opposite signs (energy moved between them) shaded."""
    from ..studies.mechanism import joint_powers

    t, P = joint_powers(ds, muscle)
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH_IN, 3.6), layout="constrained")
    ax.fill_between(t, 0, 1, where=P[0] * P[1] < 0, color="0.9", transform=ax.get_xaxis_transform(),
                    label="energy moved between the joints")
    for row, name, colour in ((0, "to the ankle", _COLOURS[0]), (1, "to the knee", _COLOURS[1])):
        ax.plot(t, P[row], color=colour, lw=1.3, label=f"{muscle} spring {name}")
    ends = np.cumsum(ds.T_task.values)[:-1]
    for x in ends:
        ax.axvline(x, color="0.6", lw=0.6, ls=":")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel("time [s] (dotted: the ends of the tasks)")
    ax.set_ylabel("power [W]")
    ax.grid(alpha=0.3)
    fig.legend(fontsize=7.5, loc="outside lower center", ncols=3)
    return fig
