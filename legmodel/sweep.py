"""The weight sweep behind the book's sliders: one weight varied at a time, others at the paper's.

Each point re-solves a configuration's last stage warm-started from its base result, so a
sweep is a map of independent jobs: over local processes by default, or over a Dask cluster
given its scheduler address (for sweeps larger than one machine).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from pathlib import Path

import numpy as np
import xarray as xr

from .params import LegParams, ProblemSettings, Weights
from .pipeline import APPROACH_MU_MAX
from .problem import StageProblem
from .results import guess_from_dataset, read_result, write_json
from .verify import energies

__all__ = ["SWEPT", "FACTORS", "sweep_jobs", "sweep_segments", "run_sweep", "solve_point", "energies_at"]

#: The weights on the sliders and the factors applied to their paper values.
SWEPT = ("w_time", "w_zmp", "w_delta_ma")
FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)


def sweep_segments(segments: int, largest: int = 20) -> int:
    """The sweep's mesh for results on ``segments`` per task: the same up to ``largest``, else its
    largest divisor not above ``largest`` (10 for the paper's 50)."""
    if segments <= largest:
        return segments
    return max((d for d in range(5, largest + 1) if segments % d == 0), default=segments)


def solve_point(job: dict) -> dict:
    """One sweep point: the base result's last stage with one weight changed, warm-started."""
    ds = read_result(job["base"])
    settings = ProblemSettings(**{k: tuple(v) if isinstance(v, list) else v for k, v in ds.attrs["settings"].items()})
    segments = job.get("segments") or settings.segments
    coarser = segments != settings.segments  # like the pipeline's coarse mesh: eq. (44) at the points only
    settings = dataclasses.replace(settings, segments=segments)
    options = ds.attrs["options"]
    changed = {} if job["weight"] is None else {job["weight"]: job["value"]}
    weights = Weights(**{**ds.attrs["weights"], **changed})
    from .tasks import load_tasks

    tasks = load_tasks(ds.attrs["tasks"]["waypoints"])
    config = int(ds.attrs["configuration"])
    stage = ds.attrs["stages"][-1]["stage"]
    guess = guess_from_dataset(ds, segments)
    problem = StageProblem(stage, config, tasks, weights, settings, LegParams(), options["scheme"], options["model"],
                           gamma_fixed=None if stage == "codesign" else guess.gamma,
                           formulation=options["formulation"], midpoint_control=options["midpoint_control"],
                           zmp=options.get("zmp", "cart-table"), slack_between=not coarser)
    # the refinement's ceiling on the barrier parameter: on config 3's points 1530 instead of ~2200 iterations
    result = problem.solve(guess, warm=True, options={"mu_max": APPROACH_MU_MAX})
    sol = result.solution
    e = energies(problem, sol)
    knots = problem.time_grid(sol.T)
    out = {key: job[key] for key in ("config", "weight", "value", "factor")}
    out.update(converged=result.success, status=result.status, iterations=result.iterations, wall_s=result.wall_s,
               E_total=e["E_total"], E_SEA=e["E_SEA"], E_MA=e["E_MA"], T_total=e["T_total"],
               t=knots.tolist(), q=sol.S[:3].T.tolist())
    if sol.gamma is not None and stage == "codesign":
        m = sol.gamma.size // 2
        names = [str(a) for a in ds.actuator.values if not str(a).startswith("SEA")]
        out["k"] = dict(zip(names, sol.gamma[:m].tolist(), strict=True))
        out["n"] = dict(zip(names, sol.gamma[m:].tolist(), strict=True))
    return out


def _base_point(ds: xr.Dataset, weight: str, value: float) -> dict:
    e = ds.attrs["verification"]["energies"]
    knots = ds.sel(time=ds.time[ds.knot.values.astype(bool)])
    return {"config": int(ds.attrs["configuration"]), "weight": weight, "value": value, "factor": 1.0,
            "converged": bool(ds.attrs["converged"]), "status": ds.attrs["status"], "iterations": 0, "wall_s": 0.0,
            "E_total": e["E_total"], "E_SEA": e["E_SEA"], "E_MA": e["E_MA"], "T_total": e["T_total"],
            "t": knots.time.values.tolist(), "q": knots.q.values.tolist()}


def sweep_jobs(results: str | Path, configs: Sequence[int], swept: Sequence[str] = SWEPT,
               factors: Sequence[float] = FACTORS, segments: int | None = None) -> list[dict]:
    """The jobs of a sweep.

    On the base results' own mesh the factor 1 points are the base results themselves; with
    ``segments`` (a coarser mesh, for paper-size sweeps) the base is re-solved there once per
    configuration, so that every point of a slider comes from the same mesh.
    """
    base = Weights()
    jobs = []
    for c in configs:
        path = str(Path(results) / f"config-{c}.nc")
        if segments is not None:
            jobs.append({"base": path, "config": c, "weight": None, "value": None, "factor": 1.0,
                         "segments": segments})
        for w in swept:
            for f in factors:
                if f != 1.0:
                    jobs.append({"base": path, "config": c, "weight": w, "value": getattr(base, w) * f, "factor": f,
                                 "segments": segments})
    return jobs


def _key(bases: dict, swept: Sequence[str], factors: Sequence[float], segments: int | None) -> str:
    keys = [ds.attrs.get("cache_key") for ds in bases.values()]
    payload = json.dumps([keys, list(swept), list(factors)] + ([] if segments is None else [segments]))
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


def run_sweep(results: str | Path, configs: Sequence[int] = (0, 1, 2, 3, 4), out: str | Path | None = None,
              swept: Sequence[str] = SWEPT, factors: Sequence[float] = FACTORS, workers: int = 2,
              scheduler: str | None = None, progress: Callable[[str], None] | None = print,
              use_cache: bool = True, segments: int | None = None, pool: Executor | None = None) -> dict:
    """Run (or load) the sweep; writes ``sweep.json`` beside the results and returns it.

    ``segments``: solve the sweep on this coarser mesh (a divisor of the results' segments)
    instead of the results' own; the book does so at paper size, where a 50-segment solve per
    point would not fit its time budget. ``pool``: a process pool to run the points on instead of
    one of its own (the book shares one between the sweep and the reproduction-notes variants).
    """
    results = Path(results)
    out = Path(out) if out is not None else results / "sweep.json"
    bases = {c: read_result(results / f"config-{c}.nc") for c in configs}
    base_n = int(bases[configs[0]].attrs["settings"]["segments"])
    segments = None if segments in (None, base_n) else segments
    key = _key(bases, swept, factors, segments)
    if use_cache and out.exists():
        cached = json.loads(out.read_text())
        if cached.get("key") == key:
            if progress:
                progress(f"sweep: cached {out} (key {key})")
            return cached
    jobs = sweep_jobs(results, configs, swept, factors, segments)
    if progress:
        where = f"Dask scheduler {scheduler}" if scheduler else f"{workers} local process(es)"
        progress(f"sweep: {len(jobs)} warm-started solves on {where}")
    if scheduler:
        from distributed import Client

        with Client(scheduler) as client:
            points = client.gather(client.map(solve_point, jobs, pure=False))
    elif workers > 1 or pool is not None:
        own = pool is None
        pool = pool or ProcessPoolExecutor(max_workers=workers)
        try:
            points = []
            for p in pool.map(solve_point, jobs):
                points.append(p)
                if progress:
                    progress(f"  config {p['config']} {p['weight'] or 'base'} = {p['value'] or 1:g}: {p['status']}, "
                             f"E_total = {p['E_total']:.4g} J ({p['wall_s']:.1f} s)")
        finally:
            if own:
                pool.shutdown()
    else:
        points = [solve_point(j) for j in jobs]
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


def energies_at(data: dict, weight: str, value: float) -> dict[int, float]:
    """E_total per configuration at one slider value."""
    return {p["config"]: p["E_total"] for p in data["points"]
            if p["weight"] == weight and np.isclose(p["value"], value)}
