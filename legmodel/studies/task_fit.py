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
from ..model.params import ActuatorParams, ProblemSettings
from ..model.spec import Strategy, digest
from ..model.task_family import BASES, PATH_COSTS, TaskFamily, lead_of, limit_excess, member, poses
from ..model.tasks import TaskError, load_tasks

__all__ = ["LOWER", "UPPER", "STEP", "CLIP", "PENALTY", "XATOL", "FATOL", "N_MAX", "FitPlan", "start", "simplex",
           "family_of", "loss_terms", "loss", "evaluate", "fit", "record", "fitted_file"]

#: Bounds of x = (depth, ankle lead [rad/rad], ln w_time [ln 1/s]). Ankle-led's lead is 0.88; within
#: the box the ankle's limit (-1.047 rad) couples the two first (on the paper's base, lead x depth
#: <= 0.607): a member past it is not solved, and costs PENALTY and more the further it is.
LOWER = np.array([0.5, 0.2, math.log(1e-2)])
UPPER = np.array([1.6, 1.2, math.log(1e5)])
#: The first simplex's steps from the start.
STEP = np.array([0.1, 0.2, math.log(4.0)])
#: A log-ratio counts at most this much (a factor of 100): a muscle switched off (k near 0) is a
#: miss, not an infinite one.
CLIP = math.log(100.0)
#: The loss of a member that cannot be solved (a pose not holdable); past a joint limit, PENALTY x
#: (1 + the excess in rad), so that the optimiser is led back. (A search that does not converge
#: counts as a miss of CLIP on each of its terms: measured, config 4 alone failed at the start.)
PENALTY = 100.0
#: The optimiser's tolerances on x and on the loss (scipy's Nelder-Mead ``xatol``, ``fatol``).
XATOL, FATOL = 1e-3, 1e-4
#: Table III's None: the transmission ratio at its bound n_max [rad/m].
N_MAX = ActuatorParams().n_max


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
        """What the optimiser's walk depends on, besides the code (as ``fit.json`` stores it): not the
        budget, so that a rerun with more evaluations goes on where the last one stopped."""
        fields = {k: v for k, v in dataclasses.asdict(self).items() if k != "evals"}
        return json.loads(json.dumps({**fields, "lower": LOWER.tolist(), "upper": UPPER.tolist(), "step": STEP.tolist(),
                                      "start": start(self).tolist(), "clip": CLIP, "penalty": PENALTY,
                                      "xatol": XATOL, "fatol": FATOL}))


def start(plan: FitPlan) -> np.ndarray:
    """Where the fit starts: the base's own poses; with the summed path cost at the calibrated
    sequence's time weight (fitted on config 0 alone under that reading) and, on the paper's base,
    its depth."""
    lead = lead_of(load_tasks(plan.base))
    if plan.path_cost == "sum":
        return np.array([1.2565 if plan.base == "paper" else 1.0, lead, math.log(5123.7478)])
    return np.array([1.0, lead, 0.0])


def simplex(plan: FitPlan) -> np.ndarray:
    """The first simplex: the start and a step along each coordinate, towards the side where the
    member keeps within the joint limits (a step deeper or with more lead can break the ankle's)."""
    x0, rows = start(plan), []
    for i in range(3):
        up, down = (np.clip(x0 + sign * np.eye(3)[i] * STEP, LOWER, UPPER) for sign in (1.0, -1.0))
        rows.append(up if limit_excess(poses(family_of(up, plan))) == 0.0 else down)
    return np.vstack([x0, *rows])


def family_of(x: Sequence[float], plan: FitPlan) -> TaskFamily:
    """The family member at x, clipped to the bounds and rounded (the evaluations' key)."""
    d, a, lw = np.clip(np.asarray(x, float), LOWER, UPPER)
    return TaskFamily(plan.base, round(float(d), 6), round(float(a), 6), float(f"{math.exp(lw):.10g}"),
                      plan.path_cost)


def _ratio(ours: float, paper: float) -> float:
    """ln(ours / paper), clipped at a factor of 100 either way."""
    return float(np.clip(math.log(max(ours, 1e-12) / paper), -CLIP, CLIP))


def loss_terms(configs: dict[str, dict], train: Sequence[int]) -> dict[str, float]:
    """The log-ratios ours / paper's the loss squares: per configuration E_total and T_total
    (Table IV), each co-designed k [N/m] and n [rad/m] of Table III (its None: n at n_max, which says
    that the muscle is passive)."""
    terms = {}
    for c in train:
        r = configs.get(str(c))
        if r is None or not r.get("converged", True):  # a search that did not converge: a miss on every term
            names = [f"E_total {c}", f"T_total {c}", *(f"{q} {m} {c}" for m in TABLE_III.get(c, {}) for q in "kn")]
            terms.update(dict.fromkeys(names, CLIP))
            continue
        terms[f"E_total {c}"] = _ratio(r["E_total"], float(TABLE_IV["E_total"][c]))
        terms[f"T_total {c}"] = _ratio(r["T_total"], float(TABLE_IV["T_total"][c]))
        for m, (k, n) in TABLE_III.get(c, {}).items():
            terms[f"k {m} {c}"] = _ratio(r["k"][m], k)
            terms[f"n {m} {c}"] = _ratio(r["n"][m], N_MAX if n is None else n)
    return terms


def loss(terms: dict[str, float]) -> float:
    """The mean square of the log-ratios."""
    return float(np.mean(np.square(list(terms.values()))))


def _folder(fam: TaskFamily, plan: FitPlan) -> str:
    """An evaluation's folder: the member and what its searches depend on (the training set does
    not: fits of other sets share the configurations they have in common)."""
    return digest([dataclasses.asdict(fam), plan.segments, plan.starts])[:12]


def evaluate(x: Sequence[float], plan: FitPlan, out: Path, pool: Executor | object | None = None,
             progress: Callable[[str], None] | None = None) -> dict:
    """One evaluation: the member at x, the training configurations searched on it into
    ``out/points/KEY/`` (loaded where done), and the loss; PENALTY where a pose cannot be held. Only
    an evaluation whose searches all converged and passed every check is ``good`` (can be the answer)."""
    from ..results.store import git_commit
    from ..search.driver import Group, reproduce_groups, specs_for

    fam = family_of(x, plan)
    entry = {"family": dataclasses.asdict(fam), "x": [fam.depth, fam.ankle_lead, math.log(fam.w_time)],
             "git_commit": git_commit()}
    try:
        tasks = member(fam)
    except TaskError as err:
        return {**entry, "feasible": False, "why": str(err), "good": False, "configs": {}, "wall_s": 0.0,
                "loss": PENALTY * (1.0 + limit_excess(poses(fam)))}
    specs = specs_for(list(plan.train), tasks, settings=ProblemSettings(segments=plan.segments),
                      strategy=Strategy(mesh=(plan.segments,), starts=plan.starts, seed=0))
    t0 = time.perf_counter()
    folder = out / "points" / _folder(fam, plan)
    summary = reproduce_groups([Group(specs, folder)], pool, progress, archives=())[0]
    configs = {lb: {"E_total": e["E_total"], "T_total": e["T_total"], "k": e["k"], "n": e["n"],
                    "converged": bool(e["converged"]), "status": e["status"],
                    "passed": bool((e.get("verification") or {}).get("passed")),
                    "failed": list((e.get("verification") or {}).get("failed_checks") or [])}
               for lb, e in summary.items()}
    converged = all(str(c) in configs and configs[str(c)]["converged"] for c in plan.train)
    terms = loss_terms(configs, plan.train)
    good = converged and all(r["passed"] for r in configs.values())
    return {**entry, "feasible": True, "folder": folder.name, "configs": configs, "terms": terms,
            "loss": loss(terms), "good": good, "wall_s": time.perf_counter() - t0}


def _line(i: int, plan: FitPlan, e: dict, kept: bool) -> str:
    """An evaluation's progress line: the member, its loss and what failed."""
    f = e["family"]
    head = (f"fit-tasks [{i}/{plan.evals}] depth {f['depth']:g}, ankle lead {f['ankle_lead']:g}, "
            f"w_time {f['w_time']:.4g}: ")
    if not e["feasible"]:
        return head + f"not a member ({e['why']})"
    flag = "" if e["good"] else " NOT GOOD (" + ", ".join(
        f"config {lb}: {r['status'] if not r['converged'] else ','.join(r['failed'])}"
        for lb, r in e["configs"].items() if not (r["converged"] and r["passed"])) + ")"
    took = "kept from the last run" if kept else f"{e['wall_s']:.0f} s"
    return head + f"loss {e['loss']:.4g} ({took}){flag}"


def _key(family: dict) -> str:
    return json.dumps(family, sort_keys=True)


def fit(plan: FitPlan, out: str | Path, pool: Executor | object | None = None,
        progress: Callable[[str], None] | None = print, argv: Sequence[str] = ()) -> dict:
    """The fit of ``plan`` into ``out``, ``fit.json`` rewritten after each evaluation and the best
    good member written as ``tasks-fit.json``. Resumable: a rerun takes the evaluations ``fit.json``
    holds (the optimiser is deterministic, so it walks the same way) and solves only new ones.
    Returns the fit's record."""
    from scipy.optimize import minimize

    from ..results import write_json
    from ..results.store import git_commit

    out, say = Path(out), progress or (lambda line: None)
    path = out / "fit.json"
    old = _earlier(path, plan, say)
    kept = {_key(e["family"]): e for e in (old or {}).get("evaluations", [])}
    t0, commit, evals = time.perf_counter(), git_commit(), []

    def f(x: np.ndarray) -> float:
        fam = dataclasses.asdict(family_of(x, plan))
        e = kept.get(_key(fam)) or evaluate(x, plan, out, pool, progress)  # its solves say how they go
        evals.append(e)
        say(_line(len(evals), plan, e, _key(fam) in kept))
        write_json(record(plan, evals, time.perf_counter() - t0, argv, commit, old), path)
        return e["loss"]

    minimize(f, start(plan), method="Nelder-Mead", bounds=list(zip(LOWER, UPPER, strict=True)),
             options={"maxfev": plan.evals, "initial_simplex": simplex(plan), "xatol": XATOL, "fatol": FATOL})
    data = record(plan, evals, time.perf_counter() - t0, argv, commit, old)
    write_json(data, path)
    if data["best"] is not None:
        fitted_file(data, out / "tasks-fit.json")
    return data


def record(plan: FitPlan, evals: list[dict], wall_s: float, argv: Sequence[str], commit: str,
           old: dict | None) -> dict:
    """The fit's record: its plan, every evaluation, the best good one (None if none is) and the
    provenance of every run (``results.run_entry``; a resumed fit adds its runs up). An evaluation
    kept from an earlier run keeps its wall time and commit; the earlier run's that this walk has not
    reached (a smaller budget now) stay listed after the others."""
    from .. import __version__
    from ..results.store import run_entry

    seen = {_key(e["family"]) for e in evals}
    later = [e for e in (old or {}).get("evaluations", []) if _key(e["family"]) not in seen]
    good = [e for e in evals if e["good"]]
    runs = [*(old or {}).get("runs", []), run_entry(wall_s, list(argv), commit)]
    return {"plan": plan.key(), "evals": plan.evals, "package_version": __version__, "git_commit": commit,
            "command": list(argv), "runs": runs, "wall_s": sum(r["wall_s"] for r in runs),
            "core_s": sum(e.get("wall_s", 0.0) for e in evals + later), "evaluations": evals + later,
            "best": min(good, key=lambda e: e["loss"]) if good else None}


def fitted_file(data: dict, path: Path) -> Path:
    """The best member as a task file (``load_tasks`` reads it, reading included), with the fit's
    loss, plan and provenance."""
    from ..results import write_json

    best = data["best"]
    tasks = member(TaskFamily(**best["family"]))
    fit = {"loss": best["loss"], "terms": best["terms"], "plan": data["plan"], "evaluations": len(data["evaluations"]),
           "package_version": data["package_version"], "git_commit": data["git_commit"], "command": data["command"]}
    write_json({**tasks.to_dict(), "fit": fit}, path)
    return path


def _earlier(path: Path, plan: FitPlan, say: Callable[[str], None]) -> dict | None:
    """An earlier ``fit.json`` of this plan; a damaged one, or another plan's (with its task file),
    set aside with a line."""
    from ..results.store import set_aside

    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
        ok = isinstance(data, dict) and isinstance(data.get("evaluations"), list)
    except (OSError, ValueError):
        ok = False
    if not ok:
        aside = set_aside(path)
        say(f"fit-tasks: {path} does not read as a fit; set aside as {aside.name if aside else '-'}")
        return None
    if data.get("plan") != plan.key():
        aside = [set_aside(p, why="replaced") for p in (path, path.with_name("tasks-fit.json"))]
        say(f"fit-tasks: {path} holds another plan's fit; set aside (with its task file) as "
            f"{', '.join(a.name for a in aside if a)}")
        return None
    return data
