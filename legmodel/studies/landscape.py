"""Design-space landscapes: the optimal objective over a grid of one muscle's design (k, n).

The grid is log-spaced over the bounds, with the result's own k and n added (on a grid of
factor 5 steps the valley floor of a passive spring is easily missed). At each grid point the
muscle is held at (k, n) and everything else (the trajectory, the other muscles' designs)
re-optimised: a co-design solve with part of the design held (eq. 46 with
lb = ub), on the coarse mesh. Each row of the grid (one k) is a job: its points are solved
outwards from the result's n, each warm-started from its neighbour, the first from the result.
Rows run as a map over local processes or a Dask cluster (``runtime.run_map``). A landscape
answers whether another basin of the design exists (the paper's stiff GAS) and what separates it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path

import numpy as np
import xarray as xr

from ..model.design import Design
from ..model.spec import digest
from ..ocp import ipopt
from ..ocp.verify import energies
from ..results import cached_json, guess_from_dataset, spec_of, write_json
from ..runtime.parallel import run_map
from ..runtime.progress import ticker
from .protocol import SEARCH, Setting, Study
from .sweep import cached_problem

__all__ = ["GRID", "grid", "row_job", "landscape", "LANDSCAPE_SEGMENTS", "BOOK", "book_size", "from_setting", "STUDY"]

#: Grid points per axis (log-spaced over the bounds of eq. 46).
GRID = 8
#: Segments per task of a landscape (the coarse mesh of the search).
LANDSCAPE_SEGMENTS = 10


def grid(params, size: int = GRID) -> tuple[np.ndarray, np.ndarray]:
    """k [N/m] and n [rad/m] values, log-spaced over [k_min, k_max] and [n_min, n_max] (eq. 46)."""
    return (np.geomspace(params.k_min, params.k_max, size), np.geomspace(params.n_min, params.n_max, size))


def _outward(values: list[float], centre: float) -> list[list[float]]:
    """The values as two chains from the one nearest ``centre`` (log distance) outwards."""
    j = int(np.argmin(np.abs(np.log(np.asarray(values) / centre))))
    return [values[j:], values[:j][::-1]]


def _with(values: np.ndarray, x: float) -> np.ndarray:
    """``values`` with ``x`` added, unless one is within 20 % of it."""
    return values if np.min(np.abs(np.log(values / x))) < np.log(1.2) else np.sort(np.append(values, x))


def row_job(job: dict) -> list[dict]:
    """One k of the grid: the points at every n, in two chains outwards from the result's n, each
    point warm-started from its neighbour (``job``: spec, muscle, k, n values, start, segments).
    A chain from the far end started from a transmission 1e5 times off the result's and carried
    that basin along the row (config 2's VAS: best cell 126 against 44.7)."""
    cfg = job["spec"].config
    out = []
    for chain in _outward(job["n_values"], Design.of(cfg, job["start"].gamma).by_muscle()[job["muscle"]][1]):
        out += _chain(job, chain)
    return sorted(out, key=lambda p: p["n"])


def _chain(job: dict, n_values: list[float]) -> list[dict]:
    spec, muscle, segments = job["spec"], job["muscle"], job["segments"]
    cfg = spec.config
    base = cached_problem(spec, "codesign", segments, segments == spec.settings.segments)
    guess, out = job["start"].copy(), []
    for n in n_values:
        problem = base.holding({muscle: (job["k"], n)})
        guess.gamma = Design.of(cfg, np.array(guess.gamma, float)).with_muscle(muscle, job["k"], n).vector()
        t0 = time.perf_counter()
        r = problem.solve(guess, options=ipopt.nearby(problem.settings))
        e = energies(problem, r.solution)
        design = cfg.split_design(r.solution.gamma)
        out.append({"k": float(job["k"]), "n": float(n), "objective": r.objective, "converged": r.success,
                    "status": r.status, "iterations": r.iterations, "wall_s": time.perf_counter() - t0,
                    "E_total": e["E_total"], "T_total": e["T_total"],
                    "design": {name: list(kn) for name, kn in design.items()}})
        if r.success:  # the next point starts from this one; else from the last converged point
            guess = r.solution.copy()
    return out


def landscape(ds: xr.Dataset, muscle: str, out: str | Path, size: int = GRID, segments: int = LANDSCAPE_SEGMENTS,
              pool: Executor | object | None = None, progress: Callable[[str], None] | None = print,
              use_cache: bool = True) -> dict:
    """The landscape of ``muscle`` around the result ``ds`` (cached in the JSON file ``out``)."""
    spec = spec_of(ds)
    cfg = spec.config
    if muscle not in cfg.muscles:
        raise ValueError(f"configuration {cfg.label} has no muscle {muscle}; its muscles are {', '.join(cfg.muscles)}")
    stored = int(ds.attrs["settings"]["segments"])
    segments = min(segments, stored) if stored % min(segments, stored) == 0 else stored
    out = Path(out)
    key = digest([ds.attrs.get("cache_key"), muscle, size, segments, "grid and the result's design, outwards"])
    if use_cache and (cached := cached_json(out, key)) is not None:
        return cached
    own = (float(ds.k.sel(actuator=muscle)), float(ds.n.sel(actuator=muscle)))
    k_values, n_values = (_with(v, x) for v, x in zip(grid(cfg.params, size), own, strict=True))
    start = guess_from_dataset(ds, segments)
    jobs = [{"spec": spec, "muscle": muscle, "k": float(k), "n_values": n_values.tolist(), "start": start,
             "segments": segments} for k in k_values]
    if progress:
        progress(f"landscape of config {cfg.label}'s {muscle}: {size} x {size} held-design solves on {segments} "
                 f"segments per task")
    t0 = time.perf_counter()
    tick = ticker(len(jobs))
    line = (lambda r: progress(f"  {tick()}k = {r[0]['k']:.3g} N/m: {sum(p['converged'] for p in r)}/{len(r)} "
                               "converged")) if progress else None
    rows = run_map(row_job, jobs, pool, line)
    points = [p for r in rows for p in r]
    data = {"key": key, "config": cfg.label, "muscle": muscle, "segments": segments, "size": size,
            "k": k_values.tolist(), "n": n_values.tolist(), "points": points, "wall_s": time.perf_counter() - t0,
            "cpu_s": float(sum(p["wall_s"] for p in points)),
            "result_design": {m: [float(ds.k.sel(actuator=m)), float(ds.n.sel(actuator=m))] for m in cfg.muscles},
            "result_objective": float(ds.attrs["stages"][-1]["objective"])}
    write_json(data, out)
    return data


#: The landscapes of the book's search chapter: the configuration and its muscles.
BOOK = ("2", ("GAS", "VAS"))


def book_size(setting: Setting) -> int:
    """Grid points per axis in the book: ``landscape_size`` if given, else ``GRID`` (8), or 4 in the quick book."""
    return setting.params.get("landscape_size") or (4 if setting.quick else GRID)


def from_setting(setting: Setting, pool: Executor | object | None, progress: Callable[[str], None] | None,
                 inputs: dict) -> dict:
    """The landscapes of ``BOOK`` (muscle -> landscape), cached beside its result; {} when its
    configuration is not shown."""
    from ..results import ResultsFolder

    config, muscles = BOOK
    if int(config) not in setting.configs:
        return {}
    out, size = Path(setting.folder), book_size(setting)
    ds = ResultsFolder(out).read(config)
    return {m: landscape(ds, m, out / f"landscape-{config}-{m}.json", size=size, pool=pool, progress=progress)
            for m in muscles}


def _planned(setting: Setting) -> int:
    return len(BOOK[1]) * (book_size(setting) + 1) * (int(BOOK[0]) in setting.configs)


STUDY = Study("landscapes", "the design landscapes", from_setting, plan=_planned, after=(SEARCH,),
              cost=lambda maps: sum(d["cpu_s"] for d in maps.values()), notebook="search",
              parameters={"landscape_size": (None, (int, type(None)))})
