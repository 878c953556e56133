"""The paper's tasks recovered from its own tables (issue 36): the task family's parameters
(``model.task_family``) that bring the co-designed results closest to Tables III and IV.

x = (depth, ankle lead, ln w_time) on one base sequence under one reading of eq. (24); every
evaluation is the reproduction's whole search (``reproduce_groups``: stages (a)-(c), the starts,
the nesting certificate) of the training configurations on the coarse mesh, and its loss the mean
square of the log-ratios ours / paper's: E_total and T_total per configuration (Table IV) and each
co-designed k, and n where the paper prints one (Table III). A mesh-free derivative-free optimiser
(scipy's Nelder-Mead) moves x: each evaluation is a search, so its noise (a basin changing between
neighbouring x) is not differentiable. Every evaluation is kept in ``DIR/points/`` (a rerun loads
what is done and the optimiser, deterministic, walks the same way again) and listed in
``DIR/fit.json`` after each; the best evaluation whose results all converged and passed every check
is the answer, written as the task file ``DIR/tasks-fit.json`` with its reading and provenance.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from pathlib import Path

import numpy as np

from ..model.paper import TABLE_III, TABLE_IV
from ..model.params import ProblemSettings
from ..model.spec import Strategy, digest
from ..model.task_family import BASES, PATH_COSTS, TaskFamily, lead_of, member
from ..model.tasks import TaskError, load_tasks

__all__ = ["LOWER", "UPPER", "STEP", "CLIP", "PENALTY", "FitPlan", "start", "family_of", "loss_terms", "loss",
           "evaluate", "fit", "fitted_file"]

#: Bounds of x = (depth, ankle lead [rad/rad], ln w_time [ln 1/s]). Ankle-led's lead is 0.88; within
#: the box the ankle's limit (-1.047 rad) couples the two first (on the paper's base, lead x depth
#: <= 0.62): a member past it is not evaluated (PENALTY).
LOWER = np.array([0.5, 0.2, math.log(1e-2)])
UPPER = np.array([1.6, 1.2, math.log(1e5)])
#: The first simplex's steps from the start.
STEP = np.array([0.1, 0.2, math.log(4.0)])
#: A log-ratio counts at most this much (a factor of 100): a muscle switched off (k near 0) is a
#: miss, not an infinite one.
CLIP = math.log(100.0)
#: The loss of an evaluation that cannot be used: a pose not holdable, or a search not converged.
PENALTY = 100.0


@dataclasses.dataclass(frozen=True)
class FitPlan:
    """The fit's size: the ``train`` configurations, solved on ``base``'s family under ``path_cost``,
    each searched on ``segments`` per task from ``starts`` starts, for at most ``evals`` evaluations."""

    train: tuple[int, ...] = (0, 1, 2, 3, 4)
    base: str = "paper"
    path_cost: str = "sum"
    segments: int = 10
    starts: int = 1
    evals: int = 30

    def __post_init__(self) -> None:
        if not self.train or any(c not in range(5) for c in self.train) or len(set(self.train)) != len(self.train):
            raise ValueError(f"fit-tasks: train = {','.join(map(str, self.train))}: give distinct configurations "
                             "among 0-4")
        if self.base not in BASES:
            raise ValueError(f"fit-tasks: base = {self.base!r}: choose one of {', '.join(BASES)}")
        if self.path_cost not in PATH_COSTS:
            raise ValueError(f"fit-tasks: path_cost = {self.path_cost!r}: choose one of {', '.join(PATH_COSTS)}")
        for name, least in (("segments", 2), ("starts", 1), ("evals", 1)):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < least:
                raise ValueError(f"fit-tasks: {name} = {v!r}: must be a whole number >= {least}")

    def key(self) -> dict:
        """What the fit's evaluations depend on, besides the code (as ``fit.json`` stores it)."""
        return json.loads(json.dumps({**dataclasses.asdict(self), "lower": LOWER.tolist(), "upper": UPPER.tolist(),
                                      "clip": CLIP, "penalty": PENALTY}))


def start(plan: FitPlan) -> np.ndarray:
    """Where the fit starts: the base's own poses; with the summed path cost at the calibrated
    sequence's depth and time weight (fitted on config 0 alone under that reading), else at ours."""
    lead = lead_of(load_tasks(plan.base))
    if plan.path_cost == "sum":
        return np.array([1.2565, lead, math.log(5123.7478)])
    return np.array([1.0, lead, 0.0])


def family_of(x: Sequence[float], plan: FitPlan) -> TaskFamily:
    """The family member at x, clipped to the bounds and rounded (the evaluations' cache key)."""
    d, a, lw = np.clip(np.asarray(x, float), LOWER, UPPER)
    return TaskFamily(plan.base, round(float(d), 6), round(float(a), 6), float(f"{math.exp(lw):.6g}"), plan.path_cost)


def _ratio(ours: float, paper: float) -> float:
    return float(np.clip(math.log(max(ours, 1e-12) / paper), -CLIP, CLIP))


def loss_terms(configs: dict[str, dict], train: Sequence[int]) -> dict[str, float]:
    """The log-ratios ours / paper's the loss squares: per configuration E_total and T_total
    (Table IV), each co-designed k [N/m] and n [rad/m] where Table III prints it (None there is
    n_max, not a number)."""
    terms = {}
    for c in train:
        r = configs[str(c)]
        terms[f"E_total {c}"] = _ratio(r["E_total"], float(TABLE_IV["E_total"][c]))
        terms[f"T_total {c}"] = _ratio(r["T_total"], float(TABLE_IV["T_total"][c]))
        for m, (k, n) in TABLE_III.get(c, {}).items():
            terms[f"k {m} {c}"] = _ratio(r["k"][m], k)
            if n is not None:
                terms[f"n {m} {c}"] = _ratio(r["n"][m], n)
    return terms


def loss(terms: dict[str, float]) -> float:
    """The mean square of the log-ratios."""
    return float(np.mean(np.square(list(terms.values()))))


def evaluate(x: Sequence[float], plan: FitPlan, out: Path, pool: Executor | object | None = None,
             progress: Callable[[str], None] | None = None) -> dict:
    """One evaluation: the member at x, the training configurations searched on it into
    ``out/points/KEY/`` (loaded where done), and the loss; PENALTY where a pose cannot be held or a
    search did not converge."""
    from ..search.driver import Group, reproduce_groups, specs_for

    fam = family_of(x, plan)
    entry = {"family": dataclasses.asdict(fam), "x": [fam.depth, fam.ankle_lead, math.log(fam.w_time)]}
    try:
        tasks = member(fam)
    except TaskError as err:
        return {**entry, "feasible": False, "why": str(err), "loss": PENALTY, "good": False, "configs": {}}
    specs = specs_for(list(plan.train), tasks, settings=ProblemSettings(segments=plan.segments),
                      strategy=Strategy(mesh=(plan.segments,), starts=plan.starts, seed=0))
    t0 = time.perf_counter()
    folder = out / "points" / digest(entry["family"])[:12]
    summary = reproduce_groups([Group(specs, folder)], pool, progress, archives=())[0]
    configs = {lb: {"E_total": e["E_total"], "T_total": e["T_total"], "k": e["k"], "n": e["n"],
                    "converged": bool(e["converged"]), "status": e["status"],
                    "passed": bool((e.get("verification") or {}).get("passed")),
                    "failed": list((e.get("verification") or {}).get("failed_checks") or [])}
               for lb, e in summary.items()}
    converged = all(r["converged"] for r in configs.values())
    terms = loss_terms(configs, plan.train) if converged else {}
    good = converged and all(r["passed"] for r in configs.values())
    return {**entry, "feasible": True, "folder": folder.name, "configs": configs, "terms": terms,
            "loss": loss(terms) if converged else PENALTY, "good": good, "wall_s": time.perf_counter() - t0}


def _line(i: int, plan: FitPlan, e: dict) -> str:
    f = e["family"]
    head = (f"fit-tasks [{i}/{plan.evals}] depth {f['depth']:g}, ankle lead {f['ankle_lead']:g}, "
            f"w_time {f['w_time']:g}: ")
    if not e["feasible"]:
        return head + f"not a member ({e['why']})"
    flag = "" if e["good"] else " NOT GOOD (" + ", ".join(
        f"config {lb}: {r['status'] if not r['converged'] else ','.join(r['failed'])}"
        for lb, r in e["configs"].items() if not (r["converged"] and r["passed"])) + ")"
    return head + f"loss {e['loss']:.4g} ({e.get('wall_s', 0):.0f} s){flag}"


def fit(plan: FitPlan, out: str | Path, pool: Executor | object | None = None,
        progress: Callable[[str], None] | None = print, argv: Sequence[str] = ()) -> dict:
    """The fit of ``plan`` into ``out`` (resumable: every evaluation's searches are kept), ``fit.json``
    rewritten after each evaluation, and the best good member written as ``tasks-fit.json``.
    Returns the fit's record."""
    from scipy.optimize import minimize

    from ..results import write_json
    from ..results.store import git_commit, set_aside

    out = Path(out)
    path = out / "fit.json"
    old = _read(path)
    if old is not None and old.get("plan") != plan.key():
        aside = set_aside(path)
        if progress:
            progress(f"fit-tasks: {path} holds another plan's fit; set aside as {aside.name if aside else '-'}")
        old = None
    t0, commit, evals = time.perf_counter(), git_commit(), []

    def f(x: np.ndarray) -> float:
        if len(evals) >= plan.evals:
            return PENALTY  # the optimiser's own count can run past maxfev by a step
        evals.append(evaluate(x, plan, out, pool, None))
        if progress:
            progress(_line(len(evals), plan, evals[-1]))
        write_json(record(plan, evals, time.perf_counter() - t0, argv, commit, old), path)
        return evals[-1]["loss"]

    x0 = start(plan)
    simplex = np.vstack([x0, *(np.clip(x0 + np.diag(STEP)[i], LOWER, UPPER) for i in range(3))])
    minimize(f, x0, method="Nelder-Mead", bounds=list(zip(LOWER, UPPER, strict=True)),
             options={"maxfev": plan.evals, "initial_simplex": simplex, "xatol": 1e-3, "fatol": 1e-4})
    data = record(plan, evals, time.perf_counter() - t0, argv, commit, old)
    write_json(data, path)
    if data["best"] is not None:
        fitted_file(data, out / "tasks-fit.json")
    return data


def record(plan: FitPlan, evals: list[dict], wall_s: float, argv: Sequence[str], commit: str,
           old: dict | None) -> dict:
    """The fit's record: its plan, every evaluation, the best good one (None if none is) and the
    provenance of every run (``results.run_entry``; a resumed fit adds its runs up)."""
    from .. import __version__
    from ..results.store import run_entry

    good = [e for e in evals if e["good"]]
    runs = [*(old or {}).get("runs", []), run_entry(wall_s, list(argv), commit)]
    return {"plan": plan.key(), "package_version": __version__, "git_commit": commit, "command": list(argv),
            "runs": runs, "wall_s": sum(r["wall_s"] for r in runs), "evaluations": evals,
            "best": min(good, key=lambda e: e["loss"]) if good else None}


def fitted_file(data: dict, path: Path) -> Path:
    """The best member as a task file (``load_tasks`` reads it, reading included), with the fit's
    loss, plan and commit."""
    from ..results import write_json

    best = data["best"]
    tasks = member(TaskFamily(**best["family"]))
    write_json({**tasks.to_dict(), "fit": {"loss": best["loss"], "terms": best["terms"], "plan": data["plan"],
                                           "git_commit": data["git_commit"], "evaluations": len(data["evaluations"])}},
               path)
    return path


def _read(path: Path) -> dict | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("evaluations"), list) else None
