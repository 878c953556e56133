"""Every number of the model, as frozen dataclasses with units.

Defaults are the paper's Table I, Table II and Section IV-A, completed by ``shared/design.md``
(motor data, link inertias). Any field can be overridden at construction
(``LegParams(m4=12.0)``); invalid values raise :class:`ParameterError` naming the field and the
rule it breaks.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from collections.abc import Mapping
from typing import Any, Literal, get_args

__all__ = [
    "ActuatorParams",
    "LegParams",
    "Method",
    "METHOD_CHOICES",
    "positive",
    "is_number",
    "finite_numbers",
    "Scheme",
    "Formulation",
    "Model",
    "MidpointControl",
    "ZmpForm",
    "PathCostForm",
    "Pretension",
    "MotorParams",
    "ParameterError",
    "ProblemSettings",
    "Weights",
    "SEA_MOTOR",
    "MA_MOTOR",
]


class ParameterError(ValueError):
    """A parameter value or name that the model cannot accept."""


def _strict(cls):
    """Make a dataclass refuse unknown fields with a message that lists the valid ones."""
    init = cls.__init__
    names = [f.name for f in dataclasses.fields(cls)]

    @functools.wraps(init)
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        unknown = sorted(set(kwargs) - set(names))
        if unknown:
            raise ParameterError(
                f"{cls.__name__}: unknown field(s) {', '.join(unknown)}; "
                f"valid fields are {', '.join(names)}"
            )
        init(self, *args, **kwargs)

    cls.__init__ = __init__
    return cls


def is_number(value: Any) -> bool:
    """A finite real number; ``True`` is no number here (JSON's ``true`` must not read as 1 m)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def positive(obj: Any, *names: str) -> None:
    """Refuse, naming the field, any of ``names`` on ``obj`` that is not a finite number above zero."""
    for name in names:
        value = getattr(obj, name)
        if not (is_number(value) and value > 0):
            raise ParameterError(f"{type(obj).__name__}.{name} = {value!r}: must be a positive number")


def _non_negative(obj: Any, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if not (is_number(value) and value >= 0):
            raise ParameterError(
                f"{type(obj).__name__}.{name} = {value!r}: must be a non-negative number"
            )


def _finite(obj: Any, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if not is_number(value):
            raise ParameterError(f"{type(obj).__name__}.{name} = {value!r}: must be a finite number")


def _whole(obj: Any, name: str, least: int) -> None:
    value = getattr(obj, name)
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= least):
        raise ParameterError(f"{type(obj).__name__}.{name} = {value!r}: must be a whole number >= {least}")


def finite_numbers(owner: str, value: Any, count: int, what: str) -> tuple[float, ...]:
    """``value`` as ``count`` finite floats, else one line naming ``owner`` and what it must hold
    (a scalar where a list belongs, a bool, a string, NaN or Infinity are refused)."""
    listed = not isinstance(value, str | bytes | Mapping) and hasattr(value, "__len__") and hasattr(value, "__iter__")
    if not (listed and len(value) == count and all(is_number(v) for v in value)):
        words = {2: "two", 3: "three"}.get(count, str(count))
        raise ParameterError(f"{owner} = {value!r}: needs {words} {what}, each a finite number")
    return tuple(float(v) for v in value)


def _ordered(obj: Any, lower: str, upper: str, index: int | None = None) -> None:
    lo, hi = getattr(obj, lower), getattr(obj, upper)
    if index is not None:
        lo, hi = lo[index], hi[index]
        lower, upper = f"{lower}[{index}]", f"{upper}[{index}]"
    if not lo < hi:
        raise ParameterError(
            f"{type(obj).__name__}: {lower} = {lo!r} must be below {upper} = {hi!r}"
        )


@_strict
@dataclasses.dataclass(frozen=True)
class MotorParams:
    """A brushless DC motor (maxon catalogue data, design.md section 3).

    inertia: rotor inertia I_m [kg m^2]; torque_constant: k_t [N m / A];
    resistance: terminal resistance R [Ohm].
    """

    name: str
    inertia: float
    torque_constant: float
    resistance: float

    def __post_init__(self) -> None:
        positive(self, "inertia", "torque_constant", "resistance")

    @property
    def loss_coefficient(self) -> float:
        """Copper loss per squared motor torque, R / k_t^2 [W / (N m)^2] (eq. 34, corrected)."""
        return self.resistance / self.torque_constant**2


SEA_MOTOR = MotorParams("maxon EC 90 flat 90 W 24 V (323772)", 3.06e-4, 70.5e-3, 0.343)
MA_MOTOR = MotorParams("maxon EC 22 100 W 48 V (386675)", 4.09e-7, 14.2e-3, 0.797)


@_strict
@dataclasses.dataclass(frozen=True)
class LegParams:
    """The planar three-link leg of Fig. 1 and Table I.

    Lengths l1 (shank), l2 (thigh), l3 (hip to load) [m]; foot x_toe, x_heel [m] from the ankle;
    masses m0 (foot, CoM/ZMP only), m1..m3 (links, at their centres), m4 (load at the top of
    link 3) [kg]; rotational inertias J1..J4 [kg m^2] (None: uniform rod m l^2 / 12; J4 = 0 is a
    point load); joint limits q_min, q_max [rad] (ankle, knee, hip); viscous joint friction
    d_joint [N m s / rad]; gravity g [m / s^2].
    """

    l1: float = 0.5
    l2: float = 0.5
    l3: float = 0.25
    x_toe: float = 0.4
    x_heel: float = -0.1
    m0: float = 0.5
    m1: float = 1.0
    m2: float = 2.0
    m3: float = 2.0
    m4: float = 10.0
    J1: float | None = None
    J2: float | None = None
    J3: float | None = None
    J4: float = 0.0
    q_min: tuple[float, float, float] = (-math.pi / 3, 1e-4, -math.pi)
    q_max: tuple[float, float, float] = (math.pi / 16, math.pi, math.pi / 8)
    d_joint: float = 1e-4
    g: float = 9.81

    def __post_init__(self) -> None:
        positive(self, "l1", "l2", "l3", "m1", "m2", "m3", "m4", "g")
        _non_negative(self, "m0", "J4", "d_joint")
        for i, (m, l) in enumerate(((self.m1, self.l1), (self.m2, self.l2), (self.m3, self.l3))):
            name = f"J{i + 1}"
            if getattr(self, name) is None:
                object.__setattr__(self, name, m * l**2 / 12.0)
            _non_negative(self, name)
        _finite(self, "x_heel", "x_toe")
        _ordered(self, "x_heel", "x_toe")
        if not self.x_heel <= 0.0 <= self.x_toe:
            raise ParameterError("LegParams: the ankle (x = 0) must lie between x_heel and x_toe")
        for name in ("q_min", "q_max"):
            object.__setattr__(self, name, finite_numbers(f"LegParams.{name}", getattr(self, name), 3,
                                                   "joint angles [rad] (ankle, knee, hip)"))
        for i in range(3):
            _ordered(self, "q_min", "q_max", i)

    @property
    def lengths(self) -> tuple[float, float, float]:
        return (self.l1, self.l2, self.l3)

    @property
    def total_mass(self) -> float:
        """All masses including the foot [kg]."""
        return self.m0 + self.m1 + self.m2 + self.m3 + self.m4


#: Table II, pulley radius vectors r = [r_ankle, r_knee, r_hip] in metres (signs included).
TABLE_II_RADII: tuple[tuple[str, tuple[float, float, float]], ...] = (
    ("SOL", (-0.075, 0.0, 0.0)),
    ("VAS", (0.0, 0.075, 0.0)),
    ("GMAX", (0.0, 0.0, -0.075)),
    ("GAS", (-0.075, -0.035, 0.0)),
    ("RF", (0.0, 0.075, 0.035)),
    ("HAM", (0.0, -0.075, -0.035)),
)


@_strict
@dataclasses.dataclass(frozen=True)
class ActuatorParams:
    """Actuator constants (Section IV-A) and the co-design bounds (eq. 46).

    sea_n: SEA gearbox ratio [-]; sea_k: SEA torsional stiffness [N m / rad]; d_m: actuator
    viscous friction in eq. (4) [N m s / rad at the motor]; k_min, k_max: MA stiffness bounds
    [N / m]; n_min, n_max: MA transmission bounds [rad / m] (the paper writes m/rad); radii:
    Table II pulley radii per muscle [m]; radius_min, radius_max: bounds of a co-designed pulley
    radius's magnitude [m] (``Configuration.free_radii``, beyond the paper: Section VI).
    """

    sea_n: float = 25.0
    sea_k: float = 1000.0
    d_m: float = 1e-3
    sea_motor: MotorParams = SEA_MOTOR
    ma_motor: MotorParams = MA_MOTOR
    k_min: float = 1.0
    k_max: float = 1e5
    n_min: float = 1.0
    n_max: float = 6.3e5
    radii: Mapping[str, tuple[float, float, float]] | tuple = TABLE_II_RADII
    radius_min: float = 0.02
    radius_max: float = 0.12

    def __post_init__(self) -> None:
        positive(self, "sea_n", "sea_k", "k_min", "k_max", "n_min", "n_max", "radius_min", "radius_max")
        _non_negative(self, "d_m")
        _ordered(self, "k_min", "k_max")
        _ordered(self, "n_min", "n_max")
        _ordered(self, "radius_min", "radius_max")
        radii = []
        try:
            given = dict(self.radii).items()
        except (TypeError, ValueError):
            raise ParameterError(f"ActuatorParams.radii = {self.radii!r}: needs muscle -> three radii [m]") from None
        for name, r in given:
            r = finite_numbers(f"ActuatorParams.radii[{name!r}]", r, 3, "radii [m] on ankle, knee, hip "
                                   "(e.g. [-0.075, 0, 0])")
            if not any(r):
                raise ParameterError(
                    f"ActuatorParams.radii[{name!r}] = {r!r}: needs three radii, not all zero"
                )
            radii.append((name, r))
        object.__setattr__(self, "radii", tuple(radii))  # hashable, so parameter sets can key caches

    def radius(self, name: str) -> tuple[float, float, float]:
        """Table II pulley radii of one muscle [m]."""
        return dict(self.radii)[name]


@_strict
@dataclasses.dataclass(frozen=True)
class Weights:
    """Cost weights of eqs. (39)-(40), Section IV-A.

    w_power on the energy of positive electrical power [1/J]; w_time on T_total [1/s];
    w_delta_sea, w_delta_ma on the squared elongation rate (eq. 35); w_zmp and beta_zmp [1/m] on the
    ZMP barrier (eq. 36); eps_power [W]: width of the tanh smoothing of P^+ (not in the paper).
    """

    w_power: float = 1.0
    w_time: float = 1.0
    w_delta_sea: float = 100.0
    w_delta_ma: float = 1.0
    w_zmp: float = 1.0
    beta_zmp: float = 100.0
    eps_power: float = 1.0

    def __post_init__(self) -> None:
        _non_negative(self, "w_power", "w_time", "w_delta_sea", "w_delta_ma", "w_zmp")
        positive(self, "beta_zmp", "eps_power")


@_strict
@dataclasses.dataclass(frozen=True)
class ProblemSettings:
    """Settings of the transcribed problem that are not weights.

    segments: collocation segments per task; T_max: bound on the total time [s] (eq. 42);
    T_task_min: lower bound on each task duration [s] (eq. 41); zmp_bounds, zmp_bounds_rigid:
    the ZMP box [m] of eq. (45) for the actuated and the rigid-body stage; theta2_min: knee
    lower bound used on the trajectory [rad] (the paper's 1e-4 excludes the upright start);
    tol: IPOPT tolerance; max_iter: IPOPT iteration cap.
    """

    segments: int = 50
    T_max: float = 30.0
    T_task_min: float = 0.1
    zmp_bounds: tuple[float, float] = (-0.2, 0.5)
    zmp_bounds_rigid: tuple[float, float] = (-0.1, 0.4)
    theta2_min: float = 0.0
    tol: float = 1e-6
    max_iter: int = 3000
    #: IPOPT's wall-time cap per solve [s] (None: none); the benchmark sets it
    max_wall_s: float | None = None

    def __post_init__(self) -> None:
        _whole(self, "segments", 1)
        _whole(self, "max_iter", 1)
        positive(self, "T_max", "T_task_min", "tol")
        _finite(self, "theta2_min")
        if self.max_wall_s is not None:
            positive(self, "max_wall_s")
        for name in ("zmp_bounds", "zmp_bounds_rigid"):
            lo, hi = finite_numbers(f"ProblemSettings.{name}", getattr(self, name), 2, "bounds [m] (lower, upper)")
            if not lo < hi:
                raise ParameterError(f"ProblemSettings.{name} = {(lo, hi)!r}: lower must be below upper")


#: The choices of each field of ``Method`` (see its docstring for what each means).
Scheme = Literal["hermite-simpson", "trapezoidal"]
Formulation = Literal["separated", "compressed"]
Model = Literal["paper", "complete"]
MidpointControl = Literal["mean", "mixed", "free"]
ZmpForm = Literal["cart-table", "multibody"]
PathCostForm = Literal["integral", "sum"]
Pretension = Literal["zero", "periodic"]


@_strict
@dataclasses.dataclass(frozen=True)
class Method:
    """How the problem is transcribed (the reproduction notes give the reasons for each default).

    scheme: collocation scheme; formulation: ``separated`` (accelerations as variables, implicit
    dynamics) or ``compressed`` (explicit dynamics); model: ``paper`` (no Coriolis terms) or
    ``complete`` leg dynamics; midpoint_control: ``mean`` (piecewise-linear motor torques),
    ``free`` or ``mixed`` (free for SEAs only); zmp: ``cart-table`` (design.md) or ``multibody``;
    path_cost: eq. (24) as an ``integral`` (the scheme's quadrature) or as a ``sum`` over the
    collocation points, each counted as one second at the paper's 50 segments per task (a reading of
    the paper tested in the fidelity chapter; it changes the balance of power against time);
    pretension: the muscles' motor positions at both ends, ``zero`` (the paper: no stored energy at
    the start) or ``periodic`` (free but equal at both ends, still at rest: the start with
    pretension the paper tried, Section V-C).
    """

    scheme: Scheme = "hermite-simpson"
    formulation: Formulation = "separated"
    model: Model = "paper"
    midpoint_control: MidpointControl = "mean"
    zmp: ZmpForm = "cart-table"
    path_cost: PathCostForm = "integral"
    pretension: Pretension = "zero"

    def __post_init__(self) -> None:
        for name, choices in METHOD_CHOICES.items():
            value = getattr(self, name)
            if value not in choices:
                raise ParameterError(f"Method.{name} = {value!r}: choose one of {', '.join(choices)}")


#: The valid choices of each field of ``Method``: the values of its fields' ``Literal`` types.
METHOD_CHOICES: dict[str, tuple[str, ...]] = {
    "scheme": get_args(Scheme),
    "formulation": get_args(Formulation),
    "model": get_args(Model),
    "midpoint_control": get_args(MidpointControl),
    "zmp": get_args(ZmpForm),
    "path_cost": get_args(PathCostForm),
    "pretension": get_args(Pretension),
}
