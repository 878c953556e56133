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

__all__ = ["Pendulum", "solve", "resonant_k"]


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

    def f(x, u):  # m l^2 theta'' = -m g l sin(theta) - k theta + u
        return ca.vertcat(x[1], (-p.m * p.g * p.l * ca.sin(x[0]) - k * x[0] + u) / (p.m * p.l**2))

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
    return {"k": float(sol.value(k)), "cost": float(sol.value(cost)), "t": t,
            "theta": sol.value(X[0, :]), "u": sol.value(U), "status": opti.stats()["return_status"]}
