"""Forward simulation with scipy, independent of the optimiser.

It calls the same CasADi acceleration functions as the collocation, so a mismatch between a
simulated and an optimised trajectory can only come from the transcription.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from .leg import Model
from .params import LegParams
from .system import ActuatedSystem, RigidSystem, get_system

__all__ = ["simulate", "passive_leg", "Trajectory"]

Inputs = Callable[[float], np.ndarray]


class Trajectory:
    """Times t [s], coordinates s (n_t, n_s) and rates v (n_t, n_s) of a simulation."""

    def __init__(self, t: np.ndarray, s: np.ndarray, v: np.ndarray, status: int, message: str):
        self.t, self.s, self.v = t, s, v
        self.success, self.message = status == 0, message


def simulate(system: RigidSystem | ActuatedSystem, s0: np.ndarray, v0: np.ndarray,
             inputs: Inputs, t_span: tuple[float, float], gamma: np.ndarray | None = None,
             t_eval: np.ndarray | None = None, rtol: float = 1e-10, atol: float = 1e-10,
             method: str = "DOP853", events: Callable | None = None) -> Trajectory:
    """Integrate ds/dt = v, dv/dt = a(s, v, u(t), gamma) (eq. 20) from (s0, v0)."""
    n = system.n_s
    gamma = np.zeros(system.n_gamma) if gamma is None else np.asarray(gamma, float)
    acc = system.acceleration

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        a = np.asarray(acc(x[:n], x[n:], inputs(t), gamma)).ravel()
        return np.concatenate([x[n:], a])

    sol = solve_ivp(rhs, t_span, np.concatenate([s0, v0]), method=method, rtol=rtol, atol=atol,
                    t_eval=t_eval, events=events)
    return Trajectory(sol.t, sol.y[:n].T, sol.y[n:].T, sol.status, sol.message)


def passive_leg(q0: np.ndarray, qd0: np.ndarray, duration: float, model: Model = "complete",
                params: LegParams | None = None, n_eval: int = 201) -> Trajectory:
    """The unactuated leg falling from (q0, qd0): tau = 0 in eq. (1)."""
    system = get_system(None, params, model)
    t_eval = np.linspace(0.0, duration, n_eval)
    return simulate(system, np.asarray(q0, float), np.asarray(qd0, float),
                    lambda t: np.zeros(3), (0.0, duration), t_eval=t_eval)
