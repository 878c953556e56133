"""The pretension actuator of Section II-B (Fig. 2), eqs. (4)-(12) and its power, eqs. (32)-(34).

One model serves both kinds. A series-elastic actuator (SEA) acts on one joint with r = -e_i,
its pretension p is an output-side angle [rad], k is torsional [N m / rad] and n a gearbox ratio.
A muscle-like actuator (MA) pulls a cable over pulleys of radii r [m], its pretension p is a
length [m], k is linear [N / m] and n converts motor angle to cable length [rad / m]. The
functions below are plain arithmetic, so they accept numbers, numpy arrays and CasADi symbols.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

from .params import ActuatorParams, MotorParams

__all__ = [
    "Actuator",
    "MUSCLES",
    "SEA_COLOUR",
    "is_sea",
    "sea",
    "muscle",
    "elongation",
    "actuator_torque",
    "actuator_force_residual",
    "actuator_acceleration",
    "electrical_power",
    "mechanical_power",
    "copper_loss",
]

Kind = Literal["SEA", "MA"]

#: What each muscle-like actuator does, from the signs of its Table II radii (design.md section 1).
MUSCLES: dict[str, dict[str, str]] = {
    "SOL": {"long": "soleus", "colour": "#f28e2b", "role": "resists forward shank tilt (ankle)"},
    "VAS": {"long": "vastus lateralis", "colour": "#f28e2b", "role": "extends the knee"},
    "GMAX": {"long": "gluteus maximus", "colour": "#f28e2b", "role": "extends the hip"},
    "GAS": {"long": "gastrocnemius", "colour": "#1f77b4",
            "role": "plantar-flexes the ankle and flexes the knee"},
    "RF": {"long": "rectus femoris", "colour": "#2ca02c", "role": "extends the knee and flexes the hip"},
    "HAM": {"long": "hamstrings", "colour": "#d62728", "role": "flexes the knee and extends the hip"},
}
SEA_COLOUR = "#7f7f7f"


@dataclasses.dataclass(frozen=True)
class Actuator:
    """One actuator of a configuration.

    r: pulley radius vector [m] (MA) or -e_i (SEA) over (ankle, knee, hip), eq. (5);
    k: stiffness [N m / rad or N / m], n: transmission [- or rad / m], None when co-designed;
    motor: the motor that drives it; colour: the paper's colour for plots.
    """

    name: str
    kind: Kind
    r: tuple[float, float, float]
    motor: MotorParams
    k: float | None
    n: float | None
    colour: str
    role: str

    @property
    def codesigned(self) -> bool:
        return self.k is None

    @property
    def joints(self) -> tuple[int, ...]:
        """Indices of the joints this actuator spans."""
        return tuple(i for i, r in enumerate(self.r) if r != 0.0)

    @property
    def biarticular(self) -> bool:
        return len(self.joints) == 2


def sea(joint: int, params: ActuatorParams | None = None) -> Actuator:
    """The SEA on joint 0 (ankle), 1 (knee) or 2 (hip): r = -e_i (eq. 8)."""
    params = params or ActuatorParams()
    r = [0.0, 0.0, 0.0]
    r[joint] = -1.0
    names = ("ankle", "knee", "hip")
    return Actuator(f"SEA{joint + 1}", "SEA", tuple(r), params.sea_motor, params.sea_k,
                    params.sea_n, SEA_COLOUR, f"drives the {names[joint]} directly")


def is_sea(name: str) -> bool:
    """Whether the actuator named ``name`` (as in a configuration or a result file) is an SEA (``sea``'s
    SEA1-3); every other one is muscle-like."""
    return str(name).startswith("SEA")


def muscle(name: str, params: ActuatorParams | None = None) -> Actuator:
    """A co-designed muscle-like actuator with its pulley radii (Table II, or the configuration's own; eqs. 13-18)."""
    params = params or ActuatorParams()
    radii = dict(params.radii)
    if name not in radii:
        raise ValueError(f"unknown muscle {name!r}; valid muscles are {', '.join(radii)} "
                         "(another needs its pulley radii)")
    info = MUSCLES.get(name, {"colour": "#8c564b", "role": "a muscle of your own"})
    return Actuator(name, "MA", radii[name], params.ma_motor, None, None, info["colour"], info["role"])


def elongation(p: Any, q: Any, r: Any) -> Any:
    """Spring elongation Delta = p + r . q [m or rad], eq. (5)."""
    return p + sum(r[i] * q[i] for i in range(3))


def actuator_torque(r: Any, k: Any, delta: Any) -> list[Any]:
    """Joint torques -r k Delta [N m] of one actuator, eqs. (7), (10), (11).

    The MA's pull-only clause of eq. (6) is enforced as the path constraint Delta >= 0
    (eq. 44), so the torque stays linear, as in the paper.
    """
    return [-r[i] * k * delta for i in range(3)]


def actuator_force_residual(pdd: Any, tau_m: Any, pd: Any, delta: Any, k: Any, n: Any,
                            inertia: float, d_m: float) -> Any:
    """n^2 I_m pdd + n^2 d_m pd + k Delta - n tau_m [N or N m], eq. (4) as a force balance.

    Zero on every solution. Unlike pdd itself it stays finite as n^2 I_m -> 0 (a muscle at
    small n), which is why the optimiser constrains this form.
    """
    return n**2 * inertia * pdd + n**2 * d_m * pd + k * delta - n * tau_m


def actuator_acceleration(tau_m: Any, pd: Any, delta: Any, k: Any, n: Any,
                          inertia: float, d_m: float) -> Any:
    """pdd [m/s^2 or rad/s^2] solving eq. (4): the force residual at pdd = 0 over n^2 I_m."""
    return -actuator_force_residual(0.0, tau_m, pd, delta, k, n, inertia, d_m) / (n**2 * inertia)


def mechanical_power(tau_m: Any, pd: Any, n: Any) -> Any:
    """Motor shaft power tau_m * (n pd) [W], eq. (33)."""
    return tau_m * n * pd


def copper_loss(tau_m: Any, motor: MotorParams) -> Any:
    """Joule loss (R / k_t^2) tau_m^2 [W], eq. (34) with the physical coefficient."""
    return motor.loss_coefficient * tau_m**2


def electrical_power(tau_m: Any, pd: Any, n: Any, motor: MotorParams) -> Any:
    """Electrical power drawn by one actuator [W], eq. (32): work plus copper loss."""
    return mechanical_power(tau_m, pd, n) + copper_loss(tau_m, motor)
