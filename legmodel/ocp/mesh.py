"""Moving a solution between meshes: the collocation interpolant sampled on another grid.

Used by mesh continuation (solve on few segments, where a solve takes seconds, then refine).
"""

from __future__ import annotations

import numpy as np

from .collocation import quadratic_inputs
from .problem import Guess, StageProblem

__all__ = ["resample"]


def resample(problem: StageProblem, sol: Guess, segments: int) -> Guess:
    """``sol`` (on ``problem``'s mesh) interpolated onto ``segments`` segments per task.

    Positions are measured in task units (task i spans [i, i + 1)), so each task keeps its
    duration and its waypoint falls on a knot of the new mesh.
    """
    N1, nt = problem.N, problem.tasks.n_tasks
    a = problem.points(sol)["a"]
    A0, AC, A1 = a[:, 0:-1:2], a[:, 1::2], a[:, 2::2]
    h_old = np.repeat(sol.T / N1, N1)

    def at(x: np.ndarray) -> tuple[np.ndarray, ...]:
        k = np.minimum(np.floor(x * N1 + 1e-12).astype(int), nt * N1 - 1)
        sigma = x * N1 - k
        s, v, acc = problem.method.dense(h_old[k], sol.S[:, k], sol.V[:, k], A0[:, k], sol.S[:, k + 1],
                                         sol.V[:, k + 1], A1[:, k], AC[:, k], sigma)
        return s, v, acc, quadratic_inputs(sol.U[:, k], sol.UC[:, k], sol.U[:, k + 1], sigma)

    knots = np.concatenate([np.arange(nt * segments) / segments, [float(nt)]])
    mids = (np.arange(nt * segments) + 0.5) / segments
    S, V, A, U = at(knots)
    SC, VC, ACm, UC = at(mids)
    S[:, -1], V[:, -1], U[:, -1] = sol.S[:, -1], sol.V[:, -1], sol.U[:, -1]
    A[:, -1] = A1[:, -1]
    return Guess(sol.T.copy(), S, V, U, UC, None if sol.gamma is None else sol.gamma.copy(), A, (SC, VC, ACm))
