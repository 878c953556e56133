"""Co-design from scratch: a pendulum, a motor and a parallel spring whose stiffness is optimised.

The whole method of the book in one small problem a student can read whole (the teaching
chapter shows this file): Hermite-Simpson collocation written out, the stiffness k a decision
variable beside the motion and the torque, and a known answer to check it against. The
pendulum swings from +A to -A, at rest at both ends, in a given time; the motor pays copper
losses, proportional to the torque squared. A spring whose natural half-period is that time
makes the swing free (for small A): k* = m l^2 (pi / T)^2 - m g l.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

__all__ = ["Pendulum", "dynamics", "free_swing", "solve", "resonant_k", "draw", "animation"]


def _with_unit(default: float, unit: str) -> float:
    """A field's default with its unit kept beside it (``dataclasses.fields(p)[i].metadata["unit"]``)."""
    return dataclasses.field(default=default, metadata={"unit": unit})


@dataclasses.dataclass(frozen=True)
class Pendulum:
    """A point mass m at the end of a massless rod of length l, swung from +A to -A in T by a motor
    in parallel with a torsion spring whose stiffness (at most k_max) is co-designed; N segments."""

    m: float = _with_unit(1.0, "kg")
    l: float = _with_unit(0.5, "m")
    g: float = _with_unit(9.81, "m/s^2")
    A: float = _with_unit(0.3, "rad")
    T: float = _with_unit(0.5, "s")
    k_max: float = _with_unit(50.0, "N m/rad")
    N: int = _with_unit(30, "segments")

    def __post_init__(self) -> None:
        from ..model.params import ParameterError, positive

        positive(self, "m", "l", "g", "A", "T", "k_max")
        if not (isinstance(self.N, int) and self.N >= 2):
            raise ParameterError(f"Pendulum.N = {self.N!r}: must be a whole number >= 2")


def resonant_k(p: Pendulum, swings: int = 1) -> float:
    """The stiffness with which ``swings`` free half-periods (small amplitude) take T: no torque
    needed [N m / rad]. An odd number of swings ends at -A."""
    return p.m * p.l**2 * (swings * np.pi / p.T) ** 2 - p.m * p.g * p.l


def dynamics(p: Pendulum, k, x, u):
    """The state's rate: m l^2 theta'' = -m g l sin(theta) - k theta + u, for x = (theta, omega).
    Written once, for CasADi symbols and for numbers: the optimiser and the simulation share it."""
    return ca.vertcat(x[1], (-p.m * p.g * p.l * ca.sin(x[0]) - k * x[0] + u) / (p.m * p.l**2))


def free_swing(p: Pendulum, k: float = 0.0, t_end: float | None = None) -> dict:
    """The pendulum let go at +A with the motor off and a spring of stiffness k [N m/rad]: theta(t),
    omega(t) over ``t_end`` (default 2 T), and when it first comes to rest at the far side, its
    half-period [s]; the swing the motor must correct to arrive at -A at T exactly."""
    from scipy.integrate import solve_ivp

    def turned(t, x):  # omega back to zero after leaving +A: the far end of the swing
        return x[1]

    turned.direction = 1.0
    span = 2 * p.T if t_end is None else t_end
    run = solve_ivp(lambda t, x: np.array(dynamics(p, k, x, 0.0)).ravel(), (0.0, span), [p.A, 0.0], events=turned,
                    max_step=span / 400, rtol=1e-10, atol=1e-12)
    half = run.t_events[0][0] if run.t_events[0].size else float("nan")
    return {"t": run.t, "theta": run.y[0], "omega": run.y[1], "half_period": float(half)}


def solve(p: Pendulum, k_fixed: float | None = None, k0: float | None = None) -> dict:
    """Minimise the integral of u^2 over the swing; k free in [0, k_max] from ``k0`` (default
    k_max / 2) unless ``k_fixed``."""
    opti = ca.Opti()
    X = opti.variable(2, p.N + 1)  # theta [rad], omega [rad/s] at the knots
    XC = opti.variable(2, p.N)  # at the segment midpoints
    U = opti.variable(1, p.N + 1)  # motor torque [N m] at the knots
    UC = opti.variable(1, p.N)  # and at the midpoints
    k = opti.variable() if k_fixed is None else k_fixed
    h = p.T / p.N

    def f(x, u):
        return dynamics(p, k, x, u)

    cost = 0
    for i in range(p.N):
        x0, x1, xc = X[:, i], X[:, i + 1], XC[:, i]
        f0, f1, fc = f(x0, U[i]), f(x1, U[i + 1]), f(xc, UC[i])
        opti.subject_to(xc == (x0 + x1) / 2 + h / 8 * (f0 - f1))  # Hermite interpolation at the midpoint
        opti.subject_to(x1 - x0 == h / 6 * (f0 + 4 * fc + f1))  # Simpson quadrature of the dynamics
        cost += h / 6 * (U[i] ** 2 + 4 * UC[i] ** 2 + U[i + 1] ** 2)  # Simpson quadrature of the cost
    opti.subject_to(X[:, 0] == ca.vertcat(p.A, 0))  # at rest at +A ...
    opti.subject_to(X[:, -1] == ca.vertcat(-p.A, 0))  # ... and at rest at -A
    if k_fixed is None:
        opti.subject_to(opti.bounded(0, k, p.k_max))
        opti.set_initial(k, 0.5 * p.k_max if k0 is None else k0)
    t = np.linspace(0, p.T, p.N + 1)
    opti.set_initial(X[0, :], p.A * np.cos(np.pi * t / p.T))  # a cosine swing as the first guess
    opti.minimize(cost)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "tol": 1e-10})
    sol = opti.solve()
    return {"k": float(sol.value(k)), "cost": float(sol.value(cost)), "t": t, "theta": sol.value(X[0, :]),
            "omega": sol.value(X[1, :]), "u": sol.value(U), "status": opti.stats()["return_status"]}


def draw(ax, p: Pendulum, theta: float, k: float | None = None, labels: bool = True) -> None:
    """The pendulum at angle ``theta`` [rad] (from hanging straight down, positive to the right): the
    rod, the mass, the joint with its motor and, where ``k`` is given, the spring drawn as a coil."""
    x, y = p.l * np.sin(theta), -p.l * np.cos(theta)
    ax.plot([0, x], [0, y], color="0.2", lw=3)
    ax.plot(x, y, "o", color="tab:red", ms=16)
    ax.plot(0, 0, "s", color="0.35", ms=14)  # the motor at the joint
    if k is not None:
        a = np.linspace(0, 4 * np.pi, 200)
        r = 0.04 + 0.012 * a / (4 * np.pi)
        ax.plot(r * np.cos(a), r * np.sin(a), color="tab:blue", lw=1.5)
    ax.plot([-0.15, 0.15], [0.03, 0.03], color="0.4", lw=4)
    if labels:
        ax.annotate("m", (x, y), xytext=(12, -4), textcoords="offset points", fontsize=11)
        ax.annotate("l", (x / 2, y / 2), xytext=(8, 0), textcoords="offset points", fontsize=11)
        ax.annotate("motor u,\nspring k", (0, 0), xytext=(22, -26), textcoords="offset points", fontsize=10)
        arc = np.linspace(0, theta, 30)
        ax.plot(0.22 * np.sin(arc), -0.22 * np.cos(arc), color="0.5", lw=1)
        ax.annotate("θ", (0.22 * np.sin(theta / 2), -0.22 * np.cos(theta / 2)), xytext=(4, -12),
                    textcoords="offset points", fontsize=11)
        ax.plot([0, 0], [0, -p.l], ":", color="0.6", lw=1)
    ax.set_aspect("equal")
    ax.set_xlim(-0.45, 0.45)
    ax.set_ylim(-0.62, 0.12)
    ax.set_axis_off()


def animation(p: Pendulum, runs: dict[str, dict], frames: int = 40):
    """A plotly animation of one or more solved swings (name -> ``solve``'s answer) side by side in
    one frame, with Play and a time slider; it starts when its reader presses Play."""
    import plotly.graph_objects as go

    t = np.linspace(0.0, p.T, frames)
    names = list(runs)
    offset = {n: 1.1 * i for i, n in enumerate(names)}

    def rods(i: int) -> list:
        out = []
        for n in names:
            th = float(np.interp(t[i], runs[n]["t"], runs[n]["theta"]))
            x, y = offset[n] + p.l * np.sin(th), -p.l * np.cos(th)
            out.append(go.Scatter(x=[offset[n], x], y=[0, y], mode="lines+markers", name=n,
                                  line={"width": 4}, marker={"size": [8, 18]}))
        return out

    fig = go.Figure(data=rods(0), frames=[go.Frame(data=rods(i), name=f"{t[i]:.3f}") for i in range(frames)])
    steps = [{"method": "animate", "label": f"{v:.2f}", "args": [[f"{v:.3f}"], {"mode": "immediate",
             "frame": {"duration": 0, "redraw": False}}]} for v in t]
    fig.update_layout(
        height=360, margin={"t": 30, "b": 10, "l": 10, "r": 10}, showlegend=True,
        legend={"orientation": "h", "y": 1.08},
        xaxis={"range": [-0.6, 1.1 * len(names) - 0.5], "visible": False},
        yaxis={"range": [-0.65, 0.1], "visible": False, "scaleanchor": "x"},
        updatemenus=[{"type": "buttons", "showactive": False, "x": 0, "y": 0, "xanchor": "left", "yanchor": "top",
                      "buttons": [{"label": "Play", "method": "animate",
                                   "args": [None, {"frame": {"duration": 60, "redraw": False},
                                                   "fromcurrent": True}]}]}],
        sliders=[{"steps": steps, "currentvalue": {"prefix": "t = ", "suffix": " s"}, "x": 0.12, "len": 0.88}])
    return fig
