"""The initialisation pipeline of Fig. 5 (Section III-D).

(a) rigid-body TO with joint torques, (b) actuator states from (a) with estimated design values,
(c) TO with the design fixed, (d) co-design with the design free. Each stage warm-starts the
next; configuration 0 has nothing to co-design and stops after (c).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..model.configurations import Configuration, configuration
from ..model.design import Design
from ..model.leg import get_leg
from ..model.paper import TABLE_III
from ..model.spec import RunSpec
from ..model.tasks import holding_hip_angle
from ..ocp import ipopt
from ..ocp.mesh import resample
from ..ocp.nesting import OFF_K_FACTOR
from ..ocp.problem import Guess, StageProblem, StageResult

__all__ = ["refine", "release", "switched_off", "rigid_guess", "actuator_guess", "retimed",
           "estimated_design", "stage_problem", "fixed_stage", "continue_mesh", "scale_from", "TABLE_III", "Log",
           "limits_step", "LIMITS_ITER"]

#: Where a solve writes its IPOPT log: a name suffix -> a path, or None for no log.
Log = Callable[[str], "Path | None"]

#: Starting stiffness of a muscle that Table III does not list (a configuration of your own) [N/m].
DEFAULT_K = 5000.0


def estimated_design(config: Configuration | int | str, n_at_bound: float = 0.5) -> dict[str, tuple[float, float]]:
    """Starting design of stage (b) per muscle, (k [N/m], n [rad/m]): the paper's Table III, n_max
    replaced by a fraction of it.

    A configuration of your own takes each muscle's value from the first paper configuration
    that has it, else ``DEFAULT_K`` at the fraction of n_max.
    """
    c = configuration(config)
    n_max = c.params.n_max
    table = TABLE_III.get(c.number, {}) if c.number is not None else {}
    out = {}
    for m in c.muscles:
        k, n = table.get(m) or next((TABLE_III[i][m] for i in sorted(TABLE_III) if m in TABLE_III[i]),
                                    (DEFAULT_K, None))
        out[m] = (k, n if n is not None else n_at_bound * n_max)
    return out


def stage_problem(spec: RunSpec, stage: str, segments: int, **kwargs) -> StageProblem:
    """One stage of ``spec`` on ``segments`` segments per task."""
    settings = dataclasses.replace(spec.settings, segments=segments)
    return StageProblem(stage, spec.config, spec.tasks, spec.weights, settings, spec.leg, spec.method, **kwargs)


def _smoothstep(sigma: np.ndarray) -> np.ndarray:
    return 0.5 * (1 - np.cos(np.pi * sigma))


def rigid_guess(problem: StageProblem, duration: float | None = None) -> Guess:
    """Rest-to-rest moves between held waypoints, with gravity-compensating joint torques."""
    tasks, N, lp = problem.tasks, problem.N, problem.leg_params
    nt, nm = tasks.n_tasks, len(tasks.moves)
    T_each = duration / nm if duration else min(1.5, 0.5 * problem.settings.T_max / nm)
    T = np.array([tasks.hold(i) or max(T_each, problem.settings.T_task_min) for i in range(nt)])
    way = tasks.as_array()
    poses = np.array([[w[0], w[1], holding_hip_angle(w[0], w[1], lp)[0] if i not in (0, nt) else 0.0]
                      for i, w in enumerate(way)])
    for i in range(1, nt + 1):
        if tasks.hold(i - 1):
            poses[i] = poses[i - 1]  # a hold stays where its move arrived
    sigma = np.linspace(0, 1, N + 1)[:-1]
    S = np.zeros((3, problem.K + 1))
    V = np.zeros_like(S)
    for i in range(nt):
        k = slice(i * N, (i + 1) * N)
        d = poses[i + 1] - poses[i]
        S[:, k] = poses[i][:, None] + d[:, None] * _smoothstep(sigma)
        V[:, k] = d[:, None] * (0.5 * np.pi / T[i]) * np.sin(np.pi * sigma)
    S[:, -1] = poses[-1]
    leg = get_leg(lp)
    U = -np.array(leg.gravity.map(problem.K + 1)(S))
    UC = 0.5 * (U[:, :-1] + U[:, 1:])
    return Guess(T, S, V, U, UC)


def actuator_guess(rigid: StageProblem, sol: Guess, target: StageProblem, gamma: np.ndarray) -> Guess:
    """Stage (b): actuator states that reproduce the rigid-body joint torques with design gamma.

    Every muscle starts as a passive spring at zero pretension (p = 0, so Delta = r . q); the
    SEAs supply the rest of the rigid-body torque through their elongation k Delta (eq. 12).
    Rates follow by differentiation in time and motor torques from eq. (4). A muscle that
    follows the joint torques instead has to accelerate its reflected inertia n^2 I_m (up to
    1e4 kg at large n), which gives a start far from any sensible solution.
    """
    sys_ = target.system
    pts = rigid.points(sol)
    t, q, qd = pts["t"], pts["s"], pts["v"]
    k, n = sys_.full_design(gamma)
    acts = sys_.actuators
    r = np.array([a.r for a in acts])  # (n_act, 3)
    p = np.zeros((len(acts), t.size))
    tau_ma = np.zeros_like(q)
    for i, a in enumerate(acts):
        if a.kind == "MA":
            tau_ma += -np.outer(a.r, k[i] * (r[i] @ q))  # eq. (10)-(11) with p = 0
    for i, a in enumerate(acts):
        if a.kind == "SEA":
            joint = a.joints[0]
            p[i] = q[joint] + (pts["u"][joint] - tau_ma[joint]) / k[i]  # eq. (8)-(9)
    p[:, 0] = p[:, -1] = 0.0
    delta = p + r @ q  # eq. (5)
    pd = np.gradient(p, t, axis=1)
    pdd = np.gradient(pd, t, axis=1)
    inertia = np.array([a.motor.inertia for a in acts])[:, None]
    d_m = target.config.params.d_m
    nn = n[:, None]
    tau_m = (nn**2 * inertia * pdd + nn**2 * d_m * pd + k[:, None] * delta) / nn  # eq. (4)
    v_all = np.vstack([qd, pd])
    v_all[:, 0] = v_all[:, -1] = 0.0
    # accelerations and midpoints as computed here, not re-derived from the explicit dynamics:
    # there the stiff SEA spring turns the interpolation error of p into joint accelerations of
    # ~3000 rad/s^2 at the midpoints (ZMP cost 5e6 at one point, measured on config 2)
    return Guess.from_points(sol.T, np.vstack([q, p]), v_all, np.vstack([pts["a"], pdd]), tau_m, gamma)


def scale_from(previous: StageResult) -> float:
    """Objective scale of a warm-started stage: the previous stage's converged objective.

    The objective at an interpolated or re-designed start can be orders of magnitude above the
    optimum; scaling by it would shrink the objective (the trap issue 4 describes for IPOPT's
    own gradient scaling).
    """
    return 1.0 / max(1.0, abs(previous.objective))


def refine(problem: StageProblem, start: Guess, objective_scale: float, log: Callable[[str], Path | None],
           progress: Callable[[str], None] | None = None, before: StageResult | None = None,
           converged_start: bool = False, budget: int | None = None, polish_first: bool = False,
           near_first: bool = False) -> StageResult:
    """One mesh-refinement solve, warm-started from an interpolated solution.

    IPOPT's inertia check regularises the Hessian in nearly every iteration on this problem: it
    gets close and then creeps (inf_du ~ 1e-5 for 1500 iterations at 50 segments). The
    inertia-free curvature test with a small fixed barrier parameter (the polish) converges in
    about 30 iterations from close by and diverges from an interpolated start. So attempts
    alternate: ``APPROACH_ITER`` iterations with the inertia check (each continuing from the
    previous one's end), then at most ``POLISH_ITER`` of polish from there, until one ends in
    Solve_Succeeded or the stage's iteration cap is spent. The returned ``wall_s`` and
    ``iterations`` count every attempt, and those of ``before``: an unconverged solve of this
    problem that ended at ``start`` (stage (c) continues this way when its cold solve creeps);
    the iteration cap applies to the attempts made here. ``converged_start``: ``start`` solves a
    nearby problem to the tolerance (a release), so the first approach is already a continued
    one (barrier parameter ``CONTINUE_MU``: the warm start's 1e-4 threw such a start away).
    ``polish_first``: ``start`` is an optimum of this very problem (an archive's result solved again),
    so the first attempt is the polish, whose barrier parameter stays small: from config 3's optimum on
    50 segments (83.0138) the continued approach raised it and ended at another, 83.0273.
    ``near_first``: give up when the first approach ends neither converged nor at IPOPT's acceptable
    level (``limits_step``: the start solves a problem a few rows away).
    """
    budget, st = budget or problem.settings.max_iter, problem.settings
    spent, iters, result = 0.0, 0, None
    k = k0 = 1 if polish_first else 2 if converged_start else 0
    base: StageResult | None = None  # where the next attempt starts (None: at ``start``)
    while iters < budget:
        polish = k % 2 == 1
        cap = min(ipopt.POLISH_ITER if polish else ipopt.APPROACH_ITER, budget - iters)
        opts = ipopt.polish(st, cap) if polish else ipopt.approach(st, k // 2, cap)
        result = problem.solve(start if base is None else base.solution, log(f"-{k - k0}" if k > k0 else ""),
                               options=opts, objective_scale=objective_scale, progress=progress)
        spent, iters, k = spent + result.wall_s + result.build_s, iters + result.iterations, k + 1
        if result.success:
            break
        if near_first and k == k0 + 1 and result.status != "Solved_To_Acceptable_Level":
            if progress is not None:
                progress(f"  {result.status} (approach), not even at the acceptable level: not continued")
            break
        if not polish or (base is not None and result.objective < base.objective and result.infeasibility < 1e-4):
            base = result  # the next attempt starts from the better of the two ends
        if progress is not None and iters < budget:
            now, then = ("polish", "approach") if polish else ("approach", "polish")
            progress(f"  {result.status} ({now}); {then} next")
    if before is not None:
        spent, iters = spent + before.wall_s + before.build_s, iters + before.iterations
    result.wall_s, result.iterations = spent - result.build_s, iters
    return result


#: Iteration budget of a release's refinement loop (after its first polish).
RELEASE_ITER = 800


def switched_off(problem: StageProblem, gamma: np.ndarray | None) -> dict[str, tuple[float, float]]:
    """The muscles a co-design solution has switched off (k near k_min), with their (k, n).

    A switched-off muscle's design and motor are nearly free directions of the NLP (its spring
    transmits almost nothing, whatever n and the motor do). At 50 segments IPOPT then creeps for
    1000-2000 iterations (configs 3 and 4); ``run_pipeline`` holds these muscles during mesh
    refinement and then releases them: their held values are kept when the first-order
    conditions of the full problem hold there (``StageResult.held_gradient``), else a last solve
    frees them (``release``).
    """
    if problem.stage != "codesign" or gamma is None:
        return {}
    k_off = OFF_K_FACTOR * problem.config.params.k_min
    return {name: kn for name, kn in Design.of(problem.config, gamma).by_muscle().items() if kn[0] <= k_off}


def release(problem: StageProblem, held: StageResult, objective_scale: float, log: Callable[[str], Path | None],
            progress: Callable[[str], None] | None = None, budget: int = RELEASE_ITER) -> StageResult:
    """The last solve: every design value free again, from the solution with some muscles held.

    The held solution is close to a solution of the full problem (the held muscles carry
    almost nothing), so the polish alone often converges in 1-40 iterations; if it does not,
    the refinement loop continues from the held solution, as from a converged point, for at most
    ``budget`` iterations: a release that creeps beyond that has wandered off (config 4,
    seed 1: 1300 iterations, the objective rising from 203.2 to 204.1) and the search falls back
    on its next candidate. ``budget`` 0: the polish only (the search has a next candidate ready).
    """
    r = problem.solve(held.solution, log("-release"), options=ipopt.polish(problem.settings),
                      objective_scale=objective_scale, progress=progress)
    if r.success or budget <= 0:
        if not r.success and progress is not None:
            progress(f"  {r.status} (release); not refined further: the next candidate instead")
        return r
    if progress is not None:
        progress(f"  {r.status} (release); refining the full problem")
    return refine(problem, held.solution, objective_scale, lambda tag: log("-release-again" + tag), progress,
                  before=r, converged_start=True, budget=budget)


def fixed_stage(spec: RunSpec, rigid: tuple[StageProblem, StageResult], gamma0: np.ndarray | None,
                log: Log, progress: Callable[[str], None] | None, slack_between: bool,
                start: Guess | None = None) -> tuple[StageProblem, StageResult]:
    """Stages (b) and (c) on the first mesh: actuator states from the rigid motion (or ``start``,
    a retimed one), then the trajectory optimised with the design held at ``gamma0``."""
    p_rigid, r_rigid = rigid
    n0 = spec.mesh[0]
    p_fixed = stage_problem(spec, "fixed", n0, gamma_fixed=gamma0, slack_between=slack_between)
    motion = r_rigid.solution if start is None else start
    guess = actuator_guess(p_rigid, motion, p_fixed, gamma0 if gamma0 is not None else np.zeros(0))
    r_fixed = p_fixed.solve(guess, log(f"fixed-{n0}"), options=ipopt.cold(p_fixed.settings, ipopt.COLD_ITER),
                            progress=progress)
    if not r_fixed.success:  # the cold start crept: continue from where it stopped
        name = f"fixed-{n0}-again"
        r_fixed = refine(p_fixed, r_fixed.solution, scale_from(r_fixed), lambda tag: log(name + tag), progress,
                         before=r_fixed)
    return p_fixed, r_fixed


def continue_mesh(spec: RunSpec, problem: StageProblem, r_last: StageResult, log: Log,
                  progress: Callable[[str], None] | None, upto: int | None = None,
                  held: dict[str, tuple[float, float]] | None = None,
                  release_budget: int = RELEASE_ITER) -> tuple[StageProblem, list[StageResult]]:
    """The last stage re-solved on each further mesh size up to ``upto`` (default: the last), the
    switched-off muscles held at their coarse design (``held``, default ``switched_off`` on the
    first mesh), then, on the last size, released (``release``, with ``release_budget``). Returns
    the final problem and the new stages."""
    sizes, settings = list(spec.mesh), spec.settings
    upto = sizes[-1] if upto is None else upto
    if held is None:
        held = switched_off(problem, r_last.solution.gamma) if len(sizes) > 1 and problem.N == sizes[0] else {}
        if held and progress is not None:
            progress(f"  holding the switched-off {', '.join(held)} during refinement")
    stages: list[StageResult] = []
    for n_seg in (n for n in sizes if problem.N < n <= upto):
        finer = stage_problem(spec, problem.stage, n_seg, gamma_fixed=problem.gamma_fixed, held=held)
        start = resample(problem, r_last.solution, n_seg)
        name = f"{problem.stage}-{n_seg}"
        r_last = refine(finer, start, scale_from(r_last), lambda tag, name=name: log(name + tag), progress)
        stages.append(r_last)
        problem = finer
    if held and upto == sizes[-1]:  # the problem as posed: every design value free
        full = problem.holding({})
        if r_last.success and r_last.held_gradient <= settings.tol:
            if progress is not None:  # nothing to release: the held point solves the full problem
                progress(f"  {', '.join(held)} released: the first-order conditions with every design value "
                         f"free hold (dual infeasibility {r_last.held_gradient:.1e} <= tol {settings.tol:g})")
        else:
            name = f"{problem.stage}-{sizes[-1]}"
            stages.append(release(full, r_last, scale_from(r_last), lambda tag: log(name + tag), progress,
                                  release_budget))
        problem = full
    return problem, stages


#: Iteration budget of the re-solve with eq. (43) held between the points. It starts at a converged
#: point with a few rows more; those that converged took 31-542 iterations (the prediction's configs
#: 0, 3 and 4, 10 segments), each at least at IPOPT's acceptable level after its first approach (31,
#: 61, 120 iterations), while config 4 with periodic pretension on 50 segments crept through its
#: first 300 iterations and then ten more rounds of approach and polish to the 3,000-iteration cap
#: (39 core-minutes, the book's longest solve) without converging. So the re-solve stops after a first
#: approach that is not even acceptable (``refine``'s ``near_first``), else at this budget; then the
#: result stands, as after any failed re-solve.
LIMITS_ITER = 800


def limits_step(spec: RunSpec, problem: StageProblem, r_last: StageResult, log: Log,
                progress: Callable[[str], None] | None) -> tuple[StageProblem, list[StageResult]]:
    """The final solve again with eq. (43) held between the points (``path.limits_between``) where
    the fine grid finds a joint limit broken there beyond the check's tolerance; else nothing.
    Eq. (43) binds at the points only, and a segment's quartic can bulge past a limit between
    them (config 4: 3.1 mrad against the check's 1). Held on every segment always, the rows would
    change every result's path through IPOPT; so only the solutions that need them pay. Returns
    the problem solved and the new stage (none when nothing was broken or the re-solve failed:
    then the result stands, and fails its check, as before). The re-solve poses the problem with
    every design value free, as the final problem is once its held muscles are released."""
    from ..ocp.verify import TOLERANCES, limits_broken

    if problem.limits_between or not r_last.success:
        return problem, []
    broken = limits_broken(problem, r_last.solution)
    if broken <= TOLERANCES["joint_limits_rad"]:
        return problem, []
    strict = stage_problem(spec, problem.stage, problem.N, gamma_fixed=problem.gamma_fixed, limits_between=True)
    if progress is not None:
        progress(f"  a joint limit broken between the points by {broken * 1e3:.2g} mrad: solved again with eq. (43) "
                 "held there")
    name = f"{problem.stage}-{problem.N}-limits"
    r = refine(strict, r_last.solution, scale_from(r_last), lambda tag: log(name + tag), progress,
               converged_start=True, budget=LIMITS_ITER, near_first=True)
    if not r.success:
        if progress is not None:
            progress(f"  the re-solve with the limits held between the points ended {r.status}: the result stands")
        return problem, []
    return strict, [r]


def retimed(guess: Guess, factors: np.ndarray, N: int) -> Guess:
    """The same path with task i taking ``factors[i]`` times as long: rates divided by the factor,
    accelerations by its square, motor torques kept (a start for the motion's other basins)."""
    f = np.asarray(factors, float)
    out = guess.copy()
    out.T = guess.T * f
    K = guess.S.shape[1] - 1
    knot = f[np.minimum(np.arange(K + 1) // N, f.size - 1)]
    mid = f[np.arange(K) // N]
    out.V = guess.V / knot
    if out.A is not None:
        out.A = guess.A / knot**2
    if out.mid is not None:
        sc, vc, ac = out.mid
        out.mid = (sc, vc / mid, ac / mid**2)
    return out
