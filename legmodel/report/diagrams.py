"""The paper's schematic figures drawn by code: the leg (Fig. 1), the actuator (Fig. 2), the
co-design over a sequence of tasks (Fig. 4) and the pipeline of initial guesses (Fig. 5).

Drawn from the package's own parameters and names, so that a change of the model shows in its
picture; the equations named are the ones the code implements.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Arc, FancyArrowPatch, FancyBboxPatch

from ..model.leg import get_leg
from ..model.params import LegParams
from .plots import JOINT_COLOURS, draw_leg

__all__ = ["leg_model", "actuator_model", "task_series", "pipeline"]


def _box(ax: plt.Axes, x: float, y: float, text: str, w: float = 1.6, h: float = 0.7, colour: str = "#eef3f8") -> None:
    ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.03", fc=colour, ec="0.3"))
    ax.text(x, y, text, ha="center", va="center", fontsize=9.5)


def _arrow(ax: plt.Axes, a: tuple[float, float], b: tuple[float, float], text: str = "") -> None:
    ax.add_patch(FancyArrowPatch(a, b, arrowstyle="-|>", mutation_scale=12, color="0.3", lw=1.2))
    if text:
        ax.text((a[0] + b[0]) / 2, (a[1] + b[1]) / 2 + 0.12, text, ha="center", va="bottom", fontsize=8.5, color="0.25")


def leg_model(params: LegParams | None = None, q: tuple[float, float, float] = (-0.3, 0.7, -0.6)) -> plt.Figure:
    """Fig. 1: links l_i from the ankle, knee and hip (angles theta_i, relative), the link masses at
    their centres, the load m4 on top, the foot and its base of support from x_heel to x_toe."""
    params = params or LegParams()
    fig, ax = plt.subplots(figsize=(4.2, 4.6), layout="constrained")
    draw_leg(ax, np.array(q), params)
    pts = np.array(get_leg(params).points(np.array(q)))
    phi = np.cumsum(q)
    for i, name in enumerate(("ankle", "knee", "hip")):
        up = 90 + np.degrees(phi[i - 1] if i else 0.0)
        a0, a1 = sorted((up, up + np.degrees(q[i])))
        ax.add_patch(Arc(pts[:, i], 0.16, 0.16, theta1=a0, theta2=a1, color=JOINT_COLOURS[name], lw=1.5))
        dy = 0.08 if i == 0 else 0.0  # the ankle's label above the foot
        ax.text(pts[0, i] + 0.1, pts[1, i] + dy, f"θ{i + 1} ({name})", fontsize=9.5, color=JOINT_COLOURS[name],
                va="center")
        mid = (pts[:, i] + pts[:, i + 1]) / 2
        ax.plot(*mid, "o", color="0.3", ms=6)
        ax.text(mid[0] - 0.05, mid[1], f"l{i + 1}, m{i + 1}", fontsize=9.5, ha="right", va="center")
    ax.text(pts[0, 3] + 0.06, pts[1, 3], "load m4", fontsize=9.5, va="center")
    ax.annotate("", (params.x_heel, -0.04), (params.x_toe, -0.04), arrowprops={"arrowstyle": "<->", "color": "0.3"})
    ax.text((params.x_heel + params.x_toe) / 2, -0.1, "base of support: x_heel to x_toe", fontsize=8.5, ha="center")
    ax.text(0.35, 0.9, "× CoM", color="crimson", fontsize=9.5)
    ax.set(xlim=(-0.6, 0.7), ylim=(-0.15, 1.4))
    ax.set_axis_off()
    return fig


def actuator_model() -> plt.Figure:
    """Fig. 2: a motor drives the pretension p through the transmission n (eq. 4); the spring k is
    stretched by Delta = p + r . q (eq. 5) and pulls the joints it spans with torques -r k Delta."""
    fig, ax = plt.subplots(figsize=(8, 2.2), layout="constrained")
    _box(ax, 0.8, 1, "motor\nτ_m, inertia I_m", w=1.4)
    _box(ax, 3.1, 1, "transmission n\n(ball screw, gears)", w=1.6)
    _box(ax, 5.6, 1, "spring k, force k Δ\n(Δ ≥ 0 for an MA)", w=1.9, colour="#fdf0dc")
    _box(ax, 8.3, 1, "pulleys r on the joints\nτ = -r k Δ", w=1.8)
    _arrow(ax, (1.5, 1), (2.3, 1), "n τ_m")
    _arrow(ax, (3.9, 1), (4.65, 1), "p")
    _arrow(ax, (6.55, 1), (7.4, 1), "Δ")
    ax.text(4.6, 0.25, "eq. (4): n² I_m p'' + n² d_m p' + k Δ = n τ_m        eq. (5): Δ = p + r·q", fontsize=9.5,
            ha="center")
    ax.set(xlim=(0, 9.3), ylim=(0, 1.6))
    ax.set_axis_off()
    return fig


def task_series(n_tasks: int = 4) -> plt.Figure:
    """Fig. 4: the tasks as sub-problems in series, each with its own duration and trajectory, the
    end of one the start of the next, and one design gamma (every muscle's k and n) shared by all."""
    fig, ax = plt.subplots(figsize=(8, 2.6), layout="constrained")
    xs = np.linspace(1.0, 7.4, n_tasks)
    names = [f"task {i + 1}" for i in range(n_tasks - 1)] + ["task N_t"]
    for i, (x, name) in enumerate(zip(xs, names, strict=True)):
        _box(ax, x, 0.8, f"{name}\nT_{i + 1 if i < n_tasks - 1 else 'N_t'}, q(t), τ_m(t)", w=1.5)
        _arrow(ax, (4.2, 2.0), (x, 1.17))
        if i:
            _arrow(ax, (xs[i - 1] + 0.75, 0.8), (x - 0.75, 0.8), "state" if i == 1 else "")
    _box(ax, 4.2, 2.2, "design γ = (k, n) of every muscle: one for all tasks", w=4.2, colour="#fdf0dc")
    ax.set(xlim=(0, 8.4), ylim=(0.2, 2.7))
    ax.set_axis_off()
    return fig


def pipeline(mesh: tuple[int, ...] = (10, 25, 50)) -> plt.Figure:
    """Fig. 5 as this package runs it: (a) rigid TO, (b) actuator states at the estimated design,
    (c) TO with the design fixed, (d) co-design from many starts; then the best few refined."""
    fig, ax = plt.subplots(figsize=(8.5, 2.6), layout="constrained")
    steps = [("(a) rigid TO\njoint torques", "#eef3f8"), ("(b) actuator states\nat Table III's design", "#eef3f8"),
             ("(c) TO, design fixed", "#eef3f8"), ("(d) co-design\nfrom many starts", "#fdf0dc")]
    xs = [0.9, 3.0, 5.1, 7.3]
    for (text, c), x in zip(steps, xs, strict=True):
        _box(ax, x, 1.6, text, w=1.7, colour=c)
    for a, b in zip(xs, xs[1:], strict=False):
        _arrow(ax, (a + 0.85, 1.6), (b - 0.85, 1.6))
    sizes = " → ".join(str(m) for m in mesh)
    _box(ax, 4.2, 0.45, f"the best few optima refined on {sizes} segments per task, the best kept", w=5.6)
    _arrow(ax, (7.3, 1.25), (6.6, 0.8))
    ax.text(0.9, 2.15, f"all on {mesh[0]} segments per task", fontsize=8.5, color="0.3")
    ax.set(xlim=(0, 8.4), ylim=(0, 2.4))
    ax.set_axis_off()
    return fig
