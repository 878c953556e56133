"""How robust is a co-designed design? (Section VI: "a trend that can be used for iterative design")

A design is co-designed for one load on one task sequence. Held fixed, how much does it cost when
the load or the tasks change? For each condition (another load ``m4``, or the alternative
waypoints) two solves on one mesh: the trajectory re-optimised with the reproduction's design held
(stage ``fixed``), then the design freed and co-designed from that optimum (stage ``codesign``).
The fixed-design optimum is a feasible point of the co-design problem, so co-design can only end
lower (IPOPT is local: the book flags a condition where it does not); the gap between the two is
the price of using the design away from what it was made for. A lower bound of that price: a
global search at each condition could only find a lower co-design optimum.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import xarray as xr

from . import ipopt
from .problem import StageProblem, StageResult
from .results import guess_from_dataset, spec_of, write_json
from .spec import digest
from .verify import verify

__all__ = ["CONFIG", "LOADS_KG", "conditions", "jobs", "solve", "study", "penalties", "cost_s"]

#: The configuration whose design is tested (the paper's best) and the loads [kg] of ``leg.m4``.
CONFIG = "2"
LOADS_KG = (5.0, 7.5, 10.0, 12.5, 15.0)


def conditions(loads: tuple[float, ...] = LOADS_KG, alternative: bool = True) -> list[dict]:
    """The conditions as data: a load [kg] on the design's own tasks, and the alternative waypoints."""
    out = [{"name": f"{m:g} kg", "load_kg": m, "tasks": "own", "override": [f"leg.m4={m:g}"]} for m in loads]
    if alternative:
        out.append({"name": "alternative waypoints", "load_kg": None, "tasks": "alternative", "override": []})
    return out


def jobs(base: xr.Dataset, alternative: xr.Dataset | None, segments: int,
         loads: tuple[float, ...] = LOADS_KG) -> list[dict]:
    """One job per condition: its specification and a start on ``segments`` per task (the base's
    motion, or for the alternative waypoints that configuration's own result there), with the
    base's design. Jobs carry data, not paths."""
    design = guess_from_dataset(base, segments).gamma
    out = []
    for cond in conditions(loads, alternative is not None):
        ds = alternative if cond["tasks"] == "alternative" else base
        guess = guess_from_dataset(ds, segments)
        guess.gamma = design.copy()
        out.append({**cond, "spec": spec_of(ds).override(cond["override"]), "guess": guess, "segments": segments,
                    "names": [str(a) for a in ds.actuator.values if not str(a).startswith("SEA")]})
    return out


def _record(problem: StageProblem, r: StageResult, names: list[str]) -> dict:
    ver = verify(problem, r.solution)
    e, m, g, failed = ver["energies"], len(names), r.solution.gamma, ver["failed_checks"]
    return {"status": r.status, "converged": r.success, "passed": r.success and not failed, "failed_checks": failed,
            "violations": {c: ver["constraints"].get(c) for c in failed}, "objective": r.objective,
            "E_total": e["E_total"], "E_SEA": e["E_SEA"], "E_MA": e["E_MA"], "T_total": e["T_total"],
            "iterations": r.iterations, "wall_s": r.wall_s, "build_s": r.build_s,
            "k": dict(zip(names, g[:m].tolist(), strict=True)), "n": dict(zip(names, g[m:].tolist(), strict=True))}


def solve(job: dict) -> dict:
    """One condition: the design held (trajectory re-optimised), then co-designed from there."""
    from .sweep import cached_problem

    spec, seg, names = job["spec"], job["segments"], job["names"]
    opts = ipopt.warm(spec.settings, mu_max=ipopt.APPROACH_MU_MAX)  # as the sweep's warm starts
    out = {key: job[key] for key in ("name", "load_kg", "tasks")}
    held = cached_problem(spec, "fixed", seg, True, job["guess"].gamma)
    r_held = held.solve(job["guess"], options=opts)
    out["fixed"] = _record(held, r_held, names)
    free = cached_problem(spec, "codesign", seg, True)
    out["codesign"] = _record(free, free.solve(r_held.solution, options=opts), names)
    return out


def study(base: xr.Dataset, alternative: xr.Dataset | None, out: str | Path, segments: int,
          loads: tuple[float, ...] = LOADS_KG, pool: object | None = None,
          progress: Callable[[str], None] | None = print) -> dict:
    """Every condition solved (``solve``) into ``out`` (JSON), cached by the results it starts
    from, the loads and the mesh."""
    import json

    from . import __version__
    from .progress import ticker
    from .search import run_map

    out = Path(out)
    key = digest({"base": base.attrs.get("cache_key"), "alternative": None if alternative is None
                  else alternative.attrs.get("cache_key"), "loads": list(loads), "segments": segments,
                  "version": __version__, "method": "held, then co-designed from there; both verified"})
    if out.exists():
        cached = json.loads(out.read_text())
        if cached.get("key") == key:
            if progress:
                progress(f"robustness: cached {out}")
            return cached
    todo = jobs(base, alternative, segments, loads)
    say, tick, t0 = progress or (lambda _: None), ticker(len(todo)), time.perf_counter()
    say(f"robustness of config {CONFIG}'s design: {len(todo)} conditions x 2 solves on {segments} segments per task")

    def done(row: dict) -> None:
        f, c = row["fixed"], row["codesign"]
        say(f"  {tick()}{row['name']}: E_total {f['E_total']:.4g} J held, {c['E_total']:.4g} J co-designed "
            f"({f['status']}, {c['status']})")

    rows = run_map(solve, todo, pool, done)
    names = todo[0]["names"]
    data = {"key": key, "config": CONFIG, "segments": segments, "loads_kg": list(loads),
            "design": {q: {m: float(base[q].sel(actuator=m)) for m in names} for q in ("k", "n")},
            "base_load_kg": float(spec_of(base).leg.m4), "rows": rows, "wall_s": time.perf_counter() - t0}
    write_json(data, out)
    return data


def penalties(data: dict) -> list[dict]:
    """Per condition: the energy and objective of the held design against the co-designed one, the
    penalty [%] of holding it, whether each solve passed (converged, every check), and the
    co-designed design."""
    table = []
    for row in data["rows"]:
        f, c = row["fixed"], row["codesign"]
        table.append({"condition": row["name"], "load_kg": row["load_kg"], "E_held": f["E_total"],
                      "E_codesigned": c["E_total"], "penalty_E_pct": 100 * (f["E_total"] / c["E_total"] - 1),
                      "objective_held": f["objective"], "objective_codesigned": c["objective"],
                      "penalty_objective_pct": 100 * (f["objective"] / c["objective"] - 1),
                      "T_held": f["T_total"], "T_codesigned": c["T_total"], "passed": f["passed"] and c["passed"],
                      "held_passed": f["passed"], "codesigned_passed": c["passed"],
                      "failed": _failures(f, "held") + _failures(c, "co-designed"),
                      "codesign_higher": c["objective"] > f["objective"] * (1 + 1e-6),
                      "k": c["k"], "n": c["n"]})
    return table


def _failures(rec: dict, which: str) -> list[str]:
    """What is wrong with one solve, in words: not converged, and each failed check with its size."""
    out = [] if rec["converged"] else [f"{which} not converged ({rec['status']})"]
    for check in rec["failed_checks"]:
        size = rec["violations"].get(check)
        out.append(f"{which} {check}" + ("" if size is None else f" {size:.2g}"))
    return out


def cost_s(data: dict) -> float:
    """The study's solver time [core-s]: IPOPT and the builds, summed over every solve."""
    return float(np.sum([row[s]["wall_s"] + row[s]["build_s"] for row in data["rows"]
                         for s in ("fixed", "codesign")]))
