"""A reconstruction fitted to the paper's baseline alone (config 0's E_total and T_total).

Two unknowns are fitted, chosen from the sensitivity map: the depth of the reconstructed squats
(our tasks' strongest unknown on energy) and the time weight w_time (what sets the pace: the
strongest on time; the paper prints w_time = 1 but not what it multiplied). Nothing else is
tuned, and no other configuration enters the fit, so that configs 1-4 solved on a fitted problem
that meets the target would predict the paper's Tables III and IV from numbers the fit never saw.

The fit is a secant (Broyden) iteration on r(x) = (ln E_total - ln E*, ln T_total - ln T*) over
x = (depth, ln w_time), started from a log-linear fit over the map's good cells; depth is bounded
by the joint limits and holdability of the deepest waypoint. Every evaluation is a whole search of
config 0 (``sensitivity.point_job``), and every one is recorded; only evaluations that converged
and passed every check (``sensitivity.good``) can end the fit or be its answer.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .progress import ticker
from .results import write_json
from .sensitivity import PAPER_BASELINE, apply, baseline_spec, good, grid_good, grid_values, point_job
from .spec import RunSpec, digest
from .tasks import TaskError

__all__ = ["FIT", "depth_bound", "calibrate", "TOL", "MAX_EVALS", "TARGET_WITHIN",
           "verdict", "evaluations", "start_from_map"]

#: The issue's target: config 0 within this relative distance of the paper's E_total and T_total.
TARGET_WITHIN = 0.10

#: The fitted unknowns, in the order of x.
FIT = ("depth", "w_time")
#: Stop when both E_total and T_total are within this relative distance of the target.
TOL = 0.02
#: Evaluations (searches of config 0) at most, besides the start.
MAX_EVALS = 8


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


def _changes(x: np.ndarray) -> dict:
    return {"depth": round(float(x[0]), 4), "w_time": round(float(math.exp(x[1])), 4)}


def _residual(point: dict, target: tuple[float, float]) -> np.ndarray:
    return np.array([math.log(point["E_total"] / target[0]), math.log(point["T_total"] / target[1])])


def start_from_map(sens: dict, target: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """A first guess and the slopes of r, from a log-linear fit over the map's converged and
    verified cells (ln E and ln T linear in depth and ln w_time). A fit over every cell rather than
    differences between neighbours: one cell in another basin (a motion that stands still) would
    otherwise set the slopes."""
    if list(sens["pair"]) != list(FIT):
        raise ValueError(f"the calibration needs a map over {FIT}, this one is over {sens['pair']}")
    E, T = grid_values(sens, "E_total"), grid_values(sens, "T_total")
    ok = grid_good(sens)
    a, b = np.meshgrid(np.asarray(sens["grid"]["depth"]), np.log(np.asarray(sens["grid"]["w_time"])), indexing="ij")
    A = np.column_stack([np.ones(ok.sum()), a[ok], b[ok]])
    coef = np.linalg.lstsq(A, np.column_stack([np.log(E[ok]), np.log(T[ok])]), rcond=None)[0]
    J = coef[1:].T  # rows ln E, ln T; columns depth, ln w_time
    x = np.linalg.solve(J, np.log(np.asarray(target)) - coef[0])
    return x, J


def calibrate(spec: RunSpec, sens: dict, out: str | Path, segments: int = 10,
              target: tuple[float, float] = PAPER_BASELINE, progress: Callable[[str], None] | None = print,
              use_cache: bool = True, max_evals: int = MAX_EVALS) -> dict:
    """Fit (depth, w_time) so that config 0 reaches ``target`` (E_total [J], T_total [s]) in at most
    ``max_evals`` steps after the start; cached in the JSON file ``out``. ``sens`` is the
    sensitivity map over the same pair."""
    base = baseline_spec(spec, segments)
    key = digest([base.key(), sens["key"], list(target), TOL, max_evals, "broyden on (depth, ln w_time)"])
    out = Path(out)
    if use_cache and out.exists():
        cached = json.loads(out.read_text())
        if cached.get("key") == key:
            return cached
    t0 = time.perf_counter()
    x, J0 = start_from_map(sens, target)
    J = J0
    upper = depth_bound(base)
    lo, hi = np.array([0.5, math.log(1e-3)]), np.array([upper, math.log(1e3)])
    evals = []
    tick = ticker(max_evals + 1)
    ours = next(p for p in sens["points"] if not p["changes"])
    last = {**ours, "changes": {"depth": 1.0, "w_time": 1.0}} if good(ours) else None  # where a step backs off to
    for k in range(max_evals + 1):
        changes = _changes(np.clip(x, lo, hi))
        p = point_job({"spec": base, "changes": changes})
        evals.append(p)
        r = _residual(p, target)
        if progress:
            progress(f"  {tick()}calibration {k}: depth {changes['depth']:.4g}, w_time {changes['w_time']:.4g} "
                     f"-> E_total {p['E_total']:.4g} J, T_total {p['T_total']:.3g} s ({p['wall_s']:.0f} s)"
                     + ("" if good(p) else f" NOT GOOD ({p['status']}; failed: {', '.join(p['failed_checks'])})"))
        if not good(p):  # back half-way towards the last good point
            if last is None:
                break
            x = 0.5 * (_x(changes) + _x(last["changes"]))
            continue
        if np.all(np.abs(r) <= math.log(1 + TOL)):
            break
        if last is not None:
            J = _broyden(J, J0, _x(changes) - _x(last["changes"]), r - _residual(last, target))
        last = p
        x = np.clip(_x(changes) + _step(J, r, _x(changes), lo, hi), lo, hi)
        if np.isclose(_changes(x)["depth"], changes["depth"]) and np.isclose(_changes(x)["w_time"],
                                                                               changes["w_time"]):
            break  # at a bound, or the step is below the rounding: nothing new to try
    ok = [p for p in evals if good(p)]
    best = min(ok or evals, key=lambda p: float(np.abs(_residual(p, target)).max()))
    data = {"key": key, "fit": list(FIT), "target": list(target), "segments": segments, "depth_bound": upper,
            "evaluations": evals, "best": best, "best_good": good(best),
            "within": float(np.exp(np.abs(_residual(best, target)).max()) - 1), "wall_s": time.perf_counter() - t0}
    write_json(data, out)
    return data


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
    """Every evaluation of the fit as a table row: the two fitted values, config 0's E_total and
    T_total, their distance from the target, and whether the search converged and verified."""
    E0, T0 = cal["target"]
    return [{"evaluation": k, "depth": p["changes"]["depth"], "w_time": p["changes"]["w_time"],
             "E_total [J]": p["E_total"], "T_total [s]": p["T_total"], "E vs paper [%]": 100 * (p["E_total"] / E0 - 1),
             "T vs paper [%]": 100 * (p["T_total"] / T0 - 1), "converged": "✓" if p["converged"] else "✗",
             "verified": "✓" if p["verified"] else "✗ " + ", ".join(p["failed_checks"])}
            for k, p in enumerate(cal["evaluations"])]


def verdict(cal: dict) -> str:
    """One paragraph from the numbers: the best fit, whether it meets the target, and (only where
    the evaluations show it) what bounds it."""
    best, (E0, T0) = cal["best"], cal["target"]
    c = best["changes"]
    text = (f"The best of {len(cal['evaluations'])} evaluations holds depth x {c['depth']:g} and w_time = "
            f"{c['w_time']:g}: config 0 uses {best['E_total']:.4g} J ({100 * (best['E_total'] / E0 - 1):+.0f} % "
            f"against {E0:g} J) in {best['T_total']:.3g} s ({100 * (best['T_total'] / T0 - 1):+.0f} % against "
            f"{T0:g} s), on {cal['segments']} segments per task. ")
    if not good(best):
        return text + ("No evaluation converged and passed every check, so the fit has no answer: "
                       + ", ".join(best["failed_checks"] or [best["status"]]) + ".")
    if cal["within"] <= TARGET_WITHIN:
        return text + f"That is within {100 * TARGET_WITHIN:.0f} % of both: the fit meets the target."
    text += f"That misses the {100 * TARGET_WITHIN:.0f} % target. "
    ok = [p for p in cal["evaluations"] if good(p)]
    deepest = max(ok, key=lambda p: p["changes"]["depth"])
    if best["E_total"] < E0 * (1 - TARGET_WITHIN) and abs(deepest["changes"]["depth"] - cal["depth_bound"]) < 1e-3:
        text += (f"At the depth bound (x {cal['depth_bound']:g}: the deepest waypoint at the ankle's joint limit or "
                 f"no longer holdable) config 0 used {deepest['E_total']:.4g} J, so deeper squats cannot supply the "
                 "missing energy. ")
    slowest = max(ok, key=lambda p: p["T_total"])
    smallest = min(ok, key=lambda p: p["changes"]["w_time"])
    if best["T_total"] < T0 * (1 - TARGET_WITHIN) and slowest["T_total"] < T0:
        text += (f"The slowest good motion took {slowest['T_total']:.3g} s "
                 f"(w_time = {slowest['changes']['w_time']:g}), and the smallest time weight tried, "
                 f"{smallest['changes']['w_time']:g}, gave {smallest['T_total']:.3g} s: with time almost free the "
                 f"motion still does not slow to {T0:g} s. Plausibly a slower motion holds the load longer and pays "
                 "more copper loss; then something else must make slow motions cheaper in the paper's problem (how "
                 "its cost was summed over time is one suspect).")
    return text.rstrip()
