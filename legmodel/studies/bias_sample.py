"""The bias test's sample: the shipped archive tested by every build (``studies.bias``).

The build solves the archive's cheapest fully verified sequence again with this code (config
0 alone in a quick build) and compares its objectives with the archive's; a disagreement, or a
draw that no longer gives the archived poses, is said on the page. The notebook's ``bias_rerun``
(``legmodel notebook beyond -p bias_rerun True``) runs the whole study again instead of reading the
shipped archive (as ``legmodel bias`` does).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path

from .bias import Plan, plan_of, run, sequences, shipped, specs, tasks_of
from .bias_stats import cheapest, config_names
from .protocol import Setting, Study

__all__ = ["SAMPLE_RTOL", "sample", "sample_line", "sample_cost_s", "from_setting", "STUDY"]


#: Objectives of a re-solved sequence agree with the archive's within this fraction.
SAMPLE_RTOL = 1e-3


def sample(archive: dict, out: str | Path, labels: Sequence[str] = tuple("01234"), pool: object | None = None,
           progress: Callable[[str], None] | None = print) -> dict:
    """The cheapest fully verified sequence solved again (``labels``) by this code, into ``out``, and its
    objectives compared with the archive's: the archive tested by every build."""
    from ..search.driver import Group, search_once

    plan, pick = plan_of(archive), cheapest(archive)
    if pick is None:
        return {"name": None, "configs": {}, "agrees": False, "why": "no sequence of the archive is fully verified"}
    tasks = tasks_of(pick, plan)
    if tasks is None:
        return {"name": pick["name"], "configs": {}, "agrees": False,
                "why": f"this code makes other waypoints for {pick['name']} than the archive holds"}
    todo = [s for s in specs(tasks, plan) if s.config.label in labels]
    t0 = time.perf_counter()
    got = search_once(Group(todo, Path(out)), pool, progress)
    rows = {}
    for lb, e in got.items():
        old = pick["configs"][lb]["objective"]
        rel = (e["objective"] - old) / abs(old)
        rows[lb] = {"archived": old, "rebuilt": e["objective"], "rel_diff": rel, "agrees": abs(rel) <= SAMPLE_RTOL,
                    "verified": bool(e["converged"] and (e.get("verification") or {}).get("passed")),
                    "total_s": e.get("total_s")}
    agrees = all(r["agrees"] and r["verified"] for r in rows.values())
    return {"name": pick["name"], "configs": rows, "agrees": agrees, "why": None, "wall_s": time.perf_counter() - t0,
            "segments": plan.segments}


def sample_line(data: dict) -> str:
    """The sample's result in one sentence (the book's check of the archive): whether the objectives
    came back, and, apart from that, whether each result passed verification here."""
    if not data["configs"]:
        return f"The archive could not be tested here: {data['why']}."
    rows = data["configs"]
    worst = max(abs(r["rel_diff"]) for r in rows.values())
    one = len(rows) == 1
    came_back = worst <= SAMPLE_RTOL
    size = "exactly" if worst == 0 else f"within {100 * worst:.2g} %" if came_back else f"by up to {100 * worst:.2g} %"
    verb = ("agrees with" if one else "agree with") if came_back else ("differs from" if one else "differ from")
    unverified = [lb for lb, r in rows.items() if not r["verified"]]
    failed = f"; {config_names(unverified)} failed verification here" if unverified else ""
    mesh = f", on the archive's {data['segments']} segments per task" if data.get("segments") else ""
    return (f"This build solved {data['name']} again ({config_names(list(rows))}{mesh}): "
            f"{'its objective' if one else 'their objectives'} {verb} the archive's {size} (the test: "
            f"{100 * SAMPLE_RTOL:g} %){failed}.")


def sample_cost_s(data: dict) -> float:
    """The sample's solver time [core-s]."""
    return float(sum(r["total_s"] or 0.0 for r in data["configs"].values()))


def from_setting(setting: Setting, pool: object | None, progress: Callable[[str], None] | None,
                 inputs: dict) -> dict | None:
    """The book's step: the archive the chapter draws (``archive``: the shipped one, or with the
    notebook's ``bias_rerun`` the whole study run again under the build's folder, ``source`` says
    which) and its cheapest sequence solved again (``sample``: config 0 alone in a quick build);
    None where no archive is shipped and none is asked for."""
    archive, source = shipped(), "shipped"
    if setting.params.get("bias_rerun"):
        archive = run(plan_of(archive) if archive else Plan(), Path(setting.folder) / "bias", pool, progress,
                      argv=["legmodel notebook beyond -p bias_rerun True"])
        source = "rerun"
    if archive is None:
        return None
    labels = ("0",) if setting.quick else tuple("01234")
    return {"archive": archive, "source": source,
            "sample": sample(archive, Path(setting.folder) / "bias-sample", labels, pool, progress)}


def _planned(setting: Setting) -> int:
    """The step's jobs: the sample's (config 0 alone in a quick build), and with ``bias_rerun`` every
    sequence of the study not yet in the build's folder."""
    from ..search.driver import Group, planned_jobs

    archive = shipped(say=lambda line: None)  # the step itself says what is wrong with it
    plan = plan_of(archive) if archive else Plan()
    rerun = [Group(specs(t, plan), Path(setting.folder) / "bias" / t.name) for t in sequences(plan)] \
        if setting.params.get("bias_rerun") else []
    pick = cheapest(archive) if archive else None
    tasks = tasks_of(pick, plan) if pick else None
    if tasks is None:
        return planned_jobs(rerun)
    todo = specs(tasks, plan)
    todo = todo[:1] if setting.quick else todo
    return planned_jobs([*rerun, Group(todo, Path(setting.folder) / "bias-sample")])


STUDY = Study("bias", "the bias test's cheapest sequence solved again", from_setting, plan=_planned,
              cost=lambda d: sample_cost_s(d["sample"]) if d else 0.0, notebook="beyond",
              parameters={"bias_rerun": (False, (bool,))})
