"""The planar three-link leg of Section II-A (Fig. 1), eqs. (1)-(3).

The symbolic model is built once per :class:`~legmodel.params.LegParams` as CasADi
``Function`` objects. The same functions serve the optimiser (called on MX symbols), the
simulator and the plots (called on numbers). Conventions (design.md section 1): x forward, y up,
origin at the ankle, relative joint angles counter-clockwise positive, all zero standing upright.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from .params import LegParams, Model

__all__ = ["Leg", "get_leg", "mass_matrix", "gravity_torque", "com", "JOINTS", "Model"]

JOINTS = ("ankle", "knee", "hip")


def _direction(phi: ca.SX) -> ca.SX:
    """Unit vector along a link whose absolute angle from vertical is phi."""
    return ca.vertcat(-ca.sin(phi), ca.cos(phi))


def _kinematics(p: LegParams, q: ca.SX) -> tuple:
    """Absolute link angles, the knee, hip and top of link 3 [m], and the four bodies' centres [m]."""
    phi = ca.vertcat(q[0], q[0] + q[1], q[0] + q[1] + q[2])  # absolute link angles
    knee = p.l1 * _direction(phi[0])
    hip = knee + p.l2 * _direction(phi[1])
    top = hip + p.l3 * _direction(phi[2])
    centres = [
        0.5 * p.l1 * _direction(phi[0]),
        knee + 0.5 * p.l2 * _direction(phi[1]),
        hip + 0.5 * p.l3 * _direction(phi[2]),
        top,  # the load m4 sits at the top of link 3
    ]
    return phi, knee, hip, top, centres


def _zmp_multibody(p: LegParams, q: ca.SX, qd: ca.SX, qdd: ca.SX, masses: list, centres: list, foot: ca.DM) -> ca.SX:
    """The exact ZMP of the bodies and the foot [m] (the cart-table form's reference, design.md section 4)."""
    acc_bodies = [ca.jacobian(c, q) @ qdd + ca.jtimes(ca.jacobian(c, q) @ qd, q, qd) for c in centres]
    num = sum(m * (c[0] * (a[1] + p.g) - c[1] * a[0]) for m, c, a in zip(masses, centres, acc_bodies, strict=True))
    den = sum(m * (a[1] + p.g) for m, a in zip(masses, acc_bodies, strict=True))
    num += p.m0 * foot[0] * p.g
    den += p.m0 * p.g
    return num / den


class Leg:
    """Kinematics and dynamics of the leg as CasADi Functions.

    Use :func:`get_leg` to share one instance per parameter set.
    """

    def __init__(self, params: LegParams | None = None) -> None:
        self.params = p = params or LegParams()
        q = ca.SX.sym("q", 3)
        qd = ca.SX.sym("qd", 3)
        qdd = ca.SX.sym("qdd", 3)
        tau = ca.SX.sym("tau", 3)

        phi, knee, hip, top, centres = _kinematics(p, q)
        masses = [p.m1, p.m2, p.m3, p.m4]
        inertias = [p.J1, p.J2, p.J3, p.J4]
        body_phi = [phi[0], phi[1], phi[2], phi[2]]

        # eq. (3): M = J^T M_c J over the bodies' (x, y, phi)
        coords = ca.vertcat(*[ca.vertcat(c, a) for c, a in zip(centres, body_phi, strict=True)])
        jac = ca.jacobian(coords, q)
        m_c = ca.diag(ca.vertcat(*[ca.vertcat(m, m, j) for m, j in zip(masses, inertias, strict=True)]))
        mass = ca.simplify(jac.T @ m_c @ jac)

        # eq. (2): G = J_g^T G_c, the generalised gravity force (minus the gradient of V)
        potential = p.g * sum(m * c[1] for m, c in zip(masses, centres, strict=True))
        gravity = -ca.gradient(potential, q)

        # Coriolis and centripetal force C(q, qd) qd of the complete Lagrangian model
        mqd = mass @ qd
        coriolis = ca.jtimes(mqd, q, qd) - ca.gradient(0.5 * ca.dot(qd, mqd), q)
        kinetic = 0.5 * ca.dot(qd, mqd)

        # whole-body centre of mass, foot m0 at the middle of the base of support
        foot = ca.DM([0.5 * (p.x_toe + p.x_heel), 0.0])
        com_moving = sum(m * c for m, c in zip(masses, centres, strict=True))
        com_ = (com_moving + p.m0 * foot) / p.total_mass
        jac_com = ca.jacobian(com_, q)
        com_acc = jac_com @ qdd + ca.jtimes(jac_com @ qd, q, qd)

        # ZMP of the cart-table model with vertical acceleration (eq. 37 as corrected in
        # design.md section 4) and the exact multibody form for comparison
        zmp_cart = com_[0] - com_[1] * com_acc[0] / (com_acc[1] + p.g)
        zmp_multibody = _zmp_multibody(p, q, qd, qdd, masses, centres, foot)

        damping = p.d_joint * qd
        self.mass_matrix = ca.Function("mass_matrix", [q], [mass], ["q"], ["M"])
        self.gravity = ca.Function("gravity", [q], [gravity], ["q"], ["G"])
        self.coriolis = ca.Function("coriolis", [q, qd], [coriolis], ["q", "qd"], ["Cqd"])
        self.potential = ca.Function("potential", [q], [potential], ["q"], ["V"])
        self.kinetic = ca.Function("kinetic", [q, qd], [kinetic], ["q", "qd"], ["T"])
        self.points = ca.Function(
            "points", [q], [ca.horzcat(ca.DM.zeros(2), knee, hip, top)], ["q"], ["P"]
        )
        self.centres = ca.Function("centres", [q], [ca.horzcat(*centres)], ["q"], ["C"])
        self.com = ca.Function("com", [q], [com_], ["q"], ["com"])
        self.com_acceleration = ca.Function(
            "com_acceleration", [q, qd, qdd], [com_acc], ["q", "qd", "qdd"], ["acc"]
        )
        self.zmp = ca.Function("zmp", [q, qd, qdd], [zmp_cart], ["q", "qd", "qdd"], ["x_zmp"])
        self.zmp_multibody = ca.Function(
            "zmp_multibody", [q, qd, qdd], [zmp_multibody], ["q", "qd", "qdd"], ["x_zmp"]
        )
        # eq. (1) with and without the velocity-squared terms
        rhs_paper = tau + gravity - damping
        self._dynamics = {
            "paper": ca.Function(
                "leg_paper", [q, qd, tau], [ca.solve(mass, rhs_paper)], ["q", "qd", "tau"], ["qdd"]
            ),
            "complete": ca.Function(
                "leg_complete", [q, qd, tau], [ca.solve(mass, rhs_paper - coriolis)],
                ["q", "qd", "tau"], ["qdd"],
            ),
        }
        self.bias = {  # the part of M qdd that does not come from tau: G - D qd (- C qd)
            "paper": ca.Function("bias_paper", [q, qd], [gravity - damping]),
            "complete": ca.Function("bias_complete", [q, qd], [gravity - damping - coriolis]),
        }

    def dynamics(self, model: Model = "paper") -> ca.Function:
        """qdd = M(q)^-1 [tau + G(q) - D qd (- C(q, qd) qd)], eq. (1).

        ``"paper"`` drops the Coriolis and centripetal terms as the paper does; ``"complete"``
        keeps them and conserves energy without friction.
        """
        if model not in self._dynamics:
            raise ValueError(f"unknown leg model {model!r}; choose 'paper' or 'complete'")
        return self._dynamics[model]


@functools.lru_cache(maxsize=16)
def get_leg(params: LegParams | None = None) -> Leg:
    """The shared :class:`Leg` for a parameter set (built once, then cached)."""
    return Leg(params or LegParams())


def _as_q(q: np.ndarray | list[float]) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape != (3,):
        raise ValueError(f"q must hold three joint angles (ankle, knee, hip), got shape {q.shape}")
    return q


def mass_matrix(q: np.ndarray | list[float], params: LegParams | None = None) -> np.ndarray:
    """Generalised inertia M(q) [kg m^2], eq. (3), as a 3x3 array."""
    return np.array(get_leg(params).mass_matrix(_as_q(q)))


def gravity_torque(q: np.ndarray | list[float], params: LegParams | None = None) -> np.ndarray:
    """Generalised gravity torque G(q) [N m], eq. (2): the torque gravity applies to each joint."""
    return np.array(get_leg(params).gravity(_as_q(q))).ravel()


def com(q: np.ndarray | list[float], params: LegParams | None = None) -> np.ndarray:
    """Whole-body centre of mass (x, y) [m], foot included."""
    return np.array(get_leg(params).com(_as_q(q))).ravel()
