"""Figures of the chapter beyond the paper (``notebooks/beyond.ipynb``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import matplotlib.pyplot as plt
import matplotlib.ticker as mticker
import numpy as np
import xarray as xr

from ..studies import bias, bias_stats
from ..studies.holds import HoldsRow
from ..studies.pretension import muscle_power
from ..studies.radii import RadiiRow
from ..studies.robustness import RobustnessRow
from .plots import FIGURE_WIDTH_IN, colour

__all__ = ["plot_startup", "plot_robustness", "plot_holds", "plot_radii", "plot_bias", "bias_caption"]

#: how many of the first tasks the start-up figure shows
STARTUP_TASKS = 2


def plot_startup(zero: Mapping[str, xr.Dataset], periodic: Mapping[str, xr.Dataset]) -> plt.Figure:
    """The muscles' summed electrical power over the first tasks, without and with pretension, one
    panel per configuration: where the paper's Fig. 7 shows a peak at the start."""
    configs = [c for c in zero if c in periodic]
    fig, axes = plt.subplots(len(configs), 1, figsize=(FIGURE_WIDTH_IN, 1.9 * max(len(configs), 1) + 0.6),
                             squeeze=False, layout="constrained")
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


def plot_robustness(table: Sequence[RobustnessRow], design: Mapping[str, Mapping[str, float]],
                    base_load_kg: float) -> plt.Figure:
    """Left: E_total over the load with the design held and co-designed for each load (the price of
    holding it is the gap). Right: the co-designed springs' stiffness over the load, the held one
    dashed: what an iterative design would follow. Conditions without a load are left out."""
    rows = sorted((r for r in table if r.load_kg is not None), key=lambda r: r.load_kg)
    m = [r.load_kg for r in rows]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(FIGURE_WIDTH_IN, 3.6), layout="constrained")
    ax.plot(m, [r.E_held for r in rows], "o-", color="C3", label="design held")
    ax.plot(m, [r.E_codesigned for r in rows], "s--", color="0.35", label="co-designed for the load")
    for r in rows:  # ringed: a solve that did not converge or failed a check, or a co-design above the held one
        bad = ((r.E_held, not r.held_passed), (r.E_codesigned, not r.codesigned_passed or r.codesign_higher))
        for energy, ringed in bad:
            if ringed:
                ax.plot(r.load_kg, energy, "o", ms=11, mfc="none", mec="k")
    ax.axvline(base_load_kg, color="0.6", lw=0.8, ls=":", zorder=0)
    ax.set_xlabel(f"load m4 [kg] (dotted: the design's own, {base_load_kg:g} kg)")
    ax.set_ylabel("E_total [J]")
    ax.legend(fontsize=9, frameon=False)
    for i, muscle in enumerate(design["k"]):
        k = [r.k[muscle] for r in rows]
        bx.plot(m, k, "s-", color=f"C{i}", label=f"{muscle} co-designed")
        bx.axhline(design["k"][muscle], color=f"C{i}", lw=0.9, ls="--", label=f"{muscle} held")
    bx.set_yscale("log")
    bx.set_xlabel("load m4 [kg]")
    bx.set_ylabel("spring stiffness k [N/m]")
    bx.legend(fontsize=8, frameon=False, ncol=2)
    return fig


def _energy_bars(ax: plt.Axes, table: Sequence[HoldsRow | RadiiRow], bars: tuple, width: float,
                 mark: Callable[[HoldsRow | RadiiRow], list[tuple[float, float]]] | None = None) -> None:
    """Each configuration's energies side by side on a log scale, one bar per (offset, key, style) of
    ``bars``; a solve that is not good (not converged, or a failed check) is labelled above its bar
    (``mark``: row -> (offset, height) of each such bar; by default the row's "with" bar)."""
    x = np.arange(len(table))
    for dx, key, style in bars:
        ax.bar(x + dx, [getattr(r, key) for r in table], width, **style)
    mark = mark or (lambda r: [] if r.passed else [(0.0, r.E_with)])
    top = 0.0
    for i, r in enumerate(table):
        for dx, height in mark(r):
            ax.text(i + dx, height * 1.3, "not good", ha="center", fontsize=9)
            top = max(top, height * 1.3)
    ax.set_yscale("log")
    if top * 1.6 > ax.get_ylim()[1]:  # room for the label inside the frame
        ax.set_ylim(top=top * 1.6)
    ax.set_xticks(x, [f"config {r.config}" for r in table], fontsize=9)
    ax.set_ylabel("E_total [J]")
    ax.legend(fontsize=9, frameon=False, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=3)  # above the bars


def plot_holds(table: Sequence[HoldsRow], n_max: Mapping[str, float]) -> plt.Figure:
    """Left: each configuration's E_total without and with the holds, and the part of the latter
    spent while holding, side by side on a log scale (the baseline's energies are an order of
    magnitude above the others'). Right: every muscle's transmission n with and without the holds
    against its configuration's bound n_max: a muscle at the bound holds its tension as a passive
    spring (``holds.table``; ``n_max`` per configuration)."""
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(FIGURE_WIDTH_IN, 6.8), layout="constrained")  # stacked: legible
    _energy_bars(ax, table, ((-0.27, "E_without", {"color": "0.7", "label": "without holds"}),
                             (0.0, "E_with", {"color": "C3", "alpha": 0.55, "label": "with holds"}),
                             (0.27, "E_holds", {"color": "C3", "label": "with: while holding"})), 0.27)
    labels, i = [], 0
    for r in table:
        first = i
        for m in r.n:
            bx.plot(i, r.n_without[m], "s", color="0.55", mfc="none", label="without holds" if not i else None)
            bx.plot(i, r.n[m], "o", color="C3", label="with holds" if not i else None)
            labels.append(f"{r.config}: {m}")
            i += 1
        if i > first:  # this configuration's bound over its muscles
            bx.hlines(n_max[r.config], first - 0.4, i - 0.6, color="k", lw=0.8, ls="--",
                      label="n_max (passive)" if not first else None)
    bx.set_yscale("log")
    bx.set_xticks(range(len(labels)), labels, rotation=60, ha="right", fontsize=9)
    bx.set_ylabel("transmission n [rad/m]")
    bx.legend(fontsize=9, frameon=False, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=3)  # above: on no point
    return fig


def plot_radii(table: Sequence[RadiiRow], bounds: Mapping[str, Mapping[str, float]]) -> plt.Figure:
    """Left: each configuration's E_total with Table II's radii and with its radii co-designed, on a
    log scale. Right: every co-designed radius's magnitude, Table II's against the one found, between
    the bounds (``radii.table``; ``bounds`` per configuration)."""
    from ..model.leg import JOINTS

    fig, (ax, bx) = plt.subplots(2, 1, figsize=(FIGURE_WIDTH_IN, 6.8), layout="constrained")  # stacked: legible
    _energy_bars(ax, table, ((-0.2, "E_without", {"color": "0.7", "label": "Table II's radii"}),
                             (0.2, "E_with", {"color": "C3", "label": "radii co-designed"})), 0.4,
                 mark=lambda r: [(dx, e) for dx, e, ok in ((-0.2, r.E_without, r.without_passed),
                                                            (0.2, r.E_with, r.with_passed)) if not ok])
    labels, i = [], 0
    for r in table:
        first = i
        for m, mu in r.muscles.items():
            for j, (a, b) in enumerate(zip(mu.r0, mu.r, strict=True)):
                if not a:
                    continue
                bx.plot(i, 100 * abs(a), "s", color="0.55", mfc="none", label="Table II" if not i else None)
                bx.plot(i, 100 * abs(b), "o", color="C3", label="co-designed" if not i else None)
                labels.append(f"{r.config}: {m} {JOINTS[j]}")
                i += 1
        if i > first:
            bd = bounds[r.config]
            bx.hlines([100 * bd["radius_min"], 100 * bd["radius_max"]], first - 0.4, i - 0.6, color="k", lw=0.8,
                      ls="--", label="bounds" if not first else None)
    bx.set_yscale("log")
    for axis in (ax.yaxis, bx.yaxis):  # plain numbers (2, 3, 10), not 2x10^0
        axis.set_minor_locator(mticker.LogLocator(base=10, subs=(2.0, 3.0, 5.0)))
        axis.set_major_formatter(mticker.FormatStrFormatter("%g"))
        axis.set_minor_formatter(mticker.FormatStrFormatter("%g"))
    bx.set_xticks(range(len(labels)), labels, rotation=60, ha="right", fontsize=9)
    bx.set_ylabel("pulley radius |r| [cm]")
    bx.legend(fontsize=9, frameon=False, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=3)
    return fig


#: The named sequences' markers in the bias figure.
NAMED_MARKERS = {"paper": ("*", "k", "our reconstruction of the paper's tasks"),
                 "ankle-led": ("D", "C0", "the ankle-led sequence")}


def plot_bias(archive: Mapping) -> plt.Figure:
    """Left: on how many counted drawn sequences each configuration is best by E_total (within
    ``bias.TIE``). Right: each muscle configuration's saving against config 0 on every counted drawn
    sequence (grey dots, jittered), the named sequences marked. Sequences not fully verified are
    left out of both."""
    counts = bias_stats.best_counts(archive)
    good = bias_stats.counted(archive)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(FIGURE_WIDTH_IN, 3.4), layout="constrained",
                                 gridspec_kw={"width_ratios": [1, 1.6]})
    labels = list("01234")
    ax.bar(labels, [counts[lb] for lb in labels], color=[colour(m) for m in ("SEA1", "SOL", "GAS", "RF", "HAM")])
    ax.set_xlabel("configuration")
    ax.set_ylabel(f"best on (of {len(good)} sequences)")
    ax.yaxis.set_major_locator(mticker.MaxNLocator(integer=True))
    rng = np.random.default_rng(0)
    for i, lb in enumerate("1234"):
        vals = [v for e in good if (v := bias_stats.savings(e)[lb]) is not None]
        bx.plot(i + rng.uniform(-0.15, 0.15, len(vals)), vals, "o", color="0.45", ms=5, alpha=0.8,
                label="drawn sequences" if i == 0 else None)
    for e in bias_stats.counted(archive, drawn=False):
        marker, col, name = NAMED_MARKERS.get(e["name"], ("s", "C2", e["name"]))
        save = bias_stats.savings(e)
        bx.plot([i for i, lb in enumerate("1234") if save[lb] is not None],
                [save[lb] for lb in "1234" if save[lb] is not None], marker, color=col, ms=10, ls="none", label=name)
    bx.set_xticks(range(4), [f"config {lb}" for lb in "1234"])
    bx.set_ylabel("E_total saved against config 0 [%]")
    bx.axhline(0, color="0.6", lw=0.8, zorder=0)
    bx.legend(fontsize=9, frameon=False, loc="lower left")
    return fig


def bias_caption(archive: Mapping, number: int = 1) -> str:
    """``plot_bias``'s caption, naming only the named sequences it draws (those fully verified)."""
    n = len(bias_stats.counted(archive))
    named = [NAMED_MARKERS.get(e["name"], ("s", "C2", e["name"])) for e in bias_stats.counted(archive, drawn=False)]
    marks = {"*": "star", "D": "diamond", "s": "square"}
    colours = {"k": "black", "C0": "blue", "C2": "green"}
    also = (", with " + " and ".join(f"{name} ({colours[c]} {marks[m]})" for m, c, name in named)) if named else ""
    return (f"**Figure {number}.** Left: on how many of the {n} fully verified drawn sequence{'s' * (n != 1)} each "
            f"configuration uses the least energy (E_total within {100 * bias.TIE:g} % of the least: a tie counts for "
            "each). Right: each muscle "
            "configuration's E_total saved against config 0 on each of those sequences (grey dots, spread "
            f"sideways to be seen){also}. Click to enlarge.")
