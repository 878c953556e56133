"""Configs 1-4 predicted from the baseline's fit alone, and the calibrated task file.

The fit (``calibration``) sees config 0's E_total and T_total and nothing else. When it meets its
target, every configuration is searched on the fitted problem (the fit's reading, depth and
w_time; the sweep's mesh) with no further tuning, like the book's own reproduction: the same
search, seeds, certificate and checks. Their Tables III and IV against the paper's, entry by
entry, are then a prediction; the paper's timing cues for config 2 are a check it never saw.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..model.spec import RunSpec, digest
from ..model.tasks import TaskSequence
from .calibration import OFF_MAP_STARTS, TARGET_WITHIN
from .protocol import Setting, Study
from .sensitivity import good
from .unknowns import apply

__all__ = ["PREDICT_STARTS", "meets_target", "fitted_changes", "calibrated_spec", "predict", "CUES", "cues",
           "task_file", "errors", "verdict", "folder_for", "headline", "packaged_note", "from_setting", "STUDY"]

#: Starts per configuration of the predicting search: the fit's (one, the paper's own pipeline;
#: the reproduction's: 6); the seeds from the other configurations and the certificate's repairs
#: come on top.
PREDICT_STARTS = OFF_MAP_STARTS

#: The paper's timing cues for config 2 (Section IV-B), as task boundaries [s]: task 5 ends and the
#: recovery (task 6, our reading of "a recovery after task 5 from 9 s to 14 s") follows; the GAS
#: transfer of 14-17 s falls in task 7; the motion ends at T_total.
CUES: tuple[tuple[str, int, float], ...] = (
    ("task 5 ends, the recovery begins", 5, 9.0), ("task 6 (the recovery) ends, GAS transfers", 6, 14.0),
    ("the last task ends (T_total)", -1, 21.8))


def meets_target(fit: dict | None) -> bool:
    """A fit whose best evaluation converged, passed every check and is within the target."""
    return bool(fit and good(fit["best"]) and fit["within"] <= TARGET_WITHIN)


def fitted_changes(fit: dict) -> dict:
    """The fit's answer as sensitivity changes: its fixed reading, the depth and w_time."""
    return {**fit["fixed"], **fit["best"]["changes"]}


def calibrated_spec(spec: RunSpec, fit: dict, segments: int) -> RunSpec:
    """``spec`` on the fitted problem, searched on one mesh of ``segments`` with ``PREDICT_STARTS``."""
    spec = spec.on_one_mesh(segments, PREDICT_STARTS)
    for name, value in fitted_changes(fit).items():
        spec = apply(spec, name, value)
    return spec


def predict(specs: list[RunSpec], fit: dict, out: str | Path, segments: int, pool: object | None = None,
            progress: Callable[[str], None] | None = print) -> dict[int, dict] | None:
    """Every configuration of ``specs`` searched on the fitted problem into ``out`` (cached like any
    reproduction); the summary entries by configuration number, or None when the fit misses."""
    from ..search.driver import Group, search_once

    if not meets_target(fit):
        return None
    group = Group([calibrated_spec(s, fit, segments) for s in specs], Path(out))
    return {int(label): entry for label, entry in search_once(group, pool, progress).items()}


def folder_for(results: Path, fit: dict) -> Path:
    """Where a fit's prediction lives: one folder per fitted problem."""
    return Path(results) / f"prediction-{digest(fitted_changes(fit))[:8]}"


def cues(ds) -> list[dict]:
    """The paper's timing cues against a config 2 result ``ds``: when each task boundary it names
    falls in the prediction."""
    ends = np.cumsum(ds.T_task.values)
    return [{"cue": what, "paper [s]": when,
             "predicted [s]": float(ends[task - 1 if task > 0 else task]) if task <= len(ends) else None,
             "predicted / paper": float(ends[task - 1 if task > 0 else task]) / when if task <= len(ends) else None}
            for what, task, when in CUES]


def task_file(tasks: TaskSequence, fit: dict, path: str | Path) -> Path:
    """The fitted task sequence as a task file (``--tasks calibrated``): the scaled waypoints and
    the reading they were fitted under, with what the fit saw."""
    c, best = fit["best"]["changes"], fit["best"]
    reading = {f"method.{k}": v for k, v in fit["fixed"].items()} | {"weights.w_time": c["w_time"]}
    data = {"name": "calibrated",
            "description": (f"The paper's reconstruction (tasks-paper.json) with every waypoint x {c['depth']:g}, "
                            f"fitted to the paper's config 0 alone (E_total {fit['target'][0]:g} J, T_total "
                            f"{fit['target'][1]:g} s) under the reading below, on {fit['segments']} segments per task: "
                            f"config 0 reached {best['E_total']:.4g} J in {best['T_total']:.3g} s."),
            "waypoints": [[round(float(v), 6) for v in w] for w in tasks.waypoints], "reading": reading}
    text = json.dumps(data, indent=2)
    pairs = ",\n".join(f"    {json.dumps(w)}" for w in data["waypoints"])  # one waypoint per line, as the others
    start, end = text.index('"waypoints": ['), text.index('"reading"')
    text = text[:start] + f'"waypoints": [\n{pairs}\n  ],\n  ' + text[end:]
    path = Path(path)
    path.write_text(text + "\n")
    return path


def errors(pred: dict[int, dict]) -> list[dict]:
    """Per configuration: predicted E_total, E_MA and T_total against the paper's [%]."""
    from ..model.paper import TABLE_IV

    rows = []
    for c in sorted(pred):
        e = pred[c]
        row = {"config": c}
        for q in ("E_total", "E_MA", "T_total"):
            theirs = TABLE_IV[q].get(c)
            row[q] = None if theirs is None or e.get(q) is None or c == 0 and q == "E_MA" else 100 * (e[q] / theirs - 1)
        rows.append(row)
    return rows


def verdict(pred: dict[int, dict]) -> str:
    """What the prediction gets right and wrong, from the numbers: the errors, the ranking by
    energy, whether the muscle configurations are slower than the baseline, and GAS."""
    from ..model.paper import GAS_POWER_SHARE, TABLE_IV

    held = [c for c in sorted(pred) if c != 0 and c in TABLE_IV["E_total"] and pred[c].get("converged", True)]
    left = [c for c in sorted(pred) if c != 0 and c not in held]
    if not held or not pred.get(0, {}).get("converged", True):
        return "The predicting search did not converge for config 0 or for every held-out configuration."
    err = {r["config"]: r for r in errors(pred)}
    worst_e = max(held, key=lambda c: abs(err[c]["E_total"]))
    worst_t = max(held, key=lambda c: abs(err[c]["T_total"]))
    text = (f"Held out, configs {', '.join(map(str, held))} are predicted with E_total errors of "
            + ", ".join(f"{err[c]['E_total']:+.0f} %" for c in held)
            + " and T_total errors of " + ", ".join(f"{err[c]['T_total']:+.0f} %" for c in held)
            + f" (the largest: config {worst_e} in energy, config {worst_t} in time)"
            + (f"; config(s) {', '.join(map(str, left))} did not converge and are left out. " if left else ". "))
    ours_best = min(held, key=lambda c: pred[c]["E_total"])
    theirs_best = min((c for c in TABLE_IV["E_total"] if c != 0), key=lambda c: TABLE_IV["E_total"][c])
    text += (f"The paper's least energy is config {theirs_best}'s; the prediction's is config {ours_best}'s"
             + (" too. " if ours_best == theirs_best else ". "))
    slower = [c for c in held if pred[c]["T_total"] > pred[0]["T_total"]]
    text += ("In the paper every configuration with muscles takes longer than config 0; in the prediction "
             + ("every one does too. " if len(slower) == len(held) else
                (f"only configs {', '.join(map(str, slower))} do. " if slower else "none does. ")))
    gas = [c for c in held if "GAS" in pred[c]["k"]]
    if gas:
        ks = ", ".join(f"{pred[c]['k']['GAS']:.3g}" for c in gas)
        energy = [(pred[c].get("E_per_actuator") or {}).get("GAS") for c in gas]
        carries = (" and carries " + ", ".join(f"{e:.2g}" for e in energy) + " J") if None not in energy else ""
        share = ", ".join(f"{GAS_POWER_SHARE[c]:g} %" for c in gas if c in GAS_POWER_SHARE)
        text += (f"GAS ends at k = {ks} N/m (configs {', '.join(map(str, gas))}){carries}; the paper's Table III has "
                 "it at 2.2e4-3.1e4 N/m" + (f", carrying {share} of the muscles' mean power." if share else "."))
    return text


def headline(pred: dict[int, dict] | None, within: float = 0.25) -> str:
    """The prediction in one clause for other chapters: how many held-out configurations land
    within ``within`` of the paper's E_total and T_total."""
    if pred is None:
        return "this build predicts nothing from it (the fit did not meet its target, or there is no fit)"
    held = [r for r in errors(pred) if r["config"] != 0 and r["E_total"] is not None
            and pred[r["config"]].get("converged", True)]
    e = sum(abs(r["E_total"]) <= 100 * within for r in held)
    t = sum(abs(r["T_total"]) <= 100 * within for r in held)
    return (f"its prediction of configs 1-4 puts {e} of the {len(held)} that converged within {100 * within:.0f} % of "
            f"the paper's E_total and {t} within {100 * within:.0f} % of its T_total")


def packaged_note(fit: dict) -> str:
    """Whether the packaged ``tasks-calibrated.json`` holds this fit, in one sentence."""
    from ..model.tasks import load_tasks

    shipped, paper = load_tasks("calibrated"), load_tasks("paper")
    depth = float(np.asarray(shipped.waypoints)[0, 1] / np.asarray(paper.waypoints)[0, 1])
    w = float(dict(shipped.reading).get("weights.w_time", float("nan")))
    c = fit["best"]["changes"]
    same = abs(depth / c["depth"] - 1) < 1e-4 and abs(w / c["w_time"] - 1) < 1e-4
    return (f"The packaged task file (`tasks = \"calibrated\"`: depth x {depth:.4g}, w_time = {w:.4g}) "
            + ("holds this fit." if same else
               f"is not this build's fit (depth x {c['depth']:.4g}, w_time = {c['w_time']:.4g}); "
               "`legmodel.prediction.task_file` writes it anew."))


def from_setting(setting: Setting, pool: object | None, progress: Callable[[str], None] | None,
                 inputs: dict) -> dict[int, dict] | None:
    """Every shown configuration searched on the summed-cost fit's problem (``predict``), cached
    beside the results: summary entries by configuration, or None when that fit (among ``inputs``)
    misses its target or there is none."""
    fit = (inputs["calibration"] or {}).get("sum")
    if not meets_target(fit):
        if progress and fit is not None:
            progress("prediction: the fit misses its target, so nothing is predicted")
        return None
    return predict(list(setting.specs), fit, folder_for(setting.folder, fit), setting.mesh, pool, progress)


STUDY = Study("prediction", "configs 1-4 predicted from the fit", from_setting, after=("calibration",),
              plan=lambda setting: 0 if setting.quick else len(setting.specs) * (PREDICT_STARTS + 1),
              notebook="fidelity")
