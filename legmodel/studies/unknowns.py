"""The paper's unknowns: each quantity the paper does not pin down, with our reading and one or two
defensible alternatives, and how each reading changes a run specification (``apply``).

The sensitivity map (``sensitivity``) solves the baseline under each; the calibration fits two of them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from ..model.configurations import configuration
from ..model.params import LegParams
from ..model.spec import RunSpec
from ..model.tasks import TaskSequence, load_tasks

__all__ = ["Unknown", "UNKNOWNS", "unknown", "apply"]


@dataclasses.dataclass(frozen=True)
class Unknown:
    """One open reading: ``ours`` as text, ``values`` its alternatives as (label, value) pairs,
    ``why`` the reason for the range. ``scale`` is how a 2-D map spaces it (``log``, ``linear``,
    or None: not a number, so it cannot be mapped)."""

    name: str
    label: str
    ours: str
    values: tuple[tuple[str, object], ...]
    why: str
    scale: str | None = "log"
    ours_value: object = None


UNKNOWNS: tuple[Unknown, ...] = (
    Unknown("loss", "copper loss of eq. (34)", "κ = R / k_t^2 (69 W/(N m)^2 for the SEA motor)",
            (("eq. (34) literally: κ = k_t", "literal"),),
            "The paper names the torque constant as the coefficient; dimensionally it cannot be.", scale=None),
    Unknown("resistance", "winding resistance R", "the datasheet's, at 25 °C",
            (("x 1.5 (a hot winding)", 1.5),), "Copper at 100 °C has about 1.3-1.4 x its resistance at 25 °C.",
            scale="linear", ours_value=1.0),
    Unknown("depth", "depth of the reconstructed squats", "our reconstruction of Fig. 6 (x 1)",
            (("every waypoint x 0.75", 0.75), ("every waypoint x 1.25", 1.25)),
            "The waypoints are read from a figure we do not have; ±25 % keeps every pose holdable.",
            scale="linear", ours_value=1.0),
    Unknown("squats", "number of deep squats", "one squat at the deepest depth",
            (("none as deep: the deepest made as deep as the next", "fewer"),
             ("two: the next deepest made as deep as the deepest", "more")),
            "How many deep squats Fig. 6 shows is the least certain part of our reading.", scale=None),
    Unknown("order", "order of the tasks", "our reading of Fig. 6",
            (("reversed", "reversed"), ("shallow to deep", "sorted")),
            "The same poses in another order: what the order alone costs.", scale=None),
    Unknown("J4", "load inertia J4 [kg m^2]", "0 (a point load)",
            (("0.25 (a 10 kg load of ~0.5 m)", 0.25),), "Table I gives the load's mass, not its shape.",
            scale="linear", ours_value=0.0),
    Unknown("links", "link inertias J1-J3", "uniform rods, m l^2 / 12",
            (("x 0.5", 0.5), ("x 2", 2.0)), "Table I gives masses and lengths; the distribution is ours.",
            ours_value=1.0),
    Unknown("friction", "motor viscous friction d_m [N m s/rad]", "1e-3",
            (("1e-4", 1e-4), ("1e-2", 1e-2)),
            "Section IV-A gives d = 1e-3 for both actuators, without a unit or a word on where it acts.",
            ours_value=1e-3),
    Unknown("w_time", "time weight w_time [1/s]", "1 (the paper's weight)",
            (("0.25", 0.25), ("4", 4.0)), "The paper's weight, but what it multiplies (and how the cost was "
            "scaled) is not said.", ours_value=1.0),
    Unknown("path_cost", "path cost of eq. (24)", "an integral over time (Simpson's rule)",
            (("summed over the collocation points", "sum"),),
            "Eq. (24) is an integral, but a sum over the points is the simplest code of it. A sum weighs each "
            "task by its mean power, not its energy, so that a slow task costs less.", scale=None),
    Unknown("zmp", "ZMP formula", "cart-table, with the vertical acceleration", (("multibody", "multibody"),),
            "Eq. (37) is garbled: our reading of it as the cart-table model, and the exact multibody ZMP.",
            scale=None),
    Unknown("zmp_box", "ZMP bound [m]", "[-0.2, 0.5]",
            (("the foot itself, [-0.1, 0.4]", (-0.1, 0.4)), ("wider, [-0.3, 0.6]", (-0.3, 0.6))),
            "design.md gives the bound; the paper's own is not printed.", scale=None),
    Unknown("eps_power", "P+ smoothing width ε [W]", "1",
            (("0.3", 0.3), ("10", 10.0)), "Ours, not the paper's: its max(P, 0) is the limit ε -> 0. Below 0.3 W "
            "IPOPT creeps (measured: 0.1 W took 300 s, 0.3 W 18 s, objectives 0.04 % apart).", ours_value=1.0),
)


def unknown(name: str) -> Unknown:
    """The unknown called ``name`` (looked up in ``UNKNOWNS`` each time, so a caller may narrow it)."""
    found = next((u for u in UNKNOWNS if u.name == name), None)
    if found is None:
        raise ValueError(f"unknown {name!r}; choose one of {', '.join(u.name for u in UNKNOWNS)}")
    return found


def _tasks(spec: RunSpec, waypoints: np.ndarray, tag: str) -> TaskSequence:
    t = spec.tasks
    seq = TaskSequence(tuple((float(a), float(b)) for a, b in waypoints), f"{t.name}, {tag}",
                       f"{t.description} ({tag})")
    return load_tasks(seq, spec.leg, spec.settings.theta2_min)


def _squats(spec: RunSpec, which: str) -> TaskSequence:
    """The deepest squat made as deep as the next (``fewer``), or the next as deep as the deepest
    (``more``): both angles scaled, so the pose keeps its shape."""
    w = spec.tasks.as_array()[1:-1].copy()
    if len(w) < 2:
        raise ValueError(f"tasks {spec.tasks.name}: the squat alternatives need at least two waypoints before "
                         "the last")
    deepest, nxt = np.argsort(-w[:, 1])[:2]
    if which == "fewer":
        w[deepest] *= w[nxt, 1] / w[deepest, 1]
    else:
        w[nxt] *= w[deepest, 1] / w[nxt, 1]
    return _tasks(spec, np.vstack([w, [0.0, 0.0]]), f"{which} deep squats")


def _order(spec: RunSpec, how: str) -> TaskSequence:
    w = spec.tasks.as_array()[1:-1]
    w = w[::-1] if how == "reversed" else w[np.argsort(w[:, 1], kind="stable")]
    return _tasks(spec, np.vstack([w, [0.0, 0.0]]), f"order {how}")


def _motors(spec: RunSpec, factors: dict[str, float]) -> RunSpec:
    cfg = spec.config
    ap = cfg.params
    hot = {m: dataclasses.replace(getattr(ap, m), resistance=getattr(ap, m).resistance * f) for m, f in factors.items()}
    return spec.replace(config=configuration(cfg, dataclasses.replace(ap, **hot)))


def _links(spec: RunSpec, factor: float) -> RunSpec:
    lp = spec.leg
    rods = LegParams(**{**dataclasses.asdict(lp), "J1": None, "J2": None, "J3": None})
    return spec.replace(leg=dataclasses.replace(lp, **{f"J{i}": getattr(rods, f"J{i}") * factor for i in (1, 2, 3)}))


def _literal(spec: RunSpec, _: object) -> RunSpec:
    """Each motor's R scaled so that R / k_t^2 equals its k_t: eq. (34) read literally."""
    ap = spec.config.params
    return _motors(spec, {m: getattr(ap, m).torque_constant**3 / getattr(ap, m).resistance
                          for m in ("sea_motor", "ma_motor")})


def _field(section: str, name: str, kind: type = float) -> Callable[[RunSpec, object], RunSpec]:
    return lambda spec, value: spec.replace(**{section: dataclasses.replace(getattr(spec, section),
                                                                            **{name: kind(value)})})


_APPLY: dict[str, Callable[[RunSpec, object], RunSpec]] = {
    "loss": _literal,
    "resistance": lambda spec, v: _motors(spec, {"sea_motor": float(v), "ma_motor": float(v)}),
    "depth": lambda spec, v: spec.replace(tasks=_tasks(spec, spec.tasks.as_array()[1:] * float(v), f"depth x {v:g}")),
    "squats": lambda spec, v: spec.replace(tasks=_squats(spec, str(v))),
    "order": lambda spec, v: spec.replace(tasks=_order(spec, str(v))),
    "J4": _field("leg", "J4"),
    "links": _links,
    "friction": lambda spec, v: spec.override({"actuators.d_m": float(v)}),
    "w_time": _field("weights", "w_time"),
    "eps_power": _field("weights", "eps_power"),
    "zmp": _field("method", "zmp", str),
    "path_cost": _field("method", "path_cost", str),
    "zmp_box": _field("settings", "zmp_bounds", tuple),
}


def apply(spec: RunSpec, name: str, value: object) -> RunSpec:
    """``spec`` with the unknown ``name`` set to ``value`` (its own meaning: a factor, a depth scale,
    a task rearrangement, a weight, ...)."""
    unknown(name)
    return _APPLY[name](spec, value)
