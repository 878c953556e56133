"""Figures: they take parameters or result datasets and draw; they never solve or write files.

Colours follow the paper's Fig. 3: orange mono-articular MAs, blue GAS, green RF, red HAM,
grey SEAs, a dotted line for totals.
"""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.ticker import NullFormatter

from ..model.actuators import MUSCLES, SEA_COLOUR, is_sea
from ..model.configurations import Configuration, configuration
from ..model.leg import JOINTS, get_leg
from ..model.params import LegParams
from ..model.tasks import TaskSequence, holding_hip_angle

__all__ = [
    "colour",
    "style",
    "LINE_STYLES",
    "JOINT_COLOURS",
    "draw_leg",
    "draw_configuration",
    "muscle_path",
    "plot_configurations",
    "plot_tasks",
    "plot_power",
    "plot_trajectories",
    "plot_torques",
    "plot_gas_transfer",
    "filmstrip",
    "plot_convergence",
    "COLUMN_PX",
    "FIGURE_WIDTH_IN",
]

TOTAL_STYLE = {"color": "black", "linestyle": ":", "linewidth": 1.5}


def colour(name: str) -> str:
    """The paper's colour for an actuator name (brown for a muscle of the user's own)."""
    return SEA_COLOUR if is_sea(name) else MUSCLES.get(name, {}).get("colour", "#8c564b")


#: Line styles that tell apart actuators of one colour: the three SEAs (grey), and SOL, VAS and
#: GMAX (the paper draws every monoarticular muscle orange).
LINE_STYLES = {"SEA1": "-", "SEA2": "--", "SEA3": ":", "SOL": "-", "VAS": "--", "GMAX": "-."}
#: Joint colours, none of them an actuator's or the waypoints' (black).
JOINT_COLOURS = {"ankle": "#9467bd", "knee": "#8c564b", "hip": "#17becf"}


def style(name: str) -> dict:
    """Matplotlib keywords of an actuator's line: its colour and its line style."""
    return {"color": colour(name), "linestyle": LINE_STYLES.get(name, "-")}


def draw_leg(ax: plt.Axes, q: np.ndarray, params: LegParams | None = None, alpha: float = 1.0,
             colour_: str = "black", com: bool = True) -> None:
    """The leg as a stick figure: foot, shank, thigh, trunk, load; the CoM as a cross."""
    params = params or LegParams()
    leg = get_leg(params)
    pts = np.array(leg.points(q))
    ax.plot([params.x_heel, params.x_toe], [0, 0], color="saddlebrown", lw=4, alpha=alpha, solid_capstyle="butt")
    ax.plot(pts[0], pts[1], "-o", color=colour_, lw=2.5, ms=4, alpha=alpha)
    ax.plot(pts[0, -1], pts[1, -1], "s", color=colour_, ms=9, alpha=alpha)
    if com:
        c = np.array(leg.com(q)).ravel()
        ax.plot(c[0], c[1], "x", color="crimson", ms=7, mew=2, alpha=alpha)
    ax.set_aspect("equal")


def muscle_path(actuator, q: np.ndarray, params: LegParams | None = None) -> np.ndarray:
    """Where a muscle-like actuator's cable runs, as (points, 2) [m]: from the link below the
    lowest joint it spans (the foot for the ankle) past each joint, on the side it pulls, to the
    link above the highest (Fig. 3; the animation draws the same path)."""
    params = params or LegParams()
    pts = np.array(get_leg(params).points(np.asarray(q, float)))  # ankle, knee, hip, top
    phi = np.cumsum(q)
    dirs = np.array([[-np.sin(a), np.cos(a)] for a in phi])  # link directions
    normals = np.array([[-d[1], d[0]] for d in dirs])  # left of each link
    lo, hi = actuator.joints[0], actuator.joints[-1]
    if lo == 0:
        start = np.array([0.06 if actuator.r[0] < 0 else -0.06, 0.02])
    else:
        start = pts[:, lo] - 0.35 * params.lengths[lo - 1] * dirs[lo - 1]
    end = pts[:, hi] + 0.4 * params.lengths[hi] * dirs[hi]
    offset = 0.05 * -np.sign(sum(actuator.r)) * normals[min(hi, 2)]  # the side of the leg the cable runs
    return np.array([start, *(pts[:, j] + offset for j in actuator.joints), end + offset])


def draw_configuration(ax: plt.Axes, config: Configuration | int, q: np.ndarray | None = None,
                       params: LegParams | None = None) -> None:
    """Fig. 3: the leg with each actuator drawn across the joints it spans, on the side it pulls."""
    cfg = config if isinstance(config, Configuration) else configuration(config)
    params = params or LegParams()
    q = np.array([-0.35, 0.8, -0.55]) if q is None else np.asarray(q)
    draw_leg(ax, q, params, com=False)
    pts = np.array(get_leg(params).points(q))  # ankle, knee, hip, top
    for a in cfg.actuators:
        if a.kind == "SEA":
            ax.plot(*pts[:, a.joints[0]], "o", ms=13, mfc="none", mec=SEA_COLOUR, mew=2.5)
            continue
        path = muscle_path(a, q, params)
        ax.plot(path[:, 0], path[:, 1], linestyle=LINE_STYLES.get(a.name, "-"), color=a.colour, lw=3, alpha=0.85,
                label=a.name)
    ax.set_title(f"Config {cfg.number}: {cfg.title}", fontsize=9)
    ax.set_xlim(-0.55, 0.65)
    ax.set_ylim(-0.1, 1.35)
    ax.set_xticks([])
    ax.set_yticks([])
    if cfg.muscles:
        ax.legend(loc="upper right", fontsize=7, frameon=False)


#: The width of the book's text column at 1280 px [px]: a figure wider than this at 100 dpi is shrunk,
#: and its text with it, so the book's figures are drawn at most this wide (``FIGURE_WIDTH_IN``).
COLUMN_PX = 680
FIGURE_WIDTH_IN = COLUMN_PX / 100


def plot_configurations(params: LegParams | None = None) -> plt.Figure:
    """All five configurations (the paper's Fig. 3), three over two, at the width the book shows it:
    side by side the five were shrunk to half their size, titles and legends to 5 px."""
    fig, axes = plt.subplots(2, 3, figsize=(FIGURE_WIDTH_IN, 5.6), layout="constrained")
    for i, ax in enumerate(axes.flat[:5]):
        draw_configuration(ax, i, params=params)
    key = axes.flat[5]
    key.set_axis_off()
    key.text(0.05, 0.5, "Grey rings: the SEAs,\none on every joint.\n\nLines: the muscle-like\nactuators, across the\n"
             "joints they span, on the\nside they pull.", fontsize=9, va="center", ha="left", transform=key.transAxes)
    return fig


def plot_tasks(tasks: TaskSequence, params: LegParams | None = None) -> plt.Figure:
    """Fig. 6: waypoints of theta1 and theta2 per task, theta3 free within its limits."""
    params = params or LegParams()
    way = tasks.as_array()
    idx = np.arange(way.shape[0])
    # stacked at the column's width: side by side the poses were too small to read
    fig, axes = plt.subplots(2, 1, figsize=(FIGURE_WIDTH_IN, 7.4), gridspec_kw={"height_ratios": [1, 1.25]})
    ax = axes[0]
    for j, (name, c) in enumerate((("theta1 (ankle)", "#1f77b4"), ("theta2 (knee)", "#d62728"))):
        ax.plot(idx, way[:, j], "--", color=c, lw=1)
        ax.plot(idx, way[:, j], "o", color="black", ms=5)
        ax.plot([], [], "--o", color=c, label=name)
    ax.fill_between(idx, params.q_min[2], params.q_max[2], color="green", alpha=0.08, label="theta3 free (limits)")
    ax.set_xlabel("task boundary (0 = start)")
    ax.set_ylabel("angle [rad]")
    ax.set_xticks(idx)
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title(f"Task sequence '{tasks.name}': waypoints", fontsize=10)
    ax = axes[1]
    for i, w in enumerate(way):
        th3 = holding_hip_angle(w[0], w[1], params)[0] if 0 < i < len(way) - 1 else 0.0
        draw_leg(ax, np.array([w[0], w[1], th3]), params, alpha=0.25 + 0.75 * i / len(way), com=False)
    ax.set_title("waypoint poses (theta3 holding the CoM over the foot)", fontsize=10)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    fig.tight_layout()
    return fig


def _task_boundaries(ax: plt.Axes, ds: xr.Dataset) -> None:
    for t in np.cumsum(ds.T_task.values)[:-1]:
        ax.axvline(t, color="0.85", lw=0.7, zorder=0)


def _rows(n: int, cols: int, height: float = 1.9, width: float = FIGURE_WIDTH_IN):
    return plt.subplots(n, cols, figsize=(width, height * n + 0.4), squeeze=False, sharex="row",
                        layout="constrained")


def _one_legend(fig: plt.Figure, axes: np.ndarray, ncol: int = 6) -> None:
    """One legend for the whole figure, above it: every actuator keeps its style in every row, and
    a legend per panel would cover the data and be too small to read. It reads row by row, and an
    SEA names its joint."""
    seen: dict[str, object] = {}
    for ax in np.ravel(axes):
        for h, label in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(SEA_JOINT.get(label, label), h)
    if not seen:
        return
    ncol = min(ncol, len(seen))
    names = sorted(seen, key=lambda k: "total" in k)  # the actuators first, the sums last (stable)
    labels = _row_major(names, ncol)
    fig.legend([seen[k] for k in labels], labels, loc="outside upper center", ncol=ncol, fontsize=9, frameon=False)


#: The joint each SEA drives, for the legends.
SEA_JOINT = {f"SEA{i + 1}": f"SEA{i + 1} ({j})" for i, j in enumerate(JOINTS)}


def _row_major(items: list, ncol: int) -> list:
    """``items`` in the order that makes matplotlib's column-filled legend read row by row."""
    rows, large = divmod(len(items), ncol)
    heights = [rows + 1] * large + [rows] * (ncol - large)
    places = [(r, c) for c, h in enumerate(heights) for r in range(h)]  # where each slot is shown
    out: list = [None] * len(items)
    for item, slot in zip(items, sorted(range(len(items)), key=lambda i: places[i]), strict=True):
        out[slot] = item
    return out


def plot_power(results: Mapping[int, xr.Dataset]) -> plt.Figure:
    """Fig. 7: electrical power per configuration (one row each): the SEAs left, the muscle-like
    actuators right, each panel on its own y axis (their magnitudes differ by orders)."""
    rows = sorted(results)
    fig, axes = _rows(len(rows), 2)
    for i, c in enumerate(rows):
        ds, (left, right) = results[c], axes[i]
        t = ds.time.values
        sea = [a for a in ds.actuator.values if is_sea(a)]
        ma = [a for a in ds.actuator.values if not is_sea(a)]
        for a in sea:
            left.plot(t, ds.power.sel(actuator=a), **style(str(a)), lw=0.9, label=str(a))
        left.plot(t, ds.power.sel(actuator=sea).sum("actuator"), **TOTAL_STYLE, label="SEA total")
        for a in ma:
            right.plot(t, ds.power.sel(actuator=a), **style(str(a)), lw=1.2, label=str(a))
        if ma:
            right.plot(t, ds.power.sel(actuator=ma).sum("actuator"), **TOTAL_STYLE, label="MA total")
        else:
            right.text(0.5, 0.5, "no muscle-like actuators", ha="center", va="center", transform=right.transAxes,
                       color="0.4", fontsize=9)
            right.set_yticks([])
        for ax, what in ((left, "SEA"), (right, "MA")):
            _task_boundaries(ax, ds)
            ax.set_ylabel(f"config {c}\n{what} power [W]", fontsize=9)
    _one_legend(fig, axes)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    return fig


def plot_trajectories(results: Mapping[int, xr.Dataset]) -> plt.Figure:
    """Fig. 8: joint angles per configuration (one row each), with the waypoints reached at the
    task ends (black circles: ankle and knee, fixed; grey crosses: the free hip)."""
    rows = sorted(results)
    fig, axes = _rows(len(rows), 1, height=1.7)
    for i, c in enumerate(rows):
        ds, ax = results[c], axes[i, 0]
        for jn in JOINTS:
            ax.plot(ds.time, ds.q.sel(joint=jn), color=JOINT_COLOURS[jn], label=jn)
        ends = np.concatenate([[0.0], np.cumsum(ds.T_task.values)])
        knots = ds.sel(time=ds.time[ds.knot.values.astype(bool)])
        at = knots.sel(time=ends, method="nearest")
        for jn in ("ankle", "knee"):
            ax.plot(at.time, at.q.sel(joint=jn), "o", mfc="none", mec="black", ms=5,
                    label="waypoint" if jn == "ankle" else None)
        ax.plot(at.time, at.q.sel(joint="hip"), "x", color="0.45", ms=4, label="hip at task end (free)")
        _task_boundaries(ax, ds)
        ax.set_ylabel(f"config {c}\nangle [rad]", fontsize=9)
    _one_legend(fig, axes)
    axes[-1, 0].set_xlabel("time [s]")
    return fig


def plot_torques(results: Mapping[int, xr.Dataset]) -> plt.Figure:
    """Fig. 9: torque of each actuator on each joint (columns), one configuration per row, and
    the total (dotted); each panel on its own y axis."""
    rows = sorted(results)
    fig, axes = _rows(len(rows), 3, height=1.9)
    for i, c in enumerate(rows):
        ds = results[c]
        for j, jn in enumerate(JOINTS):
            ax = axes[i, j]
            for a in ds.actuator.values:
                tau = ds.tau.sel(actuator=a, joint=jn)
                if np.abs(tau).max() > 0:
                    ax.plot(ds.time, tau, **style(str(a)), lw=1.1, label=str(a))
            ax.plot(ds.time, ds.tau.sel(joint=jn).sum("actuator"), **TOTAL_STYLE, label="total")
            _task_boundaries(ax, ds)
            if j == 0:
                ax.set_ylabel(f"config {c}\ntorque [N m]", fontsize=9)
            if i == 0:
                ax.set_title(jn, fontsize=10)
    _one_legend(fig, axes, ncol=7)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    return fig


def plot_gas_transfer(ds: xr.Dataset) -> plt.Figure:
    """The energy GAS exchanges with the knee and the ankle: power tau_j qd_j and its integral.

    Positive: GAS does work on that joint. Knee power negative while ankle power is positive
    is energy taken from the knee and delivered to the ankle.
    """
    fig, axes = plt.subplots(2, 1, figsize=(FIGURE_WIDTH_IN, 5), sharex=True)
    t = ds.time.values
    for jn in ("ankle", "knee"):
        c = JOINT_COLOURS[jn]
        p = (ds.tau.sel(actuator="GAS", joint=jn) * ds.qd.sel(joint=jn)).values
        axes[0].plot(t, p, color=c, label=f"to the {jn}")
        e = np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(t))])
        axes[1].plot(t, e, color=c, label=f"to the {jn}")
    axes[0].set_ylabel("GAS power to joint [W]")
    axes[1].set_ylabel("cumulative energy [J]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        _task_boundaries(ax, ds)
        ax.axhline(0, color="0.5", lw=0.6)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def filmstrip(ds: xr.Dataset, params: LegParams | None = None, frames: int = 12) -> plt.Figure:
    """Snapshots of the leg at evenly spaced times, ZMP marked on the floor."""
    fig, axes = plt.subplots(1, frames, figsize=(1.3 * frames, 2.6))
    times = np.linspace(ds.time.values[0], ds.time.values[-1], frames)
    for ax, t in zip(axes, times, strict=True):
        snap = ds.sel(time=t, method="nearest")
        draw_leg(ax, snap.q.values, params)
        ax.plot(float(snap.x_zmp), 0, "^", color="purple", ms=6)
        ax.set_xlim(-0.45, 0.6)
        ax.set_ylim(-0.05, 1.3)
        ax.set_axis_off()
        ax.set_title(f"{float(snap.time):.1f} s", fontsize=7)
    fig.tight_layout()
    return fig


def plot_convergence(h: np.ndarray, errors: Mapping[str, np.ndarray]) -> plt.Figure:
    """Error against step size on log axes, with reference slopes 2 and 4."""
    fig, ax = plt.subplots(figsize=(5, 3.6))
    for name, err in errors.items():
        ax.loglog(h, err, "o-", label=name)
    ref = np.asarray(errors[next(iter(errors))])
    for order, style in ((2, "--"), (4, ":")):
        ax.loglog(h, ref[-1] * (h / h[-1]) ** order, style, color="0.5", label=f"slope {order}")
    ax.set_xlabel("segment length h [s]")
    ax.set_ylabel("error at the final time")
    # h spans less than a decade: minor tick labels on a log axis would run into each other
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xticks(h, [f"{v:.2g}" for v in h])
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
