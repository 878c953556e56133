"""A result embedded in another configuration: the seeds of the search and the certificate's repair.

Both rest on ``nesting.embed``: a solution of one configuration is a point of another that
contains its used muscles (Section IV's nesting), so it can start that configuration's solve.
"""

from __future__ import annotations

import numpy as np

from ..model.actuators import is_sea
from ..model.configurations import Configuration
from ..ocp.nesting import embed
from ..ocp.problem import Guess, StageProblem

__all__ = ["embed_solution", "embed_result"]


def embed_solution(problem: StageProblem, sol: Guess, target: Configuration) -> Guess:
    """A solution of ``problem`` as a point of configuration ``target`` (``nesting.embed``)."""
    pts = problem.points(sol)
    names = [a.name for a in problem.system.actuators]
    acts = {n: (pts["s"][3 + i], pts["v"][3 + i], pts["a"][3 + i], pts["u"][i]) for i, n in enumerate(names)}
    m = problem.config.muscles
    design = problem.config.split_design(sol.gamma)
    radii = {}
    if m:  # the solution's own radii (co-designed ones included)
        r = np.array(problem.system.radius(sol.gamma))
        radii = {name: r[3 + i].tolist() for i, name in enumerate(m)}
    return embed(sol.T, (pts["s"][:3], pts["v"][:3], pts["a"][:3]), acts, design, target, radii)


def embed_result(ds, target: Configuration) -> Guess:
    """A result file's solution as a point of configuration ``target`` (whose radii must be the file's,
    or co-designed)."""
    names = [str(a) for a in ds.actuator.values]
    radii = {n: ds.r.values[i].tolist() for i, n in enumerate(names) if not is_sea(n)}
    acts = {n: (ds.p.values[:, i], ds.pd.values[:, i], ds.pdd.values[:, i], ds.u.values[:, i])
            for i, n in enumerate(names)}
    design = {n: (float(ds.k.values[i]), float(ds.n.values[i])) for i, n in enumerate(names) if not is_sea(n)}
    return embed(ds.T_task.values, (ds.q.values.T, ds.qd.values.T, ds.qdd.values.T), acts, design, target, radii)
