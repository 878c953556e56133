"""The cost of the co-design problem in one module: eqs. (23)-(25), (31), (35)-(36), (39)-(40).

J = sum over the tasks of [ integral of J_path dt + w_time T_i ], with J_path = w_power P^+ (positive
electrical power, eqs. 31-34), + w_delta Delta_dot^2 (the elongation rates, eq. 35; w_delta_sea for the
SEAs, w_delta_ma for the muscles) + w_zmp J_ZMP (the ZMP barrier, eq. 36). The rigid stage of Fig. 5(a)
prices the SEAs' Joule loss of its joint torques instead of P^+.

Here: the weights and where they sit in the NLP's parameter vector (read by name, never by position),
the terms at one point (``PathCost``, called by ``path.PathFunctions``) and each point's share of the
quadrature and of the time cost (``Shares``, called by the transcriptions). Changing the cost is a
change of this module (and of ``model.params.Weights`` for a new weight).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from ..model.params import ActuatorParams, LegParams, Weights

__all__ = ["WEIGHTS", "SHAPING", "SUM_SEGMENTS", "weight_vector", "shaping", "named", "weights_in", "fixed_design",
           "n_parameters", "parameters", "PathCost", "Shares"]

#: Weights that enter the NLP as parameters, in this order (after the objective scale).
WEIGHTS = ("w_power", "w_time", "w_delta_sea", "w_delta_ma", "w_zmp")
#: Weights that shape the NLP (built in, not parameters): a problem is built anew for other values.
SHAPING = ("beta_zmp", "eps_power")
#: Segments per task at which each point of a summed path cost counts one second (the paper's mesh).
SUM_SEGMENTS = 50


def weight_vector(weights: Weights) -> np.ndarray:
    """The weights of eqs. (39)-(40) in ``WEIGHTS`` order (w_power [1/J], w_time [1/s], the rest as in ``Weights``)."""
    return np.array([getattr(weights, name) for name in WEIGHTS], float)


def shaping(weights: Weights) -> Weights:
    """The weights with only those that shape the NLP (``SHAPING``) kept, the others at their defaults:
    what a built problem depends on."""
    return Weights(**{name: getattr(weights, name) for name in SHAPING})


def named(wt: Any) -> dict[str, Any]:
    """The weights of a vector laid out as ``WEIGHTS``, by name (numbers or CasADi)."""
    return {name: wt[i] for i, name in enumerate(WEIGHTS)}


# ---- the NLP's parameter vector p: [objective scale, WEIGHTS..., the fixed stage's design...] --------
def weights_in(p: Any) -> Any:
    """The weights' part of the NLP's parameters p, in ``WEIGHTS`` order (``named`` reads it by name)."""
    return p[1:1 + len(WEIGHTS)]


def fixed_design(p: Any) -> Any:
    """The fixed stage's design gamma in the NLP's parameters p (empty in the other stages)."""
    return p[1 + len(WEIGHTS):]


def n_parameters(n_design: int) -> int:
    """The size of p with a fixed design of ``n_design`` values."""
    return 1 + len(WEIGHTS) + n_design


def parameters(objective_scale: float, weights: Weights, design: Sequence[float] = ()) -> np.ndarray:
    """p: the objective scale [-], the weights of eqs. (39)-(40) (``WEIGHTS``) and a fixed design (k [N/m]...,
    n [rad/m]...)."""
    return np.concatenate([[objective_scale], weight_vector(weights), list(design)])


# ---- the terms at one point ---------------------------------------------------------------------------
def _capped_exp(z: ca.SX, z0: float) -> ca.SX:
    """exp(z) up to z0, then exp(z0) (1 + d + d^2 / 2) with d = z - z0 (C2 continuation)."""
    d = z - z0
    return ca.if_else(d <= 0, ca.exp(ca.fmin(z, z0)), np.exp(z0) * (1 + d + 0.5 * d**2))


class PathCost:
    """J_path of eq. (39) at one point, given the model's values there.

    zmp_box: the ZMP bounds of eq. (45) [m] of the stage, where the barrier's exp is continued; the
    sharpness beta [1/m] and the smoothing width of P^+ [W] come from ``weights`` (``SHAPING``).
    """

    def __init__(self, weights: Weights, leg: LegParams, actuators: ActuatorParams,
                 zmp_box: tuple[float, float]) -> None:
        self.leg, self.beta, self.eps_power = leg, weights.beta_zmp, weights.eps_power
        z_heel = max(self.beta * (leg.x_heel - zmp_box[0]), 0.0)
        z_toe = max(self.beta * (zmp_box[1] - leg.x_toe), 0.0)
        self._z0 = (z_heel, z_toe)
        #: the rigid stage's SEA Joule loss per (N m)^2 at the joint (eq. 34 through the gearbox)
        self.c_tau = actuators.sea_motor.loss_coefficient / actuators.sea_n**2

    def zmp(self, x_zmp: ca.SX) -> ca.SX:
        """J_ZMP = exp(beta (x_heel - x_zmp)) + exp(beta (x_zmp - x_toe)), eq. (36).

        Inside the hard ZMP box of eq. (45) this is the paper's cost exactly. Beyond the box,
        where only intermediate iterates go, exp is continued by its second-order Taylor
        polynomial at the box edge (C2), so that one bad trial point cannot produce 1e12.
        """
        lp, beta = self.leg, self.beta
        return (_capped_exp(beta * (lp.x_heel - x_zmp), self._z0[0])
                + _capped_exp(beta * (x_zmp - lp.x_toe), self._z0[1]))

    def rigid(self, tau: ca.SX, x_zmp: ca.SX, w: dict[str, ca.SX]) -> ca.SX:
        """The rigid stage's J_path: the SEAs' Joule loss of the joint torques tau [N m] and the ZMP barrier."""
        return self.c_tau * ca.sumsqr(tau) + w["w_zmp"] * self.zmp(x_zmp)

    def actuated(self, power: ca.SX, rate: ca.SX, x_zmp: ca.SX, w: dict[str, ca.SX], sea: Sequence[bool]) -> ca.SX:
        """J_path of eq. (39): the smoothed P^+ of eq. (31) of each actuator's electrical power [W], its squared
        elongation rate (eq. 35; ``sea`` tells which weight) and the ZMP barrier (eq. 36)."""
        P_plus = 0.5 * power * (1 + ca.tanh(power / self.eps_power))  # smoothed positive part of eq. (31)
        w_delta = ca.vertcat(*[w["w_delta_sea"] if s else w["w_delta_ma"] for s in sea])
        return w["w_power"] * ca.sum1(P_plus) + ca.dot(w_delta, rate**2) + w["w_zmp"] * self.zmp(x_zmp)  # eq. (39)


# ---- each point's share of the integrals --------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Shares:
    """Each collocation point's share of eq. (24)'s integral and the knots' share of the time cost (eq. 40).

    N: segments per task; K: segments in all; knot_weight, mid_weight: the scheme's quadrature weights
    per step length; summed: ``Method.path_cost == "sum"`` (each point counts ``point_weight`` seconds).
    """

    N: int
    K: int
    knot_weight: float
    mid_weight: float
    summed: bool

    @property
    def point_weight(self) -> float:
        """A collocation point's share of the summed path cost [s]: one second at the paper's
        segments per task, so that a coarser mesh sums to about the same."""
        return SUM_SEGMENTS / self.N

    def knot_data(self) -> np.ndarray:
        """Per knot: its quadrature weight towards each neighbouring segment, and its time-cost factor."""
        K, N = self.K, self.N
        k = np.arange(K + 1)
        w = self.knot_weight
        # T_i = N h at task i's first knot; a hold's fixed time adds a constant (left in: taking it out
        # moved IPOPT's path, as in ``transcription.linear_rows``)
        time = np.where((k % N == 0) & (k < K), float(N), 0.0)
        if self.summed:
            return np.vstack([np.full(K + 1, self.point_weight), np.zeros(K + 1), time])
        return np.vstack([np.where(k > 0, w, 0.0), np.where(k < K, w, 0.0), time])

    def knot(self, L: ca.SX, w: dict[str, ca.SX], d: ca.SX, h_prev: ca.SX, h_next: ca.SX) -> ca.SX:
        """A knot's part of J, eqs. (23)-(25), (39), (40): its share of the path cost L and of T_i w_time
        (``d``: its column of ``knot_data``; h_prev, h_next [s]: the steps of its segments)."""
        share = d[0] if self.summed else d[0] * h_prev + d[1] * h_next
        return share * L + w["w_time"] * d[2] * h_next

    def midpoint(self, L: ca.SX, h: ca.SX) -> ca.SX:
        """The midpoint's part of eq. (24): Simpson's 4h/6 of the path cost L, or one point of the sum."""
        return (self.point_weight if self.summed else self.mid_weight * h) * L
