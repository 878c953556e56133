"""The co-design problem of Section III, eqs. (19)-(46), transcribed for one stage of Fig. 5.

Stages: ``"rigid"`` (joint torques drive the bare leg, Fig. 5a), ``"fixed"`` (the full actuated
model with the design gamma held constant, Fig. 5c) and ``"codesign"`` (gamma free, Fig. 5d).
All tasks are transcribed at once on one time grid: the last knot of task i is the first knot
of task i+1, so the continuity of x and u between tasks (eqs. 26-30) holds by construction.

Decision variables are scaled to O(1) (physical = scale * decision); the co-design values are
optimised as log10 k and log10 n, since both span five decades. The MA motor torque enters as
the output-side effort w = n tau_m (a force [N]; for SEAs a torque [N m]), so its scale does not
change with n. Constraints are scaled by hand and the objective by a chosen constant.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Literal

import casadi as ca
import numpy as np

from .collocation import scheme as get_scheme
from .configurations import configuration
from .leg import Model
from .params import LegParams, ProblemSettings, Weights
from .system import ActuatedSystem, RigidSystem, get_system
from .tasks import TaskSequence

__all__ = ["Stage", "Guess", "StageProblem", "StageResult", "SolveError"]

Stage = Literal["rigid", "fixed", "codesign"]


class SolveError(RuntimeError):
    """A problem that cannot be built or posed as requested."""


# --------------------------------------------------------------------------- variables
@dataclasses.dataclass
class Guess:
    """A trajectory on the collocation grid, in physical units.

    T: task durations [s] (n_tasks,); S, V: coordinates and rates at the knots (n_s, K + 1);
    U: inputs at the knots (n_u, K + 1), joint torques [N m] for the rigid stage, motor torques
    tau_m [N m] otherwise; UC: inputs at the segment midpoints (n_u, K); gamma: design
    (k..., n...) of the co-designed actuators, physical units, or None.
    """

    T: np.ndarray
    S: np.ndarray
    V: np.ndarray
    U: np.ndarray
    UC: np.ndarray
    gamma: np.ndarray | None = None
    #: optional accelerations at the knots and midpoint (s, v, a); ``StageProblem.points`` (and
    #: so packing, refinement, results and verification) takes them as they are instead of
    #: recomputing them from the dynamics, which for the stiff actuator coordinates turns small
    #: interpolation errors into huge accelerations
    A: np.ndarray | None = None
    mid: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @classmethod
    def from_points(cls, T: np.ndarray, s: np.ndarray, v: np.ndarray, a: np.ndarray, u: np.ndarray,
                    gamma: np.ndarray | None) -> Guess:
        """A guess from values at every collocation point in time order (knots even, midpoints odd),
        the layout of ``StageProblem.points`` and of the result files; physical units as above."""
        s, v, a, u = (np.array(x, float) for x in (s, v, a, u))
        mid = (s[:, 1::2], v[:, 1::2], a[:, 1::2])
        return cls(np.array(T, float), s[:, 0::2], v[:, 0::2], u[:, 0::2], u[:, 1::2],
                   None if gamma is None else np.array(gamma, float), a[:, 0::2], mid)

    def copy(self) -> Guess:
        c = lambda x: None if x is None else np.array(x, float)  # noqa: E731
        mid = None if self.mid is None else tuple(c(m) for m in self.mid)
        return Guess(c(self.T), c(self.S), c(self.V), c(self.U), c(self.UC), c(self.gamma), c(self.A), mid)


class _Block:
    def __init__(self, name: str, shape: tuple[int, int], scale: np.ndarray, lb: np.ndarray, ub: np.ndarray):
        self.name, self.shape = name, shape
        self.scale = np.broadcast_to(np.asarray(scale, float).reshape(-1, 1) if np.ndim(scale) else scale, shape)
        self.lb = np.broadcast_to(lb, shape).astype(float).copy()
        self.ub = np.broadcast_to(ub, shape).astype(float).copy()


class Layout:
    """Named, scaled blocks of the decision vector (no index arithmetic in the problem code)."""

    def __init__(self) -> None:
        self.blocks: dict[str, _Block] = {}
        self._offsets: dict[str, int] = {}
        self.size = 0

    def add(self, name: str, shape: tuple[int, int], scale: float | np.ndarray = 1.0,
            lb: float | np.ndarray = -np.inf, ub: float | np.ndarray = np.inf) -> _Block:
        block = _Block(name, shape, scale, lb, ub)
        self.blocks[name] = block
        self._offsets[name] = self.size
        self.size += shape[0] * shape[1]
        return block

    def symbols(self) -> tuple[ca.MX, dict[str, ca.MX]]:
        """The decision vector and physical-unit views of each block."""
        x = ca.MX.sym("x", self.size)
        views = {}
        for name, b in self.blocks.items():
            o = self._offsets[name]
            raw = ca.reshape(x[o:o + b.shape[0] * b.shape[1]], b.shape[0], b.shape[1])
            views[name] = raw * ca.DM(np.asarray(b.scale))
        return x, views

    def _flatten(self, values: dict[str, np.ndarray], attr: str | None) -> np.ndarray:
        out = np.zeros(self.size)
        for name, b in self.blocks.items():
            o = self._offsets[name]
            val = getattr(b, attr) if attr else np.broadcast_to(values[name], b.shape)
            scaled = val / b.scale
            out[o:o + b.shape[0] * b.shape[1]] = np.asarray(scaled).ravel(order="F")
        return out

    def pack(self, values: dict[str, np.ndarray]) -> np.ndarray:
        return self._flatten(values, None)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self._flatten({}, "lb"), self._flatten({}, "ub")

    def unpack(self, x: np.ndarray) -> dict[str, np.ndarray]:
        out = {}
        for name, b in self.blocks.items():
            o = self._offsets[name]
            raw = np.asarray(x[o:o + b.shape[0] * b.shape[1]]).reshape(b.shape, order="F")
            out[name] = raw * b.scale
        return out


def _capped_exp(z: ca.MX, z0: float) -> ca.MX:
    """exp(z) up to z0, then exp(z0) (1 + d + d^2 / 2) with d = z - z0 (C2 continuation)."""
    d = z - z0
    return ca.if_else(d <= 0, ca.exp(ca.fmin(z, z0)), np.exp(z0) * (1 + d + 0.5 * d**2))


# --------------------------------------------------------------------------- results
@dataclasses.dataclass
class StageResult:
    """What one IPOPT solve of a stage returns."""

    stage: str
    status: str
    success: bool
    iterations: int
    wall_s: float
    objective: float
    infeasibility: float
    dual_infeasibility: float
    solution: Guess
    t_function_s: float = 0.0
    log_file: str | None = None
    segments: int = 0
    build_s: float = 0.0
    #: muscles whose design this solve held (``StageProblem.held``); empty: the stage as posed
    held: tuple[str, ...] = ()
    #: with ``held``: how far the solution is from the first-order conditions of the problem with
    #: every design value free (``StageProblem.held_gradient``; scaled, as IPOPT's dual infeasibility)
    held_gradient: float = float("nan")

    def line(self) -> str:
        held = f" ({', '.join(self.held)} held)" if self.held else ""
        return (f"[{self.stage:8s} N={self.segments:3d}{held}] {self.status:22s} iter {self.iterations:5d}  "
                f"obj {self.objective:11.5g}  "
                f"inf_pr {self.infeasibility:8.2e}  inf_du {self.dual_infeasibility:8.2e}  {self.wall_s:7.1f} s")


# --------------------------------------------------------------------------- the problem
#: IPOPT's ``neg_curv_test_tol``: positive switches from the inertia check to the curvature test.
NEG_CURV_TEST_TOL = 1e-8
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


class StageProblem:
    """One stage of Fig. 5 as an NLP, eqs. (19)-(46).

    config: configuration number (ignored by the rigid stage); tasks: the waypoint sequence;
    gamma_fixed: design of the ``"fixed"`` stage (k..., n...) in physical units; scheme:
    ``"hermite-simpson"`` or ``"trapezoidal"``; model: ``"paper"`` or ``"complete"`` leg dynamics;
    held: muscles of a ``"codesign"`` stage whose design is held at the given (k [N/m], n [rad/m])
    while the others stay free (the mesh refinement holds the switched-off muscles, see
    ``pipeline.switched_off``).
    slack_between: also hold eq. (44) between the points (``SLACK_HULL``); the pipeline drops it
    on the coarse mesh of a continuation, where it only slows the search for a basin.
    """

    def __init__(self, stage: Stage, config: int, tasks: TaskSequence, weights: Weights | None = None,
                 settings: ProblemSettings | None = None, leg_params: LegParams | None = None,
                 scheme: str = "hermite-simpson", model: Model = "paper",
                 gamma_fixed: np.ndarray | None = None, formulation: str = "separated",
                 midpoint_control: str = "mean", zmp: str = "cart-table",
                 held: dict[str, tuple[float, float]] | None = None, slack_between: bool = True) -> None:
        if stage not in ("rigid", "fixed", "codesign"):
            raise SolveError(f"unknown stage {stage!r}; choose rigid, fixed or codesign")
        self.stage, self.tasks = stage, tasks
        self.weights, self.settings = weights or Weights(), settings or ProblemSettings()
        self.leg_params = leg_params or LegParams()
        self.config = configuration(config)
        self.method = get_scheme(scheme)
        self.model = model
        if formulation not in ("separated", "compressed"):
            raise SolveError(f"unknown formulation {formulation!r}; choose separated or compressed")
        self.formulation = formulation
        if midpoint_control not in ("free", "mean", "mixed"):
            raise SolveError(f"unknown midpoint_control {midpoint_control!r}; choose free, mean or mixed")
        self.midpoint_control = midpoint_control
        self.mu_strategy = "adaptive"
        if zmp not in ("cart-table", "multibody"):
            raise SolveError(f"unknown ZMP formula {zmp!r}; choose cart-table or multibody")
        self.zmp_model = zmp
        self.slack_between = slack_between
        self.expand = True  # the whole NLP as SX: slower to build (~15 s at 10 x 50), 4x faster Hessians
        st = self.settings
        if st.T_max < tasks.n_tasks * st.T_task_min:
            raise SolveError(
                f"infeasible request: T_max = {st.T_max:g} s is too small for {tasks.n_tasks} tasks of at least "
                f"{st.T_task_min:g} s each (T_max >= {tasks.n_tasks * st.T_task_min:g} s needed)"
            )
        self.system: RigidSystem | ActuatedSystem = get_system(None if stage == "rigid" else self.config.number,
                                                               self.leg_params, model)
        if stage == "codesign" and self.system.n_gamma == 0:
            raise SolveError(f"configuration {self.config.number} has nothing to co-design")
        needs_design = stage == "fixed" and self.system.n_gamma
        if needs_design and (gamma_fixed is None or len(gamma_fixed) != self.system.n_gamma):
            raise SolveError(f"the fixed stage needs {self.system.n_gamma} design values")
        self.gamma_fixed = None if gamma_fixed is None else np.asarray(gamma_fixed, float)
        self.held: dict[str, tuple[float, float]] = {}
        self._check_held(held or {})
        self.N = st.segments
        self.K = tasks.n_tasks * self.N
        self._build()
        self._hold(held or {})

    # ---- scales and bounds -------------------------------------------------------------
    def _scales(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self.stage == "rigid":
            return np.ones(3), np.ones(3), np.full(3, 50.0)
        kinds = [a.kind for a in self.system.actuators]
        s = np.concatenate([np.ones(3), [1.0 if k == "SEA" else 0.1 for k in kinds]])
        v = np.concatenate([np.ones(3), [1.0 if k == "SEA" else 0.1 for k in kinds]])
        u = np.array([50.0 if k == "SEA" else 500.0 for k in kinds])  # output effort n tau_m
        return s, v, u

    def _build(self) -> None:
        sys_, st, w, lp = self.system, self.settings, self.weights, self.leg_params
        n_s, n_u, K, N, nt = sys_.n_s, sys_.n_u, self.K, self.N, self.tasks.n_tasks
        s_scale, v_scale, u_scale = self._scales()
        self.scales = {"s": s_scale, "v": v_scale, "u": u_scale}
        hs = self.method.has_midpoint

        # ---- decision variables
        lay = Layout()
        q_lo = np.array([lp.q_min[0], min(lp.q_min[1], st.theta2_min), lp.q_min[2]])
        s_lb = np.full((n_s, K + 1), -np.inf)
        s_ub = np.full((n_s, K + 1), np.inf)
        s_lb[:3], s_ub[:3] = q_lo[:, None], np.array(lp.q_max)[:, None]
        v_lb, v_ub = np.full((n_s, K + 1), -np.inf), np.full((n_s, K + 1), np.inf)
        for i, (th1, th2) in enumerate(self.tasks.as_array()):  # eqs. (26)-(30) and the waypoints
            k = i * N
            s_lb[0, k] = s_ub[0, k] = th1
            s_lb[1, k] = s_ub[1, k] = th2
        for k in (0, K):  # x(0) = x(T_total) = 0: upright, at rest, no stored energy
            s_lb[:, k] = s_ub[:, k] = 0.0
            v_lb[:, k] = v_ub[:, k] = 0.0
        # one step length per segment, equal within a task (a dense T column would couple the
        # whole task in the KKT matrix; the chain h_k = h_k+1 keeps it banded)
        lay.add("h", (1, K), 0.05, st.T_task_min / N, st.T_max / N)  # eq. (41)
        lay.add("S", (n_s, K + 1), s_scale, s_lb, s_ub)  # eq. (43) at the knots
        lay.add("V", (n_s, K + 1), v_scale, v_lb, v_ub)
        lay.add("W", (n_u, K + 1), u_scale)
        free_rows = self._free_midpoint_rows() if hs else []
        if free_rows:
            lay.add("WC", (len(free_rows), K), u_scale[free_rows])
        if self.formulation == "separated":
            a_scale = 10.0 * v_scale
            self.scales["a"] = a_scale
            lay.add("A", (n_s, K + 1), a_scale)
            if hs:
                sc_lb, sc_ub = np.full((n_s, K), -np.inf), np.full((n_s, K), np.inf)
                sc_lb[:3], sc_ub[:3] = q_lo[:, None], np.array(lp.q_max)[:, None]  # eq. (43) at midpoints
                lay.add("SC", (n_s, K), s_scale, sc_lb, sc_ub)
                lay.add("VC", (n_s, K), v_scale)
                lay.add("AC", (n_s, K), a_scale)
        m = sys_.n_gamma // 2
        if self.stage == "codesign":
            ap = self.config.params
            lo = [np.log10(ap.k_min)] * m + [np.log10(ap.n_min)] * m
            hi = [np.log10(ap.k_max)] * m + [np.log10(ap.n_max)] * m
            # one copy of the design per knot, chained equal below: the design enters every point,
            # and a single shared column would make the KKT matrix dense (as a shared T did)
            lay.add("log_gamma", (2 * m, K + 1), 1.0, np.array(lo)[:, None], np.array(hi)[:, None])  # eq. (46)
        self.layout = lay
        x, var = lay.symbols()
        if hs and len(free_rows) < n_u:  # tied midpoint controls: the mean of the two knots
            mean = 0.5 * (var["W"][:, :-1] + var["W"][:, 1:])
            free = {r: i for i, r in enumerate(free_rows)}
            rows = [var["WC"][free[r], :] if r in free else mean[r, :] for r in range(n_u)]
            var["WC"] = ca.vertcat(*rows)

        if self.stage == "codesign":
            gamma = 10 ** var["log_gamma"]  # (2m, K + 1): knots; segment k uses copy k
            gamma_c = gamma[:, :-1]
        elif self.stage == "fixed" and m:
            gamma = gamma_c = ca.DM(self.gamma_fixed)
        else:
            gamma = gamma_c = ca.DM.zeros(0, 1)

        # ---- transcription over the whole task sequence
        S, V, W, H = var["S"], var["V"], var["W"], var["h"]
        T = ca.vertcat(*[N * H[i * N] for i in range(nt)])  # task durations
        g_parts, lbg, ubg = [], [], []

        def constrain(expr: ca.MX, lo: float | np.ndarray, hi: float | np.ndarray) -> None:
            expr = ca.vec(expr)
            g_parts.append(expr)
            lbg.append(np.broadcast_to(lo, (expr.shape[0],)))
            ubg.append(np.broadcast_to(hi, (expr.shape[0],)))

        s, v, a = ca.MX.sym("s", n_s), ca.MX.sym("v", n_s), ca.MX.sym("a", n_s)
        eff, g = ca.MX.sym("w", n_u), ca.MX.sym("gamma", sys_.n_gamma)
        c_lo, c_hi = self._path_bounds()
        slack_between = self._slack_between_fn()
        if self.formulation == "separated":
            # accelerations (and midpoint states) are variables; the dynamics are local residuals
            A = var["A"]
            res, L, c = self._point(s, v, eff, g, a)
            point = ca.Function("point", [s, v, a, eff, g], [res, L, c]).expand()
            Rk, Lk, Ck = point.map(K + 1)(S, V, A, W, gamma)
            constrain(Rk, 0.0, 0.0)  # eq. (20) at the knots, implicit
            args = [H, S[:, :-1], V[:, :-1], A[:, :-1], S[:, 1:], V[:, 1:], A[:, 1:]]
            if hs:
                SC, VC, AC = var["SC"], var["VC"], var["AC"]
                sc, vc = self.method.midpoint_state(*[ca.repmat(x_, n_s, 1) if i == 0 else x_
                                                      for i, x_ in enumerate(args)])
                constrain((SC - sc) / s_scale, 0.0, 0.0)  # midpoint of the interpolant
                constrain((VC - vc) / v_scale, 0.0, 0.0)
                Rc, Lc_all, Cc = point.map(K)(SC, VC, AC, var["WC"], gamma_c)
                constrain(Rc, 0.0, 0.0)  # ... and at the midpoints
                ds, dv = self.method.defects(ca.repmat(H, n_s, 1), *args[1:], AC)
            else:
                ds, dv = self.method.defects(ca.repmat(H, n_s, 1), *args[1:], None)
            constrain(ds / s_scale, 0.0, 0.0)  # collocation defects
            constrain(dv / v_scale, 0.0, 0.0)
            constrain(Ck, np.tile(c_lo, K + 1), np.tile(c_hi, K + 1))  # eqs. (44), (45) at knots
            if hs:
                constrain(Cc, np.tile(c_lo, K), np.tile(c_hi, K))  # ... and at midpoints
            if slack_between is not None:  # eq. (44) between the points too
                rows = slack_between.map(K)(*args, AC if hs else A[:, :-1])  # trapezoidal: no midpoint acceleration
                n_ma = rows.shape[0] // len(SLACK_HULL)
                for j in range(len(SLACK_HULL)):
                    constrain(rows[j * n_ma:(j + 1) * n_ma, :], -SLACK_HULL_M / SLACK_SCALE_M, np.inf)
        else:
            # "compressed": accelerations evaluated from the explicit dynamics, midpoints implied
            acc, L, c = self._point(s, v, eff, g)
            point = ca.Function("point", [s, v, eff, g], [acc, L, c, s[:3]]).expand()
            h = ca.MX.sym("h")
            s0, v0, a0, s1, v1, a1 = (ca.MX.sym(nm, n_s) for nm in ("s0", "v0", "a0", "s1", "v1", "a1"))
            if hs:
                wc = ca.MX.sym("wc", n_u)
                sc, vc = self.method.midpoint_state(h, s0, v0, a0, s1, v1, a1)
                ac, Lc, cc, qc = point(sc, vc, wc, g)
                ds, dv = self.method.defects(h, s0, v0, a0, s1, v1, a1, ac)
                slack = ca.MX(0, 1) if slack_between is None else slack_between(h, s0, v0, a0, s1, v1, a1, ac)
                seg = ca.Function("segment", [h, s0, v0, a0, s1, v1, a1, wc, g],
                                  [ds / s_scale, dv / v_scale, Lc, cc, qc, slack]).expand()
            else:
                ds, dv = self.method.defects(h, s0, v0, a0, s1, v1, a1, None)
                slack = ca.MX(0, 1) if slack_between is None else slack_between(h, s0, v0, a0, s1, v1, a1, a0)
                seg = ca.Function("segment", [h, s0, v0, a0, s1, v1, a1, g],
                                  [ds / s_scale, dv / v_scale, slack]).expand()
            A, Lk, Ck, _ = point.map(K + 1)(S, V, W, gamma)
            args = [H, S[:, :-1], V[:, :-1], A[:, :-1], S[:, 1:], V[:, 1:], A[:, 1:]]
            if hs:
                DS, DV, Lc_all, Cc, Qc, Dq = seg.map(K)(*args, var["WC"], gamma_c)
            else:
                DS, DV, Dq = seg.map(K)(*args, gamma_c)
            constrain(DS, 0.0, 0.0)  # eq. (20), collocated
            constrain(DV, 0.0, 0.0)
            if slack_between is not None:
                constrain(Dq, -SLACK_HULL_M / SLACK_SCALE_M, np.inf)  # eq. (44) between the points
            constrain(Ck, np.tile(c_lo, K + 1), np.tile(c_hi, K + 1))  # eqs. (44), (45) at knots
            if hs:
                constrain(Cc, np.tile(c_lo, K), np.tile(c_hi, K))  # ... and at midpoints
                constrain(Qc, np.tile(q_lo, K), np.tile(lp.q_max, K))  # eq. (43) at midpoints
        same = [k for k in range(K - 1) if (k + 1) % N]
        if same:
            constrain(H[same] - H[[k + 1 for k in same]], 0.0, 0.0)  # equal steps within a task
        constrain(ca.sum1(T), 0.0, st.T_max)  # eq. (42)
        if self.stage == "codesign":  # eq. (25): one design for all tasks and times
            constrain(var["log_gamma"][:, 1:] - var["log_gamma"][:, :-1], 0.0, 0.0)

        integral = ca.sum2(self.method.quadrature(H, Lk[:, :-1], Lk[:, 1:], Lc_all if hs else None))
        objective = integral + w.w_time * ca.sum1(T)  # eqs. (23)-(25), (39), (40)

        self.x = x
        self.g = ca.vertcat(*g_parts)
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)
        self.objective = objective
        self._functions = {"f": ca.Function("f", [x], [objective])}
        self._scale_sym = ca.MX.sym("objective_scale")
        self._derivatives: dict[str, ca.Function] = {}

    # ---- held muscles: bounds only, so the built NLP and its derivatives are shared -------
    def _check_held(self, held: dict[str, tuple[float, float]]) -> None:
        if held and self.stage != "codesign":
            raise SolveError("only a codesign stage can hold part of its design")
        unknown = set(held) - set(self.config.muscles)
        if unknown:
            raise SolveError(f"configuration {self.config.number} has no muscle {', '.join(sorted(unknown))}; "
                             f"its muscles are {', '.join(self.config.muscles)}")

    def _hold(self, held: dict[str, tuple[float, float]]) -> None:
        """Bounds of the decision vector with the ``held`` muscles' log k and log n fixed (lb = ub,
        which IPOPT treats as parameters)."""
        self.lbx, self.ubx = self.layout.bounds()
        self.held = dict(held)
        if not held:
            return
        lb, ub = self.layout.unpack(self.lbx), self.layout.unpack(self.ubx)
        m = len(self.config.muscles)
        for name, (k_held, n_held) in held.items():
            i = self.config.muscles.index(name)
            for row, value in ((i, k_held), (m + i, n_held)):
                lb["log_gamma"][row] = ub["log_gamma"][row] = np.clip(np.log10(value), lb["log_gamma"][row, 0],
                                                                      ub["log_gamma"][row, 0])
        self.lbx, self.ubx = self.layout.pack(lb), self.layout.pack(ub)

    def held_gradient(self, x: np.ndarray, lam_g: np.ndarray, objective_scale: float) -> float:
        """Dual infeasibility of the problem with every design value free, at a solution with some held.

        Every other first-order condition is the held problem's own. A held value has K + 1
        copies chained equal (eq. 25). The chain's multipliers can move the gradient of the
        Lagrangian between copies but not change its sum, so the smallest largest residual is
        that sum spread evenly: |sum| / (K + 1), which is what IPOPT would measure on the full
        problem. A value held at a bound of eq. (46) may keep a gradient pointing out of the box
        (its bound multiplier).
        """
        _, grad_f = self._derivatives["grad_f"](x, objective_scale)
        _, jac = self._derivatives["jac_g"](x, objective_scale)
        grad = np.array(grad_f).ravel() + np.array(ca.mtimes(jac.T, ca.DM(lam_g))).ravel()
        g = self.layout.unpack(grad)["log_gamma"].sum(axis=1)  # scale 1: the decision variable itself
        lo, hi = (self.layout.unpack(b)["log_gamma"][:, 0] for b in self.layout.bounds())  # eq. (46)
        value = self.layout.unpack(x)["log_gamma"][:, 0]
        m, worst = len(self.config.muscles), 0.0
        for name in self.held:
            i = self.config.muscles.index(name)
            for row in (i, m + i):
                r = g[row]
                if value[row] <= lo[row] + 1e-12:
                    r = min(r, 0.0)  # at the lower bound a positive gradient is the bound's multiplier
                elif value[row] >= hi[row] - 1e-12:
                    r = max(r, 0.0)
                worst = max(worst, abs(r))
        return worst / (self.K + 1)

    def holding(self, held: dict[str, tuple[float, float]]) -> StageProblem:
        """This problem with other muscles held (none: as posed), sharing the built NLP and its
        generated derivatives: only the bounds differ, so no second build (~20 s at 10 x 50)."""
        self._check_held(held)
        other = copy.copy(self)  # shallow: the symbolic NLP and the derivative cache are the same objects
        other._hold(held)
        return other

    def _point(self, s: ca.MX, v: ca.MX, eff: ca.MX, g: ca.MX, a: ca.MX | None = None) -> tuple:
        """Dynamics, path cost J_path (eq. 39) and path-constraint values at one point.

        Without ``a`` the first output is the explicit acceleration; with ``a`` (the separated
        formulation) it is the scaled residual of the implicit dynamics.
        """
        sys_, w = self.system, self.weights
        if self.stage == "rigid":
            tau = eff
            acc = sys_.acceleration(s, v, tau, g) if a is None else a
            x_zmp = self._zmp_fn()(s, v, acc, g)
            sea = self.config.params
            c_tau = sea.sea_motor.loss_coefficient / sea.sea_n**2  # SEA Joule loss per (N m)^2 at the joint
            L = c_tau * ca.sumsqr(tau) + w.w_zmp * self._zmp_cost(x_zmp)
            first = acc if a is None else sys_.residual(s, v, a, tau, g) / 50.0
            return first, L, x_zmp
        k, n = sys_.design(g)
        tau_m = eff / n  # motor torque from output effort
        acc = sys_.acceleration(s, v, tau_m, g) if a is None else a
        x_zmp = self._zmp_fn()(s, v, acc, g)
        P = sys_.power(s, v, tau_m, g)  # eqs. (32)-(34)
        P_plus = 0.5 * P * (1 + ca.tanh(P / w.eps_power))  # smoothed positive part of eq. (31)
        rate = sys_.elongation_rate(v)
        w_delta = ca.DM([w.w_delta_sea if act.kind == "SEA" else w.w_delta_ma for act in sys_.actuators])
        L = w.w_power * ca.sum1(P_plus) + ca.dot(w_delta, rate**2) + w.w_zmp * self._zmp_cost(x_zmp)  # eq. (39)
        delta_ma = [sys_.elongation(s)[i] for i, act in enumerate(sys_.actuators) if act.kind == "MA"]
        c = ca.vertcat(*(d / SLACK_SCALE_M for d in delta_ma), x_zmp)  # eq. (44) scaled to cm, eq. (45)
        if a is None:
            return acc, L, c
        res = sys_.residual(s, v, a, tau_m, g)
        # actuator rows divided by effort scale + damping force at unit velocity: O(1) coefficients
        # from n = 1 (massless rotor, the row is W = k Delta) to n_max (damping dominates)
        d_m = self.config.params.d_m
        res_scale = ca.vertcat(ca.DM.ones(3) * 50.0, self.scales["u"] + n**2 * d_m * self.scales["v"][3:])
        return res / res_scale, L, c

    def _slack_between_fn(self) -> ca.Function | None:
        """Eq. (44) between the points for one segment: (h [s], s0, v0, a0, s1, v1, a1, ac) -> the
        inner Bernstein coefficients of each muscle's elongation [cm], hull row by hull row; None
        when the stage has no such rows (no muscles, the rigid stage, or ``slack_between`` off)."""
        sys_ = self.system
        if not self.slack_between or self.stage == "rigid":
            return None
        ma = [i for i, act in enumerate(sys_.actuators) if act.kind == "MA"]
        if not ma:
            return None
        h = ca.SX.sym("h")
        s0, v0, a0, s1, v1, a1, ac = (ca.SX.sym(nm, sys_.n_s) for nm in ("s0", "v0", "a0", "s1", "v1", "a1", "ac"))
        samples = [sys_.elongation(self.method.dense(h, s0, v0, a0, s1, v1, a1, ac, sigma)[0])[ma]
                   for sigma in SLACK_SAMPLES]
        return ca.Function("slack_between", [h, s0, v0, a0, s1, v1, a1, ac],
                           [ca.vertcat(*slack_hull(samples)) / SLACK_SCALE_M])

    def _zmp_fn(self) -> ca.Function:
        """The ZMP of eq. (37) as corrected (cart-table with vertical acceleration) or exact."""
        return self.system.zmp if self.zmp_model == "cart-table" else self.system.zmp_multibody

    def _free_midpoint_rows(self) -> list[int]:
        """Inputs whose midpoint value is a free variable (the others are the mean of the knots).

        "mean" (the default) ties every actuator: piecewise-linear motor torques. A free midpoint
        torque excites modes the mesh does not resolve: the MA rotor (I_m / d_m = 0.4 ms) and, once
        the segments grow past ~1/70 s, the SEA rotor on its spring (72 rad/s). At 10 x 50 the
        optimiser used them: free SEA midpoints gave -94 % that failed re-simulation by 0.76 rad.
        "mixed" ties the muscle-like actuators only.
        """
        n_u = self.system.n_u
        if self.midpoint_control == "free" or self.stage == "rigid":
            return list(range(n_u))
        if self.midpoint_control == "mean":
            return []
        return [i for i, a in enumerate(self.system.actuators) if a.kind == "SEA"]

    def _zmp_cost(self, x_zmp: ca.MX) -> ca.MX:
        """J_ZMP = exp(beta (x_heel - x_zmp)) + exp(beta (x_zmp - x_toe)), eq. (36).

        Inside the hard ZMP box of eq. (45) this is the paper's cost exactly. Beyond the box,
        where only intermediate iterates go, exp is continued by its second-order Taylor
        polynomial at the box edge (C2), so that one bad trial point cannot produce 1e12.
        """
        lp, beta = self.leg_params, self.weights.beta_zmp
        lo, hi = self._path_bounds()
        z_heel = max(beta * (lp.x_heel - lo[-1]), 0.0)
        z_toe = max(beta * (hi[-1] - lp.x_toe), 0.0)
        return _capped_exp(beta * (lp.x_heel - x_zmp), z_heel) + _capped_exp(beta * (x_zmp - lp.x_toe), z_toe)

    def _path_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        st = self.settings
        if self.stage == "rigid":
            return np.array([st.zmp_bounds_rigid[0]]), np.array([st.zmp_bounds_rigid[1]])
        n_ma = sum(a.kind == "MA" for a in self.system.actuators)
        lo = np.concatenate([np.zeros(n_ma), [st.zmp_bounds[0]]])
        hi = np.concatenate([np.full(n_ma, np.inf), [st.zmp_bounds[1]]])
        return lo, hi

    # ---- guesses ------------------------------------------------------------------------
    def _n_of(self, gamma: np.ndarray | None) -> np.ndarray:
        if self.stage == "rigid":
            return np.ones(3)
        g = np.asarray(gamma if gamma is not None else self.gamma_fixed if self.gamma_fixed is not None else [])
        return self.system.full_design(g)[1] if self.system.n_gamma else self.system.n_fixed

    def pack(self, guess: Guess) -> np.ndarray:
        """Decision vector from a physical-unit guess (motor torques become output efforts)."""
        n = self._n_of(guess.gamma)[:, None]
        values = {"h": np.repeat(guess.T / self.N, self.N)[None, :], "S": guess.S, "V": guess.V, "W": guess.U * n}
        if "WC" in self.layout.blocks:
            values["WC"] = (guess.UC * n)[self._free_midpoint_rows()]
        if self.stage == "codesign":
            values["log_gamma"] = np.repeat(np.log10(guess.gamma)[:, None], self.K + 1, axis=1)
        if self.formulation == "separated":
            pts = self.points(guess)  # the guess's own accelerations and midpoints when it has them
            values["A"] = pts["a"][:, 0::2]
            if self.method.has_midpoint:
                values.update(SC=pts["s"][:, 1::2], VC=pts["v"][:, 1::2], AC=pts["a"][:, 1::2])
        x = self.layout.pack(values)
        return np.clip(x, self.lbx, self.ubx)

    def unpack(self, x: np.ndarray) -> Guess:
        """Physical-unit trajectory from a decision vector."""
        val = self.layout.unpack(np.asarray(x).ravel())
        if self.stage == "codesign":  # projected onto eq. (46): IPOPT relaxes bounds by ~1e-8
            b = self.layout.blocks["log_gamma"]
            gamma = np.clip(10 ** val["log_gamma"][:, 0], 10 ** b.lb[:, 0], 10 ** b.ub[:, 0])
            ap, m = self.config.params, self.system.n_gamma // 2
            gamma = np.clip(gamma, [ap.k_min] * m + [ap.n_min] * m, [ap.k_max] * m + [ap.n_max] * m)
        else:
            gamma = None if self.gamma_fixed is None else self.gamma_fixed.copy()
        n = self._n_of(gamma)[:, None]
        U = val["W"] / n
        UC = 0.5 * (U[:, :-1] + U[:, 1:])
        if "WC" in val:
            UC[self._free_midpoint_rows()] = val["WC"] / n[self._free_midpoint_rows()]
        A = val.get("A")
        mid = (val["SC"], val["VC"], val["AC"]) if "SC" in val else None
        return Guess(val["h"].ravel()[::self.N] * self.N, val["S"], val["V"], U, UC, gamma, A, mid)

    # ---- solve --------------------------------------------------------------------------
    def solve(self, guess: Guess, log_file: str | Path | None = None, warm: bool = False,
              options: dict | None = None, objective_scale: float | None = None,
              progress: Callable[[str], None] | None = None, curvature_test: bool = False) -> StageResult:
        """Solve with IPOPT from ``guess``; only Solve_Succeeded counts as converged.

        The objective is divided by a constant chosen here (by default the magnitude of the
        objective at the start, at least 1) rather than left to IPOPT's gradient scaling,
        which on warm starts shrinks the objective by orders of magnitude and lets
        "acceptable" stops through.
        """
        x0 = self.pack(guess)
        f0 = float(self._functions["f"](x0))
        scale = objective_scale or 1.0 / max(1.0, abs(f0))
        ipopt = {
            "tol": self.settings.tol,
            "max_iter": self.settings.max_iter,
            "print_level": 0,
            "sb": "yes",
            "nlp_scaling_method": "none",
            "mu_strategy": self.mu_strategy,
            "acceptable_iter": 0,
        }
        if warm:
            ipopt.update({"mu_init": 1e-4, "bound_push": 1e-6, "bound_frac": 1e-6})
        if curvature_test:
            # the inertia-free curvature test (Chiang and Zavala 2016) instead of IPOPT's inertia
            # check. Near a solution (mesh refinement) the check forced a Hessian shift of 0.1-0.4
            # in every iteration and 50-segment stages crept at inf_du ~ 1e-5 for 1500 iterations;
            # with the test the same stage converged in 157. Far from one (a cold start, or the
            # design just released) the test diverged: measured, see the reproduction notes.
            ipopt["neg_curv_test_tol"] = NEG_CURV_TEST_TOL
        if log_file is not None:
            Path(log_file).parent.mkdir(parents=True, exist_ok=True)
            ipopt.update({"output_file": str(log_file), "file_print_level": 5})
        ipopt.update(options or {})
        # the objective scale is an NLP parameter, so that the derivatives generated for the first
        # solve (~20 s at 10 x 50) serve every later solve of this problem with other options
        nlp = {"x": self.x, "p": self._scale_sym, "f": self.objective * self._scale_sym, "g": self.g}
        t_build = time.perf_counter()
        solver = ca.nlpsol(f"{self.stage}_{self.config.number}", "ipopt", nlp,
                           {"ipopt": ipopt, "print_time": False, "expand": self.expand, **self._derivatives})
        if not self._derivatives:  # filled in place: problems from ``holding`` share this dict
            self._derivatives.update({key: solver.get_function(name) for key, name in
                                      (("hess_lag", "nlp_hess_l"), ("jac_g", "nlp_jac_g"), ("grad_f", "nlp_grad_f"))})
        t0 = time.perf_counter()
        t_build = t0 - t_build
        sol = solver(x0=x0, p=scale, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        wall = time.perf_counter() - t0
        stats = solver.stats()
        it = stats.get("iterations", {})
        inf_pr = float(it["inf_pr"][-1]) if it.get("inf_pr") else float("nan")
        inf_du = float(it["inf_du"][-1]) if it.get("inf_du") else float("nan")
        x_opt = np.array(sol["x"]).ravel()
        t_fun = sum(v for k_, v in stats.items() if k_.startswith("t_wall_nlp"))
        result = StageResult(
            stage=self.stage, status=stats["return_status"],
            success=stats["return_status"] == "Solve_Succeeded",
            iterations=int(stats["iter_count"]), wall_s=wall,
            objective=float(self._functions["f"](x_opt)), infeasibility=inf_pr,
            dual_infeasibility=inf_du, solution=self.unpack(x_opt), t_function_s=t_fun,
            log_file=None if log_file is None else str(log_file), segments=self.N, build_s=t_build,
            held=tuple(self.held),
        )
        if self.held and result.success:
            result.held_gradient = self.held_gradient(x_opt, np.array(sol["lam_g"]).ravel(), scale)
        if progress is not None:
            progress(result.line())
        return result

    def points(self, sol: Guess) -> dict[str, np.ndarray]:
        """Every collocation point (knots and midpoints, in time order) of a solution.

        Returns time t, coordinates s, rates v, accelerations a, inputs u (physical), the
        task index and whether the point is a knot.
        """
        sys_, K, N = self.system, self.K, self.N
        gamma = np.zeros(0) if sol.gamma is None else sol.gamma
        t_knot = self.time_grid(sol.T)
        h = np.diff(t_knot)
        if sol.A is not None and sol.mid is not None and sol.A.shape == sol.S.shape and sol.mid[0].shape[1] == K:
            # the solution's own accelerations and midpoints (separated formulation). Re-derived
            # midpoint states differ from them slightly, and the stiff SEA spring turns that into
            # large midpoint accelerations (as in stage (b)): it is not the returned trajectory
            A, (SC, VC, AC) = sol.A, sol.mid
        else:
            A = np.array(sys_.acceleration.map(K + 1)(sol.S, sol.V, sol.U, gamma))
            SC, VC = self.method.midpoint_state(h, sol.S[:, :-1], sol.V[:, :-1], A[:, :-1], sol.S[:, 1:],
                                                sol.V[:, 1:], A[:, 1:])
            AC = np.array(sys_.acceleration.map(K)(SC, VC, sol.UC, gamma))
        n_pts = 2 * K + 1
        out = {name: np.zeros((arr.shape[0], n_pts)) for name, arr in (("s", sol.S), ("v", sol.V), ("a", A),
                                                                        ("u", sol.U))}
        for name, knot, mid in (("s", sol.S, SC), ("v", sol.V, VC), ("a", A, AC), ("u", sol.U, sol.UC)):
            out[name][:, 0::2], out[name][:, 1::2] = knot, mid
        t = np.zeros(n_pts)
        t[0::2], t[1::2] = t_knot, t_knot[:-1] + h / 2
        task = np.zeros(n_pts, int)
        task[1::2] = np.arange(K) // N
        task[2::2] = np.arange(K) // N  # a knot belongs to the task that ends there
        out.update(t=t, task=task, knot=np.arange(n_pts) % 2 == 0, h=h)
        return out

    def time_grid(self, T: np.ndarray) -> np.ndarray:
        """Knot times [s] for task durations T."""
        h = np.repeat(np.asarray(T, float) / self.N, self.N)
        return np.concatenate([[0.0], np.cumsum(h)])
