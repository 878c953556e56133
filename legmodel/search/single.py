"""One configuration searched on its own, in this process: the studies' search of one point.

The same steps as the multi-configuration driver (``driver``), without the seeds from other
configurations and without the certificate: starts on the first mesh, the candidates compared
on the middle mesh, the best refined.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from ..model.spec import RunSpec
from ..ocp.problem import StageResult
from ..results import PipelineResult
from ..solve.stages import continue_mesh, limits_step
from .jobs import (
    FixedJob,
    JobContext,
    MiddleJob,
    StartJob,
    fixed_job,
    held_values,
    middle_job,
    problem_at,
    rigid_job,
    start_job,
)
from .ranking import MIDDLE_ITER, best_candidate, candidates, start_records
from .starts import start_plan

__all__ = ["run_pipeline"]


def run_pipeline(spec: RunSpec, log_dir: str | Path | None = None, progress: Callable[[str], None] | None = print,
                 rigid: StageResult | None = None) -> PipelineResult:
    """One configuration searched on its own (no other configuration's results): its starts on the
    first mesh, the best few refined, the best refined one returned (``starts`` records them all)."""
    t0 = time.perf_counter()
    context = JobContext(spec, None if log_dir is None else str(log_dir), progress is not None, progress)
    rigid = rigid if rigid is not None else rigid_job(spec, log_dir)
    say = progress or (lambda _: None)
    plan = start_plan(spec)
    if spec.config.codesigned:
        fixed = fixed_job(FixedJob(context, rigid))
        starts = [start_job(StartJob(context, s, i, fixed.last, fixed.stages)) for i, s in enumerate(plan)]
    else:
        starts = [fixed_job(FixedJob(context, rigid, s, i)) for i, s in enumerate(plan)]
    for s in starts:
        say(f"start {s.index} ({s.start.name}): {s.last.line()}")
    chosen = candidates(starts)
    if len(spec.mesh) == 1:  # on a single mesh the candidates are final already
        chosen = chosen[:1]
    if len(spec.mesh) > 2 and len(chosen) > 1:  # compared again on the middle mesh
        chosen = [best_candidate([middle_job(MiddleJob(context, c, MIDDLE_ITER if i else None))
                                  for i, c in enumerate(chosen)])]
    results = []
    for c in chosen:
        last = c.last
        problem = problem_at(spec, last)
        problem, more = continue_mesh(spec, problem, last, context.log, progress,
                                      held=held_values(problem, last) if last.held else None)
        problem, held_between = limits_step(spec, problem, more[-1] if more else last, context.log, progress)
        results.append((c, problem, [*c.stages, *more, *held_between]))
    ok = [r for r in results if all(s.success for s in r[2])] or results
    c, problem, stages = min(ok, key=lambda r: r[2][-1].objective)
    records = start_records(starts, {r[0].index: r[2][-1] for r in results}, c.index, spec.config.muscles)
    return PipelineResult(spec.config.label, stages, problem, None, time.perf_counter() - t0, records)
