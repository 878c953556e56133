"""Which coarse optima go on to the finer meshes, and what a result file records of every start.

The coarse mesh ranks optima within a few per cent in the wrong order often enough (config 3,
config 4) that one best start is not enough: the best few distinct ones go on, and the one whose
motion is most unlike theirs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ..model.design import Design
from ..ocp.problem import StageResult
from .starts import StartPlan

__all__ = ["REFINE_WITHIN", "REFINE_MAX", "REFINE_APART", "MIDDLE_ITER", "Coarse", "candidates", "motion_apart",
           "best_candidate", "ranking", "distinct_optima", "start_records"]

#: The ``REFINE_MAX`` best distinct coarse optima go through the middle mesh sizes, and the best there on
#: to the final mesh. Always three: a coarse optimum far below the rest can be the coarse mesh's own
#: (config 3: 70.3 on 10 segments, others 83-88; unconverged on 25). ``REFINE_WITHIN``: see ``REFINE_APART``.
REFINE_WITHIN, REFINE_MAX = 0.03, 3
#: Besides those, of the other distinct optima within ``REFINE_WITHIN``, the one whose motion is
#: farthest from theirs, if it differs from each of them by more than this factor in some task's
#: duration: the coarse mesh ranks config 3's motions in the wrong order (seed 2: the three best
#: coarse, 85.68-87.28, went to 86.03 on 25 segments; the worst of its six, 87.55, to 84.81).
REFINE_APART = 1.25
#: Iteration budget on the middle mesh of every candidate but the best coarse one: one that has
#: not converged by then is dropped (config 3's second candidate crept for 650 s at 25 and 50).
MIDDLE_ITER = 400


@dataclasses.dataclass(frozen=True, eq=False)
class Coarse:
    """One start's stages so far (a coarse optimum, later a candidate on finer meshes): its
    configuration, its index among the configuration's starts, its plan, every stage solved
    and the energy of the first-mesh solve E_total [J] (None where not computed)."""

    label: str
    index: int
    start: StartPlan
    stages: list[StageResult]
    E_total: float | None = None

    @property
    def last(self) -> StageResult:
        """The latest stage: the coarse optimum, or the candidate on the mesh it reached."""
        return self.stages[-1]

    def line(self) -> str:
        """The start's progress line of the search."""
        return (f"config {self.label} start {self.index} ({self.start.name}): {self.last.objective:.6g} "
                f"{self.last.status}, {self.last.wall_s:.0f} s")


def candidates(starts: list[Coarse]) -> list[Coarse]:
    """The coarse optima worth refining: converged and distinct; the ``REFINE_MAX`` best of them and,
    of the others within ``REFINE_WITHIN`` of the best, the one whose motion is most unlike theirs
    (``REFINE_APART``)."""
    ok = sorted((s for s in starts if s.last.success), key=lambda s: s.last.objective)
    if not ok:  # nothing converged: refine the best end, loudly unconverged
        return sorted(starts, key=lambda s: s.last.objective)[:1]
    best, distinct = ok[0].last.objective, []
    for s in ok:
        if all(abs(s.last.objective - c.last.objective) > 1e-4 * abs(best) for c in distinct):
            distinct.append(s)
    out = distinct[:REFINE_MAX]
    rest = [s for s in distinct[REFINE_MAX:] if s.last.objective <= best + REFINE_WITHIN * abs(best)]
    nearest = lambda s: min(motion_apart(s, c) for c in out)  # noqa: E731
    far = max(rest, key=nearest, default=None)
    return out + [far] if far is not None and nearest(far) > REFINE_APART else out


def motion_apart(a: Coarse, b: Coarse) -> float:
    """How unlike two starts' motions are: the largest factor (>= 1, no unit) between their
    durations T_i [s] of one task (the free times of eqs. 40-41). A ratio, not a difference, so that
    a short task counts as much as a long one; config 3's basins differ in which task gets the
    long, slow part of the motion."""
    ta, tb = (np.asarray(s.last.solution.T, float) for s in (a, b))
    return float(np.exp(np.max(np.abs(np.log(ta / tb)))))


def best_candidate(cands: list[Coarse]) -> Coarse:
    """Converged first, then the lowest objective of the last stage."""
    return min(cands, key=ranking)


def ranking(c: Coarse) -> tuple[bool, float]:
    """The order of candidates on one mesh: converged first, then the lower objective."""
    return not c.last.success, c.last.objective


def distinct_optima(starts: Sequence[Coarse]) -> list[Coarse]:
    """The converged starts, best first, one of each objective (within 1e-4 of the best, as
    ``ranking.candidates`` tells them apart)."""
    ok = sorted((s for s in starts if s.last.success), key=lambda s: s.last.objective)
    out: list[Coarse] = []
    for s in ok:
        if all(abs(s.last.objective - c.last.objective) > 1e-4 * abs(ok[0].last.objective) for c in out):
            out.append(s)
    return out


def start_records(starts: list[Coarse], refined: dict[int, StageResult], chosen: int,
                  muscles: Sequence[str]) -> list[dict]:
    """What a result file records of every start: kind, starting design, the coarse optimum (its
    objective, status, motion: T_total and each task's duration, and design: k and n of the
    co-designed ``muscles``) and, when refined, the refined objective."""
    out = []
    for s in starts:
        r = s.last
        k, n = Design.from_vector(muscles, r.solution.gamma).lists()
        T = np.asarray(r.solution.T, float)
        rec = {"index": s.index, "kind": s.start.name, "design0": s.start.design0, "retime": s.start.retime,
               "objective": r.objective, "status": r.status, "converged": r.success,
               "T_total": float(T.sum()), "T_task": T.tolist(), "E_total": s.E_total,
               "wall_s": r.wall_s + r.build_s, "chosen": s.index == chosen,
               "k": k, "n": n}
        if s.index in refined:
            f = refined[s.index]
            rec.update(refined_objective=f.objective, refined_converged=f.success)
        out.append(rec)
    return out
