"""Solve, verify and save every requested configuration: the ``reproduce`` command's engine.

Everything that determines a solve (configuration, tasks, weights, settings, leg parameters,
transcription options, package version) goes into a cache key stored in the result file; a
rerun with the same key loads the file instead of solving.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from pathlib import Path

from .configurations import configuration
from .params import LegParams, ParameterError, ProblemSettings, Weights
from .pipeline import rigid_guess, run_pipeline
from .problem import StageProblem
from .results import read_result, summary_entry, to_dataset, write_dataset, write_json
from .tasks import TaskSequence, load_tasks
from .verify import verify

__all__ = ["Options", "reproduce", "submit", "summarise", "cache_key", "INFEASIBLE"]

INFEASIBLE = {"Infeasible_Problem_Detected", "Restoration_Failed", "Local_Infeasibility"}


@dataclasses.dataclass(frozen=True)
class Options:
    """Transcription choices (see the reproduction notes)."""

    scheme: str = "hermite-simpson"
    formulation: str = "separated"
    model: str = "paper"
    midpoint_control: str = "mean"
    zmp: str = "cart-table"
    mesh: tuple[int, ...] | None = None  # mesh continuation sizes, ending at settings.segments
    starts: int = 3  # starting designs tried on the first mesh (multi-start), the estimate first

    def mesh_for(self, segments: int) -> tuple[int, ...]:
        """The mesh sequence used for ``segments``: by default 10 -> 25 -> segments when above 25."""
        if self.mesh:
            if self.mesh[-1] != segments:
                raise ParameterError(f"the mesh sequence {self.mesh} must end at segments = {segments}")
            return tuple(self.mesh)
        return (10, 25, segments) if segments > 25 else (segments,)


def cache_key(config: int, tasks: TaskSequence, weights: Weights, settings: ProblemSettings,
              leg: LegParams, options: Options) -> str:
    """A hash of everything that determines a configuration's solve."""
    from . import __version__

    payload = {"config": config, "tasks": tasks.to_dict()["waypoints"], "weights": dataclasses.asdict(weights),
               "settings": dataclasses.asdict(settings), "leg": dataclasses.asdict(leg),
               "options": dataclasses.asdict(options), "version": __version__}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _cached(path: Path, key: str) -> bool:
    if not path.exists():
        return False
    try:
        ds = read_result(path)
    except (OSError, ValueError):
        return False
    return ds.attrs.get("cache_key") == key and bool(ds.attrs.get("converged"))


def _checked(configs: Sequence[int | str], tasks: str | Path | list | TaskSequence, leg: LegParams,
             settings: ProblemSettings) -> tuple[list[int], TaskSequence]:
    """Configuration numbers and the task sequence, every value checked (before any solve)."""
    numbers = [configuration(c).number for c in configs]
    if not numbers:
        raise ParameterError("no configuration requested")
    tasks = load_tasks(tasks, leg, settings.theta2_min)
    if settings.T_max < tasks.n_tasks * settings.T_task_min:
        raise ParameterError(f"infeasible request: T_max = {settings.T_max:g} s is too small for "
                             f"{tasks.n_tasks} tasks of at least "
                             f"{settings.T_task_min:g} s each")
    return numbers, tasks


def submit(pool: Executor, configs: Sequence[int | str] = (0, 1, 2, 3, 4),
           tasks: str | Path | list | TaskSequence = "paper", weights: Weights | None = None,
           settings: ProblemSettings | None = None, leg: LegParams | None = None, options: Options | None = None,
           out: str | Path = "results", progress: bool = True, use_cache: bool = True) -> list[Future]:
    """Queue one ``reproduce`` per configuration on a process pool; ``summarise`` collects them.

    Lets several reproductions (the book's and its variants') share one pool, so that no core
    idles while the last configuration of one of them is solved. Input is checked here, first.
    """
    weights, settings = weights or Weights(), settings or ProblemSettings()
    leg, options = leg or LegParams(), options or Options()
    numbers, tasks = _checked(configs, tasks, leg, settings)
    return [pool.submit(reproduce, [c], tasks, weights, settings, leg, options, out, print if progress else None,
                        use_cache, 1, False) for c in numbers]


def summarise(out: str | Path, configs: Sequence[int], futures: Sequence[Future] = ()) -> dict:
    """Wait for ``futures`` (from ``submit``), then write ``summary.json`` for ``configs`` from their files."""
    for f in futures:
        f.result()
    out = Path(out)
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    numbers = [configuration(c).number for c in configs]
    for c in numbers:
        best = out / f"config-{c}.nc"
        summary[str(c)] = {**summary_entry(read_result(best)), "file": best.name}
    write_json(summary, summary_path)
    return {c: summary[str(c)] for c in numbers}


def reproduce(configs: Sequence[int | str] = (0, 1, 2, 3, 4), tasks: str | Path | list | TaskSequence = "paper",
              weights: Weights | None = None, settings: ProblemSettings | None = None,
              leg: LegParams | None = None, options: Options | None = None, out: str | Path = "results",
              progress: Callable[[str], None] | None = print, use_cache: bool = True, jobs: int = 1,
              _write_summary: bool = True) -> dict:
    """Solve the pipeline of Fig. 5 for each configuration, verify, write results; returns the summary.

    All input is checked before the first solve; a bad value raises ``ValueError`` naming it.
    ``jobs`` > 1 solves configurations in parallel processes (each then solves its own rigid stage).
    """
    weights, settings = weights or Weights(), settings or ProblemSettings()
    leg, options = leg or LegParams(), options or Options()
    numbers, tasks = _checked(configs, tasks, leg, settings)
    out = Path(out)
    mesh = options.mesh_for(settings.segments)
    if jobs > 1 and len(numbers) > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = submit(pool, numbers, tasks, weights, settings, leg, options, out, progress is not None,
                             use_cache)
            return summarise(out, numbers, futures)
    say = progress or (lambda _: None)
    meta = {"weights": dataclasses.asdict(weights), "settings": dataclasses.asdict(settings),
            "tasks": tasks.to_dict(), "options": dataclasses.asdict(options)}
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    opts = {k: v for k, v in dataclasses.asdict(options).items() if k != "mesh"}  # starts passes through
    first = dataclasses.replace(settings, segments=mesh[0])
    rigid = None
    for c in numbers:
        path = out / f"config-{c}.nc"
        key = cache_key(c, tasks, weights, settings, leg, options)
        if use_cache and _cached(path, key):
            say(f"config {c}: cached result {path} (key {key})")
            summary[str(c)] = summary_entry(read_result(path))
            continue
        say(f"config {c}: {configuration(c).title}, {tasks.n_tasks} tasks x {settings.segments} segments")
        t0 = time.perf_counter()
        if rigid is None:
            p_rigid = StageProblem("rigid", c, tasks, weights, first, leg, options.scheme, options.model,
                                   formulation=options.formulation, midpoint_control=options.midpoint_control,
                                   zmp=options.zmp)
            rigid = (p_rigid, p_rigid.solve(rigid_guess(p_rigid), out / "logs" / f"rigid-{mesh[0]}.log",
                                            progress=lambda line: say(f"  {line}")))
        result = run_pipeline(c, tasks, weights, settings, leg, log_dir=out / "logs",
                              progress=lambda line: say(f"  {line}"), rigid=rigid, mesh=mesh, **opts)
        for st in result.stages:
            if st.status in INFEASIBLE:
                say(f"  config {c}: IPOPT reports the {st.stage} stage infeasible ({st.status}); "
                    f"check T_max = {settings.T_max:g} s, the waypoints and the ZMP bounds")
        t_verify = time.perf_counter()
        ver = verify(result.problem, result.final.solution)
        t_verify = time.perf_counter() - t_verify
        ds = to_dataset(result, ver, meta)
        ds.attrs["cache_key"] = key
        ds.attrs["verify_s"] = t_verify
        ds.attrs["total_s"] = time.perf_counter() - t0
        written = write_dataset(ds, path)
        entry = summary_entry(ds)  # the dataset in hand, not a re-read of the file
        entry["file"] = written.name
        if written == path or not summary.get(str(c), {}).get("converged"):
            summary[str(c)] = entry
        e = entry
        flag = "converged" if e["converged"] else "NOT CONVERGED"
        stages = e["stages"]
        say(f"config {c}: {flag} in {time.perf_counter() - t0:.1f} s (IPOPT {sum(x['wall_s'] for x in stages):.1f} s, "
            f"building {sum(x['build_s'] for x in stages):.1f} s, verification {t_verify:.1f} s), "
            f"E_total = {e['E_total']:.4g} J, T_total = {e['T_total']:.3g} s -> {written}")
        if _write_summary:
            write_json(summary, summary_path)
    if _write_summary:
        write_json(summary, summary_path)
    return {k: summary[str(k)] for k in numbers if str(k) in summary}
