"""Task sequences (Section III-A, IV-A.3): waypoints on the ankle and knee angles.

The paper gives its waypoints only in Fig. 6, which we do not have, so the package ships a
reconstructed sequence (``data/tasks-paper.json``, design.md section 6). A sequence starts and
ends upright at rest; every task ends at a waypoint (theta1, theta2); theta3 is free. Each
waypoint is checked against the joint limits and for a statically holdable pose: some theta3
within its limits puts the whole-body CoM over the base of support.

A waypoint may be held (the task file's ``"hold"``, seconds; the question of Section V-C): the
hold is a task of its own, to the same waypoint, whose duration is fixed and in which the whole
pose stays at rest (q constant, qd = qdd = 0). So every count of tasks, durations and segments
below includes the holds.
"""

from __future__ import annotations

import dataclasses
import json
from importlib import resources
from pathlib import Path

import numpy as np

from .jsonfile import read_json
from .leg import get_leg
from .params import LegParams, ParameterError, finite_numbers

__all__ = ["TaskSequence", "TaskError", "load_tasks", "packaged", "short_tasks", "holding_hip_angle", "validate"]


class TaskError(ValueError):
    """A task sequence that the problem cannot accept."""


@dataclasses.dataclass(frozen=True)
class TaskSequence:
    """Waypoints [rad] of (theta1, theta2) reached at the end of each task, the last one upright."""

    waypoints: tuple[tuple[float, float], ...]
    name: str = "custom"
    description: str = ""
    #: the problem's reading a fitted sequence belongs to, as ``--set`` assignments (SECTION.FIELD,
    #: value), applied by ``search.driver.specs_for`` before the caller's own overrides
    reading: tuple[tuple[str, object], ...] = ()
    #: per task: 0 for a move, else the fixed duration [s] of a hold of the previous task's waypoint
    #: (empty: no holds); ``with_holds`` builds it from holds per waypoint
    holds: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "holds", tuple(float(h) for h in self.holds) if any(self.holds) else ())

    @property
    def n_tasks(self) -> int:
        return len(self.waypoints)

    def hold(self, i: int) -> float:
        """The fixed duration [s] of task i if it is a hold, else 0."""
        return self.holds[i] if self.holds else 0.0

    @property
    def moves(self) -> list[int]:
        """The tasks whose duration is free (eqs. 40-42): every one but the holds."""
        return [i for i in range(self.n_tasks) if not self.hold(i)]

    @classmethod
    def with_holds(cls, waypoints, holds, name: str = "custom", description: str = "",
                   reading: tuple = (), source: str | None = None) -> TaskSequence:
        """A sequence whose waypoint i is held ``holds[i]`` seconds after it is reached (0: not held);
        ``source`` (the file) names it in errors, else ``name``."""
        _check_holds(holds, len(waypoints), source or name)
        tasks, times = [], []
        for w, h in zip(waypoints, holds, strict=True):
            tasks.append(tuple(w))
            times.append(0.0)
            if h > 0:
                tasks.append(tuple(w))
                times.append(float(h))
        return cls(tuple(tasks), name, description, tuple(reading), tuple(times))

    def per_waypoint(self) -> tuple[tuple[tuple[float, float], ...], tuple[float, ...]]:
        """The waypoints as a task file lists them, and each one's hold [s] (``with_holds`` inverted)."""
        way, holds = [], []
        for i, w in enumerate(self.waypoints):
            if self.hold(i):
                holds[-1] = self.hold(i)
            else:
                way.append(w)
                holds.append(0.0)
        return tuple(way), tuple(holds)

    def as_array(self) -> np.ndarray:
        """(n_tasks + 1, 2): the upright start, then every waypoint."""
        return np.vstack([[0.0, 0.0], np.asarray(self.waypoints, float)])

    def to_dict(self) -> dict:
        way, holds = self.per_waypoint()
        out = {"name": self.name, "description": self.description, "waypoints": [list(w) for w in way]}
        if self.holds:  # only then: the keys of sequences without holds stand
            out["hold"] = list(holds)
        if self.reading:  # only then: the keys of sequences without one stand
            out["reading"] = dict(self.reading)
        return out


def holding_hip_angle(theta1: float, theta2: float, params: LegParams | None = None,
                      margin: float = 0.05, samples: int = 721) -> tuple[float, float]:
    """A hip angle theta3 that holds the pose statically, and the CoM x [m] it gives.

    Among the hip angles within the joint limits that put the CoM over the foot (``margin`` [m]
    inside its edges), the one with the trunk closest to vertical; if there is none, the one
    with the CoM closest to the middle of the foot. A coarse scan is enough: it only decides
    holdability and seeds the initial guess.
    """
    params = params or LegParams()
    leg = get_leg(params)
    theta3 = np.linspace(params.q_min[2], params.q_max[2], samples)
    q = np.vstack([np.full(samples, theta1), np.full(samples, theta2), theta3])
    x = np.array(leg.com.map(samples)(q))[0]
    inside = (x >= params.x_heel + margin) & (x <= params.x_toe - margin)
    if inside.any():
        trunk = np.abs(theta1 + theta2 + theta3)
        best = int(np.argmin(np.where(inside, trunk, np.inf)))
    else:
        best = int(np.argmin(np.abs(x - 0.5 * (params.x_heel + params.x_toe))))
    return float(theta3[best]), float(x[best])


def _check_holds(holds, count: int, source: str, what: str = "waypoint") -> None:
    if len(holds) != count:
        raise TaskError(f"{source}: 'hold' has {len(holds)} value{'s' * (len(holds) != 1)} for {count} {what}s")
    for i, h in enumerate(holds, start=1):
        if not np.isfinite(h) or h < 0:
            raise TaskError(f"{source}: hold {h!r} s at {what} {i}: a hold is a finite duration >= 0 s")


def validate(tasks: TaskSequence, params: LegParams | None = None, theta2_min: float = 0.0) -> None:
    """Refuse a sequence whose waypoints break a joint limit or cannot be held statically."""
    params = params or LegParams()
    if tasks.n_tasks < 1:
        raise TaskError("a task sequence needs at least one waypoint")
    last = tasks.waypoints[-1]
    if any(abs(v) > 1e-12 for v in last):
        raise TaskError(f"the last waypoint must be upright (0, 0), got {tuple(last)}")
    if tasks.holds:
        _check_holds(tasks.holds, tasks.n_tasks, tasks.name, "task")
    for i in range(tasks.n_tasks):
        if tasks.hold(i) and (i == 0 or tasks.hold(i - 1) or tasks.waypoints[i] != tasks.waypoints[i - 1]):
            raise TaskError(f"task {i + 1} is a hold but does not follow a move to its waypoint")
    lower = (params.q_min[0], min(params.q_min[1], theta2_min))
    names = ("theta1", "theta2")
    way = tasks.per_waypoint()[0]  # as the task file numbers them
    for i, w in enumerate(way, start=1):
        if len(w) != 2 or not all(np.isfinite(w)):
            raise TaskError(f"waypoint {i} = {w!r}: needs two finite angles (theta1, theta2)")
        for j in range(2):
            if not lower[j] <= w[j] <= params.q_max[j]:
                raise TaskError(
                    f"waypoint {i}: {names[j]} = {w[j]:.4g} rad is outside the joint limits "
                    f"[{lower[j]:.4g}, {params.q_max[j]:.4g}]"
                )
        if i < len(way):
            _, x = holding_hip_angle(w[0], w[1], params)
            if not params.x_heel <= x <= params.x_toe:
                raise TaskError(
                    f"waypoint {i} = ({w[0]:.3g}, {w[1]:.3g}) cannot be held statically: the best hip "
                    f"angle leaves the CoM at x = {x:.3f} m, outside the foot [{params.x_heel}, {params.x_toe}]"
                )


def _waypoints(data: object, source: str) -> tuple[tuple[float, float], ...]:
    """The file's waypoints, each two finite angles [rad] (no bool, no NaN or Infinity), else one line
    naming the waypoint."""
    way = data.get("waypoints") if isinstance(data, dict) else None
    if not isinstance(way, list | tuple) or not way:
        raise TaskError(f"{source}: a task file needs a list 'waypoints' of [theta1, theta2] pairs [rad]")
    out = []
    for i, w in enumerate(way, start=1):
        try:
            out.append(finite_numbers(f"waypoint {i}", w, 2, "angles [rad] (theta1, theta2)"))
        except ParameterError as err:
            raise TaskError(f"{source}: {err}") from None
    return tuple(out)


def _from_dict(data: dict, default_name: str, source: str | None = None) -> TaskSequence:
    """``source`` (the file) names it in errors, else ``default_name``."""
    source = source or default_name
    waypoints = _waypoints(data, source)
    reading = data.get("reading", {})
    if not isinstance(reading, dict) or not all(isinstance(k, str) and "." in k for k in reading):
        raise TaskError(f"{source}: 'reading' must map SECTION.FIELD names to values, e.g. "
                        '{"weights.w_time": 2.0}')
    name, description = data.get("name", default_name), data.get("description", "")
    if "hold" not in data:
        return TaskSequence(waypoints, name, description, tuple(sorted(reading.items())))
    hold = data["hold"]
    if isinstance(hold, int | float) and not isinstance(hold, bool):
        hold = [float(hold)] * (len(waypoints) - 1) + [0.0]  # every waypoint but the final rest
    if not isinstance(hold, list) or not all(isinstance(h, int | float) and not isinstance(h, bool) for h in hold):
        raise TaskError(f"{source}: 'hold' must be seconds, one number for every waypoint but the last "
                        f"or a list with one per waypoint, got {hold!r}")
    return TaskSequence.with_holds(waypoints, [float(h) for h in hold], name, description,
                                   tuple(sorted(reading.items())), source=source)


def packaged(name: object) -> bool:
    """Whether ``name`` names one of the package's sequences (``"paper"``, ``"short"``, ...), which
    ``load_tasks`` reads before any file of that name."""
    return (isinstance(name, str) and bool(name) and "/" not in name
            and resources.files("legmodel.model").joinpath(f"data/tasks-{name}.json").is_file())


def load_tasks(source: str | Path | list | dict | TaskSequence, params: LegParams | None = None,
               theta2_min: float = 0.0) -> TaskSequence:
    """A validated task sequence from a JSON file, a list of waypoints or a sequence.

    ``"paper"``, ``"short"``, ``"alt"``, ``"short-alt"`` and ``"calibrated"`` name the packaged
    sequences.
    """
    if isinstance(source, TaskSequence):
        tasks = source
    elif isinstance(source, list | tuple):
        tasks = _from_dict({"waypoints": source}, "custom")
    elif isinstance(source, dict):  # as ``TaskSequence.to_dict`` wrote it (a result file's specification)
        tasks = _from_dict(source, "custom")
    elif packaged(source):
        text = resources.files("legmodel.model").joinpath(f"data/tasks-{source}.json").read_text()
        tasks = _from_dict(json.loads(text), str(source))
    else:
        path = Path(source)
        tasks = _from_dict(read_json(path, "task", TaskError), path.stem, f"task file {path}")
        try:
            validate(tasks, params, theta2_min)
        except TaskError as err:
            raise TaskError(f"task file {path}: {err}") from None
        return tasks
    validate(tasks, params, theta2_min)
    return tasks


def short_tasks() -> TaskSequence:
    """A 3-task sequence for tests and quick builds."""
    return load_tasks("short")
