"""Trajectories between physical units and a stage's decision vector, and sampled at its points."""

from __future__ import annotations

import numpy as np

from .layout import Guess

__all__ = ["pack", "unpack", "points", "motor_n"]


def motor_n(problem, gamma: np.ndarray | None) -> np.ndarray:
    """Transmission n of every actuator (ones for the rigid stage's joint torques)."""
    if problem.stage == "rigid":
        return np.ones(3)
    sys_ = problem.system
    if not sys_.n_gamma:
        return sys_.n_fixed
    g = gamma if gamma is not None else problem.gamma_fixed
    return sys_.full_design(np.asarray(g))[1]


def pack(problem, guess: Guess) -> np.ndarray:
    """Decision vector from a physical-unit guess (motor torques become output efforts n tau_m)."""
    lay, N, K = problem.layout, problem.N, problem.K
    n = motor_n(problem, guess.gamma)[:, None]
    values = {"h": np.repeat(guess.T / N, N)[None, :], "S": guess.S, "V": guess.V, "W": guess.U * n}
    if "WC" in lay:
        values["WC"] = (guess.UC * n)[problem.free_midpoint_rows]
    if "log_gamma" in lay:
        values["log_gamma"] = np.repeat(np.log10(guess.gamma)[:, None], K + 1, axis=1)
    if "A" in lay:
        pts = points(problem, guess)  # the guess's own accelerations and midpoints when it has them
        values["A"] = pts["a"][:, 0::2]
        if "SC" in lay:
            values.update(SC=pts["s"][:, 1::2], VC=pts["v"][:, 1::2], AC=pts["a"][:, 1::2])
    return np.clip(lay.pack(values), problem.lbx, problem.ubx)


def unpack(problem, x: np.ndarray) -> Guess:
    """Physical-unit trajectory from a decision vector."""
    lay = problem.layout
    val = lay.unpack(x)
    if "log_gamma" in lay:  # projected onto eq. (46): IPOPT relaxes bounds by ~1e-8
        b = lay["log_gamma"]
        gamma = np.clip(10 ** val["log_gamma"][:, 0], 10 ** b.lb[:, 0], 10 ** b.ub[:, 0])
        gamma = np.clip(gamma, *problem.config.design_bounds())
    else:
        gamma = None if problem.gamma_fixed is None else problem.gamma_fixed.copy()
    n = motor_n(problem, gamma)[:, None]
    U = val["W"] / n
    UC = 0.5 * (U[:, :-1] + U[:, 1:])
    free = problem.free_midpoint_rows
    if "WC" in val:
        UC[free] = val["WC"] / n[free]
    mid = (val["SC"], val["VC"], val["AC"]) if "SC" in val else None
    return Guess(val["h"].ravel()[::problem.N] * problem.N, val["S"], val["V"], U, UC, gamma, val.get("A"), mid)


def points(problem, sol: Guess) -> dict[str, np.ndarray]:
    """Every collocation point (knots and midpoints, in time order) of a solution.

    Returns time t, coordinates s, rates v, accelerations a, inputs u (physical), the task index,
    whether the point is a knot, and the step lengths h.
    """
    sys_, K, N = problem.system, problem.K, problem.N
    gamma = np.zeros(0) if sol.gamma is None else sol.gamma
    t_knot = problem.time_grid(sol.T)
    h = np.diff(t_knot)
    if sol.A is not None and sol.mid is not None and sol.A.shape == sol.S.shape and sol.mid[0].shape[1] == K:
        # the solution's own accelerations and midpoints (separated formulation). Re-derived
        # midpoint states differ from them slightly, and the stiff SEA spring turns that into
        # large midpoint accelerations (as in stage (b)): it is not the returned trajectory
        A, (SC, VC, AC) = sol.A, sol.mid
    else:
        A = np.array(sys_.acceleration.map(K + 1)(sol.S, sol.V, sol.U, gamma))
        SC, VC = problem.method.midpoint_state(h, sol.S[:, :-1], sol.V[:, :-1], A[:, :-1], sol.S[:, 1:],
                                               sol.V[:, 1:], A[:, 1:])
        AC = np.array(sys_.acceleration.map(K)(SC, VC, sol.UC, gamma))
    out = {}
    for name, knot, mid in (("s", sol.S, SC), ("v", sol.V, VC), ("a", A, AC), ("u", sol.U, sol.UC)):
        out[name] = np.zeros((knot.shape[0], 2 * K + 1))
        out[name][:, 0::2], out[name][:, 1::2] = knot, mid
    t = np.zeros(2 * K + 1)
    t[0::2], t[1::2] = t_knot, t_knot[:-1] + h / 2
    task = np.zeros(2 * K + 1, int)
    task[1::2] = task[2::2] = np.arange(K) // N  # a knot belongs to the task that ends there
    out.update(t=t, task=task, knot=np.arange(2 * K + 1) % 2 == 0, h=h)
    return out
