"""The ``search`` command's engine: the global search run deeply, once, into an archive.

The configurations are searched together as ``reproduce`` searches them (stages (a)-(c) and every
start on the first mesh, ``driver.coarse_step``; the seeds, ``driver.seed_step``), but then every
converged distinct coarse optimum is carried to the ranking level (``level_step``; a size of the
mesh, by default the one before the last), where they are ranked again; the best there is refined
to the final mesh and verified as ``refinement.refine_step`` refines (``refine_chosen``; its
runner-up where it fails) and written as ``reproduce`` writes it. Every solve is kept as a unit of
the archive as it finishes (``archive.UnitStore``): a rerun solves only what is not there.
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
from .archive import UnitStore, archive_index, candidate_files
from .driver import coarse_step, seed_step
from .groups import Group, Slot, cached
from .jobs import JobContext, MiddleJob, middle_job
from .ranking import MIDDLE_ITER, REFINE_MAX, Coarse, ranking
from .refinement import refine_chosen
from .repair import repair_step

__all__ = ["DEFAULT_STARTS", "ranking_level", "distinct_optima", "level_step", "deep_search"]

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


def distinct_optima(starts: Sequence[Coarse]) -> list[Coarse]:
    """The converged starts, best first, one of each objective (within 1e-4 of the best, as
    ``ranking.candidates`` tells them apart)."""
    ok = sorted((s for s in starts if s.last.success), key=lambda s: s.last.objective)
    out: list[Coarse] = []
    for s in ok:
        if all(abs(s.last.objective - c.last.objective) > 1e-4 * abs(ok[0].last.objective) for c in out):
            out.append(s)
    return out


def level_step(slots: list[Slot], level: int, pool, contexts, say: Callable[[str], None],
               store: UnitStore) -> dict[int, list[Coarse]]:
    """Every converged distinct coarse optimum of each slot carried to ``level`` (``middle_job``, at
    most ``MIDDLE_ITER`` iterations per size); by slot index. On the first mesh: the optima as they are."""
    carried: dict[int, list[Coarse]] = {}
    todo, owner = [], []
    for i, sl in enumerate(slots):
        mine = distinct_optima(sl.starts) or sorted(sl.starts, key=ranking)[:1]  # none converged: the best end
        if level == sl.spec.mesh[0]:
            carried[i] = mine
            continue
        todo += [MiddleJob(contexts(sl.spec), c, MIDDLE_ITER, level) for c in mine]
        owner += [i] * len(mine)
    if todo:
        say(f"search: {len(todo)} coarse optima carried to {level} segments")
        tick = ticker(len(todo))
        results = store.map(middle_job, todo, pool, lambda r: say(
            tick() + f"config {r.label} start {r.index} on {level}: {r.last.objective:.6g} {r.last.status}"))
        for i, r in zip(owner, results, strict=True):
            carried.setdefault(i, []).append(r)
    return carried


def _chosen(carried: list[Coarse]) -> list[Coarse]:
    """The candidates on the ranking level: the ``REFINE_MAX`` best distinct ones, converged first."""
    ranked = sorted(carried, key=ranking)
    return (distinct_optima(ranked) or ranked)[:REFINE_MAX]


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


def _refine(slots: list[Slot], carried: dict[int, list[Coarse]], level: int, skip: set[str], pool, contexts,
            say: Callable[[str], None]) -> dict[int, list[Coarse]]:
    """The best on the ranking level refined to the final mesh, verified and written (the slots in
    ``skip`` were already); returns each slot's candidates."""
    chosen = {i: _chosen(c) for i, c in carried.items()}
    todo = [i for i, sl in enumerate(slots) if sl.label not in skip]
    middle = {j: {c.index: c.last.objective for c in carried[i]}
              for j, i in enumerate(todo) if level != slots[i].spec.mesh[0]}
    mine = [slots[i] for i in todo]
    picked = {j: chosen[i] if j in middle or len(slots[i].spec.mesh) > 1 else chosen[i][:1]
              for j, i in enumerate(todo)}
    for j, best in refine_chosen(mine, picked, middle, pool, contexts, say).items():
        mine[j].group.folder.write(best)
    return chosen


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
    keys = {s.config.label: digest({"key": s.key(), "level": lvl, "search": "deep"}) for s in specs}
    with executor(jobs, scheduler) as pool:
        def contexts(spec: RunSpec) -> JobContext:
            here = progress if in_process(pool) else None
            return JobContext(spec, str(group.folder.logs), progress is not None, here)

        slots = [Slot(group, s) for s in specs]
        coarse_step(slots, pool, contexts, say, store)
        seed_step(slots, pool, contexts, say, store)
        carried = level_step(slots, lvl, pool, contexts, say, store)
        skip = _done_before(out, specs, keys)
        for label in sorted(skip):
            say(f"config {label}: refined result {group.folder.file(label).name} of this search found")
        chosen = _refine(slots, carried, lvl, skip, pool, contexts, say)
        repair_step([group], pool, contexts, say)
    summary = group.folder.update_summary([s.config.label for s in specs])
    wall = time.perf_counter() - t0
    files = candidate_files(store, slots, chosen, out / "archive")
    command = list(sys.argv if argv is None else argv)
    index = archive_index(slots, carried, chosen, files, lvl, summary, keys, wall, command)
    for label, e in index["configurations"].items():
        tau = "n/a" if e["kendall_tau"] is None else f"{e['kendall_tau']:.3f}"
        say(f"config {label}: best on {lvl} segments {e['best_level']:.6g}, final {e['final']:.6g} "
            f"({'converged' if e['converged'] else 'NOT CONVERGED'}); rank agreement of the first mesh "
            f"and {lvl} segments over {e['carried']} starts: Kendall's tau {tau}")
    say(f"search: {store.found} units found in the archive, {store.solved} solved; {wall:.0f} s")
    return {s.config.label: summary[s.config.label] for s in specs if s.config.label in summary}  # missing: said
