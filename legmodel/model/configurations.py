"""Actuator configurations (Section II-C, Fig. 3): the paper's five, and any of your own.

A configuration is data: three SEAs (one per joint) plus named muscle-like actuators with their
pulley radii. The paper's five are built in (numbers 0-4); another is defined in Python
(``Configuration("sol-vas-gas", ("SOL", "VAS", "GAS"))``) or in a small JSON file::

    {"name": "sol-vas-gas", "muscles": {"SOL": [-0.075, 0, 0], "VAS": [0, 0.075, 0], "GAS": [-0.075, -0.035, 0]}}

with radii [m] on (ankle, knee, hip): each a finite number, zero where the muscle does not span the
joint, else of magnitude within ``RADIUS_RANGE`` (1 mm to 0.25 m: no pulley is smaller, none is
wider than half a link). A muscle of Table II (SOL, VAS, GMAX, GAS, RF, HAM) keeps Table II's signs,
the sign convention of eq. (5) (Delta = p + r . q): it spans the same joints in the same sense, its
radii may differ. Any other name is a muscle of your own, which the file must say it defines:
``"new_muscles": ["MINE"]`` (so that a typo such as ``SOLL`` is refused, not read as a new muscle).
Optional fields: "title", "actuators": any ``ActuatorParams`` field (for example {"n_max": 1e5,
"sea_k": 800}), "new_muscles", and "free_radii": muscles whose pulley radii are co-designed beside
k and n (beyond the paper), each radius's sign kept and its magnitude within
``radius_min``-``radius_max``, starting from the given one.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .actuators import Actuator, muscle, sea
from .design import Design
from .jsonfile import read_json
from .params import TABLE_II_RADII, ActuatorParams, ParameterError, finite_numbers

__all__ = ["Configuration", "ConfigurationError", "configuration", "distinct", "CONFIGURATIONS", "RADIUS_RANGE"]

#: The physical range [m] of a nonzero pulley radius's magnitude (the module's docstring).
RADIUS_RANGE = (1e-3, 0.25)
_TABLE_II = dict(TABLE_II_RADII)


class ConfigurationError(ValueError):
    """An unknown configuration, or a configuration file that cannot be read."""


@dataclasses.dataclass(frozen=True)
class Configuration:
    """Three SEAs plus the muscle-like actuators named in ``muscles`` (radii in ``params.radii``).

    number: the paper's configuration number (None for one of your own); label: the number, or
    the name, as in file names and tables; free_radii: muscles whose nonzero pulley radii are
    design variables (``radius_slots``), their radii in ``params.radii`` the start.
    """

    name: str
    muscles: tuple[str, ...]
    params: ActuatorParams = ActuatorParams()
    number: int | None = None
    title: str = ""
    free_radii: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "muscles", tuple(self.muscles))
        if isinstance(self.free_radii, str):
            raise ConfigurationError(f"configuration {self.name!r}: free_radii must be a list of muscle names, "
                                     f"not the string {self.free_radii!r}")
        object.__setattr__(self, "free_radii", tuple(self.free_radii))
        if len(set(self.muscles)) != len(self.muscles):
            raise ConfigurationError(f"configuration {self.name!r} names a muscle twice: {', '.join(self.muscles)}")
        known = dict(self.params.radii)
        missing = [m for m in self.muscles if m not in known]
        if missing:
            raise ConfigurationError(f"configuration {self.name!r}: no pulley radii for {', '.join(missing)}; "
                                     f"known muscles are {', '.join(known)}")
        for m in self.muscles:
            self._check_radii(m, known[m])
        self._check_free_radii()

    def _check_radii(self, m: str, r: tuple[float, float, float]) -> None:
        """Each nonzero radius within ``RADIUS_RANGE``; a Table II muscle with Table II's signs."""
        lo, hi = RADIUS_RANGE
        for joint, v in zip(("ankle", "knee", "hip"), r, strict=True):
            if v and not lo <= abs(v) <= hi:
                raise ConfigurationError(f"configuration {self.name!r}: {m}'s {joint} radius {v:g} m: a nonzero "
                                         f"pulley radius has a magnitude of {lo:g}-{hi:g} m")
        table = _TABLE_II.get(m)
        sign = lambda v: (v > 0) - (v < 0)  # noqa: E731
        if table is not None and [sign(v) for v in r] != [sign(v) for v in table]:
            raise ConfigurationError(
                f"configuration {self.name!r}: {m}'s radii {list(r)} m do not have Table II's signs "
                f"{list(table)} (the joints it spans and the sense it pulls, eq. 5); a muscle of other "
                "signs is one of your own: give it another name and list it in \"new_muscles\"")

    def _check_free_radii(self) -> None:
        ap = self.params
        unknown = [m for m in self.free_radii if m not in self.muscles]
        if unknown or len(set(self.free_radii)) != len(self.free_radii):
            raise ConfigurationError(f"configuration {self.name!r}: free_radii {list(self.free_radii)} must name "
                                     f"each of its muscles at most once; its muscles are {', '.join(self.muscles)}")
        for m in self.free_radii:
            outside = [r for r in ap.radius(m) if r and not ap.radius_min <= abs(r) <= ap.radius_max]
            if outside:
                raise ConfigurationError(
                    f"configuration {self.name!r}: {m}'s radius {outside[0]:g} m is outside the co-design bounds "
                    f"{ap.radius_min:g}-{ap.radius_max:g} m (actuators.radius_min, radius_max)")

    @property
    def label(self) -> str:
        return str(self.number) if self.number is not None else self.name

    @property
    def actuators(self) -> tuple[Actuator, ...]:
        """SEA1-3, then the muscles in the configuration's order."""
        return tuple(sea(j, self.params) for j in range(3)) + tuple(muscle(m, self.params) for m in self.muscles)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.actuators)

    @property
    def codesigned(self) -> bool:
        return bool(self.muscles)

    @property
    def radius_slots(self) -> tuple[tuple[int, int], ...]:
        """(actuator index, joint) of each co-designed pulley radius: the nonzero radii of
        ``free_radii``, in the configuration's order of muscles and then joints."""
        return tuple((3 + self.muscles.index(m), j) for m in self.muscles if m in self.free_radii
                     for j, r in enumerate(self.params.radius(m)) if r)

    def design_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of the design vector gamma (eq. 46): k [N/m] and n [rad/m] of each muscle, then the
        magnitude [m] of each co-designed radius (``radius_slots``)."""
        ap, m, f = self.params, len(self.muscles), len(self.radius_slots)
        return (Design(self.muscles, (ap.k_min,) * m, (ap.n_min,) * m, (ap.radius_min,) * f).vector(),
                Design(self.muscles, (ap.k_max,) * m, (ap.n_max,) * m, (ap.radius_max,) * f).vector())

    def radius_tail(self, radii: Mapping[str, Sequence[float]] | None = None) -> list[float]:
        """gamma's tail: the magnitudes [m] of the co-designed radii (``Design.tail``)."""
        return list(Design.tail(self, radii))

    def split_design(self, gamma) -> dict[str, tuple[float, float]]:
        """Each muscle's (k [N/m], n [rad/m]) of design ``gamma`` (eq. 46; ``Design.by_muscle``); empty for
        the baseline (``gamma`` None or empty)."""
        return Design.of(self, gamma).by_muscle()

    def radii_at(self, gamma) -> dict[str, list]:
        """Each muscle's radius vector r of eq. (5) [m] over (ankle, knee, hip) at design ``gamma``
        (``Design.radius_vectors``; numbers or CasADi)."""
        return Design.of(self, gamma).radius_vectors(self)

    def to_dict(self) -> dict:
        """Everything that defines the configuration, as JSON-ready data (``configuration`` reads it back)."""
        defaults = ActuatorParams()
        act = {f.name: getattr(self.params, f.name) for f in dataclasses.fields(ActuatorParams)
               if f.name != "radii" and getattr(self.params, f.name) != getattr(defaults, f.name)}
        for key in ("sea_motor", "ma_motor"):
            if key in act:
                act[key] = dataclasses.asdict(act[key])
        out = {"name": self.name, "number": self.number, "title": self.title,
               "muscles": {m: list(self.params.radius(m)) for m in self.muscles}, "actuators": act}
        if self.free_radii:  # only when used, so that the keys written before it stand
            out["free_radii"] = list(self.free_radii)
        return out

    def __str__(self) -> str:
        lines = [f"Configuration {self.label} ({self.name}): {self.title}"]
        for a in self.actuators:
            radii = ", ".join(f"{v:+.3f}" for v in a.r)
            fixed = f"k = {a.k:g}, n = {a.n:g}" if not a.codesigned else "k, n co-designed"
            fixed += ", r co-designed" if a.name in self.free_radii else ""
            lines.append(f"  {a.name:5s} {a.kind:3s} r = [{radii}]  {fixed:{36 if self.free_radii else 22}s} {a.role}")
        return "\n".join(lines)


_TABLE = (
    (0, "sea-only", "SEA only (baseline)", ()),
    (1, "mono", "mono-compliance", ("SOL", "VAS")),
    (2, "single-bi", "single biarticulation", ("VAS", "GAS")),
    (3, "double-bi", "double biarticulation", ("GAS", "RF", "GMAX")),
    (4, "triple-bi", "triple biarticulation", ("GAS", "RF", "HAM")),
)
CONFIGURATIONS: tuple[Configuration, ...] = tuple(
    Configuration(name, muscles, number=number, title=title) for number, name, title, muscles in _TABLE)


_FIELDS = ("name", "muscles", "title", "actuators", "new_muscles", "free_radii")


def _muscle_radii(data: dict, source: str, file: bool) -> dict[str, tuple[float, ...]]:
    """The file's muscles and their radii, each refused by name where it is not three finite numbers; in
    a file (``file``), a name outside Table II only if ``new_muscles`` lists it."""
    new = data.get("new_muscles", [])
    if not (isinstance(new, list | tuple) and all(isinstance(m, str) for m in new)):
        raise ConfigurationError(f"{source}: 'new_muscles' must be a list of the names of the muscles it defines")
    table = ", ".join(_TABLE_II)
    clash = [m for m in new if m in _TABLE_II or m not in data["muscles"]]
    if clash:
        raise ConfigurationError(f"{source}: new_muscles {clash[0]!r} must name a muscle of its 'muscles' that is "
                                 f"not one of Table II's ({table})")
    out = {}
    for m, r in data["muscles"].items():
        if file and m not in _TABLE_II and m not in new:
            raise ConfigurationError(f"{source}: unknown muscle {m!r}; the known muscles are {table} (a muscle of "
                                     f"your own: list it in \"new_muscles\": [{m!r}])")
        try:
            out[m] = finite_numbers(f"muscle {m}", r, 3, "radii [m] on ankle, knee, hip (e.g. [-0.075, 0, 0])")
        except ParameterError as err:
            raise ConfigurationError(f"{source}: {err}") from None
    return out


def _from_dict(data: dict, source: str, file: bool = False) -> Configuration:
    if not isinstance(data, dict) or "name" not in data or not isinstance(data.get("muscles", {}), dict):
        raise ConfigurationError(f"{source}: a configuration needs a 'name' and a 'muscles' object "
                                 "{name: [r_ankle, r_knee, r_hip]}")
    unknown = sorted(set(data) - {*_FIELDS, "number"})
    if unknown:
        raise ConfigurationError(f"{source}: unknown field(s) {', '.join(unknown)}; "
                                 f"valid fields are {', '.join(_FIELDS)}")
    if not isinstance(data.get("free_radii", []), list | tuple):
        raise ConfigurationError(f"{source}: 'free_radii' must be a list of muscle names")
    if not isinstance(data.get("actuators") or {}, dict):
        raise ConfigurationError(f"{source}: 'actuators' must be an object of ActuatorParams fields")
    act = dict(data.get("actuators") or {})
    own = _muscle_radii({"muscles": {}, **data}, source, file)
    try:
        for key in ("sea_motor", "ma_motor"):
            if isinstance(act.get(key), dict):
                from .params import MotorParams

                act[key] = MotorParams(**act[key])
        radii = dict(ActuatorParams().radii)
        radii.update(own)
        params = ActuatorParams(**{**act, "radii": tuple(radii.items())})
        found = Configuration(str(data["name"]), tuple(data["muscles"]), params, data.get("number"),
                              data.get("title", "") or "", tuple(data.get("free_radii", ())))
    except (ParameterError, TypeError, ValueError) as err:
        raise ConfigurationError(f"{source}: {err}") from None
    number = found.number
    if number is not None and not (isinstance(number, int) and not isinstance(number, bool)):
        raise ConfigurationError(f"{source}: 'number' {number!r} must be a whole number (0-4 are the paper's)")
    paper = next((c for c in CONFIGURATIONS if c.number == number), None)
    same = lambda a, b: (a.muscles, a.params, a.free_radii) == (b.muscles, b.params, b.free_radii)  # noqa: E731
    if file and paper is not None and not same(found, paper):  # its results would replace the paper's
        raise ConfigurationError(f"{source}: 'number' {number} names the paper's configuration {number} "
                                 f"({paper.name}), which this one is not; remove it (yours is labelled by its name)")
    return found


def configuration(key: int | str | dict | Path | Configuration, params: ActuatorParams | None = None) -> Configuration:
    """A configuration by number (0-4), name (``"single-bi"``), JSON file, dictionary or as it is.

    ``params`` replaces its actuator parameters (the muscles keep their radii).
    """
    if isinstance(key, Configuration):
        found = key
    elif isinstance(key, dict):
        found = _from_dict(key, "configuration")
    elif isinstance(key, Path) or (isinstance(key, str) and key.endswith(".json")):
        path = Path(key)
        data = read_json(path, "configuration", ConfigurationError)
        found = _from_dict(data, f"configuration file {path}", file=True)
    else:
        found = next((c for c in CONFIGURATIONS
                      if key == c.number or (isinstance(key, str) and key in (c.name, c.label))), None)
        if found is None:
            valid = ", ".join(f"{c.number} ({c.name})" for c in CONFIGURATIONS)
            raise ConfigurationError(f"unknown configuration {key!r}; valid configurations are {valid}, "
                                     "or a JSON file")
    if params is None:
        return found
    radii = dict(params.radii)
    radii.update({m: found.params.radius(m) for m in found.muscles if m not in radii})
    return dataclasses.replace(found, params=dataclasses.replace(params, radii=tuple(radii.items())))


def distinct(keys: Sequence) -> tuple[list[Configuration], list[str]]:
    """The configurations ``keys`` name (``configuration``), each once, and a note per one named twice
    (``2`` and ``"single-bi"``, or ``0, 0``: solved once). Two different configurations with one label
    are refused: their results would share one file."""
    found: dict[str, Configuration] = {}
    named: dict[str, list[str]] = {}
    for key in keys:
        c = configuration(key)
        if c.label in found and found[c.label] != c:
            raise ConfigurationError(f"two different configurations are labelled {c.label!r} ({named[c.label][0]}, "
                                     f"{key}): their results would share config-{c.label}.nc; rename one")
        found.setdefault(c.label, c)
        named.setdefault(c.label, []).append(str(key))
    notes = [f"configuration {label} is named {len(names)} times ({', '.join(names)}): solved once"
             for label, names in named.items() if len(names) > 1]
    return list(found.values()), notes
