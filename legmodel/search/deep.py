"""The ``search`` command's engine: the global search run deeply, once, into an archive.

The configurations are searched together as ``reproduce`` searches them (stages (a)-(c) and every
start on the first mesh, ``driver.coarse_step``; the seeds, ``driver.seed_step``), but then every
converged distinct coarse optimum is carried to the ranking level (``level_step``; a size of the
mesh, by default the one before the last), and every distinct optimum there on to the final mesh
(``final_step``), where they are ranked: the level does not rank them as the final mesh does. The
best there is verified and written as ``reproduce`` writes it (the next where it fails a check).
Every solve is kept as a unit of the archive as it finishes (``archive.UnitStore``): a rerun solves
only what is not there.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from ..model.params import ParameterError
from ..model.spec import RunSpec, digest
from ..results import ResultsFolder, remove_stale_temps
from ..runtime.parallel import executor, in_process
from ..runtime.progress import stamped, ticker
from .archive import UnitStore
from .driver import coarse_step, seed_step
from .groups import Group, Slot, cached
from .index import archive_index, candidate_files, final_unit
from .jobs import JobContext, ResolveJob, resolve_job, search_map
from .ranking import MIDDLE_ITER, REFINE_MAX, Coarse, distinct_optima, ranking, start_records
from .refinement import better, carry, passed, result_objective
from .repair import repair_step

__all__ = ["DEFAULT_STARTS", "FINAL_ITER", "FEASIBLE", "final_ranking", "ranking_level", "distinct_optima",
           "level_step", "final_step", "deep_search"]

#: Starts per configuration of ``legmodel search`` (``reproduce``: ``Strategy().starts``).
DEFAULT_STARTS = 24


def ranking_level(spec: RunSpec, level: int | None = None) -> int:
    """The mesh size the starts are ranked on: ``level``, else the one before the last where the
    mesh has three sizes or more, else the first. ``ParameterError`` unless it is a size of the mesh
    before the last (the first of a single mesh)."""
    mesh = spec.mesh
    allowed = mesh[:-1] if len(mesh) > 1 else mesh
    if level is None:
        return mesh[-2] if len(mesh) > 2 else mesh[0]
    if level not in allowed:
        raise ParameterError(f"--level {level}: must be a size of the mesh {','.join(map(str, mesh))} before the "
                             f"last ({', '.join(map(str, allowed))})")
    return level


def level_step(slots: list[Slot], level: int, pool, contexts, say: Callable[[str], None],
               store: UnitStore) -> dict[int, list[Coarse]]:
    """Every converged distinct coarse optimum of each slot carried to ``level`` (``middle_job``, at
    most ``MIDDLE_ITER`` iterations per size); by slot index. On the first mesh: the optima as they are."""
    mine = {i: distinct_optima(sl.starts) or sorted(sl.starts, key=ranking)[:1]  # none converged: the best end
            for i, sl in enumerate(slots)}
    return carry(slots, mine, lambda i: level, MIDDLE_ITER, pool, contexts, say,
                 f"coarse optima carried to {level} segments", store.map)


#: Iteration cap per stage of a level optimum carried on to the final mesh (its release: ``RELEASE_ITER``).
FINAL_ITER = MIDDLE_ITER


def final_step(slots: list[Slot], carried: dict[int, list[Coarse]], pool, contexts, say: Callable[[str], None],
               store: UnitStore) -> dict[int, list[Coarse]]:
    """Every converged distinct optimum of the level carried on to the final mesh (``middle_job`` up
    to the last size, the release of held muscles included, at most ``FINAL_ITER`` iterations per
    stage), where they are ranked; by slot index. The level does not rank the final mesh's optima
    (config 4, seed 0, 24 starts: the best on 25 segments, 207.419, ended unconverged at 207.408 on 50,
    while one of 207.450 ended at 206.964)."""
    mine = {i: distinct_optima(carried.get(i, [])) or sorted(carried.get(i, []), key=ranking)[:1]
            for i in range(len(slots))}
    return carry(slots, mine, lambda i: slots[i].spec.mesh[-1], FINAL_ITER, pool, contexts, say,
                 "optima of the level carried on to the final mesh", store.map)


def _done_before(out: Path, specs: Sequence[RunSpec], keys: dict[str, str]) -> set[str]:
    """The configurations whose refined result this search wrote already (the archive's index
    says so, and the result file is converged and of the specification)."""
    try:
        old = json.loads((out / "archive" / "archive.json").read_text()).get("configurations", {})
    except (OSError, ValueError, AttributeError):
        return set()
    folder = ResultsFolder(out)
    return {s.config.label for s in specs if isinstance(old.get(s.config.label), dict)
            and old[s.config.label].get("refined_key") == keys[s.config.label] and cached(folder, s)}


#: Primal infeasibility below which a final-mesh end counts as a point of the problem, ranked by its
#: objective whether or not IPOPT converged there within ``FINAL_ITER`` (config 3 creeps on 50
#: segments: start 2 stood at 83.138 after 400 iterations, and converged at 83.0138 given more).
FEASIBLE = 1e-6


def final_ranking(c: Coarse) -> tuple[bool, float]:
    """The order of the optima carried to the final mesh: near-feasible ends first, then the lower objective."""
    return not (c.last.success or c.last.infeasibility <= FEASIBLE), c.last.objective


def _verify(slots: list[Slot], finals: dict[int, list[Coarse]], skip: set[str], pool, contexts,
            say: Callable[[str], None]) -> None:
    """Each slot's best end on the final mesh (``final_ranking``) solved on from there with the
    settings' whole budget (``resolve_job``: a few iterations where it converged already), verified and
    written; where it fails, the next, at most ``REFINE_MAX``. The slots in ``skip`` were written already."""
    ranked = {i: sorted(finals.get(i, []), key=final_ranking) for i, sl in enumerate(slots) if sl.label not in skip}
    done: dict[int, list] = {i: [] for i in ranked}
    for k in range(REFINE_MAX):
        todo = [(i, r[k]) for i, r in ranked.items() if k < len(r) and not any(passed(d) for d in done[i])]
        if not todo:
            break
        records = lambda sl: start_records(sl.starts, {}, -1, sl.spec.config.muscles)  # noqa: E731
        jobs = [ResolveJob(contexts(slots[i].spec), c, records(slots[i])) for i, c in todo]
        say(f"search: the best end on the final mesh of {len(jobs)} configuration(s) solved on and verified"
            + (" (the next best)" if k else ""))
        tick = ticker(len(jobs))
        line = lambda ds, tick=tick: say(tick() + f"config {ds.attrs['configuration']} start "  # noqa: E731
                                         f"{ds.attrs['candidate']}: {result_objective(ds):.6g} {ds.attrs['status']}")
        for (i, _), ds in zip(todo, search_map(resolve_job, jobs, pool, line), strict=True):
            done[i].append(ds)
    for i, mine in done.items():
        if not mine:
            continue
        best = mine[0]
        for ds in mine[1:]:
            best = ds if better(ds, best) else best
        at = {c.index: c for c in ranked[i]}
        starts = json.loads(best.attrs["starts"]) if isinstance(best.attrs["starts"], str) else best.attrs["starts"]
        for rec in starts:
            rec["chosen"] = rec["index"] == int(best.attrs["candidate"])
            if rec["index"] in at:
                rec.update(refined_objective=at[rec["index"]].last.objective,
                           refined_converged=at[rec["index"]].last.success)
        best.attrs["starts"] = json.dumps(starts)
        slots[i].group.folder.write(best)
        say(f"config {slots[i].label}: start {best.attrs['candidate']} written, {result_objective(best):.6g} "
            f"{'verified' if passed(best) else 'NOT VERIFIED'}")


def _shipped(carried: dict[int, list[Coarse]], finals: dict[int, list[Coarse]]) -> dict[int, list[Coarse]]:
    """The candidates to ship, per slot: the level's units of the ``REFINE_MAX`` best distinct
    optima of the final mesh (what a rebuild refines where the final result does not solve again)."""
    out = {}
    for i, mine in carried.items():
        best = []
        for f in sorted(finals.get(i, []), key=final_ranking):  # distinct ends, as distinct_optima tells them
            if len(best) < REFINE_MAX and all(abs(f.last.objective - b.last.objective) > 1e-4 * abs(b.last.objective)
                                              for b in best):
                best.append(f)
        at = {c.index: c for c in mine}
        out[i] = [at[f.index] for f in best if f.index in at]
    return out


def deep_search(specs: Sequence[RunSpec], out: str | Path, level: int | None = None, jobs: int | None = None,
                scheduler: str | None = None, progress: Callable[[str], None] | None = print,
                argv: Sequence[str] | None = None) -> dict:
    """Search every specification deeply into ``out`` (result files, ``summary.json`` and the
    archive, ``out/archive/``); returns the summary entries by label. ``jobs`` local processes (default:
    the cores) or the Dask cluster at ``scheduler``."""
    t0 = time.perf_counter()
    say = stamped(progress, t0)
    out = Path(out)
    levels = {ranking_level(s, level) for s in specs}
    if len(levels) != 1:
        raise ParameterError(f"the configurations rank on different levels {sorted(levels)}: give --level")
    lvl = levels.pop()
    group = Group(list(specs), out, list(specs))
    remove_stale_temps(out)
    store = UnitStore(out / "archive" / "units", say)
    method = "deep, ranked on the final mesh, the best solved on there from a polish"
    keys = {s.config.label: digest({"key": s.key(), "level": lvl, "search": method}) for s in specs}
    with executor(jobs, scheduler) as pool:
        def contexts(spec: RunSpec) -> JobContext:
            here = progress if in_process(pool) else None
            return JobContext(spec, str(group.folder.logs), progress is not None, here)

        slots = [Slot(group, s) for s in specs]
        coarse_step(slots, pool, contexts, say, store)
        seed_step(slots, pool, contexts, say, store)
        carried = level_step(slots, lvl, pool, contexts, say, store)
        finals = final_step(slots, carried, pool, contexts, say, store)
        skip = _done_before(out, specs, keys)
        for label in sorted(skip):
            say(f"config {label}: refined result {group.folder.file(label).name} of this search found")
        _verify(slots, finals, skip, pool, contexts, say)
        chosen = _shipped(carried, finals)
        repair_step([group], pool, contexts, say)
    summary = group.folder.update_summary([s.config.label for s in specs])
    wall = time.perf_counter() - t0
    written = {i: f for i, sl in enumerate(slots)  # the result as written (the certificate may have repaired it)
               if (ds := group.folder.checked(sl.spec.config)) is not None and (f := final_unit(ds, sl.starts))}
    files = candidate_files(store, slots, chosen, out / "archive", written)
    command = list(sys.argv if argv is None else argv)
    index = archive_index(slots, carried, chosen, files, lvl, summary, keys, wall, command, finals)
    for label, e in index["configurations"].items():
        tau = lambda t: "n/a" if t is None else f"{t:.3f}"  # noqa: E731
        say(f"config {label}: best on {lvl} segments {e['best_level']:.6g}, final {e['final']:.6g} "
            f"({'converged' if e['converged'] else 'NOT CONVERGED'}); Kendall's tau of the first mesh and {lvl} "
            f"segments over {e['carried']} starts {tau(e['kendall_tau'])}, of {lvl} segments and the final mesh "
            f"{tau(e.get('kendall_tau_final'))}")
    say(f"search: {store.found} units found in the archive, {store.solved} solved; {wall:.0f} s")
    return {s.config.label: summary[s.config.label] for s in specs if s.config.label in summary}  # missing: said
