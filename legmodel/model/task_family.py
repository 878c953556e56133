"""A low-dimensional family of task sequences of the paper's kind (issue 36), to be fitted to the
paper's own tables (``studies.task_fit``).

A member takes the poses of a ``base`` sequence and moves them along the two directions the
reproduction found to matter, with the problem's two open readings beside them:

- ``depth``: every pose's knee flexion (and the backward lean) times this factor. The sensitivity
  map's strongest unknown on energy; the calibrated sequence is our reconstruction at depth 1.2565.
- ``ankle_lead``: the ankle's dorsiflexion per unit of knee flexion in the squats [rad/rad], the
  mean over the base's squats (each pose keeps its own share of it). GAS is stretched by a squat
  only above its knee-to-ankle radius ratio (``GAS_LEAD``, 0.467): our reconstruction's squats lead
  by 0.46 on average (three of them by 0.47-0.50, stretching GAS by at most 1.5 mm), and GAS is
  switched off on it; ``ankle-led``'s by 0.88, where config 2 co-designs GAS as Table III does.
- ``w_time`` [1/s] and ``path_cost``: the time weight and the reading of eq. (24), which set the
  pace (the paper's configs 3 and 4 end near T_max; config 0 at 12.33 s).

The bases are the packaged sequences ``paper`` (the reconstruction of Fig. 6: ten tasks with the
deepest squat fifth, which Figs. 7-9's recovery after task 5 in config 2 refers to) and
``ankle-led`` (six squats, then upright). Our reconstruction and the calibrated sequence are
members on the paper base, ``ankle-led`` on its own (``KNOWN``; a test rebuilds each); a fit moves
one base's poses. On the paper base, ankle-led's lead of 0.88 keeps the ankle within its limit
(-1.047 rad) only below depth 0.69.
"""

from __future__ import annotations

import dataclasses
import math
from typing import get_args

import numpy as np

from .params import TABLE_II_RADII, LegParams, PathCostForm
from .tasks import TaskSequence, load_tasks

__all__ = ["BASES", "PATH_COSTS", "GAS_LEAD", "TaskFamily", "squats", "lead_of", "poses", "limit_excess", "member",
           "KNOWN"]

#: The sequences whose poses a member moves.
BASES = ("paper", "ankle-led")
#: Readings of eq. (24): an integral over time (ours) or a sum over the collocation points.
PATH_COSTS: tuple[str, ...] = get_args(PathCostForm)
#: GAS's knee over ankle pulley radius (Table II): a squat stretches GAS only where the ankle
#: dorsiflexes more than this per unit of knee flexion.
GAS_LEAD = abs(dict(TABLE_II_RADII)["GAS"][1]) / abs(dict(TABLE_II_RADII)["GAS"][0])


@dataclasses.dataclass(frozen=True)
class TaskFamily:
    """One member of the family: ``base``'s poses at ``depth`` x their knee flexion, the ankle leading
    by ``ankle_lead`` rad per rad of knee flexion on average (None: the base's own), solved under
    ``w_time`` [1/s] and ``path_cost``."""

    base: str = "paper"
    depth: float = 1.0
    ankle_lead: float | None = None
    w_time: float = 1.0
    path_cost: str = "integral"

    def __post_init__(self) -> None:
        if self.base not in BASES:
            raise ValueError(f"task family: base {self.base!r}; choose one of {', '.join(BASES)}")
        if self.path_cost not in PATH_COSTS:
            raise ValueError(f"task family: path_cost {self.path_cost!r}; choose one of {', '.join(PATH_COSTS)}")
        for name in ("depth", "ankle_lead", "w_time"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"task family: {name} = {v!r}: must be a number > 0")

    def reading(self) -> tuple[tuple[str, object], ...]:
        """The member's reading as a task file carries it (only what differs from ours)."""
        out = []
        if self.path_cost != "integral":
            out.append(("method.path_cost", self.path_cost))
        if self.w_time != 1.0:
            out.append(("weights.w_time", float(self.w_time)))
        return tuple(sorted(out))


def squats(poses: np.ndarray) -> np.ndarray:
    """Which poses are squats: the knee flexed and the ankle dorsiflexed (not the lean, not upright)."""
    return (poses[:, 1] > 0) & (poses[:, 0] < 0)


def lead_of(tasks: TaskSequence) -> float:
    """The mean ankle lead of a sequence's squats [rad/rad]: dorsiflexion per unit of knee flexion."""
    w = np.asarray(tasks.waypoints, float)
    sq = squats(w)
    if not sq.any():
        raise ValueError(f"tasks {tasks.name}: no squat (knee flexed, ankle dorsiflexed) to take a lead from")
    return float(np.mean(-w[sq, 0] / w[sq, 1]))


def poses(fam: TaskFamily) -> np.ndarray:
    """The member's waypoints [rad], not yet checked: the base's times ``depth``, the squats' ankles
    leading by ``ankle_lead``."""
    base = load_tasks(fam.base)
    w = np.asarray(base.waypoints, float) * fam.depth
    if fam.ankle_lead is not None:
        w[squats(w), 0] *= fam.ankle_lead / lead_of(base)
    return np.round(w, 6)


def limit_excess(w: np.ndarray, leg: LegParams | None = None, theta2_min: float = 0.0) -> float:
    """How far [rad] the waypoints ``w`` go past the ankle's and knee's joint limits at worst (0 inside;
    the limits ``tasks.validate`` checks): a fit's measure of how far a member is from the family's
    feasible part."""
    leg = leg or LegParams()
    lo, hi = np.array([leg.q_min[0], min(leg.q_min[1], theta2_min)]), np.asarray(leg.q_max[:2])
    return float(np.max(np.maximum(0.0, np.maximum(lo - w, w - hi)), initial=0.0))


def member(fam: TaskFamily, leg: LegParams | None = None, theta2_min: float = 0.0) -> TaskSequence:
    """The family's sequence for ``fam``, validated (``tasks.TaskError`` where a pose cannot be held
    or leaves the joint limits)."""
    lead = fam.ankle_lead or lead_of(load_tasks(fam.base))
    name = f"{fam.base} family: depth {fam.depth:g}, ankle lead {lead:.3g}"
    description = (f"The {fam.base} sequence's poses with {fam.depth:g} x their knee flexion and the ankle "
                   f"leading by {lead:.3g} rad per rad of knee flexion (legmodel.model.task_family), under "
                   f"w_time = {fam.w_time:g} and the {fam.path_cost} path cost.")
    seq = TaskSequence(tuple((float(a), float(b)) for a, b in poses(fam)), name, description, fam.reading())
    return load_tasks(seq, leg, theta2_min)


#: The packaged sequences that are members, with their parameters (tested).
KNOWN: dict[str, TaskFamily] = {
    "paper": TaskFamily("paper"),
    "calibrated": TaskFamily("paper", depth=1.2565, w_time=5123.7478, path_cost="sum"),
    "ankle-led": TaskFamily("ankle-led"),
}
