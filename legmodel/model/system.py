"""The leg driven by a configuration's actuators: the state-space model of Section III.

State x = [q, p, qd, pd] (eq. 20): joint angles q (3), actuator pretensions p (one per
actuator), and their rates. Input u = tau_m, the motor torques. Design gamma = (k, n) of every
co-designed actuator, then the co-designed pulley radii [m] of ``Configuration.free_radii`` (none in
the paper). The second-order coordinates s = [q, p] and their rates v = [qd, pd] are
what the collocation works with. Everything here is a CasADi ``Function`` built once per
(configuration, parameters, model); the optimiser, the simulator and the plots call the same
functions.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from .actuators import (
    actuator_acceleration,
    actuator_force_residual,
    actuator_torque,
    copper_loss,
    electrical_power,
    elongation,
)
from .configurations import Configuration, configuration
from .design import Design
from .leg import Leg, Model, get_leg
from .params import ActuatorParams, LegParams

__all__ = ["ActuatedSystem", "RigidSystem", "get_system"]


class RigidSystem:
    """The leg alone, driven by joint torques: the rigid-body stage of Fig. 5(a).

    s = q, v = qd, u = tau (joint torques) [N m]; no design parameters.
    """

    kind = "rigid"

    def __init__(self, leg: Leg, model: Model = "paper") -> None:
        self.leg, self.model = leg, model
        self.n_s, self.n_u, self.n_gamma = 3, 3, 0
        s, v, u = ca.SX.sym("s", 3), ca.SX.sym("v", 3), ca.SX.sym("u", 3)
        gamma = ca.SX.sym("gamma", 0)
        a, a_in = leg.dynamics(model)(s, v, u), ca.SX.sym("a", 3)
        self.acceleration = ca.Function("acc", [s, v, u, gamma], [a], ["s", "v", "u", "gamma"], ["a"])
        self.zmp = ca.Function("zmp", [s, v, a_in, gamma], [leg.zmp(s, v, a_in)])
        self.zmp_multibody = ca.Function("zmp_mb", [s, v, a_in, gamma], [leg.zmp_multibody(s, v, a_in)])
        # implicit form of eq. (1): M(q) qdd - (tau + G - D qd [- C qd]) = 0, in N m
        res = leg.mass_matrix(s) @ a_in - (u + leg.bias[model](s, v))
        self.residual = ca.Function("residual", [s, v, a_in, u, gamma], [res], ["s", "v", "a", "u", "gamma"], ["r"])


class ActuatedSystem:
    """The leg with three SEAs and a configuration's muscle-like actuators (eqs. 1, 4, 12).

    gamma = [k_1..k_m, n_1..n_m, rho_1..rho_f] of the m co-designed actuators, in physical units
    (k [N / m], n [rad / m]), then the magnitudes rho [m] of the f co-designed pulley radii
    (``Configuration.radius_slots``, signs kept; f = 0 in the paper), read by ``design.Design``; the problem
    decides how to scale them.
    """

    kind = "actuated"

    def __init__(self, leg: Leg, config: Configuration, model: Model = "paper") -> None:
        self.leg, self.config, self.model = leg, config, model
        self.actuators = acts = config.actuators
        self.params: ActuatorParams = config.params
        na = len(acts)
        self.n_act = na
        self.n_s, self.n_u = 3 + na, na
        self.codesigned = [i for i, a in enumerate(acts) if a.codesigned]
        self.radius_slots = config.radius_slots
        self.n_gamma = Design.size(config)

        s, v = ca.SX.sym("s", 3 + na), ca.SX.sym("v", 3 + na)
        u, gamma = ca.SX.sym("u", na), ca.SX.sym("gamma", self.n_gamma)
        q, p, qd, pd = s[:3], s[3:], v[:3], v[3:]
        k, n = self.design(gamma)
        r = self.radii(gamma)

        delta = ca.vertcat(*[elongation(p[i], q, r[i]) for i in range(na)])  # eq. (5)
        delta_rate = ca.vertcat(*[elongation(pd[i], qd, r[i]) for i in range(na)])
        tau_each = ca.horzcat(*[ca.vertcat(*actuator_torque(r[i], k[i], delta[i])) for i in range(na)])
        tau = ca.sum2(tau_each)  # eq. (12)
        qdd = leg.dynamics(model)(q, qd, tau)  # eq. (1)
        pdd = ca.vertcat(*[
            actuator_acceleration(u[i], pd[i], delta[i], k[i], n[i], a.motor.inertia, self.params.d_m)
            for i, a in enumerate(acts)
        ])  # eq. (4)
        a_ = ca.vertcat(qdd, pdd)
        power = ca.vertcat(*[electrical_power(u[i], pd[i], n[i], a.motor) for i, a in enumerate(acts)])
        loss = ca.vertcat(*[copper_loss(u[i], a.motor) for i, a in enumerate(acts)])

        # energy bookkeeping terms (used by verify.py on the complete model)
        spring = 0.5 * ca.sum1(k * delta**2)
        motor_kinetic = 0.5 * ca.sum1(n**2 * ca.vertcat(*[a.motor.inertia for a in acts]) * pd**2)
        friction = leg.params.d_joint * ca.sumsqr(qd) + self.params.d_m * ca.sum1(n**2 * pd**2)
        shaft = ca.vertcat(*[u[i] * n[i] * pd[i] for i in range(na)])

        args, names = [s, v, u, gamma], ["s", "v", "u", "gamma"]
        self.acceleration = ca.Function("acc", args, [a_], names, ["a"])
        self.power = ca.Function("power", args, [power], names, ["P"])
        self.copper_loss = ca.Function("copper_loss", [u], [loss], ["u"], ["P_loss"])
        self.shaft_power = ca.Function("shaft_power", args, [shaft], names, ["P_shaft"])
        self.elongation = ca.Function("delta", [s, gamma], [delta], ["s", "gamma"], ["delta"])
        self.elongation_rate = ca.Function("delta_rate", [v, gamma], [delta_rate], ["v", "gamma"], ["delta_rate"])
        self.radius = ca.Function("radius", [gamma], [ca.vertcat(*[ca.horzcat(*ri) for ri in r])],
                                  ["gamma"], ["r"])  # (actuators x joints) [m, or - for an SEA]
        self.torques = ca.Function("torques", [s, gamma], [tau_each], ["s", "gamma"], ["tau"])
        a_in = ca.SX.sym("a", 3 + na)
        self.zmp = ca.Function("zmp", [s, v, a_in, gamma], [leg.zmp(q, qd, a_in[:3])])
        self.zmp_multibody = ca.Function("zmp_mb", [s, v, a_in, gamma], [leg.zmp_multibody(q, qd, a_in[:3])])
        # implicit leg rows (N m) and actuator rows as force balances (N or N m): eqs. (1), (4)
        force = ca.vertcat(*[
            actuator_force_residual(a_in[3 + i], u[i], pd[i], delta[i], k[i], n[i], a.motor.inertia, self.params.d_m)
            for i, a in enumerate(acts)
        ])
        res = ca.vertcat(leg.mass_matrix(q) @ a_in[:3] - (tau + leg.bias[model](q, qd)), force)
        self.residual = ca.Function("residual", [s, v, a_in, u, gamma], [res], ["s", "v", "a", "u", "gamma"], ["r"])
        self.energy = ca.Function(
            "energy", [s, v, gamma],
            [leg.kinetic(q, qd), leg.potential(q), motor_kinetic, spring],
            ["s", "v", "gamma"], ["T_leg", "V", "T_motor", "V_spring"],
        )
        self.friction_power = ca.Function("friction", [v, gamma], [friction], ["v", "gamma"], ["P_fric"])
        self.k_fixed = np.array([a.k if a.k is not None else np.nan for a in acts])
        self.n_fixed = np.array([a.n if a.n is not None else np.nan for a in acts])

    def design(self, gamma: ca.SX | ca.MX) -> tuple[ca.SX | ca.MX, ca.SX | ca.MX]:
        """k and n per actuator: fixed for SEAs, from gamma for co-designed ones (any CasADi type)."""
        d = Design.of(self.config, gamma)
        k, n = [], []
        for i, a in enumerate(self.actuators):
            if a.codesigned:
                j = self.codesigned.index(i)
                k.append(d.k[j])
                n.append(d.n[j])
            else:
                k.append(a.k)
                n.append(a.n)
        return ca.vertcat(*k), ca.vertcat(*n)

    def radii(self, gamma: ca.SX | ca.MX) -> list[list]:
        """Each actuator's radius vector over (ankle, knee, hip) (eq. 5): its own, or for a co-designed
        radius its given sign times gamma's magnitude."""
        muscles = Design.of(self.config, gamma).radius_vectors(self.config)
        return [muscles[a.name] if a.kind == "MA" else list(a.r) for a in self.actuators]

    def design_vector(self, k: dict[str, float] | None = None, n: dict[str, float] | None = None) -> np.ndarray:
        """gamma from per-muscle dictionaries {name: value}; missing names raise."""
        names = [self.actuators[i].name for i in self.codesigned]
        k, n = k or {}, n or {}
        missing = [m for m in names if m not in k or m not in n]
        if missing:
            raise ValueError(f"design values missing for {', '.join(missing)}")
        return Design.from_muscles(self.config, {m: (k[m], n[m]) for m in names}).vector()

    def full_design(self, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(k, n) for every actuator, SEAs included, as numpy arrays."""
        k, n = self.k_fixed.copy(), self.n_fixed.copy()
        d = Design.of(self.config, gamma)
        for j, i in enumerate(self.codesigned):
            k[i], n[i] = d.k[j], d.n[j]
        return k, n


@functools.lru_cache(maxsize=32)
def get_system(config: int | str | Configuration | None, leg_params: LegParams | None = None,
               model: Model = "paper") -> RigidSystem | ActuatedSystem:
    """The shared system for a configuration (None: the rigid leg), built once."""
    leg = get_leg(leg_params)
    if config is None:
        return RigidSystem(leg, model)
    if not isinstance(config, Configuration):
        config = configuration(config)
    return ActuatedSystem(leg, config, model)
