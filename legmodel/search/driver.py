"""Solve, verify and save configurations: the ``reproduce`` command's engine.

Each configuration's run is one ``RunSpec``; its key (stored in the result file) decides whether
a rerun loads the file instead of solving. The configurations of one reproduction are searched
together: stages (a)-(c) and the starts on the first mesh (``coarse_step``), each seeded from the
others' results (``seed_step``), the candidates refined (``refinement``), and the nesting
certificate checked, and repaired where it fails, on the final results, cached ones included
(``repair``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Protocol

from ..model.configurations import Configuration, distinct
from ..model.params import LegParams, Method, ParameterError, ProblemSettings, Weights
from ..model.spec import RunSpec, Strategy, digest
from ..model.tasks import TaskSequence
from ..ocp.nesting import maps_into, used_muscles
from ..ocp.problem import StageResult
from ..results import cached_json, write_json
from ..runtime.parallel import executor, in_process
from ..runtime.progress import stamped, ticker
from .ahead import Ahead
from .groups import Contexts, Group, Slot, cached, todo
from .jobs import FixedJob, JobContext, SeedJob, StartJob, fixed_job, rigid_job, search_map, seed_job, start_job
from .ranking import REFINE_MAX
from .rebuild import Match, archive_folders, covers, find, rebuild_step, shipped
from .refinement import refine_step
from .repair import repair_step
from .starts import start_plan

__all__ = ["reproduce", "reproduce_groups", "Group", "cached", "specs_for", "planned_jobs", "INFEASIBLE",
           "search_once", "coarse_step", "seed_step", "Units"]

INFEASIBLE = {"Infeasible_Problem_Detected", "Restoration_Failed", "Local_Infeasibility"}


def specs_for(configs: Sequence[int | str | Configuration | dict], tasks: str | Path | list | TaskSequence = "paper",
              weights: Weights | None = None, settings: ProblemSettings | None = None, leg: LegParams | None = None,
              method: Method | None = None, strategy: Strategy | None = None,
              overrides: list[str] | dict | None = None) -> list[RunSpec]:
    """One validated specification per configuration (every value checked before any solve), a
    configuration named twice once (``configurations.distinct``); a task sequence's ``reading`` is
    applied first, then ``overrides``."""
    if not configs:
        raise ParameterError("no configuration requested")
    specs = [RunSpec(c, tasks, weights or Weights(), settings or ProblemSettings(), leg or LegParams(),
                     method or Method(), strategy or Strategy()) for c in distinct(configs)[0]]
    if specs[0].tasks.reading:  # a fitted sequence brings the reading it was fitted under
        try:
            specs = [s.override(dict(s.tasks.reading)) for s in specs]
        except ParameterError as err:
            raise ParameterError(f"tasks {specs[0].tasks.name}: its reading: {err}") from None
    if overrides:
        specs = [s.override(overrides) for s in specs]
    return specs


def planned_jobs(groups: list[Group], use_cache: bool = True) -> int:
    """An estimate of the search's jobs before it starts: per configuration to solve, its coarse
    starts (and stage (c) before them), the candidates on the middle mesh (at most ``REFINE_MAX``
    and the motion-distinct one) and one refinement.
    Seeds and repairs depend on the results and are not counted (their tickers add them). A
    configuration a shipped archive covers counts its rebuild: stage (c), the paper's start, its
    carry to the level and the final solve."""
    n, folders = 0, shipped()
    quiet = lambda line: None  # noqa: E731  (the run itself says what the archives hold)
    for g in groups:
        for s in todo(g, use_cache):
            if folders and find(s, folders, quiet) is not None:
                n += 4 if s.config.codesigned else 3
                continue
            extra = 1 if s.config.codesigned else 0  # stage (c); the motion-distinct candidate
            middle = REFINE_MAX + extra if len(s.mesh) > 2 else 0
            n += len(start_plan(s)) + extra + middle + 1
    return n


class Units(Protocol):
    """Where the search's solves are kept as they finish (``search.archive.UnitStore``): ``map`` is
    ``search_map`` that takes the jobs it holds from its files, ``rigid`` is ``rigid_job`` so."""

    def map(self, fn: Callable, jobs: Sequence, pool: object | None, done: Callable | None = None) -> list: ...

    def rigid(self, spec: RunSpec, log_dir: str | None = None) -> StageResult: ...


def _rigid_key(spec: RunSpec) -> str:
    """What stage (a) depends on: all but the muscles."""
    return spec.replace(config=Configuration("rigid", (), spec.config.params)).key()


def coarse_step(slots: list[Slot], pool, contexts: Contexts, say: Callable[[str], None],
                units: Units | None = None) -> None:
    """Stages (a)-(c) and every start of stage (d) on the first mesh; ``units`` (the ``search``
    command's archive): each solve taken from it where it holds one, else run and saved there."""
    run, solo = (search_map, rigid_job) if units is None else (units.map, units.rigid)
    rigid: dict[str, object] = {}
    for sl in slots:
        key = _rigid_key(sl.spec)
        if key not in rigid:
            rigid[key] = solo(sl.spec, str(sl.group.folder.logs))
    plans = [start_plan(sl.spec)[:1] if sl.archived else start_plan(sl.spec) for sl in slots]  # archived: its own
    todo, owner = [], []
    for i, sl in enumerate(slots):
        starts = [plans[i][0]] if sl.spec.config.codesigned else plans[i]
        todo += [FixedJob(contexts(sl.spec), rigid[_rigid_key(sl.spec)], p, j) for j, p in enumerate(starts)]
        owner += [i] * len(starts)
    say(f"search: stages (a)-(c) on the first mesh, {len(todo)} solves")
    fixed = {}
    tick = ticker(len(todo))
    done = lambda r: say(tick() + f"config {r.label} stage (c) done")  # noqa: E731
    for i, r in zip(owner, run(fixed_job, todo, pool, done), strict=True):
        if slots[i].spec.config.codesigned:
            fixed[i] = r
        else:
            slots[i].starts.append(r)
            say(r.line())
    todo, owner = [], []
    for i, f in fixed.items():
        todo += [StartJob(contexts(slots[i].spec), p, j, f.last, f.stages) for j, p in enumerate(plans[i])]
        owner += [i] * len(plans[i])
    say(f"search: {len(todo)} starts of stage (d) on the first mesh")
    tick = ticker(len(todo))
    for i, r in zip(owner, run(start_job, todo, pool, lambda r: say(tick() + r.line())), strict=True):
        slots[i].starts.append(r)


def seed_step(slots: list[Slot], pool, contexts: Contexts, say: Callable[[str], None],
              units: Units | None = None) -> None:
    """Every configuration from each other's best coarse optimum, where that is a point of it
    (``units``: as ``coarse_step``'s)."""
    run = search_map if units is None else units.map
    todo, owner = [], []
    best = [sl.best() for sl in slots]
    for a, ra in zip(slots, best, strict=True):
        if ra is None:
            continue
        design = a.spec.config.split_design(ra.last.solution.gamma)
        used = used_muscles(a.spec.config, {name: k for name, (k, _) in design.items()})
        for i, b in enumerate(slots):
            own = b.best()
            # a seed above b's best start could only find b's best again by luck: from the baseline
            # (all muscles entering switched off) the starts stayed there, 480 against 49, in 33-87 s each
            useful = own is None or ra.last.objective < own.last.objective
            if (b.group is a.group and b.spec.config.codesigned and useful and not b.archived
                    and maps_into(a.spec.config, used, b.spec.config)):
                todo.append(SeedJob(contexts(b.spec), a.spec, ra.last, a.label, len(b.starts) + owner.count(i),
                                    b.starts[0].stages[:-1]))
                owner.append(i)
    say(f"search: {len(todo)} cross-configuration seeds on the first mesh")
    tick = ticker(len(todo))
    for i, r in zip(owner, run(seed_job, todo, pool, lambda r: say(tick() + r.line())), strict=True):
        slots[i].starts.append(r)


def _report(groups: list[Group], say: Callable[[str], None]) -> list[dict]:
    """Each group's summary (label -> entry), with a line per configuration solved and per
    infeasible stage."""
    out = []
    for g in groups:
        labels = [s.config.label for s in g.specs]
        data = g.folder.update_summary(labels)
        out.append({label: data[label] for label in labels if label in data})
        for label in labels:
            e = data.get(label)
            for st in (e or {}).get("stages", []):
                if st["status"] in INFEASIBLE:
                    say(f"config {label}: IPOPT reports the {st['stage']} stage infeasible ({st['status']}); check "
                        f"T_max, the waypoints and the ZMP bounds")
            if e is not None and any(s.config.label == label for s in g.todo):
                say(f"config {label}: {'converged' if e['converged'] else 'NOT CONVERGED'}, objective "
                    f"{e['objective']:.6g}, E_total = {e['E_total']:.4g} J, T_total = {e['T_total']:.3g} s")
    return out


def _sources(groups: list[Group], archives: Sequence[str | Path] | None,
             say: Callable[[str], None]) -> tuple[dict[int, dict[str, Match]], str | None]:
    """The archives covering each group's configurations (by group index, then label): the shipped
    ones where ``archives`` is None, none where it is empty (``reproduce --fresh``); and what the
    archives hold, in words (None: none was looked for)."""
    if archives is not None and not archives:
        return {}, None
    folders = shipped() if archives is None else archive_folders(archives)
    found = {j: {s.config.label: m for s in g.specs if (m := find(s, folders, say)) is not None}
             for j, g in enumerate(groups)}
    return found, covers(folders) if folders else ""


def _slots(groups: list[Group], found: dict[int, dict[str, Match]], held: str | None,
           say: Callable[[str], None]) -> tuple[list[Slot], dict[int, Match]]:
    """The slots to solve, those covered by an archive marked (their candidates read), and the
    matches of those by slot index; a line each on where its optimum will come from."""
    slots, matches = [], {}
    for j, g in enumerate(groups):
        for s in g.todo:
            m = found.get(j, {}).get(s.config.label)
            loaded = m is not None and m.load(say)
            if loaded:
                matches[len(slots)] = m
                say(m.line())
            elif held is not None:
                why = "its candidates do not read" if m is not None else \
                    f"no archive covers its specification ({f'they hold: {held}' if held else 'none found'})"
                say(f"config {s.config.label}: {why}; searched as without one, from {s.strategy.starts} starts")
            slots.append(Slot(g, s, archived=loaded))
    return slots, matches


def reproduce_groups(groups: list[Group], pool: Executor | object | None = None,
                     progress: Callable[[str], None] | None = print, use_cache: bool = True,
                     archives: Sequence[str | Path] | None = None) -> list[dict]:
    """Search every group's configurations, write their results and summaries.

    Returns one summary (label -> entry) per group. Cached results are not re-solved, but take
    part in the certificate (and may be replaced by a better repaired one). A configuration an
    archive covers (``archives``: folders; None: the shipped ones; empty: none) is rebuilt from it
    (``rebuild``), the others searched.
    """
    t0 = time.perf_counter()
    say = stamped(progress, t0)
    found, held = _sources(groups, archives, say)
    for j, g in enumerate(groups):
        g.out = Path(g.out)
        mine = found.get(j, {})
        g.todo = todo(g, use_cache, {s.config.label: mine[s.config.label].source if s.config.label in mine
                                     else "search" for s in g.specs})
        for s in g.specs:
            if s not in g.todo:
                say(f"config {s.config.label}: cached result {g.folder.file(s.config)} (key {s.key()})")

    def contexts(spec: RunSpec) -> JobContext:
        g = next(g for g in groups if spec in g.specs)
        return JobContext(spec, str(g.folder.logs), progress is not None, progress if in_process(pool) else None)

    slots, matches = _slots(groups, found, held, say)
    if slots:
        rebuilt = [i for i, sl in enumerate(slots) if sl.archived]
        archived, by_index = [slots[i] for i in rebuilt], {k: matches[i] for k, i in enumerate(rebuilt)}
        ahead = Ahead(archived, by_index, pool, contexts, say)  # the archive's finals, beside the starts
        coarse_step(slots, pool, contexts, say)
        seed_step(slots, pool, contexts, say)
        searched = [sl for sl in slots if not sl.archived]
        if searched:
            refine_step(searched, pool, contexts, say)
        rebuild_step(archived, by_index, pool, contexts, say, ahead)
    repair_step(groups, pool, contexts, say)
    out = _report(groups, say)
    say(f"search: {time.perf_counter() - t0:.0f} s")
    return out


def search_once(group: Group, pool: Executor | object | None = None,
                progress: Callable[[str], None] | None = print) -> dict[str, dict]:
    """``reproduce_groups`` for one group of a study, at most once: a configuration that did not
    converge is reported from its file, not searched again by every later call (the book's
    notebooks each ask). Summary entries by label."""
    key = digest([s.key() for s in group.specs])
    done = Path(group.out) / "searched.json"
    fresh = cached_json(done, key) is not None  # a damaged record (not an object, not JSON) is said and redone
    if not (fresh and all(group.folder.checked(s.config) is not None for s in group.specs)):  # damaged: again
        t0 = time.perf_counter()
        reproduce_groups([group], pool, progress)
        write_json({"key": key, "wall_s": time.perf_counter() - t0}, done)
    summary = group.folder.summary()
    missing = [s.config.label for s in group.specs if s.config.label not in summary]
    if missing:  # set aside as damaged after its search: the next call searches it again
        raise FileNotFoundError(f"no result for configuration(s) {', '.join(missing)} in {group.out} after the search "
                                "(see the lines above); run again to solve them")
    return {s.config.label: summary[s.config.label] for s in group.specs}


def reproduce(specs: Sequence[RunSpec], out: str | Path = "results", progress: Callable[[str], None] | None = print,
              use_cache: bool = True, jobs: int | None = None, scheduler: str | None = None,
              archives: Sequence[str | Path] | None = None) -> dict:
    """Solve, verify and save every specification; returns the summary entries by configuration label.

    ``jobs`` (default: the cores available) local processes, or the Dask cluster at ``scheduler``;
    ``archives``: rebuild from these archives where they cover a configuration (None: the shipped
    ones, ``rebuild.ARCHIVES``; empty: search every configuration).
    """
    with executor(jobs, scheduler) as pool:
        return reproduce_groups([Group(list(specs), Path(out))], pool, progress, use_cache, archives)[0]
