"""What holds at one collocation point: the dynamics residual, the path cost and the path
constraints with their bounds, eqs. (31)-(46), as CasADi Functions.

The optimiser maps them over the mesh (``transcription.py``); the verification and the result
files evaluate the same ZMP and bounds on their own grids. The weights that only scale terms of
the cost (``WEIGHTS``) are inputs, so one built problem serves every weight setting; the ZMP
sharpness beta and the smoothing width of P^+ shape the cost and are built in.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np

from ..model.params import ActuatorParams, LegParams, ProblemSettings, Weights
from ..model.system import ActuatedSystem, RigidSystem

__all__ = ["WEIGHTS", "Scales", "PathFunctions", "SLACK_SCALE_M", "SLACK_SAMPLES", "SLACK_HULL", "SLACK_HULL_M",
           "slack_hull", "weight_vector"]

#: Weights that enter the NLP as parameters, in this order (after the objective scale).
WEIGHTS = ("w_power", "w_time", "w_delta_sea", "w_delta_ma", "w_zmp")


def weight_vector(weights: Weights) -> np.ndarray:
    """The weights of eqs. (39)-(40) in ``WEIGHTS`` order (w_power [1/J], w_time [1/s], the rest as in ``Weights``)."""
    return np.array([getattr(weights, name) for name in WEIGHTS], float)


#: Eq. (44) rows are in cm: the muscle elongation divided by this [m].
SLACK_SCALE_M = 0.01
#: Eq. (44) between the points. A segment's elongation is a quartic in time; it is >= 0 on the
#: whole segment if its five Bernstein coefficients are (the curve lies in their convex hull).
#: The outer two are the knot values, already constrained; rows for the inner three are added.
#: Sampled constraints only moved the dip: with knots and midpoint a long segment of config 3 fell
#: 1.4 mm below slack between them, with quarter points too 0.27 mm at sigma = 7/8.
SLACK_SAMPLES = np.linspace(0.0, 1.0, 5)


def _bernstein_from_samples() -> np.ndarray:
    """Matrix from a quartic's values at ``SLACK_SAMPLES`` to its Bernstein coefficients."""
    d = SLACK_SAMPLES.size - 1
    basis = np.array([[math.comb(d, j) * x**j * (1 - x) ** (d - j) for j in range(d + 1)] for x in SLACK_SAMPLES])
    return np.linalg.inv(basis)


SLACK_HULL = _bernstein_from_samples()[1:-1]  # the inner coefficients, rows of the constraint
#: How far below slack the inner coefficients may go [m]: the curve then stays within this of
#: slack, a tenth of the check's tolerance. Bounded at exactly 0, a muscle resting at slack (all
#: five coefficients 0) would make every row of the segment active at once: on 3 x 6, a warm
#: re-solve from the optimum then wandered off (121 iterations, dual infeasibility 2e-3).
SLACK_HULL_M = 1e-5


def slack_hull(samples: list) -> list:
    """Inner Bernstein coefficients [m] of a segment's elongation quartic (eq. 44 between the
    points) from its values [m] at ``SLACK_SAMPLES``; CasADi or numpy."""
    return [sum(float(c) * x for c, x in zip(row, samples, strict=True)) for row in SLACK_HULL]


@dataclasses.dataclass(frozen=True)
class Scales:
    """Physical units per decision unit: coordinates s, rates v, accelerations a, output efforts u
    (n tau_m: N for muscles, N m for SEAs, so that the scale does not change with n)."""

    s: np.ndarray
    v: np.ndarray
    a: np.ndarray
    u: np.ndarray

    @classmethod
    def of(cls, system: RigidSystem | ActuatedSystem) -> Scales:
        if isinstance(system, RigidSystem):
            return cls(np.ones(3), np.ones(3), np.full(3, 10.0), np.full(3, 50.0))
        small = [1.0 if a.kind == "SEA" else 0.1 for a in system.actuators]
        s = np.concatenate([np.ones(3), small])
        u = np.array([50.0 if a.kind == "SEA" else 500.0 for a in system.actuators])
        return cls(s, s.copy(), 10.0 * s, u)


def _capped_exp(z: ca.SX, z0: float) -> ca.SX:
    """exp(z) up to z0, then exp(z0) (1 + d + d^2 / 2) with d = z - z0 (C2 continuation)."""
    d = z - z0
    return ca.if_else(d <= 0, ca.exp(ca.fmin(z, z0)), np.exp(z0) * (1 + d + 0.5 * d**2))


class PathFunctions:
    """The per-point model of one stage: ``implicit``, ``explicit``, ``bounds``, ``zmp``, ``slack_between``.

    implicit(s, v, a, w, gamma, weights) -> (scaled residual of eqs. (1), (4), L, c);
    explicit(s, v, w, gamma, weights) -> (acceleration, L, c), with w the output efforts (joint
    torques in the rigid stage) and L the path cost of eq. (39); c the path constraints of
    eqs. (44) (in cm) and (45), bounded by ``bounds``.
    """

    def __init__(self, system: RigidSystem | ActuatedSystem, weights: Weights, settings: ProblemSettings,
                 leg: LegParams, actuators: ActuatorParams, zmp: str = "cart-table") -> None:
        self.system, self.settings, self.leg, self.actuators = system, settings, leg, actuators
        self.beta, self.eps_power = weights.beta_zmp, weights.eps_power
        self.rigid = isinstance(system, RigidSystem)
        self.scales = Scales.of(system)
        self.zmp = system.zmp if zmp == "cart-table" else system.zmp_multibody  # eq. (37) as corrected, or exact
        self.muscles = [] if self.rigid else [i for i, a in enumerate(system.actuators) if a.kind == "MA"]
        lo, hi = self.bounds()
        z_heel = max(self.beta * (leg.x_heel - lo[-1]), 0.0)
        z_toe = max(self.beta * (hi[-1] - leg.x_toe), 0.0)
        self._z0 = (z_heel, z_toe)
        n_s, n_u, n_g = system.n_s, system.n_u, system.n_gamma
        s, v, a = ca.SX.sym("s", n_s), ca.SX.sym("v", n_s), ca.SX.sym("a", n_s)
        w, g, wt = ca.SX.sym("w", n_u), ca.SX.sym("gamma", n_g), ca.SX.sym("weights", len(WEIGHTS))
        self.implicit = ca.Function("implicit", [s, v, a, w, g, wt], list(self._point(s, v, w, g, wt, a)))
        self.explicit = ca.Function("explicit", [s, v, w, g, wt], list(self._point(s, v, w, g, wt)))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of c: eq. (44) (muscles at or above slack), eq. (45) (the ZMP box)."""
        st = self.settings
        if self.rigid:
            return np.array([st.zmp_bounds_rigid[0]]), np.array([st.zmp_bounds_rigid[1]])
        n_ma = len(self.muscles)
        lo = np.concatenate([np.zeros(n_ma), [st.zmp_bounds[0]]])
        hi = np.concatenate([np.full(n_ma, np.inf), [st.zmp_bounds[1]]])
        return lo, hi

    def zmp_cost(self, x_zmp: ca.SX) -> ca.SX:
        """J_ZMP = exp(beta (x_heel - x_zmp)) + exp(beta (x_zmp - x_toe)), eq. (36).

        Inside the hard ZMP box of eq. (45) this is the paper's cost exactly. Beyond the box,
        where only intermediate iterates go, exp is continued by its second-order Taylor
        polynomial at the box edge (C2), so that one bad trial point cannot produce 1e12.
        """
        lp, beta = self.leg, self.beta
        return (_capped_exp(beta * (lp.x_heel - x_zmp), self._z0[0])
                + _capped_exp(beta * (x_zmp - lp.x_toe), self._z0[1]))

    def _point(self, s, v, eff, g, wt, a=None) -> tuple:
        """Dynamics, path cost J_path (eq. 39) and path-constraint values at one point.

        Without ``a`` the first output is the explicit acceleration; with ``a`` it is the scaled
        residual of the implicit dynamics.
        """
        sys_ = self.system
        w_power, _, w_delta_sea, w_delta_ma, w_zmp = (wt[i] for i in range(len(WEIGHTS)))
        if self.rigid:
            tau = eff
            acc = sys_.acceleration(s, v, tau, g) if a is None else a
            x_zmp = self.zmp(s, v, acc, g)
            act = self.actuators
            c_tau = act.sea_motor.loss_coefficient / act.sea_n**2  # SEA Joule loss per (N m)^2 at the joint
            L = c_tau * ca.sumsqr(tau) + w_zmp * self.zmp_cost(x_zmp)
            first = acc if a is None else sys_.residual(s, v, a, tau, g) / 50.0
            return first, L, x_zmp
        k, n = sys_.design(g)
        tau_m = eff / n  # motor torque from output effort
        acc = sys_.acceleration(s, v, tau_m, g) if a is None else a
        x_zmp = self.zmp(s, v, acc, g)
        P = sys_.power(s, v, tau_m, g)  # eqs. (32)-(34)
        P_plus = 0.5 * P * (1 + ca.tanh(P / self.eps_power))  # smoothed positive part of eq. (31)
        rate = sys_.elongation_rate(v, g)
        w_delta = ca.vertcat(*[w_delta_sea if act.kind == "SEA" else w_delta_ma for act in sys_.actuators])
        L = w_power * ca.sum1(P_plus) + ca.dot(w_delta, rate**2) + w_zmp * self.zmp_cost(x_zmp)  # eq. (39)
        delta = sys_.elongation(s, g)
        c = ca.vertcat(*(delta[i] / SLACK_SCALE_M for i in self.muscles), x_zmp)  # eq. (44) in cm, eq. (45)
        if a is None:
            return acc, L, c
        res = sys_.residual(s, v, a, tau_m, g)
        # actuator rows divided by effort scale + damping force at unit velocity: O(1) coefficients
        # from n = 1 (massless rotor, the row is W = k Delta) to n_max (damping dominates)
        d_m = sys_.params.d_m
        res_scale = ca.vertcat(ca.DM.ones(3) * 50.0, self.scales.u + n**2 * d_m * self.scales.v[3:])
        return res / res_scale, L, c

    def slack_between(self, method) -> ca.Function | None:
        """Eq. (44) between the points for one segment: (h [s], s0, v0, a0, s1, v1, a1, ac, gamma) -> the
        inner Bernstein coefficients of each muscle's elongation [cm], hull row by hull row; None
        when there are no muscles."""
        if not self.muscles:
            return None
        sys_ = self.system
        h = ca.SX.sym("h")
        s0, v0, a0, s1, v1, a1, ac = (ca.SX.sym(nm, sys_.n_s) for nm in ("s0", "v0", "a0", "s1", "v1", "a1", "ac"))
        g = ca.SX.sym("gamma", sys_.n_gamma)
        samples = [sys_.elongation(method.dense(h, s0, v0, a0, s1, v1, a1, ac, sigma)[0], g)[self.muscles]
                   for sigma in SLACK_SAMPLES]
        return ca.Function("slack_between", [h, s0, v0, a0, s1, v1, a1, ac, g],
                           [ca.vertcat(*slack_hull(samples)) / SLACK_SCALE_M])
