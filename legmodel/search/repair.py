"""The nesting certificate on the final results, repaired where it fails (Section IV's nesting).

A configuration that contains another's used muscles can do at least as well as it: where its
result is worse, it is solved again from the other's result, and kept when that is better.
"""

from __future__ import annotations

from collections.abc import Callable

from ..ocp.nesting import violations
from ..runtime.progress import ticker
from .groups import SOURCE_ATTR, Contexts, Group
from .jobs import RepairJob, repair_job, search_map
from .refinement import passed, result_objective

__all__ = ["REPAIR_ROUNDS", "repair_step"]

#: Rounds of the certificate's repair (a repaired configuration may in turn seed another).
REPAIR_ROUNDS = 2


def _repairs(g: Group, contexts: Contexts, say: Callable[[str], None]) -> list[RepairJob]:
    """The group's repairs of this round: per configuration failing the certificate, from the
    best of the results it fails against."""
    labels = [s.config.label for s in g.specs]
    entries = {label: e for label, e in g.folder.update_summary(labels).items() if label in labels}
    worst: dict[str, dict] = {}
    for v in violations(entries):
        if v["to"] not in worst or v["objective_from"] < worst[v["to"]]["objective_from"]:
            worst[v["to"]] = v
    out = []
    for v in worst.values():
        spec = next(s for s in g.specs if s.config.label == v["to"])
        src = g.folder.read(v["from"])
        starts = g.folder.read(v["to"]).attrs["starts"]
        out.append(RepairJob(contexts(spec), src, v["from"], v["objective_from"], starts))
        say(f"certificate: config {v['to']} ({v['objective_to']:.6g}) is worse than config {v['from']} "
            f"({v['objective_from']:.6g}), whose result is a point of it: solving {v['to']} from it")
    return out


def repair_step(groups: list[Group], pool, contexts: Contexts, say: Callable[[str], None]) -> None:
    """Where the nesting certificate fails, the contained configuration solved from the result of
    the one it contains; kept when it converges, verifies and is better."""
    for _ in range(REPAIR_ROUNDS):
        todo, owner = [], []
        for g in groups:
            mine = _repairs(g, contexts, say)
            todo += mine
            owner += [g] * len(mine)
        if not todo:
            return
        tick = ticker(len(todo))
        for g, job, ds in zip(owner, todo, search_map(repair_job, todo, pool), strict=True):
            current = g.folder.read(job.spec.config)
            keep = passed(ds) and result_objective(ds) < result_objective(current)
            say(f"  {tick()}config {job.spec.config.label} from {job.source_label}: {result_objective(ds):.6g} "
                f"{ds.attrs['status']} -> {'kept' if keep else 'not better, discarded'}")
            if keep:
                g.folder.write(_keeping_source(ds, current, job.source_label))


def _keeping_source(ds, current, source_label: str):
    """A repair of a result rebuilt from an archive stays the archive's (its source, and the archive's
    searches behind it), its origin the repair, its cost this run's: the archive's start records
    carried in ``starts`` were not solved here."""
    if not str(current.attrs.get(SOURCE_ATTR, "")).startswith("archive:"):
        return ds
    import json

    starts = ds.attrs["starts"]
    starts = json.loads(starts) if isinstance(starts, str) else starts
    theirs = sum(float(r.get("wall_s", 0.0)) for r in starts if r.get("archive"))
    ds.attrs.update({SOURCE_ATTR: current.attrs[SOURCE_ATTR], "search_archives": current.attrs["search_archives"],
                     "optimum_origin": f"repaired from config {source_label}'s result",
                     "optimum_reason": "the nesting certificate failed on the rebuilt result, and the repair was "
                                       "better", "total_s": float(ds.attrs["total_s"]) - theirs})
    return ds
