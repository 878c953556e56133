"""The global search over the basins of the co-design problem (the README's search strategy).

A converged solve is a local optimum, and on this problem the spread between basins is as large
as the differences between configurations. So each configuration is searched, not solved once:

1. stages (a)-(c) of Fig. 5 on the coarse mesh (``pipeline``), then stage (d) from many starts:
   the Table III design on the motion of (c), other designs, and the motion of (c) retimed task by
   task (``start_plan``: seeded, so a search can be rerun with its starts drawn differently);
2. every other configuration's best coarse result that is a point of this one (``nesting``);
3. the best few distinct coarse optima, and the one whose motion is most unlike theirs, compared
   on the middle mesh; the best there refined to the final mesh;
4. the nesting certificate on the final results, repaired where it fails by solving the
   contained configuration from the containing one's result (``repair_job``).

Every step is a map of independent jobs that carry their data (specification and starting
point, no file paths), over local processes or a Dask cluster (``run_map``).
"""

from __future__ import annotations

import dataclasses
import time
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..model.actuators import is_sea
from ..model.configurations import Configuration, configuration
from ..model.spec import RunSpec
from ..ocp import ipopt
from ..ocp.nesting import transfer
from ..ocp.problem import Guess, StageProblem, StageResult
from ..results import PipelineResult
from ..solve.stages import (
    RELEASE_ITER,
    Log,
    continue_mesh,
    estimated_design,
    fixed_stage,
    refine,
    release,
    retimed,
    rigid_guess,
    scale_from,
    stage_problem,
    switched_off,
)

__all__ = ["START_FACTORS", "RETIME_RANGE", "DESIGN_RANGE", "REFINE_WITHIN", "REFINE_MAX", "REFINE_APART",
           "MIDDLE_ITER", "starting_designs", "start_plan", "gamma_of", "rigid_job", "fixed_job", "start_job",
           "seed_job", "refine_job", "repair_job",
           "candidates", "motion_apart", "best_candidate", "middle_job", "run_pipeline", "start_records",
           "transfer_solution", "transfer_dataset"]

#: Factors on (k, n) of every muscle for the first starting designs, Table III first.
START_FACTORS = ((1.0, 1.0), (0.25, 1.0), (4.0, 1.0), (1.0, 0.25), (1.0, 4.0), (0.25, 0.25), (4.0, 4.0),
                 (0.25, 4.0), (4.0, 0.25))
#: Range of the per-task time factors of a retimed start (log-uniform).
RETIME_RANGE = (0.6, 1.7)
#: Range of the factors on each k and n of a drawn starting design (log-uniform).
DESIGN_RANGE = (0.25, 4.0)
#: The ``REFINE_MAX`` best distinct coarse optima go through the middle mesh sizes, and the best there on
#: to the final mesh. Always three: a coarse optimum far below the rest can be the coarse mesh's own
#: (config 3: 70.3 on 10 segments, others 83-88; unconverged on 25). ``REFINE_WITHIN``: see ``REFINE_APART``.
REFINE_WITHIN, REFINE_MAX = 0.03, 3
#: Besides those, of the other distinct optima within ``REFINE_WITHIN``, the one whose motion is
#: farthest from theirs, if it differs from each of them by more than this factor in some task's
#: duration: the coarse mesh ranks config 3's motions in the wrong order (seed 2: the three best
#: coarse, 85.68-87.28, went to 86.03 on 25 segments; the worst of its six, 87.55, to 84.81).
REFINE_APART = 1.25
#: Iteration budget on the middle mesh of every candidate but the best coarse one: one that has
#: not converged by then is dropped (config 3's second candidate crept for 650 s at 25 and 50).
MIDDLE_ITER = 400
#: Starts of the baseline (no design: only the motion is searched).
BASELINE_STARTS = 3


def starting_designs(config: Configuration | int | str, count: int) -> list[dict[str, tuple[float, float]]]:
    """``count`` starting designs around the estimate of stage (b), clipped to the bounds (eq. 46)."""
    ap = configuration(config).params
    base = estimated_design(config)
    return [_clipped(base, ap, fk, fn) for fk, fn in START_FACTORS[:count]]


def _clipped(base: dict, ap, fk: float | dict, fn: float | dict) -> dict[str, tuple[float, float]]:
    get = lambda f, m: f[m] if isinstance(f, dict) else f  # noqa: E731
    return {m: (float(np.clip(k * get(fk, m), ap.k_min, ap.k_max)), float(np.clip(n * get(fn, m), ap.n_min, ap.n_max)))
            for m, (k, n) in base.items()}


def _log_uniform(rng: np.random.Generator, lo_hi: tuple[float, float], size: int) -> np.ndarray:
    return np.exp(rng.uniform(np.log(lo_hi[0]), np.log(lo_hi[1]), size))


def start_plan(spec: RunSpec) -> list[dict]:
    """The starts of one configuration: kind, starting design and per-task time factors.

    Start 0 is the pipeline of Fig. 5 as the paper runs it (Table III's design on the motion of
    stage (c)); starts 1-2 vary the design only (as ``START_FACTORS``); the rest retime the motion
    task by task and draw the design, from a generator seeded by ``strategy.seed`` and the
    configuration. The baseline has no design: its starts are retimed rigid motions for stage (c).
    """
    cfg, count = spec.config, spec.strategy.starts
    rng = np.random.default_rng([spec.strategy.seed, zlib.crc32(cfg.label.encode())])
    nt = spec.tasks.n_tasks
    if not cfg.codesigned:
        plan = [{"kind": "paper", "design0": {}, "retime": None}]
        plan += [{"kind": "motion", "design0": {}, "retime": _log_uniform(rng, RETIME_RANGE, nt).tolist()}
                 for _ in range(min(count, BASELINE_STARTS) - 1)]
        return plan
    ap, base = cfg.params, estimated_design(cfg)
    plan = [{"kind": "paper" if i == 0 else "design", "design0": d, "retime": None}
            for i, d in enumerate(starting_designs(cfg, min(count, 3)))]
    for _ in range(count - len(plan)):
        fk = dict(zip(cfg.muscles, _log_uniform(rng, DESIGN_RANGE, len(cfg.muscles)), strict=True))
        fn = dict(zip(cfg.muscles, _log_uniform(rng, DESIGN_RANGE, len(cfg.muscles)), strict=True))
        plan.append({"kind": "motion", "design0": _clipped(base, ap, fk, fn),
                     "retime": _log_uniform(rng, RETIME_RANGE, nt).tolist()})
    return plan


def gamma_of(config: Configuration, design: dict) -> np.ndarray | None:
    """The design vector (k..., n..., radii as given) of a muscle -> (k, n) mapping, None for the baseline."""
    if not config.codesigned:
        return None
    return np.array([design[m][0] for m in config.muscles] + [design[m][1] for m in config.muscles]
                    + config.radius_tail(), float)


def _fit_time(spec: RunSpec, T: np.ndarray, factors: Sequence[float]) -> np.ndarray:
    """Time factors shrunk where needed so that the retimed durations respect eqs. (40)-(41); a
    hold's duration is fixed, so its factor is 1."""
    f = np.asarray(factors, float)
    st, moves = spec.settings, spec.tasks.moves
    total = float(T[moves] @ f[moves])
    if total > 0.95 * st.T_max:
        f = f * 0.95 * st.T_max / total
    f = np.maximum(f, 1.05 * st.T_task_min / np.maximum(T, 1e-9))
    if spec.tasks.holds:
        f[[i for i in range(f.size) if spec.tasks.hold(i)]] = 1.0
    return f


def _log(job: dict) -> Log:
    folder, label = job.get("log_dir"), job["spec"].config.label
    return (lambda name: None) if folder is None else (lambda name: Path(folder) / f"config-{label}-{name}.log")


def _say(job: dict) -> Callable[[str], None] | None:
    """Progress lines of a job: to ``job["progress"]`` in this process, else printed by the worker."""
    if not job.get("verbose"):
        return None
    label, out = job["spec"].config.label, job.get("progress") or (lambda line: print(line, flush=True))
    return lambda line: out(f"config {label}: {line.strip()}")


def rigid_job(spec: RunSpec, log_dir: str | None = None) -> StageResult:
    """Stage (a) on the first mesh (shared by every configuration of one problem)."""
    p = stage_problem(spec, "rigid", spec.mesh[0])
    return p.solve(rigid_guess(p), None if log_dir is None else Path(log_dir) / f"rigid-{spec.mesh[0]}.log",
                   progress=None)


def _rigid(job: dict) -> tuple[StageProblem, StageResult]:
    return stage_problem(job["spec"], "rigid", job["spec"].mesh[0]), job["rigid"]


def fixed_job(job: dict) -> dict:
    """Stages (b)-(c) at the starting design of Table III: the motion every design start uses, and
    for the baseline its answer (``retime``: the rigid motion retimed first)."""
    spec, start = job["spec"], job.get("start", {"kind": "paper", "design0": {}, "retime": None})
    p_rigid, r_rigid = _rigid(job)
    motion = None
    if start["retime"] is not None:
        motion = retimed(r_rigid.solution, _fit_time(spec, r_rigid.solution.T, start["retime"]), p_rigid.N)
    cfg = spec.config
    gamma0 = gamma_of(cfg, estimated_design(cfg))
    tag = "" if job.get("index", 0) == 0 else f"-start{job['index']}"
    p, r = fixed_stage(spec, (p_rigid, r_rigid), gamma0, lambda name: _log(job)(name + tag), _say(job),
                       len(spec.mesh) == 1, motion)
    return {"label": cfg.label, "index": job.get("index", 0), **start, "stages": [r_rigid, r],
            "E_total": _energy(p, r)}


def _energy(problem: StageProblem, r: StageResult) -> float:
    from ..ocp.verify import energies

    return float(energies(problem, r.solution)["E_total"])


def start_job(job: dict) -> dict:
    """Stage (d) on the first mesh from the motion of stage (c), retimed, at a starting design."""
    spec, start, fixed = job["spec"], job["start"], job["fixed"]
    cfg, st = spec.config, spec.settings
    guess = fixed.solution.copy()
    if start["retime"] is not None:
        guess = retimed(guess, _fit_time(spec, guess.T, start["retime"]), spec.mesh[0])
    guess.gamma = gamma_of(cfg, start["design0"])
    problem = stage_problem(spec, "codesign", spec.mesh[0], slack_between=len(spec.mesh) == 1)
    r = problem.solve(guess, _log(job)(f"codesign-{spec.mesh[0]}-start{job['index']}"), progress=_say(job),
                      objective_scale=scale_from(fixed), options=ipopt.warm(st, max_iter=min(ipopt.START_ITER,
                                                                                              st.max_iter)))
    return {"label": cfg.label, "index": job["index"], **start, "stages": [*job["before"], r],
            "E_total": _energy(problem, r)}


def transfer_solution(problem: StageProblem, sol: Guess, target: Configuration) -> Guess:
    """A solution of ``problem`` as a point of configuration ``target`` (``nesting.transfer``)."""
    pts = problem.points(sol)
    names = [a.name for a in problem.system.actuators]
    acts = {n: (pts["s"][3 + i], pts["v"][3 + i], pts["a"][3 + i], pts["u"][i]) for i, n in enumerate(names)}
    m = problem.config.muscles
    design = problem.config.split_design(sol.gamma)
    radii = {}
    if m:  # the solution's own radii (co-designed ones included)
        r = np.array(problem.system.radius(sol.gamma))
        radii = {name: r[3 + i].tolist() for i, name in enumerate(m)}
    return transfer(sol.T, (pts["s"][:3], pts["v"][:3], pts["a"][:3]), acts, design, target, radii)


def transfer_dataset(ds, target: Configuration) -> Guess:
    """A result file's solution as a point of configuration ``target`` (whose radii must be the file's,
    or co-designed)."""
    names = [str(a) for a in ds.actuator.values]
    radii = {n: ds.r.values[i].tolist() for i, n in enumerate(names) if not is_sea(n)}
    acts = {n: (ds.p.values[:, i], ds.pd.values[:, i], ds.pdd.values[:, i], ds.u.values[:, i])
            for i, n in enumerate(names)}
    design = {n: (float(ds.k.values[i]), float(ds.n.values[i])) for i, n in enumerate(names) if not is_sea(n)}
    return transfer(ds.T_task.values, (ds.q.values.T, ds.qd.values.T, ds.qdd.values.T), acts, design, target, radii)


def seed_job(job: dict) -> dict:
    """Stage (d) on the first mesh from another configuration's coarse optimum (a point of this one)."""
    spec, source = job["spec"], job["source"]
    cfg, st = spec.config, spec.settings
    guess = transfer_solution(_problem_at(job["source_spec"], source), source.solution, cfg)
    problem = stage_problem(spec, "codesign", spec.mesh[0], slack_between=len(spec.mesh) == 1)
    r = problem.solve(guess, _log(job)(f"codesign-{spec.mesh[0]}-from-{job['from']}"), progress=_say(job),
                      objective_scale=scale_from(source),
                      options=ipopt.warm(st, max_iter=min(ipopt.START_ITER, st.max_iter)))
    return {"label": cfg.label, "index": job["index"], "kind": f"from config {job['from']}", "design0": {},
            "retime": None, "stages": [*job["before"], r], "E_total": _energy(problem, r)}


def candidates(starts: list[dict]) -> list[dict]:
    """The coarse optima worth refining: converged and distinct; the ``REFINE_MAX`` best of them and,
    of the others within ``REFINE_WITHIN`` of the best, the one whose motion is most unlike theirs
    (``REFINE_APART``)."""
    ok = sorted((s for s in starts if s["stages"][-1].success), key=lambda s: s["stages"][-1].objective)
    if not ok:  # nothing converged: refine the best end, loudly unconverged
        return sorted(starts, key=lambda s: s["stages"][-1].objective)[:1]
    best, distinct = ok[0]["stages"][-1].objective, []
    for s in ok:
        if all(abs(s["stages"][-1].objective - c["stages"][-1].objective) > 1e-4 * abs(best) for c in distinct):
            distinct.append(s)
    out = distinct[:REFINE_MAX]
    rest = [s for s in distinct[REFINE_MAX:] if s["stages"][-1].objective <= best + REFINE_WITHIN * abs(best)]
    nearest = lambda s: min(motion_apart(s, c) for c in out)  # noqa: E731
    far = max(rest, key=nearest, default=None)
    return out + [far] if far is not None and nearest(far) > REFINE_APART else out


def motion_apart(a: dict, b: dict) -> float:
    """How unlike two starts' motions are: the largest factor (>= 1, no unit) between their
    durations T_i [s] of one task (the free times of eqs. 40-41). A ratio, not a difference, so that
    a short task counts as much as a long one; config 3's basins differ in which task gets the
    long, slow part of the motion."""
    ta, tb = (np.asarray(s["stages"][-1].solution.T, float) for s in (a, b))
    return float(np.exp(np.max(np.abs(np.log(ta / tb)))))


def _problem_at(spec: RunSpec, last: StageResult) -> StageProblem:
    """The problem ``last`` solved, rebuilt (a job carries results, not built problems)."""
    coarse = last.segments == spec.mesh[0] and len(spec.mesh) > 1
    gamma = None
    if last.stage == "fixed":
        gamma = last.solution.gamma if last.solution.gamma is not None else np.zeros(0)
    base = stage_problem(spec, last.stage, last.segments, slack_between=not coarse, gamma_fixed=gamma)
    return base.holding(_held_values(base, last)) if last.held else base


def _held_values(problem: StageProblem, last: StageResult) -> dict[str, tuple[float, float]]:
    return {name: kn for name, kn in problem.config.split_design(last.solution.gamma).items() if name in last.held}


def middle_job(job: dict) -> dict:
    """A coarse candidate refined through the middle sizes of the mesh sequence (say 25), where
    the candidates are compared again: the coarse ranking of optima within 1 % did not survive
    refinement (config 4: 207.66 coarse ended at 202.9, 206.99 at 207.3)."""
    spec, cand = job["spec"], job["candidate"]
    if job.get("max_iter"):
        spec = spec.replace(settings=dataclasses.replace(spec.settings, max_iter=job["max_iter"]))
    last = cand["stages"][-1]
    _, more = continue_mesh(spec, _problem_at(spec, last), last, _log(job), _say(job), upto=spec.mesh[-2])
    return {**cand, "stages": [*cand["stages"], *more]}


def refine_job(job: dict):
    """A candidate refined to the final mesh, verified, as a result Dataset (``release_budget``: the
    iterations its release may take after the polish, ``RELEASE_ITER`` unless the job says less)."""

    t0 = time.perf_counter()
    spec, cand = job["spec"], job["candidate"]
    last = cand["stages"][-1]
    problem = _problem_at(spec, last)
    held = _held_values(problem, last) if last.held else None
    problem, more = continue_mesh(spec, problem, last, _log(job), _say(job), held=held,
                                  release_budget=job.get("release_budget", RELEASE_ITER))
    stages = [*cand["stages"], *more]
    return _dataset(spec, stages, problem, t0, job["starts"], candidate=int(cand["index"]))


def _dataset(spec: RunSpec, stages: list[StageResult], problem: StageProblem, t0: float, starts: list[dict],
             **attrs: object):
    """The verified result as a Dataset; total_s counts every start of the search and this job."""
    from ..ocp.verify import verify
    from ..results import to_dataset

    t_verify = time.perf_counter()
    ver = verify(problem, stages[-1].solution)
    now = time.perf_counter()
    result = PipelineResult(spec.config.label, stages, problem, None, now - t0, starts)
    ds = to_dataset(result, ver, spec)
    ds.attrs.update(verify_s=now - t_verify, total_s=now - t0 + sum(float(s.get("wall_s", 0.0)) for s in starts),
                    **attrs)
    return ds


def repair_job(job: dict):
    """The final mesh solved from another configuration's final result (a point of this one), the
    switched-off muscles held first and then released; a result Dataset, or None if it failed."""

    t0 = time.perf_counter()
    spec, ds_from = job["spec"], job["source"]
    cfg, n = spec.config, spec.settings.segments
    start = transfer_dataset(ds_from, cfg)
    stage = "codesign" if cfg.codesigned else "fixed"
    base = stage_problem(spec, stage, n, gamma_fixed=None if cfg.codesigned else np.zeros(0))
    held = switched_off(base, start.gamma)
    problem = base.holding(held) if held else base
    scale = 1.0 / max(1.0, abs(job["objective_from"]))
    log = lambda tag: _log(job)(f"{stage}-{n}-from-{job['from']}" + tag)  # noqa: E731
    r = refine(problem, start, scale, log, _say(job), converged_start=True)
    stages = [r]
    if held:
        if not (r.success and r.held_gradient <= spec.settings.tol):
            stages.append(release(base, r, scale, lambda tag: log("-release" + tag), _say(job)))
        problem = base
    return _dataset(spec, stages, problem, t0, job["starts"], seeded_from=job["from"])


def run_pipeline(spec: RunSpec, log_dir: str | Path | None = None, progress: Callable[[str], None] | None = print,
                 rigid: StageResult | None = None) -> PipelineResult:
    """One configuration searched on its own (no other configuration's results): its starts on the
    first mesh, the best few refined, the best refined one returned (``starts`` records them all)."""
    t0 = time.perf_counter()
    common = {"spec": spec, "log_dir": None if log_dir is None else str(log_dir), "verbose": progress is not None,
              "progress": progress, "rigid": rigid if rigid is not None else rigid_job(spec, log_dir)}
    say = progress or (lambda _: None)
    plan = start_plan(spec)
    if spec.config.codesigned:
        fixed = fixed_job(common)
        starts = [start_job({**common, "start": s, "index": i, "fixed": fixed["stages"][-1],
                             "before": fixed["stages"]}) for i, s in enumerate(plan)]
    else:
        starts = [fixed_job({**common, "start": s, "index": i}) for i, s in enumerate(plan)]
    for s in starts:
        say(f"start {s['index']} ({s['kind']}): {s['stages'][-1].line()}")
    chosen = candidates(starts)
    if len(spec.mesh) == 1:  # on a single mesh the candidates are final already
        chosen = chosen[:1]
    if len(spec.mesh) > 2 and len(chosen) > 1:  # compared again on the middle mesh
        chosen = [best_candidate([middle_job({**common, "candidate": c, "max_iter": MIDDLE_ITER if i else None})
                                  for i, c in enumerate(chosen)])]
    results = []
    for c in chosen:
        last = c["stages"][-1]
        problem = _problem_at(spec, last)
        problem, more = continue_mesh(spec, problem, last, _log(common), progress,
                                      held=_held_values(problem, last) if last.held else None)
        results.append((c, problem, [*c["stages"], *more]))
    ok = [r for r in results if all(s.success for s in r[2])] or results
    c, problem, stages = min(ok, key=lambda r: r[2][-1].objective)
    records = start_records(starts, {r[0]["index"]: r[2][-1] for r in results}, c["index"], len(spec.config.muscles))
    return PipelineResult(spec.config.label, stages, problem, None, time.perf_counter() - t0, records)


def best_candidate(cands: list[dict]) -> dict:
    """Converged first, then the lowest objective of the last stage."""
    return min(cands, key=lambda c: (not c["stages"][-1].success, c["stages"][-1].objective))


def start_records(starts: list[dict], refined: dict[int, StageResult], chosen: int, muscles: int) -> list[dict]:
    """What a result file records of every start: kind, starting design, the coarse optimum (its
    objective, status, motion: T_total and each task's duration, and design: k and n of the ``muscles``
    co-designed ones) and, when refined, the refined objective."""
    out = []
    for s in starts:
        r = s["stages"][-1]
        g = r.solution.gamma
        m = 0 if g is None else muscles
        T = np.asarray(r.solution.T, float)
        rec = {"index": s["index"], "kind": s["kind"], "design0": s["design0"], "retime": s["retime"],
               "objective": r.objective, "status": r.status, "converged": r.success,
               "T_total": float(T.sum()), "T_task": T.tolist(), "E_total": s.get("E_total"),
               "wall_s": r.wall_s + r.build_s, "chosen": s["index"] == chosen,
               "k": [] if g is None else g[:m].tolist(), "n": [] if g is None else g[m:2 * m].tolist()}
        if s["index"] in refined:
            f = refined[s["index"]]
            rec.update(refined_objective=f.objective, refined_converged=f.success)
        out.append(rec)
    return out

