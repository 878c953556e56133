"""Solve, verify and save configurations: the ``reproduce`` command's engine.

Each configuration's run is one ``RunSpec``; its key (stored in the result file) decides whether
a rerun loads the file instead of solving.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from pathlib import Path

from .configurations import Configuration
from .params import LegParams, Method, ParameterError, ProblemSettings, Weights
from .pipeline import rigid_guess, run_pipeline, stage_problem
from .results import ResultsFolder, read_result, summary_entry, to_dataset
from .spec import RunSpec, Strategy
from .tasks import TaskSequence
from .verify import verify

__all__ = ["reproduce", "run", "submit", "summarise", "specs_for", "default_jobs", "INFEASIBLE"]

INFEASIBLE = {"Infeasible_Problem_Detected", "Restoration_Failed", "Local_Infeasibility"}


def default_jobs() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def specs_for(configs: Sequence[int | str | Configuration | dict], tasks: str | Path | list | TaskSequence = "paper",
              weights: Weights | None = None, settings: ProblemSettings | None = None, leg: LegParams | None = None,
              method: Method | None = None, strategy: Strategy | None = None,
              overrides: list[str] | dict | None = None) -> list[RunSpec]:
    """One validated specification per configuration (every value checked before any solve)."""
    if not configs:
        raise ParameterError("no configuration requested")
    specs = [RunSpec(c, tasks, weights or Weights(), settings or ProblemSettings(), leg or LegParams(),
                     method or Method(), strategy or Strategy()) for c in configs]
    if overrides:
        specs = [s.override(overrides) for s in specs]
    return specs


def _cached(folder: ResultsFolder, spec: RunSpec) -> bool:
    path = folder.file(spec.config)
    if not path.exists():
        return False
    try:
        ds = read_result(path)
    except (OSError, ValueError):
        return False
    return ds.attrs.get("cache_key") == spec.key() and bool(ds.attrs.get("converged"))


def run(spec: RunSpec, out: str | Path = "results", progress: Callable[[str], None] | None = print,
        use_cache: bool = True, rigid=None) -> dict:
    """One configuration: the pipeline of Fig. 5, verification, the result file. Returns its summary entry."""
    folder = ResultsFolder(out)
    say = progress or (lambda _: None)
    c, path = spec.config.label, folder.file(spec.config)
    if use_cache and _cached(folder, spec):
        say(f"config {c}: cached result {path} (key {spec.key()})")
        return summary_entry(read_result(path))
    say(f"config {c}: {spec.config.title or spec.config.name}, {spec.tasks.n_tasks} tasks x "
        f"{spec.settings.segments} segments")
    t0 = time.perf_counter()
    result = run_pipeline(spec, log_dir=folder.logs, progress=lambda line: say(f"  {line}"), rigid=rigid)
    for st in result.stages:
        if st.status in INFEASIBLE:
            say(f"  config {c}: IPOPT reports the {st.stage} stage infeasible ({st.status}); "
                f"check T_max = {spec.settings.T_max:g} s, the waypoints and the ZMP bounds")
    t_verify = time.perf_counter()
    ver = verify(result.problem, result.final.solution)
    t_verify = time.perf_counter() - t_verify
    ds = to_dataset(result, ver, spec)
    ds.attrs["verify_s"] = t_verify
    ds.attrs["total_s"] = time.perf_counter() - t0
    written = folder.write(ds)
    e = summary_entry(ds)
    stages = e["stages"]
    flag = "converged" if e["converged"] else "NOT CONVERGED"
    say(f"config {c}: {flag} in {time.perf_counter() - t0:.1f} s (IPOPT {sum(x['wall_s'] for x in stages):.1f} s, "
        f"building {sum(x['build_s'] for x in stages):.1f} s, verification {t_verify:.1f} s), "
        f"E_total = {e['E_total']:.4g} J, T_total = {e['T_total']:.3g} s -> {written}")
    return e


def submit(pool: Executor, specs: Sequence[RunSpec], out: str | Path = "results", progress: bool = True,
           use_cache: bool = True) -> list[Future]:
    """Queue one ``run`` per specification on a pool; ``summarise`` collects them. Lets several
    reproductions (the book's and its variants') share one pool, so that no core idles."""
    return [pool.submit(run, s, out, print if progress else None, use_cache) for s in specs]


def summarise(out: str | Path, specs: Sequence[RunSpec], futures: Sequence[Future] = ()) -> dict:
    """Wait for ``futures``, then refresh ``summary.json`` for ``specs``; returns their entries by label."""
    for f in futures:
        f.result()
    labels = [s.config.label for s in specs]
    data = ResultsFolder(out).update_summary(labels)
    return {label: data[label] for label in labels if label in data}


def _rigid_key(spec: RunSpec) -> tuple:
    """What stage (a) depends on: all but the muscles."""
    ap = spec.config.params
    return (spec.tasks, spec.weights, spec.settings, spec.leg, spec.method, spec.strategy.mesh_for(
        spec.settings.segments)[0], ap.sea_n, ap.sea_motor)


def reproduce(specs: Sequence[RunSpec], out: str | Path = "results", progress: Callable[[str], None] | None = print,
              use_cache: bool = True, jobs: int | None = None) -> dict:
    """Solve, verify and save every specification; returns the summary entries by configuration label.

    ``jobs`` (default: the cores available) solves configurations in parallel processes; with one
    job they share the rigid stage (a), which does not depend on the configuration's muscles.
    """
    jobs = default_jobs() if jobs is None else jobs
    if jobs > 1 and len(specs) > 1:
        with ProcessPoolExecutor(max_workers=min(jobs, len(specs))) as pool:
            return summarise(out, specs, submit(pool, specs, out, progress is not None, use_cache))
    rigid, rigid_for = None, None
    for spec in specs:
        if _rigid_key(spec) != rigid_for:
            rigid = None
        if rigid is None and not (use_cache and _cached(ResultsFolder(out), spec)):
            rigid_for = _rigid_key(spec)
            p = stage_problem(spec, "rigid", spec.mesh[0])
            rigid = (p, p.solve(rigid_guess(p), ResultsFolder(out).logs / f"rigid-{spec.mesh[0]}.log",
                                progress=None if progress is None else (lambda line: progress(f"  {line}"))))
        run(spec, out, progress, use_cache, rigid)
    return summarise(out, specs)
