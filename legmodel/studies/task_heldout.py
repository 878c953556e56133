"""The held-out tests of the inverse fit (issue 36): fits on part of the paper's configurations,
each predicting the others at the paper's size.

Leave one of configs 1-4 out (fit on config 0 and the other three, predict the fourth), and fit on
{0, 2} alone (predict 1, 3 and 4). Each fit is ``task_fit.fit`` on the coarse mesh into its own
folder; each prediction is the reproduction's search (mesh continuation to ``segments``, its
starts, the nesting certificate) of the held-out configurations on the fitted task file,
verified, beside Tables III and IV with its error, and whether each muscle is switched off or
passive (n at n_max) as the paper's is. Both resume: the fits from their ``fit.json``, the
predictions from their results folders.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path

from ..model.paper import TABLE_III, TABLE_IV
from ..model.params import ActuatorParams, ProblemSettings
from .task_fit import FitPlan, fit

__all__ = ["SPLITS", "PAPER_SEGMENTS", "muscle_state", "compare", "predict", "held_out"]

#: Each split's training and held-out configurations.
SPLITS: dict[str, tuple[tuple[int, ...], tuple[int, ...]]] = {
    "without-1": ((0, 2, 3, 4), (1,)), "without-2": ((0, 1, 3, 4), (2,)), "without-3": ((0, 1, 2, 4), (3,)),
    "without-4": ((0, 1, 2, 3), (4,)), "from-0-2": ((0, 2), (1, 3, 4))}
#: The paper's mesh (Section III-C): 50 segments per task.
PAPER_SEGMENTS = 50


def muscle_state(k: float, n: float, ap: ActuatorParams | None = None) -> str:
    """``switched off`` (k [N/m] within the nesting certificate's factor of k_min), ``passive`` (n
    [rad/m] at its bound n_max of eq. (46), as the holds study reads it: the spring does the work) or
    ``active``."""
    from ..ocp.nesting import OFF_K_FACTOR
    from .common import AT_BOUND

    ap = ap or ActuatorParams()
    if k <= OFF_K_FACTOR * ap.k_min:
        return "switched off"
    return "passive" if n * AT_BOUND >= ap.n_max else "active"


def compare(label: str, entry: dict) -> dict:
    """A prediction beside the paper: E_total [J] and T_total [s] with their errors [%], and each
    muscle's k [N/m] and state against Table III's (its None: n at n_max, passive)."""
    c = int(label)
    rows = {"config": c, "converged": bool(entry["converged"]),
            "verified": bool((entry.get("verification") or {}).get("passed"))}
    for q in ("E_total", "T_total"):
        ours, paper = float(entry[q]), float(TABLE_IV[q][c])
        rows[q] = {"ours": ours, "paper": paper, "error_pct": 100.0 * (ours / paper - 1.0)}
    muscles = {}
    for m, (k, n) in TABLE_III.get(c, {}).items():
        mine = muscle_state(entry["k"][m], entry["n"][m])
        theirs = "passive" if n is None else "active"
        muscles[m] = {"k": entry["k"][m], "k_paper": k, "state": mine, "state_paper": theirs,
                      "same_state": mine == theirs}
    rows["muscles"] = muscles
    return rows


def predict(tasks_file: Path, configs: tuple[int, ...], out: Path, pool: Executor | object | None = None,
            progress: Callable[[str], None] | None = print, segments: int = PAPER_SEGMENTS) -> list[dict]:
    """The held-out ``configs`` reproduced on the fitted ``tasks_file`` at ``segments`` per task into
    ``out`` (its results folder), each compared with the paper."""
    from ..search.driver import Group, reproduce_groups, specs_for

    specs = specs_for(list(configs), str(tasks_file), settings=ProblemSettings(segments=segments))
    summary = reproduce_groups([Group(specs, out)], pool, progress, archives=())[0]
    return [compare(lb, e) for lb, e in summary.items()]


def held_out(base: FitPlan, out: str | Path, pool: Executor | object | None = None,
             progress: Callable[[str], None] | None = print, argv: tuple[str, ...] = (),
             splits: tuple[str, ...] = tuple(SPLITS), segments: int = PAPER_SEGMENTS) -> dict:
    """Every split's fit (``base`` with the split's training set) into ``out/SPLIT/`` and its
    prediction of the held-out configurations into ``out/SPLIT/predicted/``; the whole written as
    ``out/held-out.json`` after each split."""
    from ..results import write_json

    out, t0, done = Path(out), time.perf_counter(), {}
    for name in splits:
        train, test = SPLITS[name]
        plan = dataclasses.replace(base, train=train)
        if progress:
            progress(f"fit-tasks: split {name}: fit on configs {', '.join(map(str, train))}, "
                     f"predict {', '.join(map(str, test))}")
        data = fit(plan, out / name, pool, progress, argv)
        rows = [] if data["best"] is None else predict(out / name / "tasks-fit.json", test,
                                                       out / name / "predicted", pool, progress, segments)
        done[name] = {"train": list(train), "held_out": list(test), "loss": (data["best"] or {}).get("loss"),
                      "evaluations": len(data["evaluations"]), "fit_wall_s": data["wall_s"], "predicted": rows}
        write_json({"base": dataclasses.asdict(base), "segments": segments, "splits": done,
                    "wall_s": time.perf_counter() - t0, "command": list(argv)}, out / "held-out.json")
    return done
