"""The candidates of every configuration compared on the middle mesh and refined to the final one.

The best candidate of the middle mesh goes first; the runner-up is the fallback where it fails
(``refine_step``). Each configuration's best refined result is written, its start records
completed with what the finer meshes found.
"""

from __future__ import annotations

import json
from collections.abc import Callable

import xarray as xr

from ..runtime.progress import ticker
from ..solve.stages import RELEASE_ITER
from .groups import Contexts, Slot
from .jobs import MiddleJob, RefineJob, middle_job, refine_job, search_map
from .ranking import MIDDLE_ITER, Coarse, candidates, ranking, start_records

__all__ = ["carry", "middle_step", "refine_step", "refine_chosen", "refine_round", "result_objective", "passed",
           "better"]


def carry(slots: list[Slot], mine: dict[int, list[Coarse]], upto: Callable[[int], int], max_iter: int | None, pool,
          contexts: Contexts, say: Callable[[str], None], what: str,
          run: Callable = search_map) -> dict[int, list[Coarse]]:
    """Each slot's coarse optima ``mine`` (by slot index) carried to ``upto(index)`` segments
    (``middle_job``, at most ``max_iter`` iterations per stage; those there already as they are).
    ``run``: the map (``search_map``, or an archive's ``UnitStore.map`` that keeps each solve)."""
    out: dict[int, list[Coarse]] = {}
    todo, owner = [], []
    for i, sl in enumerate(slots):
        if not mine.get(i) or mine[i][0].last.segments == upto(i):
            out[i] = mine.get(i, [])
            continue
        todo += [MiddleJob(contexts(sl.spec), c, max_iter, upto(i)) for c in mine[i]]
        owner += [i] * len(mine[i])
    if todo:
        say(f"search: {len(todo)} {what}")
        tick = ticker(len(todo))
        results = run(middle_job, todo, pool, lambda r: say(
            tick() + f"config {r.label} start {r.index} on {r.last.segments}: {r.last.objective:.6g} {r.last.status}"))
        for i, r in zip(owner, results, strict=True):
            out.setdefault(i, []).append(r)
    return out


def middle_step(slots: list[Slot], pool, contexts: Contexts,
                say: Callable[[str], None]) -> tuple[dict[int, list[Coarse]], dict[int, dict[int, float]]]:
    """Each configuration's candidates: the best few coarse optima, compared again on the middle
    mesh where there is one (the best there goes on). Returns them and the middle objectives."""
    chosen, middle, todo, owner = {}, {}, [], []
    for i, sl in enumerate(slots):
        cands = candidates(sl.starts)
        if len(sl.spec.mesh) > 2 and len(cands) > 1:
            todo += [MiddleJob(contexts(sl.spec), c, MIDDLE_ITER if j else None) for j, c in enumerate(cands)]
            owner += [i] * len(cands)
        else:  # on a single mesh the candidates are final already: the best is the answer
            chosen[i] = cands if len(sl.spec.mesh) > 1 else cands[:1]
    if todo:
        say(f"search: {len(todo)} candidates compared on {slots[owner[0]].spec.mesh[-2]} segments")
        tick = ticker(len(todo))
        results = search_map(middle_job, todo, pool, lambda r: say(
            tick() + f"config {r.label} candidate {r.index}: {r.last.objective:.6g} {r.last.status}"))
        for i in sorted(set(owner)):
            mine = [r for j, r in zip(owner, results, strict=True) if j == i]
            middle[i] = {r.index: r.last.objective for r in mine}
            chosen[i] = sorted(mine, key=ranking)
    return chosen, middle


def refine_step(slots: list[Slot], pool, contexts: Contexts, say: Callable[[str], None]) -> None:
    """The candidates refined to the final mesh and verified; the best refined one written.

    Each configuration's best candidate goes first. Where it does not converge, the runner-up of the
    middle mesh is refined. A runner-up that converged on the middle mesh is a fallback good enough
    that the best's release gets its polish only: measured (config 4, seed 1), the release's
    refinement loop crept for 800 iterations (515 s on one core) and failed, and the runner-up then
    converged lower in 46 s. Where the runner-up fails too, the best is refined again in full.
    """
    chosen, middle = middle_step(slots, pool, contexts, say)
    for i, best in refine_chosen(slots, chosen, middle, pool, contexts, say).items():
        slots[i].group.folder.write(best)


def refine_chosen(slots: list[Slot], chosen: dict[int, list[Coarse]], middle: dict[int, dict[int, float]], pool,
                  contexts: Contexts, say: Callable[[str], None]) -> dict[int, xr.Dataset]:
    """``refine_step`` after the middle mesh: ``chosen``, each slot's candidates (by slot index; ranked
    on the middle mesh where ``middle`` has the slot's objectives there, by start index). Returns each
    slot's best refined result, its start records completed, in the slots' order (not written)."""
    ranked = {i: chosen[i][1:] for i in chosen if i in middle and chosen[i][1:]}  # the middle mesh's runners-up
    handed = {i for i, r in ranked.items() if r[0].last.success}
    first = {i: c[:1] if i in middle else c for i, c in chosen.items()}
    done: dict[int, list] = {i: [] for i in chosen}
    failed = lambda: {i for i in done if not any(d.attrs["converged"] for d in done[i])}  # noqa: E731
    plan = {i: [(c, 0 if i in handed else RELEASE_ITER) for c in cands] for i, cands in first.items()}
    refine_round(slots, plan, pool, contexts, say, "", done)
    plan = {i: [(ranked[i][0], RELEASE_ITER)] for i in ranked if i in failed()}
    refine_round(slots, plan, pool, contexts, say, " (runners-up)", done)
    plan = {i: [(first[i][0], RELEASE_ITER)] for i in handed if i in failed()}  # its runner-up failed too
    refine_round(slots, plan, pool, contexts, say, " (in full, the runners-up failed)", done)
    out = {}
    for i in sorted(chosen):
        mine = done[i]
        best = mine[0]
        for ds in mine[1:]:
            best = ds if better(ds, best) else best
        _record_refined(best, {int(d.attrs["candidate"]): d for d in mine}, middle.get(i, {}))
        out[i] = best
    return out


def refine_round(slots: list[Slot], plan: dict[int, list[tuple[Coarse, int]]], pool, contexts: Contexts,
                 say: Callable[[str], None], label: str, done: dict[int, list]) -> None:
    """One round of ``refine_step``: the planned (candidate, release budget) pairs of each slot
    (by its index), their results added to ``done``."""
    todo, owner = [], []
    for i, pairs in sorted(plan.items()):  # in the slots' order
        sl = slots[i]
        records = start_records(sl.starts, {}, -1, sl.spec.config.muscles)
        todo += [RefineJob(contexts(sl.spec), c, records, b) for c, b in pairs]
        owner += [i] * len(pairs)
    if not todo:
        return
    say(f"search: {len(todo)} candidate(s) refined to the final mesh{label}")
    tick = ticker(len(todo))
    results = search_map(refine_job, todo, pool, lambda ds: say(
        tick() + f"config {ds.attrs['configuration']} candidate {ds.attrs['candidate']} refined: "
        f"{result_objective(ds):.6g} {ds.attrs['status']}"))
    for i, ds in zip(owner, results, strict=True):
        done[i].append(ds)


def _attr(ds: xr.Dataset, name: str):
    value = ds.attrs[name]
    return json.loads(value) if isinstance(value, str) else value


def result_objective(ds: xr.Dataset) -> float:
    """The objective of a result's last stage."""
    return float(_attr(ds, "stages")[-1]["objective"])


def passed(ds: xr.Dataset) -> bool:
    """Whether a result converged and passed its verification."""
    return bool(ds.attrs["converged"]) and bool(_attr(ds, "verification").get("passed"))


def better(ds: xr.Dataset, than: xr.Dataset) -> bool:
    """Converged and verified first, then the lower objective."""
    return (passed(ds), -result_objective(ds)) > (passed(than), -result_objective(than))


def _record_refined(ds: xr.Dataset, refined: dict, middle: dict[int, float]) -> None:
    """Each start's middle-mesh and refined objectives in the chosen result's start records."""
    starts = _attr(ds, "starts")
    for rec in starts:
        d = refined.get(rec["index"])
        rec["chosen"] = d is ds
        if rec["index"] in middle:
            rec["middle_objective"] = middle[rec["index"]]
        if d is not None:
            rec.update(refined_objective=result_objective(d), refined_converged=bool(d.attrs["converged"]))
    ds.attrs["starts"] = json.dumps(starts)
