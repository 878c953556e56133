"""The jobs of the global search (`legmodel/search/README.md`), each a record and its function.

A converged solve is a local optimum, and on this problem the spread between basins is as large
as the differences between configurations. So each configuration is searched, not solved once:

1. stages (a)-(c) of Fig. 5 on the coarse mesh (``rigid_job``, ``fixed_job``), then stage (d)
   from many starts (``start_job``, the plans of ``starts.start_plan``);
2. every other configuration's best coarse result that is a point of this one (``seed_job``);
3. the candidates (``ranking.candidates``) compared on the middle mesh (``middle_job``), the
   best there refined to the final mesh and verified (``refine_job``);
4. the nesting certificate on the final results, repaired where it fails by solving the
   contained configuration from the containing one's result (``repair_job``).

Every job carries its data (specification and starting point, no file paths but the log folder,
no built problems), so that it runs in this process, on local processes or on a Dask cluster
(``search_map``: on a cluster, whose workers need not see the client's files or console, the
logs and progress lines come back with the result); the records are module-level dataclasses,
so they pickle.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

import numpy as np
import xarray as xr

from ..model.spec import RunSpec
from ..ocp import ipopt
from ..ocp.problem import StageProblem, StageResult
from ..results import PipelineResult
from ..runtime.parallel import on_cluster, run_map
from ..solve.stages import (
    RELEASE_ITER,
    continue_mesh,
    estimated_design,
    fixed_stage,
    limits_step,
    refine,
    release,
    retimed,
    rigid_guess,
    scale_from,
    stage_problem,
    switched_off,
)
from .embedding import embed_result, embed_solution
from .ranking import Coarse
from .starts import PAPER_START, StartPlan, fit_time, gamma_of

J = TypeVar("J")
R = TypeVar("R")

__all__ = ["JobContext", "Carried", "Carrying", "search_map",
           "Job", "FixedJob", "StartJob", "SeedJob", "MiddleJob", "RefineJob", "ResolveJob", "RepairJob",
           "rigid_job", "fixed_job", "start_job", "seed_job", "middle_job", "refine_job", "resolve_job", "repair_job",
           "problem_at", "held_values"]


@dataclasses.dataclass(frozen=True, eq=False)
class JobContext:
    """What every job of one configuration carries: its specification, the folder of its IPOPT
    logs (None: no logs; on a Dask cluster, the client's, ``search_map``), whether it reports
    progress and, in this process only, where to (None: the worker prints its lines)."""

    spec: RunSpec
    log_dir: str | None = None
    verbose: bool = False
    progress: Callable[[str], None] | None = None

    def log(self, name: str) -> Path | None:
        """The log file of one solve, named for the configuration."""
        label = self.spec.config.label
        return None if self.log_dir is None else Path(self.log_dir) / f"config-{label}-{name}.log"

    def say(self) -> Callable[[str], None] | None:
        """The job's progress lines, prefixed with its configuration; None when it is silent."""
        if not self.verbose:
            return None
        label, out = self.spec.config.label, self.progress or (lambda line: print(line, flush=True))
        return lambda line: out(f"config {label}: {line.strip()}")


@dataclasses.dataclass(frozen=True, eq=False)
class Carried:
    """A job's result as a cluster worker returns it, with what it wrote there: its IPOPT logs
    (file name -> text) for the client's ``log_dir`` and its progress lines."""

    result: object
    log_dir: str | None
    logs: dict[str, str]
    lines: list[str]

    def deliver(self) -> object:
        """Write the logs into the client's folder, print the lines (as a local worker prints
        them), and give the result."""
        if self.log_dir is not None and self.logs:
            folder = Path(self.log_dir)
            folder.mkdir(parents=True, exist_ok=True)
            for name, text in self.logs.items():
                (folder / name).write_text(text)
        for line in self.lines:
            print(line, flush=True)
        return self.result


@dataclasses.dataclass(frozen=True, eq=False)
class Carrying:
    """``fn`` run on a cluster worker: its logs go to a folder of the worker's, its lines to a list,
    and both come back with its result (a worker need not see the client's files or console)."""

    fn: Callable

    def __call__(self, job: Job) -> Carried:
        lines: list[str] = []
        with tempfile.TemporaryDirectory(prefix="legmodel-logs-") as tmp:
            logged = tmp if job.context.log_dir is not None else None  # a job without logs stays without
            here = dataclasses.replace(job.context, log_dir=logged, progress=lines.append)
            result = self.fn(dataclasses.replace(job, context=here))
            logs = {p.name: p.read_text(errors="replace") for p in sorted(Path(tmp).iterdir()) if p.is_file()}
        return Carried(result, job.context.log_dir, logs, lines)


def search_map(fn: Callable[[J], R], jobs: Sequence[J], pool: object | None,
               done: Callable[[R], None] | None = None) -> list[R]:
    """``run_map`` of search jobs; on a Dask cluster each job's IPOPT logs and progress lines come
    back with its result, into the client's log folder and onto its console (before ``done``
    sees the result), as they do from a local worker."""
    if not on_cluster(pool):
        return run_map(fn, jobs, pool, done)
    got = run_map(Carrying(fn), jobs, pool, None if done is None else lambda c: done(c.deliver()))
    return [c.result if done is not None else c.deliver() for c in got]


@dataclasses.dataclass(frozen=True, eq=False)
class Job:
    """A job of the search: its context; ``weight`` orders a pool's jobs (most muscles first,
    the longest solves)."""

    context: JobContext

    @property
    def spec(self) -> RunSpec:
        return self.context.spec

    @property
    def weight(self) -> int:
        return len(self.context.spec.config.muscles)


def rigid_job(spec: RunSpec, log_dir: str | None = None) -> StageResult:
    """Stage (a) on the first mesh (shared by every configuration of one problem)."""
    p = stage_problem(spec, "rigid", spec.mesh[0])
    return p.solve(rigid_guess(p), None if log_dir is None else Path(log_dir) / f"rigid-{spec.mesh[0]}.log",
                   progress=None)


@dataclasses.dataclass(frozen=True, eq=False)
class FixedJob(Job):
    """Stages (b)-(c) after the shared stage (a) ``rigid``, for start ``index`` (``start``)."""

    rigid: StageResult
    start: StartPlan = PAPER_START
    index: int = 0


def fixed_job(job: FixedJob) -> Coarse:
    """Stages (b)-(c) at the starting design of Table III: the motion every design start uses, and
    for the baseline its answer (``retime``: the rigid motion retimed first)."""
    spec, start, r_rigid = job.spec, job.start, job.rigid
    p_rigid = stage_problem(spec, "rigid", spec.mesh[0])
    motion = None
    if start.retime is not None:
        motion = retimed(r_rigid.solution, fit_time(spec, r_rigid.solution.T, start.retime), p_rigid.N)
    cfg = spec.config
    gamma0 = gamma_of(cfg, estimated_design(cfg))
    tag = "" if job.index == 0 else f"-start{job.index}"
    p, r = fixed_stage(spec, (p_rigid, r_rigid), gamma0, lambda name: job.context.log(name + tag), job.context.say(),
                       len(spec.mesh) == 1, motion)
    return Coarse(cfg.label, job.index, start, [r_rigid, r], _energy(p, r))


def _energy(problem: StageProblem, r: StageResult) -> float:
    from ..ocp.verify import energies

    return float(energies(problem, r.solution)["E_total"])


@dataclasses.dataclass(frozen=True, eq=False)
class StartJob(Job):
    """Start ``index`` of stage (d) (``start``) from stage (c)'s result ``fixed``, after ``before``."""

    start: StartPlan
    index: int
    fixed: StageResult
    before: list[StageResult]


def start_job(job: StartJob) -> Coarse:
    """Stage (d) on the first mesh from the motion of stage (c), retimed, at a starting design."""
    spec, start, fixed = job.spec, job.start, job.fixed
    cfg, st = spec.config, spec.settings
    guess = fixed.solution.copy()
    if start.retime is not None:
        guess = retimed(guess, fit_time(spec, guess.T, start.retime), spec.mesh[0])
    guess.gamma = gamma_of(cfg, start.design0)
    problem = stage_problem(spec, "codesign", spec.mesh[0], slack_between=len(spec.mesh) == 1)
    r = problem.solve(guess, job.context.log(f"codesign-{spec.mesh[0]}-start{job.index}"), progress=job.context.say(),
                      objective_scale=scale_from(fixed), options=ipopt.warm(st, max_iter=min(ipopt.START_ITER,
                                                                                              st.max_iter)))
    return Coarse(cfg.label, job.index, start, [*job.before, r], _energy(problem, r))


@dataclasses.dataclass(frozen=True, eq=False)
class SeedJob(Job):
    """Start ``index`` of stage (d) from the coarse optimum ``source`` of configuration
    ``source_label`` (specification ``source_spec``), after ``before`` (this configuration's stages (a)-(c))."""

    source_spec: RunSpec
    source: StageResult
    source_label: str
    index: int
    before: list[StageResult]


def seed_job(job: SeedJob) -> Coarse:
    """Stage (d) on the first mesh from another configuration's coarse optimum (a point of this one)."""
    spec, source = job.spec, job.source
    cfg, st = spec.config, spec.settings
    guess = embed_solution(problem_at(job.source_spec, source), source.solution, cfg)
    problem = stage_problem(spec, "codesign", spec.mesh[0], slack_between=len(spec.mesh) == 1)
    r = problem.solve(guess, job.context.log(f"codesign-{spec.mesh[0]}-from-{job.source_label}"),
                      progress=job.context.say(), objective_scale=scale_from(source),
                      options=ipopt.warm(st, max_iter=min(ipopt.START_ITER, st.max_iter)))
    seeded = StartPlan("seed", source=job.source_label)
    return Coarse(cfg.label, job.index, seeded, [*job.before, r], _energy(problem, r))


def problem_at(spec: RunSpec, last: StageResult) -> StageProblem:
    """The problem ``last`` solved, rebuilt (a job carries results, not built problems)."""
    coarse = last.segments == spec.mesh[0] and len(spec.mesh) > 1
    gamma = None
    if last.stage == "fixed":
        gamma = last.solution.gamma if last.solution.gamma is not None else np.zeros(0)
    base = stage_problem(spec, last.stage, last.segments, slack_between=not coarse, gamma_fixed=gamma)
    return base.holding(held_values(base, last)) if last.held else base


def held_values(problem: StageProblem, last: StageResult) -> dict[str, tuple[float, float]]:
    """The (k, n) at which ``last`` held its held muscles."""
    return {name: kn for name, kn in problem.config.split_design(last.solution.gamma).items() if name in last.held}


@dataclasses.dataclass(frozen=True, eq=False)
class MiddleJob(Job):
    """``candidate`` through the middle mesh sizes up to ``upto`` (None: the one before the last),
    within ``max_iter`` (None: the settings')."""

    candidate: Coarse
    max_iter: int | None = None
    upto: int | None = None


def middle_job(job: MiddleJob) -> Coarse:
    """A coarse candidate refined through the middle sizes of the mesh sequence (say 25), where
    the candidates are compared again: the coarse ranking of optima within 1 % did not survive
    refinement (config 4: 207.66 coarse ended at 202.9, 206.99 at 207.3)."""
    spec, cand = job.spec, job.candidate
    if job.max_iter:
        spec = spec.replace(settings=dataclasses.replace(spec.settings, max_iter=job.max_iter))
    last = cand.last
    problem = problem_at(spec, last)
    held = held_values(problem, last) if last.held else None  # held on, as refine_job holds them
    _, more = continue_mesh(spec, problem, last, job.context.log, job.context.say(),
                            upto=spec.mesh[-2] if job.upto is None else job.upto, held=held)
    return dataclasses.replace(cand, stages=[*cand.stages, *more])


@dataclasses.dataclass(frozen=True, eq=False)
class RefineJob(Job):
    """``candidate`` to the final mesh; ``starts``: the configuration's start records (for its
    file); ``release_budget``: the iterations its release may take after the polish."""

    candidate: Coarse
    starts: list[dict]
    release_budget: int = RELEASE_ITER


def refine_job(job: RefineJob) -> xr.Dataset:
    """A candidate refined to the final mesh, verified, as a result Dataset (``release_budget``: the
    iterations its release may take after the polish, ``RELEASE_ITER`` unless the job says less)."""
    t0 = time.perf_counter()
    spec, cand = job.spec, job.candidate
    last = cand.last
    problem = problem_at(spec, last)
    held = held_values(problem, last) if last.held else None
    problem, more = continue_mesh(spec, problem, last, job.context.log, job.context.say(), held=held,
                                  release_budget=job.release_budget)
    problem, held_between = limits_step(spec, problem, more[-1] if more else last, job.context.log, job.context.say())
    stages = [*cand.stages, *more, *held_between]
    return _dataset(spec, stages, problem, t0, job.starts, candidate=int(cand.index))


def _dataset(spec: RunSpec, stages: list[StageResult], problem: StageProblem, t0: float, starts: list[dict],
             **attrs: object) -> xr.Dataset:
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


@dataclasses.dataclass(frozen=True, eq=False)
class ResolveJob(Job):
    """``candidate``, a result on the final mesh (an archive's), solved again there from itself with
    the code at hand; ``starts``: the start records its file keeps."""

    candidate: Coarse
    starts: list[dict]


def resolve_job(job: ResolveJob) -> xr.Dataset:
    """A final result re-derived: the final problem solved from it (a warm start at an optimum of
    the same problem ends in a few iterations, or moves where the code changed), verified."""
    t0 = time.perf_counter()
    spec, last = job.spec, job.candidate.last
    problem = problem_at(spec, last)
    name = f"{last.stage}-{last.segments}-again"
    r = refine(problem, last.solution, scale_from(last), lambda tag: job.context.log(name + tag), job.context.say(),
               converged_start=True, polish_first=True)
    problem, held_between = limits_step(spec, problem, r, job.context.log, job.context.say())
    return _dataset(spec, [r, *held_between], problem, t0, job.starts, candidate=int(job.candidate.index))


@dataclasses.dataclass(frozen=True, eq=False)
class RepairJob(Job):
    """The final mesh from the result ``source`` of configuration ``source_label`` (its objective
    ``objective_from``); ``starts``: the start records the written file keeps."""

    source: xr.Dataset
    source_label: str
    objective_from: float
    starts: list[dict]


def repair_job(job: RepairJob) -> xr.Dataset:
    """The final mesh solved from another configuration's final result (a point of this one), the
    switched-off muscles held first and then released; a result Dataset (marked not converged
    where it failed)."""
    t0 = time.perf_counter()
    spec = job.spec
    cfg, n = spec.config, spec.settings.segments
    start = embed_result(job.source, cfg)
    stage = "codesign" if cfg.codesigned else "fixed"
    base = stage_problem(spec, stage, n, gamma_fixed=None if cfg.codesigned else np.zeros(0))
    held = switched_off(base, start.gamma)
    problem = base.holding(held) if held else base
    scale = 1.0 / max(1.0, abs(job.objective_from))
    log = lambda tag: job.context.log(f"{stage}-{n}-from-{job.source_label}" + tag)  # noqa: E731
    say = job.context.say()
    r = refine(problem, start, scale, log, say, converged_start=True)
    stages = [r]
    if held:
        if not (r.success and r.held_gradient <= spec.settings.tol):
            stages.append(release(base, r, scale, lambda tag: log("-release" + tag), say))
        problem = base
    problem, held_between = limits_step(spec, problem, stages[-1], job.context.log, say)
    return _dataset(spec, [*stages, *held_between], problem, t0, job.starts, seeded_from=job.source_label)
