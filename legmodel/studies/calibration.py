"""A reconstruction fitted to the paper's baseline alone (config 0's E_total and T_total).

Two unknowns are fitted, chosen from the sensitivity map: the depth of the reconstructed squats
(our tasks' strongest unknown on energy) and the time weight w_time (what sets the pace: the
strongest on time; the paper prints w_time = 1 but not what it multiplied). Nothing else is
tuned, and no other configuration enters the fit, so that configs 1-4 solved on a fitted problem
that meets the target would predict the paper's Tables III and IV from numbers the fit never saw.

The fit is a secant (Broyden) iteration on r(x) = (ln E_total - ln E*, ln T_total - ln T*) over
x = (depth, ln w_time); depth is bounded by the joint limits and holdability of the deepest
waypoint. It runs under one of ``READINGS`` of the problem: ours, started from a log-linear fit
over the map's good cells, or eq. (24) summed over the points, which the map does not cover,
started from four probes. Every evaluation is a whole search of config 0
(``sensitivity.point_job``), and every one is recorded; only evaluations that converged and passed
every check (``sensitivity.good``) can end the fit or be its answer.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..model.spec import RunSpec, digest
from ..model.tasks import TaskError
from ..ocp.verify import check_names
from ..results import cached_json, write_json
from .protocol import Setting, Study
from .sensitivity import PAPER_BASELINE, baseline_spec, good, grid_good, grid_values, run_points
from .unknowns import apply

__all__ = ["FIT", "depth_bound", "calibrate", "TRUST", "MAX_EVALS", "TARGET_WITHIN", "verdict", "evaluations",
           "start_from_map", "READINGS", "probe_design", "PROBES", "READING_WORDS", "PROGRESS", "OFF_MAP_STARTS",
           "book_steps", "planned", "from_setting", "STUDY"]

#: The issue's target: config 0 within this relative distance of the paper's E_total and T_total.
TARGET_WITHIN = 0.10

#: The fitted unknowns, in the order of x.
FIT = ("depth", "w_time")
#: A round must bring the largest residual this much nearer, or the fit stops.
PROGRESS = 0.01
#: The largest step of one round in (depth, ln w_time): a secant through two basins can point
#: anywhere (measured: a step to w_time = 1e5 from 4600).
TRUST = np.array([0.1, math.log(2.0)])
#: Evaluations (searches of config 0) at most, besides the start (two per round of the iteration).
MAX_EVALS = 8
#: The problem's readings a fit is tried under, as changes of the sensitivity map: ours, and the
#: path cost of eq. (24) summed over the collocation points.
READINGS: dict[str, dict] = {"integral": {}, "sum": {"path_cost": "sum"}}
#: Probes that start the fit of a reading the map does not cover (``probe_design``).
PROBES = 4
#: Starts of each search of such a fit: one, the paper's own pipeline (``search.start_plan``); the
#: map's searches have the reproduction's, which its fit keeps.
OFF_MAP_STARTS = 1


def depth_bound(spec: RunSpec, hi: float = 2.0) -> float:
    """The largest depth scale (to 1e-3) whose waypoints the task checks accept."""
    lo = 1.0
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        try:
            apply(spec, "depth", mid)
            lo = mid
        except TaskError:
            hi = mid
    return math.floor(lo * 1000) / 1000


def _x(changes: dict) -> np.ndarray:
    return np.array([float(changes["depth"]), math.log(float(changes["w_time"]))])


def _changes(x: np.ndarray, reading: dict | None = None) -> dict:
    return {**(reading or {}), "depth": round(float(x[0]), 4), "w_time": round(float(math.exp(x[1])), 4)}


def _residual(point: dict, target: tuple[float, float]) -> np.ndarray:
    return np.array([math.log(point["E_total"] / target[0]), math.log(point["T_total"] / target[1])])


def _loglinear(x: np.ndarray, E: np.ndarray, T: np.ndarray, target: tuple[float, float]) -> tuple:
    """ln E and ln T fitted linear in x = (depth, ln w_time) by least squares: the point where the
    fit meets ``target``, and its slopes (rows ln E, ln T)."""
    A = np.column_stack([np.ones(len(x)), x])
    coef = np.linalg.lstsq(A, np.column_stack([np.log(E), np.log(T)]), rcond=None)[0]
    J = coef[1:].T
    return np.linalg.solve(J, np.log(np.asarray(target)) - coef[0]), J


def start_from_map(sens: dict, target: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """A first guess and the slopes of r, from a log-linear fit over the map's converged and
    verified cells. A fit over every cell rather than differences between neighbours: one cell in
    another basin (a motion that stands still) would otherwise set the slopes."""
    if list(sens["pair"]) != list(FIT):
        raise ValueError(f"the calibration needs a map over {FIT}, this one is over {sens['pair']}")
    ok = grid_good(sens)
    a, b = np.meshgrid(np.asarray(sens["grid"]["depth"]), np.log(np.asarray(sens["grid"]["w_time"])), indexing="ij")
    return _loglinear(np.column_stack([a[ok], b[ok]]), grid_values(sens, "E_total")[ok],
                      grid_values(sens, "T_total")[ok], target)


def probe_design(sens: dict, name: str, depth_max: float, target: tuple[float, float]) -> list[dict]:
    """Four probes for a reading the map did not cover: depth 1 and 80 % of the way to its bound,
    against two time weights. A summed path cost is much larger than the integral, so w_time = 1
    leaves time nearly free; the probes take w_time where the time cost at the paper's T_total equals
    the path cost of the reading's own point (its objective less its time cost), and four times that."""
    reading = READINGS[name]
    p = next(q for q in sens["points"] if q["changes"] == reading)
    w_ref = max((p["objective"] - p["T_total"]) / target[1], 1.0)
    depths = (1.0, round(1.0 + 0.8 * (depth_max - 1.0), 3))
    return [{**reading, "depth": d, "w_time": round(w, 4)} for d in depths for w in (w_ref, 4 * w_ref)]


def calibrate(spec: RunSpec, sens: dict, out: str | Path, segments: int = 10,
              target: tuple[float, float] = PAPER_BASELINE, progress: Callable[[str], None] | None = print,
              use_cache: bool = True, max_evals: int = MAX_EVALS, reading: str = "integral",
              pool: object | None = None) -> dict:
    """Fit (depth, w_time) so that config 0 reaches ``target`` (E_total [J], T_total [s]) in at most
    ``max_evals`` steps after the start, under one of ``READINGS``; cached in the JSON file ``out``.
    ``sens`` is the sensitivity map: it starts the fit of our reading, and its point of any other
    reading sets that reading's probes (run on ``pool``)."""
    if reading not in READINGS:
        raise ValueError(f"reading {reading!r}: choose one of {', '.join(READINGS)}")
    base = baseline_spec(spec, segments)
    if READINGS[reading]:  # off the map: the pipeline of Fig. 5 alone, as the prediction searches
        base = base.on_one_mesh(segments, OFF_MAP_STARTS)
    key = digest([base.key(), sens["key"], list(target), TARGET_WITHIN, TRUST.tolist(), PROGRESS, max_evals, reading,
                  "broyden on (depth, ln w_time), two per round"])
    out = Path(out)
    if use_cache and (cached := cached_json(out, key)) is not None:
        return cached
    t0 = time.perf_counter()
    upper = depth_bound(base)
    probes, last = [], None
    try:
        if READINGS[reading]:
            jobs = [{"spec": base, "changes": c} for c in probe_design(sens, reading, upper, target)]
            probes = run_points(jobs, pool, progress, f"calibration ({reading}), probe")
            ok = [p for p in probes if good(p)]
            if len(ok) < 3:
                raise ValueError("fewer than three probes converged and verified")
            x, J0 = _loglinear(np.array([_x(p["changes"]) for p in ok]), np.array([p["E_total"] for p in ok]),
                               np.array([p["T_total"] for p in ok]), target)
            last = min(ok, key=lambda p: np.abs(_residual(p, target)).max())
        else:
            x, J0 = start_from_map(sens, target)
            ours = next(p for p in sens["points"] if not p["changes"])
            last = {**ours, "changes": {"depth": 1.0, "w_time": 1.0}} if good(ours) else None  # a step backs off to it
        evals = _iterate(base, READINGS[reading], x, J0, last, upper, target, max_evals, progress, pool, reading)
    except (ValueError, np.linalg.LinAlgError) as err:  # no start: the probes or the map's cells say why
        if progress:
            progress(f"calibration ({reading}): no start for the fit ({err}); reported without one")
        evals = []
    if not probes + evals:  # ours, so that the record has a point to show
        probes = [{**p, "changes": {"depth": 1.0, "w_time": 1.0}} for p in sens["points"] if not p["changes"]]
    tried = probes + evals
    ok = [p for p in tried if good(p)]
    best = min(ok or tried, key=lambda p: float(np.abs(_residual(p, target)).max()))
    data = {"key": key, "fit": list(FIT), "reading": reading, "fixed": READINGS[reading], "target": list(target),
            "segments": segments, "T_max": base.settings.T_max, "depth_bound": upper, "probes": probes,
            "evaluations": evals, "best": best,
            "best_good": good(best), "within": float(np.exp(np.abs(_residual(best, target)).max()) - 1),
            "wall_s": time.perf_counter() - t0}
    write_json(data, out)
    return data


def _iterate(base: RunSpec, reading: dict, x: np.ndarray, J0: np.ndarray, last: dict | None, upper: float,
             target: tuple[float, float], max_evals: int, progress: Callable[[str], None] | None,
             pool: object | None, name: str) -> list[dict]:
    """The secant iteration from ``x``, each evaluation a search of config 0 under ``reading``.
    Every round tries the step from ``last`` (the last good point) and half of it, side by side on
    the pool: the coarse mesh's optimum can jump to another basin between neighbouring weights, and
    the shorter step often stays in the good one. A round whose points all fail backs off to a
    quarter of the step; one that brings the fit no nearer ends it."""
    lo, hi = np.array([0.5, math.log(1e-3)]), np.array([upper, math.log(1e5)])
    J, evals = J0, []
    while len(evals) < max_evals + 1:
        tries = [np.clip(x, lo, hi)] if last is None else [np.clip(x, lo, hi), np.clip(0.5 * (x + _x(last["changes"])),
                                                                                       lo, hi)]
        changes = list({json.dumps(_changes(t, reading), sort_keys=True): _changes(t, reading) for t in tries}.values())
        pts = run_points([{"spec": base, "changes": c} for c in changes[:max_evals + 1 - len(evals)]], pool,
                         progress, f"calibration ({name}) {len(evals)}")
        evals += pts
        ok = [p for p in pts if good(p)]
        if not ok:
            if last is None:
                break
            x = _x(last["changes"]) + 0.25 * (x - _x(last["changes"]))
            continue
        p = min(ok, key=lambda q: float(np.abs(_residual(q, target)).max()))
        r = _residual(p, target)
        if np.all(np.abs(r) <= math.log(1 + TARGET_WITHIN)):
            break  # each evaluation is a search, and closer than this the basins' noise decides
        if last is not None and np.abs(r).max() > np.abs(_residual(last, target)).max() - math.log(1 + PROGRESS):
            break  # no nearer than the last good point: at a bound, or the slopes no longer lead anywhere
        if last is not None:
            J = _broyden(J, J0, _x(p["changes"]) - _x(last["changes"]), r - _residual(last, target))
        last = p
        step = np.clip(_step(J, r, _x(p["changes"]), lo, hi), -TRUST, TRUST)
        x = np.clip(_x(p["changes"]) + step, lo, hi)
        if _changes(x) == {k: p["changes"][k] for k in FIT}:
            break  # at a bound, or the step is below the rounding: nothing new to try
    return evals


def _broyden(J: np.ndarray, J0: np.ndarray, dx: np.ndarray, dr: np.ndarray) -> np.ndarray:
    """Broyden's update of the slopes; a jump between basins can flip a slope, so an update that
    changes the sign of a diagonal slope (deeper costs more energy, a smaller time weight takes
    longer) is dropped for the map's slopes."""
    if not np.dot(dx, dx) > 0:
        return J
    new = J + np.outer(dr - J @ dx, dx) / np.dot(dx, dx)
    return new if np.all(np.sign(np.diag(new)) == np.sign(np.diag(J0))) else J0


def _step(J: np.ndarray, r: np.ndarray, x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The Newton step on the slopes, with a coordinate that sits at a bound and would leave it held
    there and the other solved alone (least squares)."""
    step = np.linalg.lstsq(J, -r, rcond=None)[0]
    held = ((x >= hi - 1e-12) & (step > 0)) | ((x <= lo + 1e-12) & (step < 0))
    if held.any() and not held.all():
        free = ~held
        step = np.zeros_like(step)
        step[free] = np.linalg.lstsq(J[:, free], -r, rcond=None)[0]
    return step


def evaluations(cal: dict) -> list[dict]:
    """Every search of the fit as a table row, its probes first: the two fitted values, config 0's
    E_total and T_total, their distance from the target, and whether it converged and verified."""
    E0, T0 = cal["target"]
    tried = [(f"probe {i + 1}", p) for i, p in enumerate(cal.get("probes", []))]
    tried += [(str(k), p) for k, p in enumerate(cal["evaluations"])]
    return [{"evaluation": name, "depth": p["changes"]["depth"], "w_time": p["changes"]["w_time"],
             "E_total [J]": p["E_total"], "T_total [s]": p["T_total"], "E vs paper [%]": 100 * (p["E_total"] / E0 - 1),
             "T vs paper [%]": 100 * (p["T_total"] / T0 - 1), "converged": "✓" if p["converged"] else "✗",
             "verified": "✓" if p["verified"] else "✗ " + check_names(p["failed_checks"])}
            for name, p in tried]


#: The readings in words, for sentences.
READING_WORDS = {"integral": "our reading of eq. (24), an integral over time",
                 "sum": "eq. (24) summed over the collocation points"}


#: A search ends at the time bound when its T_total is this share of T_max or more.
AT_T_MAX = 0.995


def verdict(cal: dict) -> str:
    """One paragraph from the numbers: the best fit, whether it meets the target, and (only where
    the evaluations show it) what bounds it."""
    best, (E0, T0) = cal["best"], cal["target"]
    c = best["changes"]
    n = len(cal["evaluations"]) + len(cal.get("probes", []))
    text = (f"Under {READING_WORDS[cal.get('reading', 'integral')]}, the best of {n} searches holds depth "
            f"x {c['depth']:g} and w_time = "
            f"{c['w_time']:g}: config 0 uses {best['E_total']:.4g} J ({100 * (best['E_total'] / E0 - 1):+.0f} % "
            f"against {E0:g} J) in {best['T_total']:.3g} s ({100 * (best['T_total'] / T0 - 1):+.0f} % against "
            f"{T0:g} s), on {cal['segments']} segments per task. ")
    if not good(best):
        return text + ("No evaluation converged and passed every check, so the fit has no answer: "
                       + (check_names(best["failed_checks"]) or best["status"]) + ".")
    if cal["within"] <= TARGET_WITHIN:
        return text + f"That is within {100 * TARGET_WITHIN:.0f} % of both: the fit meets the target."
    text += f"That misses the {100 * TARGET_WITHIN:.0f} % target. "
    ok = [p for p in cal.get("probes", []) + cal["evaluations"] if good(p)]
    deepest = max(ok, key=lambda p: p["changes"]["depth"])
    if best["E_total"] < E0 * (1 - TARGET_WITHIN) and abs(deepest["changes"]["depth"] - cal["depth_bound"]) < 1e-3:
        text += (f"At the depth bound (x {cal['depth_bound']:g}: the deepest waypoint at the ankle's joint limit or "
                 f"no longer holdable) config 0 used {deepest['E_total']:.4g} J, so deeper squats cannot supply the "
                 "missing energy. ")
    slowest = max(ok, key=lambda p: p["T_total"])
    smallest = min(ok, key=lambda p: p["changes"]["w_time"])
    t_max = cal.get("T_max")
    at_bound = [p for p in ok if t_max and p["T_total"] >= AT_T_MAX * t_max]
    if best["T_total"] < T0 * (1 - TARGET_WITHIN) and at_bound and t_max < T0:
        text += (f"{len(at_bound)} of the {len(ok)} good searches end at T_total = {t_max:g} s, the bound T_max of "
                 f"eq. (42) in this build, below the paper's {T0:g} s: the bound, not the cost, stops the motion "
                 "there, so these searches cannot tell how slowly it would go.")
    elif best["T_total"] < T0 * (1 - TARGET_WITHIN) and slowest["T_total"] < T0:
        text += (f"The slowest good motion took {slowest['T_total']:.3g} s "
                 f"(w_time = {slowest['changes']['w_time']:g}), below the bound T_max"
                 + (f" = {t_max:g} s" if t_max else "") + f", and the smallest time weight tried, "
                 f"{smallest['changes']['w_time']:g}, gave {smallest['T_total']:.3g} s: even there the motion does "
                 f"not slow to {T0:g} s. Plausibly a slower motion holds the load longer and pays more copper loss; "
                 "then something else must make slow motions cheaper in the paper's problem.")
    return text.rstrip()


def book_steps(setting: Setting, reading: str = "sum") -> int:
    """Searches of a fit after its first in the book: ``MAX_EVALS`` (8) for the summed cost; one
    round for ours, whose limits the map already shows (the fit only confirms them beyond its grid);
    1 in the quick book, whose short tasks cannot be compared with the paper's numbers anyway."""
    return 1 if setting.quick or reading == "integral" else MAX_EVALS


def planned(setting: Setting) -> int:
    """The fits' searches at most: each reading's start and steps, and the probes of the readings
    the map does not cover."""
    probes = PROBES * sum(1 for r in READINGS.values() if r)
    return sum(book_steps(setting, name) + 1 for name in READINGS) + probes


def from_setting(setting: Setting, pool: object | None, progress: Callable[[str], None] | None,
                 inputs: dict) -> dict | None:
    """Config 0 fitted to the paper's under each of ``READINGS`` (reading -> fit), from the
    sensitivity map among ``inputs``, cached beside the results; None when the map is not over the
    fitted pair or config 0 is not shown."""
    if 0 not in setting.configs:
        return None
    sens = inputs["sensitivity"]
    if list(sens["pair"]) != list(FIT):
        if progress:
            progress(f"calibration: the map is over {sens['pair']}, not {list(FIT)}: no fit")
        return None
    return {name: calibrate(setting.baseline, sens, Path(setting.folder) / f"calibration-{name}.json",
                            segments=setting.mesh, progress=progress, max_evals=book_steps(setting, name),
                            reading=name, pool=pool)
            for name in READINGS}


STUDY = Study("calibration", "the baseline fitted to the paper's", from_setting, plan=planned,
              after=("sensitivity",), notebook="fidelity")
