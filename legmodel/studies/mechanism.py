"""Why a muscle carries energy or not: how far the tasks stretch it.

A muscle is a spring in series with its motor: it stores energy only where the joints lengthen
it, by its joint-driven elongation r . q (eq. 5 without the motor's part p). A waypoint held in a
squat costs the SEAs their gravity torques; a spring stretched by the squat can carry part of
them for free. This module measures that stretch at every waypoint of a task sequence (the hip at
the angle that holds the pose, as ``tasks.holding_hip_angle`` chooses it), muscle by muscle.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..model.actuators import MUSCLES
from ..model.params import ActuatorParams, LegParams
from ..model.tasks import TaskSequence, holding_hip_angle
from ..results import elongation
from .protocol import Setting, Study

__all__ = ["stretch", "stretch_rows", "joint_powers", "transfer", "DESIGNED", "DESIGNED_CONFIGS", "DESIGNED_STARTS",
           "designed_specs", "designed_folder", "from_setting", "STUDY"]


def stretch(tasks: TaskSequence, muscle: str, params: ActuatorParams | None = None,
            leg: LegParams | None = None) -> np.ndarray:
    """The joint-driven elongation r . q [m] of ``muscle`` at each waypoint (eq. 5), positive where
    the pose stretches it."""
    r = np.asarray((params or ActuatorParams()).radius(muscle))
    out = []
    for t1, t2 in tasks.waypoints:
        t3, _ = holding_hip_angle(t1, t2, leg)
        out.append(float(r @ np.array([t1, t2, t3])))
    return np.array(out)


def stretch_rows(tasks: TaskSequence, muscles: tuple[str, ...] = tuple(MUSCLES), params: ActuatorParams | None = None,
                 leg: LegParams | None = None) -> list[dict]:
    """One row per waypoint: its angles and each muscle's stretch [cm]."""
    table = {m: 100 * stretch(tasks, m, params, leg) for m in muscles}
    return [{"waypoint": i + 1, "theta1 [rad]": w[0], "theta2 [rad]": w[1],
             **{f"{m} [cm]": table[m][i] for m in muscles}} for i, w in enumerate(tasks.waypoints)]


def joint_powers(ds, muscle: str) -> tuple[np.ndarray, np.ndarray]:
    """The power [W] a muscle's spring delivers to each joint over a result ``ds``: its torque
    -r_i k Delta (eq. 12) times the joint rate, rows ankle, knee, hip. Where two rows have opposite
    signs the spring moves energy from one joint to the other (a biarticular transfer)."""
    r = ds.r.sel(actuator=muscle).values
    delta = elongation(ds, [muscle])[:, 0]  # eq. (5)
    tau = -np.outer(r, ds.k.sel(actuator=muscle).values * delta)
    return ds.time.values, tau * ds.qd.values.T


def transfer(ds, muscle: str) -> dict[str, float]:
    """What a biarticular spring moved over a result: the energy it delivered to each joint while
    taking it from the other [J] (the integral of the smaller of the two opposite joint powers)."""
    from ..ocp.verify import simpson

    t, P = joint_powers(ds, muscle)
    a, k = P[0], P[1]
    moved = np.where(a * k < 0, np.minimum(np.abs(a), np.abs(k)), 0.0)
    return {"to the ankle [J]": simpson(t, np.where(a > 0, moved, 0.0)),
            "to the knee [J]": simpson(t, np.where(k > 0, moved, 0.0)),
            "peak spring force [N]": float(np.max(ds.k.sel(actuator=muscle).values
                                               * (ds.p.sel(actuator=muscle).values
                                                  + ds.q.values @ ds.r.sel(actuator=muscle).values)))}


#: The designed sequence of the mechanism study (``data/tasks-ankle-led.json``).
DESIGNED = "ankle-led"


#: The configurations searched on it: the baseline, and the one whose only biarticular muscle is GAS.
DESIGNED_CONFIGS = ("0", "2")


#: Starts of each search on it: one, the paper's own pipeline (measured at paper size: the best of
#: six for config 2 was that one, 10.837 against 10.839-11.59).
DESIGNED_STARTS = 1


def designed_specs(specs: list, segments: int, quick: bool = False) -> list:
    """``specs`` of ``DESIGNED_CONFIGS`` on the designed sequence, on one mesh of ``segments`` (5 in
    the quick book, to show the method), searched from ``DESIGNED_STARTS``."""
    from ..model.tasks import load_tasks

    out = []
    for s in specs:
        if s.config.label not in DESIGNED_CONFIGS:
            continue
        s = s.on_one_mesh(5 if quick else segments, DESIGNED_STARTS)
        out.append(s.replace(tasks=load_tasks(DESIGNED, s.leg, s.settings.theta2_min)))
    return out


def designed_folder(results) -> Path:
    """Where the searches on the designed sequence are kept: beside the reproduction's ``results``."""
    return Path(results) / f"tasks-{DESIGNED}"


def from_setting(setting: Setting, pool: object | None, progress: Callable[[str], None] | None, inputs: dict) -> dict:
    """``DESIGNED_CONFIGS`` of the book searched on the designed sequence on the studies' mesh, cached
    beside the results: summary entries by configuration number."""
    from ..search.driver import Group, search_once

    group = Group(designed_specs(list(setting.specs), setting.mesh, setting.quick), designed_folder(setting.folder))
    return {int(label): e for label, e in search_once(group, pool, progress).items()}


STUDY = Study("mechanism", "the configurations on tasks designed to stretch GAS", from_setting,
              plan=lambda setting: 2 * 3,  # configs 0 and 2: stage (c), one start, its refinement
              notebook="fidelity")
