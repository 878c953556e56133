"""The weight sweep behind the book's sliders: one weight varied at a time, others at the paper's.

Each point re-solves a configuration's last stage warm-started from its base result, so a
sweep is a map of independent jobs: over local processes by default, or over a Dask cluster
given its scheduler address (for sweeps larger than one machine).
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from pathlib import Path

import numpy as np
import xarray as xr

from ..model.actuators import is_sea
from ..model.params import Weights
from ..model.spec import RunSpec, digest
from ..ocp import ipopt
from ..ocp.cost import shaping
from ..ocp.problem import StageProblem
from ..ocp.verify import energies
from ..results import ResultsFolder, cached_json, guess_from_dataset, spec_of, write_json
from ..runtime.parallel import executor, in_process, on_cluster, run_map
from ..runtime.progress import ticker
from ..solve.stages import stage_problem
from .protocol import SEARCH, Setting, Study

__all__ = ["SWEPT", "FACTORS", "sweep_jobs", "sweep_segments", "run_sweep", "solve_point", "energies_at", "point_job",
           "cached_problem", "largest_change", "from_setting", "planned", "STUDY"]

#: The weights on the sliders and the factors applied to their paper values.
SWEPT = ("w_time", "w_zmp", "w_delta_ma")
FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)


def sweep_segments(segments: int, largest: int = 20) -> int:
    """The sweep's mesh for results on ``segments`` per task: the same up to ``largest``, else its
    largest divisor not above ``largest`` (10 for the paper's 50)."""
    if segments <= largest:
        return segments
    return max((d for d in range(5, largest + 1) if segments % d == 0), default=segments)


_PROBLEMS: dict[tuple, StageProblem] = {}


def cached_problem(spec: RunSpec, stage: str, segments: int, slack_between: bool,
                   gamma_fixed: np.ndarray | None = None) -> StageProblem:
    """A built problem of this process for the structure of ``spec`` (weights are NLP parameters,
    so one build serves every sweep point and slider move of a configuration)."""
    w = spec.weights
    structure = spec.replace(weights=shaping(w))
    key = (structure.key(), stage, segments, slack_between)
    if key not in _PROBLEMS:
        if len(_PROBLEMS) >= 8:
            _PROBLEMS.pop(next(iter(_PROBLEMS)))
        _PROBLEMS[key] = stage_problem(spec, stage, segments, slack_between=slack_between, gamma_fixed=gamma_fixed)
    fixed = gamma_fixed if stage == "fixed" and gamma_fixed is not None else None
    return _PROBLEMS[key].with_values(weights=w, gamma_fixed=fixed)


def point_job(ds: xr.Dataset, weight: str | None, value: float | None, factor: float = 1.0,
              segments: int | None = None) -> dict:
    """A sweep point as data (the base's specification and solution, no file paths), so that it
    runs on any worker, a Dask cluster's included."""
    return {**_base_data(ds, segments), "weight": weight, "value": value, "factor": factor}


def _base_data(ds: xr.Dataset, segments: int | None) -> dict:
    return {"spec": spec_of(ds), "stage": ds.attrs["stages"][-1]["stage"], "guess": guess_from_dataset(ds, segments),
            "config": str(ds.attrs["configuration"]), "segments": segments,
            "names": [str(a) for a in ds.actuator.values if not is_sea(a)]}


def solve_point(job: dict) -> dict:
    """One sweep point: the base result's last stage with one weight changed, warm-started."""
    spec: RunSpec = job["spec"]
    segments = job.get("segments") or spec.settings.segments
    coarser = segments != spec.settings.segments  # like the pipeline's coarse mesh: eq. (44) at the points only
    changed = {} if job["weight"] is None else {job["weight"]: job["value"]}
    spec = spec.replace(weights=dataclasses.replace(spec.weights, **changed))
    guess, stage = job["guess"], job["stage"]
    problem = cached_problem(spec, stage, segments, not coarser, None if stage == "codesign" else guess.gamma)
    # the refinement's ceiling on the barrier parameter: on config 3's points 1530 instead of ~2200 iterations
    result = problem.solve(guess, options=ipopt.nearby(problem.settings))
    sol = result.solution
    e = energies(problem, sol)
    knots = problem.time_grid(sol.T)
    out = {key: job[key] for key in ("config", "weight", "value", "factor")}
    out.update(converged=result.success, status=result.status, iterations=result.iterations, wall_s=result.wall_s,
               build_s=result.build_s, objective=result.objective, E_total=e["E_total"], E_SEA=e["E_SEA"],
               E_MA=e["E_MA"], T_total=e["T_total"],
               t=knots.tolist(), q=sol.S[:3].T.tolist())
    if sol.gamma is not None and stage == "codesign":
        design = problem.config.split_design(sol.gamma)
        out["k"] = {name: design[name][0] for name in job["names"]}
        out["n"] = {name: design[name][1] for name in job["names"]}
    return out


def _base_point(ds: xr.Dataset, weight: str, value: float) -> dict:
    e = ds.attrs["verification"]["energies"]
    knots = ds.sel(time=ds.time[ds.knot.values.astype(bool)])
    return {"config": str(ds.attrs["configuration"]), "weight": weight, "value": value, "factor": 1.0,
            "converged": bool(ds.attrs["converged"]), "status": ds.attrs["status"], "iterations": 0, "wall_s": 0.0,
            "E_total": e["E_total"], "E_SEA": e["E_SEA"], "E_MA": e["E_MA"], "T_total": e["T_total"],
            "t": knots.time.values.tolist(), "q": knots.q.values.tolist(), **_design(ds)}


def _design(ds: xr.Dataset) -> dict:
    """A result's muscle design as sweep points record it ({} for the baseline)."""
    names = [str(a) for a in ds.actuator.values if not is_sea(a)]
    if not names:
        return {}
    return {"k": {m: float(ds.k.sel(actuator=m)) for m in names}, "n": {m: float(ds.n.sel(actuator=m)) for m in names}}


def sweep_jobs(bases: dict[str, xr.Dataset], swept: Sequence[str] = SWEPT, factors: Sequence[float] = FACTORS,
               segments: int | None = None) -> list[dict]:
    """The jobs of a sweep over the base results ``bases`` (by configuration label).

    On the base results' own mesh the factor 1 points are the base results themselves; with
    ``segments`` (a coarser mesh, for paper-size sweeps) the base is re-solved there once per
    configuration, so that every point of a slider comes from the same mesh.
    """
    base = Weights()
    jobs = []
    for ds in bases.values():
        data = _base_data(ds, segments)  # read once per base result
        if segments is not None:
            jobs.append({**data, "weight": None, "value": None, "factor": 1.0})
        jobs += [{**data, "weight": w, "value": getattr(base, w) * f, "factor": f}
                 for w in swept for f in factors if f != 1.0]
    return jobs


def run_sweep(results: str | Path, configs: Sequence[int] = (0, 1, 2, 3, 4), out: str | Path | None = None,
              swept: Sequence[str] = SWEPT, factors: Sequence[float] = FACTORS, workers: int = 2,
              scheduler: str | None = None, progress: Callable[[str], None] | None = print,
              use_cache: bool = True, segments: int | None = None, pool: Executor | None = None) -> dict:
    """Run (or load) the sweep; writes ``sweep.json`` beside the results and returns it.

    ``segments``: solve the sweep on this coarser mesh (a divisor of the results' segments)
    instead of the results' own; the book does so at paper size, where a 50-segment solve per
    point would not fit its time budget. ``pool``: a process pool to run the points on instead of
    one of its own (the book shares one between all its steps).
    """
    folder = ResultsFolder(results)
    out = Path(out) if out is not None else folder.path / "sweep.json"
    bases = {str(c): folder.read(c) for c in configs}
    configs = list(bases)
    base_n = int(next(iter(bases.values())).attrs["settings"]["segments"])
    segments = None if segments in (None, base_n) else segments
    key = digest([[ds.attrs.get("cache_key") for ds in bases.values()], list(swept), list(factors), segments])
    if use_cache and (cached := cached_json(out, key)) is not None:
        if progress:
            progress(f"sweep: cached {out} (key {key})")
        return cached
    jobs = sweep_jobs(bases, swept, factors, segments)
    if progress:
        where = (f"Dask scheduler {scheduler}" if scheduler else "the shared pool" if pool is not None
                 else f"{workers} local process(es)")
        progress(f"sweep: {len(jobs)} warm-started solves on {where}")
    place = executor(workers, scheduler) if scheduler or pool is None else contextlib.nullcontext(pool)
    with place as on:  # each worker builds a configuration once (cached_problem)
        say = None
        if not (in_process(on) or on_cluster(on)):  # a line per point as it arrives from a local pool
            tick = ticker(len(jobs))
            say = progress and (lambda p: progress(
                f"  {tick()}config {p['config']} {p['weight'] or 'base'} = {p['value'] or 1:g}: "
                f"{p['status']}, E_total = {p['E_total']:.4g} J ({p['wall_s']:.1f} s)"))
        points = run_map(solve_point, jobs, on, say)
    base = Weights()
    resolved = {p["config"]: p for p in points if p["weight"] is None}
    points = [p for p in points if p["weight"] is not None]
    for c in configs:
        for w in swept:
            if c in resolved:  # the base re-solved on the sweep's mesh stands at factor 1
                points.append({**resolved[c], "weight": w, "value": getattr(base, w)})
            else:
                points.append(_base_point(bases[c], w, getattr(base, w)))
    points.sort(key=lambda p: (p["config"], p["weight"], p["value"]))
    data = {"key": key, "configs": list(configs), "swept": list(swept), "factors": list(factors),
            "base_weights": dataclasses.asdict(base), "points": points, "segments": segments or base_n,
            "converged": all(p["converged"] for p in points)}
    write_json(data, out)
    return data


def energies_at(data: dict, weight: str, value: float) -> dict[str, float]:
    """E_total per configuration at one slider value."""
    return {p["config"]: p["E_total"] for p in data["points"]
            if p["weight"] == weight and np.isclose(p["value"], value)}


def largest_change(data: dict, weight: str) -> tuple[str, float]:
    """The configuration whose E_total ``weight`` moves most over the sweep, and by what fraction
    of its value at the paper's weight (converged points only)."""
    points = [p for p in data["points"] if p["weight"] == weight and p["converged"]]
    ref = data["base_weights"][weight]
    base = {p["config"]: p["E_total"] for p in points if p["value"] == ref}
    change = {c: max(abs(p["E_total"] / base[c] - 1) for p in points if p["config"] == c) for c in base}
    worst = max(change, key=change.get)
    return worst, change[worst]


def from_setting(setting: Setting, pool: Executor | None, progress: Callable[[str], None] | None, inputs: dict) -> dict:
    """The sweep of the book's shown configurations on the studies' mesh (``run_sweep``)."""
    return run_sweep(setting.folder, [s.config.label for s in setting.specs], progress=progress,
                     segments=setting.mesh, pool=pool)


def planned(setting: Setting) -> int:
    """The sweep's points, the base re-solved on the studies' mesh where that is not the results' own."""
    rebase = setting.mesh != setting.params["segments"]
    return len(setting.specs) * (len(SWEPT) * (len(FACTORS) - 1) + rebase)


STUDY = Study("sweep", "the slider sweep", from_setting, plan=planned, after=(SEARCH,), notebook="explore")
