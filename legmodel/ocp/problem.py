"""The co-design problem of Section III, eqs. (19)-(46), for one stage of Fig. 5.

Stages: ``"rigid"`` (joint torques drive the bare leg, Fig. 5a), ``"fixed"`` (the full actuated
model with the design gamma held constant, Fig. 5c) and ``"codesign"`` (gamma free, Fig. 5d).
All tasks are transcribed at once on one time grid: the last knot of task i is the first knot
of task i+1, so the continuity of x and u between tasks (eqs. 26-30) holds by construction.

This module declares the decision variables and their bounds, and solves; what holds at a point
is ``path.py``, the cost's terms ``cost.py``, how they are mapped over the mesh ``transcription.py``,
IPOPT's settings ``ipopt.py``. Decision variables are scaled to O(1) (physical = scale * decision);
the co-design values are optimised as log10 k and log10 n, since both span five decades. The weights (``cost.WEIGHTS``)
and the fixed stage's design are NLP parameters: one build serves every value.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Callable
from pathlib import Path
from typing import Literal

import casadi as ca
import numpy as np

from ..model.configurations import Configuration, configuration
from ..model.design import Design
from ..model.params import LegParams, Method, ProblemSettings, Weights
from ..model.system import ActuatedSystem, RigidSystem, get_system
from ..model.tasks import TaskSequence
from ..model.tasks import validate as validate_tasks
from . import guesses, ipopt
from .collocation import scheme as get_scheme
from .cost import n_parameters, parameters, shaping
from .layout import Guess, Layout
from .nlp import SeparableNLP
from .path import PathFunctions
from .transcription import TranscriptionInput, linear_rows, transcription

__all__ = ["Stage", "Guess", "StageProblem", "StageResult", "SolveError", "held_bounds", "held_gradient",
           "periodic_rows"]

Stage = Literal["rigid", "fixed", "codesign"]


class SolveError(RuntimeError):
    """A problem that cannot be built or posed as requested."""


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


class StageProblem:
    """One stage of Fig. 5 as an NLP, eqs. (19)-(46).

    config: a configuration (or its number or name; the rigid stage uses its SEA data only);
    tasks: the waypoint sequence; gamma_fixed: design of the ``"fixed"`` stage (k..., n...) in
    physical units; held: muscles of a ``"codesign"`` stage whose design is held at the given
    (k [N/m], n [rad/m]) while the others stay free (``solve.stages.switched_off``);
    slack_between: also hold eq. (44) between the points (``path.SLACK_HULL``); the pipeline drops
    it on the coarse mesh of a continuation, where it only slows the search for a basin;
    limits_between: also hold eq. (43) between the points (``path.limits_between``); off unless the
    check on the fine grid finds a limit broken there (``solve.stages.limits_step``).
    """

    def __init__(self, stage: Stage, config: Configuration | int | str, tasks: TaskSequence,
                 weights: Weights | None = None, settings: ProblemSettings | None = None,
                 leg_params: LegParams | None = None, method: Method | None = None,
                 gamma_fixed: np.ndarray | None = None, held: dict[str, tuple[float, float]] | None = None,
                 slack_between: bool = True, limits_between: bool = False) -> None:
        if stage not in ("rigid", "fixed", "codesign"):
            raise SolveError(f"unknown stage {stage!r}; choose rigid, fixed or codesign")
        self.stage, self.tasks = stage, tasks
        self.weights, self.settings = weights or Weights(), settings or ProblemSettings()
        self.leg_params, self.method_options = leg_params or LegParams(), method or Method()
        self.config = configuration(config)
        self.method = get_scheme(self.method_options.scheme)
        self.model = self.method_options.model
        self.slack_between = slack_between and stage != "rigid"
        self.limits_between = limits_between
        st = self.settings
        if tasks.holds:  # a sequence built in Python may not have been through load_tasks
            validate_tasks(tasks, self.leg_params, st.theta2_min)
        n_moves = len(tasks.moves)
        if st.T_max < n_moves * st.T_task_min:
            raise SolveError(
                f"infeasible request: T_max = {st.T_max:g} s is too small for {n_moves} moves of at least "
                f"{st.T_task_min:g} s each (T_max >= {n_moves * st.T_task_min:g} s needed)")
        if tasks.holds and self.method_options.formulation != "separated":
            raise SolveError("a task sequence with holds needs formulation 'separated': the hold's rest "
                             "(qdd = 0) bounds the acceleration variables, which 'compressed' does not have")
        self.system: RigidSystem | ActuatedSystem = get_system(None if stage == "rigid" else self.config,
                                                               self.leg_params, self.model)
        self.periodic_rows = periodic_rows(self.system, self.method_options)
        m2 = self.system.n_gamma
        if stage == "codesign" and m2 == 0:
            raise SolveError(f"configuration {self.config.label} has nothing to co-design")
        if stage == "fixed" and m2 and (gamma_fixed is None or len(gamma_fixed) != m2):
            raise SolveError(f"the fixed stage needs {m2} design values")
        self.gamma_fixed = None if gamma_fixed is None or not m2 else np.asarray(gamma_fixed, float)
        self.n_p = n_parameters(m2 if stage == "fixed" else 0)
        self.held: dict[str, tuple[float, float]] = {}
        self._check_held(held or {})
        self.N, self.K = st.segments, tasks.n_tasks * st.segments
        self.path = PathFunctions(self.system, self.weights, st, self.leg_params, self.config.params,
                                  self.method_options.zmp)
        self.scales = dataclasses.asdict(self.path.scales)
        t0 = time.perf_counter()
        self._declare()
        self.nlp = self._assemble()
        self.build_s = self._unbilled_build_s = time.perf_counter() - t0  # billed to the first solve
        self._hold(held or {})

    # ---- decision variables and bounds, eqs. (41)-(46) ------------------------------------
    @property
    def q_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint limits of eq. (43) on the trajectory (the knee relaxed to theta2_min, design.md)."""
        lp = self.leg_params
        return np.array([lp.q_min[0], min(lp.q_min[1], self.settings.theta2_min), lp.q_min[2]]), np.array(lp.q_max)

    @property
    def free_midpoint_rows(self) -> list[int]:
        """Inputs whose midpoint value is a free variable (the others are the mean of the knots).

        "mean" (the default) ties every actuator: piecewise-linear motor torques. A free midpoint
        torque excites modes the mesh does not resolve: the MA rotor (I_m / d_m = 0.4 ms) and, once
        the segments grow past ~1/70 s, the SEA rotor on its spring (72 rad/s). At 10 x 50 the
        optimiser used them: free SEA midpoints gave -94 % that failed re-simulation by 0.76 rad.
        "mixed" ties the muscle-like actuators only.
        """
        if not self.method.has_midpoint:
            return []
        choice, n_u = self.method_options.midpoint_control, self.system.n_u
        if choice == "free" or self.stage == "rigid":
            return list(range(n_u))
        if choice == "mean":
            return []
        return [i for i, a in enumerate(self.system.actuators) if a.kind == "SEA"]

    def _declare(self) -> None:
        sys_, st, sc, K, N = self.system, self.settings, self.path.scales, self.K, self.N
        n_s, n_u = sys_.n_s, sys_.n_u
        q_lo, q_hi = self.q_bounds
        lay = Layout()
        s_lb, s_ub = np.full((n_s, K + 1), -np.inf), np.full((n_s, K + 1), np.inf)
        s_lb[:3], s_ub[:3] = q_lo[:, None], q_hi[:, None]  # eq. (43) at the knots
        v_lb, v_ub = np.full((n_s, K + 1), -np.inf), np.full((n_s, K + 1), np.inf)
        for i, (th1, th2) in enumerate(self.tasks.as_array()):  # eqs. (26)-(30) and the waypoints
            s_lb[:2, i * N] = s_ub[:2, i * N] = (th1, th2)  # a hold's end too: redundant, kept (``linear_rows``)
        for k in (0, K):  # x(0) = x(T_total) = 0: upright, at rest, no stored energy
            s_lb[:, k] = s_ub[:, k] = v_lb[:, k] = v_ub[:, k] = 0.0
            s_lb[self.periodic_rows, k], s_ub[self.periodic_rows, k] = -np.inf, np.inf  # equal ends: linear_rows
        # one step length per segment, equal within a task (a dense T column would couple the
        # whole task in the KKT matrix; the chain h_k = h_k+1 keeps it banded)
        h_lb, h_ub = np.full(K, st.T_task_min / N), np.full(K, st.T_max / N)  # eqs. (41)-(42)
        rest = np.zeros((n_s, K + 1), bool)  # a hold: its duration fixed, the pose at rest (qd = qdd = 0)
        for i in (i for i in range(self.tasks.n_tasks) if self.tasks.hold(i)):
            h_lb[i * N:(i + 1) * N] = h_ub[i * N:(i + 1) * N] = self.tasks.hold(i) / N
            rest[:3, i * N:(i + 1) * N + 1] = True
        v_lb[rest] = v_ub[rest] = 0.0
        lay.add("h", (1, K), 0.05, h_lb, h_ub)
        lay.add("S", (n_s, K + 1), sc.s, s_lb, s_ub)
        lay.add("V", (n_s, K + 1), sc.v, v_lb, v_ub)
        lay.add("W", (n_u, K + 1), sc.u)
        free = self.free_midpoint_rows
        if free:
            lay.add("WC", (len(free), K), sc.u[free])
        if self.method_options.formulation == "separated":
            free_a = np.where(rest, 0.0, np.inf)
            lay.add("A", (n_s, K + 1), sc.a, -free_a, free_a)
            if self.method.has_midpoint:
                sc_lb, sc_ub = np.full((n_s, K), -np.inf), np.full((n_s, K), np.inf)
                sc_lb[:3], sc_ub[:3] = q_lo[:, None], q_hi[:, None]  # eq. (43) at the midpoints
                lay.add("SC", (n_s, K), sc.s, sc_lb, sc_ub)
                # a hold's midpoints are left free: with its knots at rest, eq. (20)'s defects put them at
                # rest (bounding them too would leave rows with no free variable, a rank-deficient Jacobian)
                lay.add("VC", (n_s, K), sc.v)
                lay.add("AC", (n_s, K), sc.a)
        if self.stage == "codesign":
            lo, hi = (np.log10(b) for b in self.config.design_bounds())
            # one copy of the design per knot, chained equal: a single shared column would make
            # the KKT matrix dense (as a shared T did)
            lay.add("log_gamma", (sys_.n_gamma, K + 1), 1.0, lo[:, None], hi[:, None])  # eq. (46)
        self.layout = lay

    def _assemble(self) -> SeparableNLP:
        given = TranscriptionInput(self.layout, self.path, self.method, self.N, self.K, self.n_p, self.system.n_u,
                                   self.stage == "codesign", tuple(self.free_midpoint_rows), self.slack_between,
                                   self.method_options.path_cost == "sum", self.q_bounds, self.limits_between)
        method = transcription(self.method_options.formulation)(given)
        A, lo, hi = linear_rows(self.layout, self.N, self.tasks.moves, self.settings.T_max, self.periodic_rows)
        return SeparableNLP(self.layout.size, self.n_p, method.pieces(), A, lo, hi, method.order)

    def parameters(self, objective_scale: float = 1.0) -> np.ndarray:
        """The NLP parameters (``cost.parameters``): the objective scale [-], the weights of eqs. (39)-(40) and the
        fixed stage's design (k [N/m]..., n [rad/m]...; eq. (46) is then not a decision)."""
        tail = [] if self.stage != "fixed" or self.gamma_fixed is None else list(self.gamma_fixed)
        return parameters(objective_scale, self.weights, tail)

    # ---- variants that share the built NLP ------------------------------------------------
    def _check_held(self, held: dict[str, tuple[float, float]]) -> None:
        if held and self.stage != "codesign":
            raise SolveError("only a codesign stage can hold part of its design")
        unknown = set(held) - set(self.config.muscles)
        if unknown:
            raise SolveError(f"configuration {self.config.label} has no muscle {', '.join(sorted(unknown))}; "
                             f"its muscles are {', '.join(self.config.muscles)}")

    def _hold(self, held: dict[str, tuple[float, float]]) -> None:
        self.held = dict(held)
        self.lbx, self.ubx = held_bounds(self.layout, self.config.muscles, self.held)

    def _variant(self) -> StageProblem:
        """A shallow copy sharing the built NLP; a build not yet billed to a solve goes with it (billed once)."""
        other = copy.copy(self)
        self._unbilled_build_s = 0.0
        return other

    def holding(self, held: dict[str, tuple[float, float]]) -> StageProblem:
        """This problem with other muscles held (none: as posed): only the bounds differ."""
        self._check_held(held)
        other = self._variant()
        other._hold(held)
        return other

    def with_values(self, weights: Weights | None = None, gamma_fixed: np.ndarray | None = None) -> StageProblem:
        """This problem with other weights (eqs. 39-40) or another fixed design (k [N/m]..., n [rad/m]...):
        only NLP parameters differ, so the build is shared."""
        other = self._variant()
        if weights is not None:
            if shaping(weights) != shaping(self.weights):
                raise SolveError("beta_zmp and eps_power shape the NLP: build a new problem for them")
            other.weights = weights
        if gamma_fixed is not None:
            if self.stage != "fixed" or len(gamma_fixed) != self.system.n_gamma:
                raise SolveError(f"only a fixed stage takes a design ({self.system.n_gamma} values)")
            other.gamma_fixed = np.asarray(gamma_fixed, float)
        return other

    def held_gradient(self, x: np.ndarray, lam_g: np.ndarray, objective_scale: float) -> float:
        """Dual infeasibility of the problem with every design value free, at a solution with some
        held (``held_gradient`` of this module)."""
        return held_gradient(self, x, lam_g, objective_scale)

    # ---- solve ----------------------------------------------------------------------------
    def solve(self, guess: Guess, log_file: str | Path | None = None, options: dict | None = None,
              objective_scale: float | None = None, progress: Callable[[str], None] | None = None) -> StageResult:
        """Solve with IPOPT from ``guess`` (``options``: a profile of ``ipopt.py``, cold by default).

        The objective is divided by a constant chosen here (by default the magnitude of the
        objective at the start, at least 1) rather than left to IPOPT's gradient scaling.
        """
        x0 = self.pack(guess)
        f0 = float(self.nlp.objective(x0, self.parameters()))
        scale = objective_scale or 1.0 / max(1.0, abs(f0))
        opts = dict(options or ipopt.cold(self.settings))
        if log_file is not None:
            Path(log_file).parent.mkdir(parents=True, exist_ok=True)
            opts.update({"output_file": str(log_file), "file_print_level": 5})
        t_build = time.perf_counter()
        name = "".join(ch if ch.isalnum() else "_" for ch in f"{self.stage}_{self.config.label}").replace("__", "_")
        solver = ca.nlpsol(name, "ipopt", self.nlp.problem(),
                           {"ipopt": opts, "print_time": False, "expand": False, **self.nlp.derivative_options()})
        t0 = time.perf_counter()
        p = self.parameters(scale)
        sol = solver(x0=x0, p=p, lbx=self.lbx, ubx=self.ubx, lbg=self.nlp.lbg, ubg=self.nlp.ubg)
        wall = time.perf_counter() - t0
        stats = solver.stats()
        it = stats.get("iterations", {})
        x_opt = np.array(sol["x"]).ravel()
        result = StageResult(
            stage=self.stage, status=stats["return_status"], success=stats["return_status"] == "Solve_Succeeded",
            iterations=int(stats["iter_count"]), wall_s=wall,
            objective=float(self.nlp.objective(x_opt, self.parameters())),
            infeasibility=float(it["inf_pr"][-1]) if it.get("inf_pr") else float("nan"),
            dual_infeasibility=float(it["inf_du"][-1]) if it.get("inf_du") else float("nan"),
            solution=self.unpack(x_opt), t_function_s=sum(v for k, v in stats.items() if k.startswith("t_wall_nlp")),
            log_file=None if log_file is None else str(log_file), segments=self.N,
            build_s=(t0 - t_build) + self._unbilled_build_s, held=tuple(self.held))
        self._unbilled_build_s = 0.0
        if self.held and result.success:
            result.held_gradient = self.held_gradient(x_opt, np.array(sol["lam_g"]).ravel(), scale)
        if progress is not None:
            progress(result.line())
        return result

    # ---- trajectories in physical units (guesses.py) -------------------------------------
    def pack(self, guess: Guess) -> np.ndarray:
        """Decision vector from a physical-unit guess (motor torques become output efforts)."""
        return guesses.pack(self, guess)

    def unpack(self, x: np.ndarray) -> Guess:
        """Physical-unit trajectory from a decision vector."""
        return guesses.unpack(self, x)

    def points(self, sol: Guess) -> dict[str, np.ndarray]:
        """Every collocation point (knots and midpoints, in time order) of a solution: ``guesses.points``."""
        return guesses.points(self, sol)

    def time_grid(self, T: np.ndarray) -> np.ndarray:
        """Knot times [s] for task durations T."""
        h = np.repeat(np.asarray(T, float) / self.N, self.N)
        return np.concatenate([[0.0], np.cumsum(h)])


def periodic_rows(system: RigidSystem | ActuatedSystem, method: Method) -> list[int]:
    """Rows of S where eqs. (26) and (30) become x(0) = x(T_total), free (``Method.pretension = "periodic"``):
    the muscles' motor positions [m]. None in the rigid stage, which has no muscles."""
    if method.pretension != "periodic" or not isinstance(system, ActuatedSystem):
        return []
    return [3 + i for i, a in enumerate(system.actuators) if a.kind == "MA"]


def held_bounds(layout: Layout, muscles: tuple[str, ...],
                held: dict[str, tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """The layout's bounds with the ``held`` muscles' log k and log n fixed at the given (k [N/m], n [rad/m]),
    within eq. (46) (lb = ub: IPOPT treats them as parameters)."""
    lbx, ubx = layout.bounds()
    if not held:
        return lbx, ubx
    lb, ub = layout.unpack(lbx), layout.unpack(ubx)
    for name, (k_held, n_held) in held.items():
        row_k, row_n = Design.positions(muscles, name)
        for row, value in ((row_k, k_held), (row_n, n_held)):
            lb["log_gamma"][row] = ub["log_gamma"][row] = np.clip(np.log10(value), lb["log_gamma"][row, 0],
                                                                  ub["log_gamma"][row, 0])
    return layout.pack(lb), layout.pack(ub)


def held_gradient(problem: StageProblem, x: np.ndarray, lam_g: np.ndarray, objective_scale: float) -> float:
    """Dual infeasibility of the problem with every design value free, at a solution with some held.

    A held value has K + 1 copies chained equal (eq. 25). The chain's multipliers can move the
    gradient of the Lagrangian between copies but not change its sum, so the smallest largest
    residual is that sum spread evenly: |sum| / (K + 1), which is what IPOPT would measure on
    the full problem. A value held at a bound of eq. (46) may keep a gradient pointing out of
    the box (its bound multiplier).
    """
    p = problem.parameters(objective_scale)
    _, grad_f = problem.nlp.grad_f(x, p)
    _, jac = problem.nlp.jac_g(x, p)
    grad = np.array(grad_f).ravel() + np.array(ca.mtimes(jac.T, ca.DM(lam_g))).ravel()
    g = problem.layout.unpack(grad)["log_gamma"].sum(axis=1)  # scale 1: the decision variable itself
    lo, hi = (problem.layout.unpack(b)["log_gamma"][:, 0] for b in problem.layout.bounds())  # eq. (46)
    value = problem.layout.unpack(x)["log_gamma"][:, 0]
    worst = 0.0
    for name in problem.held:
        for row in Design.positions(problem.config.muscles, name):
            r = g[row]
            if value[row] <= lo[row] + 1e-12:
                r = min(r, 0.0)  # at the lower bound a positive gradient is the bound's multiplier
            elif value[row] >= hi[row] - 1e-12:
                r = max(r, 0.0)
            worst = max(worst, abs(r))
    return worst / (problem.K + 1)
