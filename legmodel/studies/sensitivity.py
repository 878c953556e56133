"""What the paper leaves open, and how far each open reading moves the baseline's energy and time.

Our baseline (config 0) uses about half the paper's energy in half its time. Each ``Unknown`` is
a quantity the paper does not pin down, with our reading and one or two defensible alternatives.
Config 0 has no co-design, so one of its searches costs seconds on the coarse mesh: the map
solves it once per alternative (a tornado chart), then over a grid of two unknowns: the one that
moves E_total most and, of the others, the one that moves T_total most (a 2-D map, to be read
against the paper's point).

Every point is the whole search of ``search.run_pipeline`` on one mesh, from its own rigid-body
stage: nothing is warm-started from our reading, so no point inherits its basin.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path

import numpy as np

from ..model.configurations import configuration
from ..model.paper import TABLE_IV
from ..model.spec import RunSpec, digest
from ..ocp.verify import energies, verify
from ..results import cached_json, write_json
from ..runtime.parallel import run_map
from ..runtime.progress import ticker
from ..search import run_pipeline
from .protocol import Setting, Study
from .unknowns import UNKNOWNS, Unknown, apply, unknown

__all__ = ["Unknown", "UNKNOWNS", "unknown", "apply", "point_job", "sensitivity_map", "strongest", "MAP_SIZE",
           "planned_points", "PAPER_BASELINE", "baseline_spec", "axis", "grid_values", "reach", "findings", "good",
           "reading_label", "value_text", "grid_good", "run_points", "book_size", "from_setting", "STUDY"]

#: Points per axis of the 2-D map: the ends of each range and ours (5 took 150 core-s more than
#: the book's time allowed once the prediction was added).
MAP_SIZE = 3
#: The paper's config 0 (Table IV): E_total [J], T_total [s].
PAPER_BASELINE = (float(TABLE_IV["E_total"][0]), float(TABLE_IV["T_total"][0]))


def point_job(job: dict) -> dict:
    """One point of the map: the baseline's whole search with the job's readings (``changes``:
    unknown -> value; empty for ours), checked like every result; E_total [J] and T_total [s] as
    Table IV counts them (``verify.energies``)."""
    spec: RunSpec = job["spec"]
    for name, value in job["changes"].items():
        spec = apply(spec, name, value)
    t0 = time.perf_counter()
    res = run_pipeline(spec, progress=None)
    sol = res.final.solution
    e = energies(res.problem, sol)
    checks = verify(res.problem, sol)
    return {"changes": job["changes"], "objective": res.final.objective, "converged": res.converged,
            "status": res.final.status, "verified": bool(checks["passed"]), "failed_checks": checks["failed_checks"],
            "E_total": e["E_total"], "T_total": e["T_total"], "wall_s": time.perf_counter() - t0}


def baseline_spec(spec: RunSpec, segments: int) -> RunSpec:
    """Config 0 of ``spec`` searched on one mesh of ``segments`` per task."""
    return spec.replace(config=configuration(0, spec.config.params)).on_one_mesh(segments)


def good(p: dict) -> bool:
    """A point that converged and passed every check of the verification: the only kind a finding
    may rest on."""
    return bool(p["converged"] and p.get("verified", True))


def reading_label(unknowns: list[dict], name: str, value: object) -> str:
    """The words for ``name`` set to ``value`` (``unknowns`` as the map stores them)."""
    u = next(u for u in unknowns if u["name"] == name)
    return next(lab for lab, v in u["values"] if json.dumps(v) == json.dumps(value))


def value_text(value: object) -> str:
    """A reading's value, short: 0.25, literal, [-0.1, 0.4]."""
    if isinstance(value, float):
        return f"{value:.3g}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(f"{v:g}" for v in value) + "]"
    return str(value)


def _moves(points: list[dict], name: str) -> list[tuple[float, float]]:
    """(ln E, ln T) of each good alternative of ``name`` against ours."""
    ours = next(p for p in points if not p["changes"])
    return [(math.log(p["E_total"] / ours["E_total"]), math.log(p["T_total"] / ours["T_total"]))
            for p in points if list(p["changes"]) == [name] and good(p)]


def reach(data: dict, name: str) -> float:
    """How far the unknown ``name`` moves (E_total, T_total) from ours: the largest log distance of
    its good alternatives (0 if none)."""
    return max((math.hypot(*m) for m in _moves(data["points"], name)), default=0.0)


def strongest(points: list[dict]) -> list[str]:
    """The mappable unknowns (numbers, not rearrangements) that move E_total most, and then, of the
    others, the one that moves T_total most: a map whose two axes can reach in both directions."""
    mappable = [u.name for u in UNKNOWNS if u.scale is not None]
    move = {n: _moves(points, n) for n in mappable}
    first = max(mappable, key=lambda n: max((abs(e) for e, _ in move[n]), default=0.0), default=None)
    rest = [n for n in mappable if n != first]
    second = max(rest, key=lambda n: max((abs(t) for _, t in move[n]), default=0.0), default=None)
    return [n for n in (first, second) if n is not None]


def findings(data: dict, paper: bool = True) -> dict[str, str]:
    """The map's answers in sentences, from the good points only: ``single``, what moves E and T
    most; ``failed``, the searches that did not converge or failed a check (empty if none); ``map``,
    what the two unknowns span and (``paper``) how near they come to the paper's point."""
    ours = next(p for p in data["points"] if not p["changes"])
    alts = [p for p in data["points"] if p["changes"] and good(p)]
    out = {"single": "", "failed": "", "map": ""}

    def said(p: dict) -> str:
        (name, value), = p["changes"].items()
        label = next(u["label"] for u in data["unknowns"] if u["name"] == name)
        return f"the {label} set to “{reading_label(data['unknowns'], name, value)}”"

    def ratio(p: dict, q: str) -> float:
        return p[q] / ours[q]

    text = (f"Our reading gives config 0 E_total = {ours['E_total']:.4g} J and T_total = {ours['T_total']:.3g} s on "
            f"{data['segments']} segments per task. ")
    if alts:
        e, t = (max(alts, key=lambda p, q=q: abs(math.log(ratio(p, q)))) for q in ("E_total", "T_total"))
        both = [p for p in alts if ratio(p, "E_total") > 1.02 and ratio(p, "T_total") > 1.02]
        text += (f"Of the readings that converged and passed every check, E_total moves most with {said(e)} "
                 f"(x {ratio(e, 'E_total'):.2f}), T_total with {said(t)} (x {ratio(t, 'T_total'):.2f}). "
                 f"{len(both)} of {len(alts)} raise both by more than 2 %"
                 + (": " + "; ".join(f"{said(p)} (x {ratio(p, 'E_total'):.2f} and x {ratio(p, 'T_total'):.2f})"
                                     for p in both) if both else "")
                 + ". ")
        slow = max(ratio(p, "T_total") for p in alts)
        pt = data["paper"][1] / ours["T_total"]
        beyond = [p for p in alts if ratio(p, "T_total") >= pt]
        if not paper:
            text += f"None takes T_total beyond x {slow:.2f} of ours."
        elif beyond:
            text += (f"The paper's baseline takes x {pt:.2f} of our time; only "
                     + "; ".join(f"{said(p)} (x {ratio(p, 'T_total'):.2f})" for p in beyond)
                     + (" takes" if len(beyond) == 1 else " take") + " as long.")
        else:
            text += f"None takes T_total beyond x {slow:.2f} of ours; the paper's baseline is at x {pt:.2f}."
    out["single"] = text
    bad = [p for p in data["points"] + data["map"] if not good(p)]
    if bad:
        out["failed"] = (f"{len(bad)} of {len(data['points']) + len(data['map'])} searches did not converge or failed "
                         "a check; they are hatched or marked in the figures and left out of these sentences.")
    if len(data["pair"]) == 2:
        out["map"] = _map_sentence(data, paper)
    return out


def _map_sentence(data: dict, paper: bool) -> str:
    a, b = data["pair"]
    labels = {u["name"]: u["label"] for u in data["unknowns"]}
    E, T = grid_values(data, "E_total"), grid_values(data, "T_total")
    ok = grid_good(data)
    if not ok.any():
        return f"No cell of the map over {labels[a]} and {labels[b]} converged and passed every check."
    text = (f"Over the good cells of the map of {labels[a]} and {labels[b]}, E_total spans {E[ok].min():.4g}-"
            f"{E[ok].max():.4g} J and T_total {T[ok].min():.3g}-{T[ok].max():.3g} s.")
    if paper:
        pE, pT = data["paper"]
        d = np.where(ok, np.maximum(np.abs(np.log(E / pE)), np.abs(np.log(T / pT))), np.inf)
        i, j = np.unravel_index(int(np.argmin(d)), d.shape)
        text += (f" The one nearest the paper's ({pE:g} J, {pT:g} s) is {a} = {data['grid'][a][i]:.3g}, {b} = "
                 f"{data['grid'][b][j]:.3g}: {E[i, j]:.4g} J in {T[i, j]:.3g} s"
                 + (", within 10 % of both." if d[i, j] <= math.log(1.1) else
                    f", x {E[i, j] / pE:.2f} in energy and x {T[i, j] / pT:.2f} in time of the paper's."))
    return text


def axis(name: str, size: int) -> list[float]:
    """The map's values of one unknown: ``size`` from its lowest to its highest value (log or
    linearly spaced), with ours and the alternatives added where the spacing misses them."""
    u = unknown(name)
    exact = [float(v) for _, v in u.values] + [float(u.ours_value)]
    lo, hi = min(exact), max(exact)
    grid = list(np.geomspace(lo, hi, size) if u.scale == "log" else np.linspace(lo, hi, size))
    for x in exact:  # exactly, replacing a value within 1e-9 of it
        grid = [g for g in grid if abs(g - x) > 1e-9 * max(1.0, abs(x))] + [x]
    return sorted(float(v) for v in grid)


def _key(changes: dict) -> str:
    """A point's readings without those equal to ours: the same point whichever study solved it."""
    return json.dumps({k: v for k, v in changes.items() if v != unknown(k).ours_value}, sort_keys=True)


def grid_values(data: dict, quantity: str) -> np.ndarray:
    """``quantity`` (E_total, T_total, objective, converged, verified) over the 2-D map, rows the
    first of the pair: cells from the map's own solves or, where a cell is a single reading (or
    ours), from that point."""
    a, b = data["pair"]
    found = {_key(p["changes"]): p for p in data["points"] + data["map"]}
    return np.array([[float(found[_key({a: x, b: y})][quantity]) for y in data["grid"][b]] for x in data["grid"][a]])


def grid_good(data: dict) -> np.ndarray:
    """Which cells of the 2-D map are ``good`` (converged and verified), as ``grid_values`` lays them out."""
    return grid_values(data, "converged").astype(bool) & grid_values(data, "verified").astype(bool)


def planned_points(size: int = MAP_SIZE) -> int:
    """Solves of one map, estimated: ours, every alternative, and the 2-D grid less the cells already
    solved (ours and, for a pair with two alternatives each, their four)."""
    return 1 + sum(len(u.values) for u in UNKNOWNS) + max(size * size - 5, 0)


def run_points(jobs: list[dict], pool: Executor | object | None, progress: Callable[[str], None] | None,
               what: str) -> list[dict]:
    """``point_job`` mapped over ``jobs`` on ``pool``, a line per finished point labelled ``what``."""
    tick = ticker(len(jobs))
    line = None
    if progress:
        def line(r: dict) -> None:
            change = ", ".join(f"{k} = {value_text(v)}" for k, v in r["changes"].items()) or "our readings"
            flag = "" if good(r) else f" NOT GOOD ({r['status']}; failed: {', '.join(r['failed_checks']) or '-'})"
            progress(f"  {tick()}{what}, {change}: E_total {r['E_total']:.1f} J, T_total {r['T_total']:.2f} s "
                     f"({r['wall_s']:.0f} s){flag}")
    return run_map(point_job, jobs, pool, line)


def sensitivity_map(spec: RunSpec, out: str | Path, segments: int = 10, size: int = MAP_SIZE,
                    pool: Executor | object | None = None, progress: Callable[[str], None] | None = print,
                    use_cache: bool = True) -> dict:
    """The tornado points and the 2-D map of the two strongest unknowns (cached in the JSON file ``out``)."""
    base = baseline_spec(spec, segments)
    definition = [dataclasses.asdict(u) for u in UNKNOWNS]
    solved = [{k: d[k] for k in ("name", "values", "scale", "ours_value")} for d in definition]
    for d in solved:  # the words of a reading are not what was solved
        d["values"] = [v for _, v in d["values"]]
    key = digest([base.key(), solved, size, "tornado, then the strongest two on a grid"])
    out = Path(out)
    if use_cache and (cached := cached_json(out, key)) is not None:
        return {**cached, "unknowns": definition}  # today's words for the same solves
    t0 = time.perf_counter()
    jobs = [{"spec": base, "changes": {}}] + [{"spec": base, "changes": {u.name: v}} for u in UNKNOWNS
                                              for _, v in u.values]
    if progress:
        progress(f"sensitivity of config 0: {len(jobs)} searches on {segments} segments per task, one per reading")
    points = run_points(jobs, pool, progress, "reading")
    pair = strongest(points)
    grid = {n: axis(n, size) for n in pair}
    done = {_key(p["changes"]) for p in points}
    cells = [{pair[0]: a, pair[1]: b} for a in grid[pair[0]] for b in grid[pair[1]]] if len(pair) == 2 else []
    cells = [c for c in cells if _key(c) not in done]
    if progress and cells:
        progress(f"sensitivity of config 0: the strongest two, {pair[0]} and {pair[1]}, on a {size} x {size} grid")
    mapped = run_points([{"spec": base, "changes": c} for c in cells], pool, progress, "map")
    data = {"key": key, "segments": segments, "size": size, "tasks": base.tasks.name, "unknowns": definition,
            "points": points, "pair": pair, "grid": grid, "map": mapped, "wall_s": time.perf_counter() - t0,
            "cpu_s": float(sum(p["wall_s"] for p in points + mapped)), "paper": list(PAPER_BASELINE)}
    write_json(data, out)
    return data


def book_size(setting: Setting) -> int:
    """Points per axis of the book's map: ``map_size`` if given, else ``MAP_SIZE`` (3)."""
    return setting.params.get("map_size") or MAP_SIZE


def from_setting(setting: Setting, pool: Executor | object | None, progress: Callable[[str], None] | None,
                 inputs: dict) -> dict:
    """Config 0's sensitivity to the paper's unknowns on the studies' mesh, cached beside the results."""
    return sensitivity_map(setting.baseline, Path(setting.folder) / "sensitivity.json", segments=setting.mesh,
                           size=book_size(setting), pool=pool, progress=progress)


STUDY = Study("sensitivity", "the sensitivity of the baseline to the paper's unknowns", from_setting,
              plan=lambda setting: planned_points(book_size(setting)), cost=lambda data: data["cpu_s"],
              notebook="fidelity", parameters={"map_size": (None, (int, type(None)))})
