"""What holds at one collocation point: the dynamics residual, the path cost and the path
constraints with their bounds, eqs. (31)-(46), as CasADi Functions.

The optimiser maps them over the mesh (``transcription.py``); the verification and the result
files evaluate the same ZMP and bounds on their own grids. The path cost's terms are ``cost.py``'s;
the weights that only scale them (``cost.WEIGHTS``) are inputs, so one built problem serves every
weight setting; the ZMP sharpness beta and the smoothing width of P^+ shape the cost and are built in.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np

from ..model.params import ActuatorParams, LegParams, ProblemSettings, Weights
from ..model.system import ActuatedSystem, RigidSystem
from .cost import WEIGHTS, PathCost, named

__all__ = ["Scales", "PathFunctions", "SLACK_SCALE_M", "SLACK_SAMPLES", "SLACK_HULL", "SLACK_HULL_M", "slack_hull",
           "LIMIT_HULL_RAD", "limits_between"]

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


#: How far past a joint limit the inner coefficients of eq. (43) between the points may go [rad]:
#: a tenth of the check's tolerance (``verify.TOLERANCES``), as ``SLACK_HULL_M`` is of eq. (44)'s.
LIMIT_HULL_RAD = 1e-4


def limits_between(method, n_s: int, q_lo: np.ndarray, q_hi: np.ndarray) -> ca.Function | None:
    """Eq. (43) between the points for one segment, as eq. (44) is held there: (h [s], s0, v0, a0,
    s1, v1, a1, ac) -> the inner Bernstein coefficients of q - q_lo and q_hi - q [rad] of each joint
    with a finite limit (each joint angle is a quartic on the segment); None when no limit is finite."""
    h = ca.SX.sym("h")
    s0, v0, a0, s1, v1, a1, ac = (ca.SX.sym(nm, n_s) for nm in ("s0", "v0", "a0", "s1", "v1", "a1", "ac"))
    q = [method.dense(h, s0, v0, a0, s1, v1, a1, ac, sigma)[0][:len(q_lo)] for sigma in SLACK_SAMPLES]
    rows = [[qs[j] - q_lo[j] for qs in q] for j in range(len(q_lo)) if np.isfinite(q_lo[j])]
    rows += [[q_hi[j] - qs[j] for qs in q] for j in range(len(q_hi)) if np.isfinite(q_hi[j])]
    if not rows:
        return None
    return ca.Function("limits_between", [h, s0, v0, a0, s1, v1, a1, ac],
                       [ca.vertcat(*(c for r in rows for c in slack_hull(r)))])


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


class PathFunctions:
    """The per-point model of one stage: ``implicit``, ``explicit``, ``bounds``, ``zmp``, ``slack_between``.

    implicit(s, v, a, w, gamma, weights) -> (scaled residual of eqs. (1), (4), L, c);
    explicit(s, v, w, gamma, weights) -> (acceleration, L, c), with w the output efforts (joint
    torques in the rigid stage), weights as ``cost.WEIGHTS`` and L the path cost of eq. (39)
    (``cost.PathCost``); c the path constraints of eqs. (44) (in cm) and (45), bounded by ``bounds``.
    """

    def __init__(self, system: RigidSystem | ActuatedSystem, weights: Weights, settings: ProblemSettings,
                 leg: LegParams, actuators: ActuatorParams, zmp: str = "cart-table") -> None:
        self.system, self.settings, self.leg, self.actuators = system, settings, leg, actuators
        self.rigid = isinstance(system, RigidSystem)
        self.scales = Scales.of(system)
        self.zmp = system.zmp if zmp == "cart-table" else system.zmp_multibody  # eq. (37) as corrected, or exact
        self.muscles = [] if self.rigid else [i for i, a in enumerate(system.actuators) if a.kind == "MA"]
        lo, hi = self.bounds()
        self.cost = PathCost(weights, leg, actuators, (lo[-1], hi[-1]))  # the ZMP box: eq. (45)'s last row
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

    def _point(self, s, v, eff, g, wt, a=None) -> tuple:
        """Dynamics, path cost J_path (eq. 39) and path-constraint values at one point.

        Without ``a`` the first output is the explicit acceleration; with ``a`` it is the scaled
        residual of the implicit dynamics.
        """
        sys_, w = self.system, named(wt)
        if self.rigid:
            tau = eff
            acc = sys_.acceleration(s, v, tau, g) if a is None else a
            x_zmp = self.zmp(s, v, acc, g)
            L = self.cost.rigid(tau, x_zmp, w)
            first = acc if a is None else sys_.residual(s, v, a, tau, g) / 50.0
            return first, L, x_zmp
        k, n = sys_.design(g)
        tau_m = eff / n  # motor torque from output effort
        acc = sys_.acceleration(s, v, tau_m, g) if a is None else a
        x_zmp = self.zmp(s, v, acc, g)
        P = sys_.power(s, v, tau_m, g)  # eqs. (32)-(34)
        rate = sys_.elongation_rate(v, g)
        L = self.cost.actuated(P, rate, x_zmp, w, [act.kind == "SEA" for act in sys_.actuators])  # eq. (39)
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
