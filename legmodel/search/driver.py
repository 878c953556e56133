"""Solve, verify and save configurations: the ``reproduce`` command's engine.

Each configuration's run is one ``RunSpec``; its key (stored in the result file) decides whether
a rerun loads the file instead of solving. The configurations of one reproduction are searched
together (``search``): each is seeded from the others' results, and the nesting certificate is
checked, and repaired where it fails, on the final results (cached ones included).
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from pathlib import Path

from ..model.configurations import Configuration
from ..model.params import LegParams, Method, ParameterError, ProblemSettings, Weights
from ..model.spec import RunSpec, Strategy, digest
from ..model.tasks import TaskSequence
from ..ocp.nesting import maps_into, used_muscles, violations
from ..results import ResultsFolder, result_attrs, write_json
from ..runtime.parallel import run_map
from ..runtime.pool import process_pool
from ..runtime.progress import stamped, ticker
from ..solve.stages import RELEASE_ITER
from . import jobs as sj

__all__ = ["reproduce", "reproduce_groups", "Group", "cached", "specs_for", "default_jobs", "planned_jobs",
           "INFEASIBLE", "REPAIR_ROUNDS", "search_once"]

INFEASIBLE = {"Infeasible_Problem_Detected", "Restoration_Failed", "Local_Infeasibility"}
#: Rounds of the certificate's repair (a repaired configuration may in turn seed another).
REPAIR_ROUNDS = 2


def default_jobs() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def specs_for(configs: Sequence[int | str | Configuration | dict], tasks: str | Path | list | TaskSequence = "paper",
              weights: Weights | None = None, settings: ProblemSettings | None = None, leg: LegParams | None = None,
              method: Method | None = None, strategy: Strategy | None = None,
              overrides: list[str] | dict | None = None) -> list[RunSpec]:
    """One validated specification per configuration (every value checked before any solve); a task
    sequence's ``reading`` is applied first, then ``overrides``."""
    if not configs:
        raise ParameterError("no configuration requested")
    specs = [RunSpec(c, tasks, weights or Weights(), settings or ProblemSettings(), leg or LegParams(),
                     method or Method(), strategy or Strategy()) for c in configs]
    if specs[0].tasks.reading:  # a fitted sequence brings the reading it was fitted under
        try:
            specs = [s.override(dict(s.tasks.reading)) for s in specs]
        except ParameterError as err:
            raise ParameterError(f"tasks {specs[0].tasks.name}: its reading: {err}") from None
    if overrides:
        specs = [s.override(overrides) for s in specs]
    return specs


def cached(folder: ResultsFolder, spec: RunSpec) -> bool:
    """Whether ``folder`` holds a converged result of ``spec`` (decided from its attributes)."""
    path = folder.file(spec.config)
    if not path.exists():
        return False
    try:
        attrs = result_attrs(path)  # the arrays are not needed to decide
    except (OSError, ValueError):
        return False
    return attrs.get("cache_key") == spec.key() and bool(attrs.get("converged"))


@dataclasses.dataclass
class Group:
    """The configurations of one reproduction (one problem, one results folder), searched together."""

    specs: list[RunSpec]
    out: Path
    todo: list[RunSpec] = dataclasses.field(default_factory=list)

    @property
    def folder(self) -> ResultsFolder:
        return ResultsFolder(self.out)


def planned_jobs(groups: list[Group], use_cache: bool = True) -> int:
    """An estimate of the search's jobs before it starts: per configuration to solve, its coarse
    starts (and stage (c) before them), the candidates on the middle mesh (at most ``REFINE_MAX``
    and the motion-distinct one) and one refinement.
    Seeds and repairs depend on the results and are not counted (their tickers add them)."""
    n = 0
    for g in groups:
        for s in _todo(g, use_cache):
            extra = 1 if s.config.codesigned else 0  # stage (c); the motion-distinct candidate
            middle = sj.REFINE_MAX + extra if len(s.mesh) > 2 else 0
            n += len(sj.start_plan(s)) + extra + middle + 1
    return n


def _todo(group: Group, use_cache: bool) -> list[RunSpec]:
    """The group's specifications without a cached, converged result."""
    return [s for s in group.specs if not (use_cache and cached(group.folder, s))]


def _rigid_key(spec: RunSpec) -> str:
    """What stage (a) depends on: all but the muscles."""
    return spec.replace(config=Configuration("rigid", (), spec.config.params)).key()


@dataclasses.dataclass
class _Slot:
    """One configuration to solve: its group, specification and the starts found so far."""

    group: Group
    spec: RunSpec
    starts: list[dict] = dataclasses.field(default_factory=list)

    @property
    def label(self) -> str:
        return self.spec.config.label

    def best(self) -> dict | None:
        ok = [r for r in self.starts if r["stages"][-1].success]
        return min(ok, key=lambda r: r["stages"][-1].objective, default=None)


def _line(r: dict) -> str:
    last = r["stages"][-1]
    return (f"config {r['label']} start {r['index']} ({r['kind']}): {last.objective:.6g} {last.status}, "
            f"{last.wall_s:.0f} s")


def _coarse(slots: list[_Slot], pool, common: Callable[[RunSpec], dict], say: Callable[[str], None]) -> None:
    """Stages (a)-(c) and every start of stage (d) on the first mesh."""
    rigid: dict[str, object] = {}
    for sl in slots:
        key = _rigid_key(sl.spec)
        if key not in rigid:
            rigid[key] = sj.rigid_job(sl.spec, str(sl.group.folder.logs))
    base = [{**common(sl.spec), "rigid": rigid[_rigid_key(sl.spec)]} for sl in slots]
    plans = [sj.start_plan(sl.spec) for sl in slots]
    jobs, owner = [], []
    for i, sl in enumerate(slots):
        starts = [plans[i][0]] if sl.spec.config.codesigned else plans[i]
        jobs += [{**base[i], "start": p, "index": j} for j, p in enumerate(starts)]
        owner += [i] * len(starts)
    say(f"search: stages (a)-(c) on the first mesh, {len(jobs)} solves")
    fixed: dict[int, dict] = {}
    tick = ticker(len(jobs))
    done = lambda r: say(tick() + f"config {r['label']} stage (c) done")  # noqa: E731
    for i, r in zip(owner, run_map(sj.fixed_job, jobs, pool, done), strict=True):
        if slots[i].spec.config.codesigned:
            fixed[i] = r
        else:
            slots[i].starts.append(r)
            say(_line(r))
    jobs, owner = [], []
    for i, f in fixed.items():
        jobs += [{**base[i], "start": p, "index": j, "fixed": f["stages"][-1], "before": f["stages"]}
                 for j, p in enumerate(plans[i])]
        owner += [i] * len(plans[i])
    say(f"search: {len(jobs)} starts of stage (d) on the first mesh")
    tick = ticker(len(jobs))
    for i, r in zip(owner, run_map(sj.start_job, jobs, pool, lambda r: say(tick() + _line(r))), strict=True):
        slots[i].starts.append(r)


def _seeds(slots: list[_Slot], pool, common: Callable[[RunSpec], dict], say: Callable[[str], None]) -> None:
    """Every configuration from each other's best coarse optimum, where that is a point of it."""
    jobs, owner = [], []
    best = [sl.best() for sl in slots]
    for a, ra in zip(slots, best, strict=True):
        if ra is None:
            continue
        design = a.spec.config.split_design(ra["stages"][-1].solution.gamma)
        used = used_muscles(a.spec.config, {name: k for name, (k, _) in design.items()})
        for i, b in enumerate(slots):
            own = b.best()
            # a seed above b's best start could only find b's best again by luck: from the baseline
            # (all muscles entering switched off) the starts stayed there, 480 against 49, in 33-87 s each
            useful = own is None or ra["stages"][-1].objective < own["stages"][-1].objective
            if (b.group is a.group and b.spec.config.codesigned and useful
                    and maps_into(a.spec.config, used, b.spec.config)):
                sj.append({**common(b.spec), "source_spec": a.spec, "source": ra["stages"][-1], "from": a.label,
                             "index": len(b.starts) + owner.count(i), "before": b.starts[0]["stages"][:-1]})
                owner.append(i)
    say(f"search: {len(jobs)} cross-configuration seeds on the first mesh")
    tick = ticker(len(jobs))
    for i, r in zip(owner, run_map(sj.seed_job, jobs, pool, lambda r: say(tick() + _line(r))), strict=True):
        slots[i].starts.append(r)


def _middle(slots: list[_Slot], pool, common: Callable[[RunSpec], dict],
            say: Callable[[str], None]) -> tuple[dict[int, list[dict]], dict[int, dict[int, float]]]:
    """Each configuration's candidates: the best few coarse optima, compared again on the middle
    mesh where there is one (the best there goes on). Returns them and the middle objectives."""
    chosen, middle, jobs, owner = {}, {}, [], []
    for i, sl in enumerate(slots):
        cands = sj.candidates(sl.starts)
        if len(sl.spec.mesh) > 2 and len(cands) > 1:
            jobs += [{**common(sl.spec), "candidate": c, "max_iter": sj.MIDDLE_ITER if j else None}
                     for j, c in enumerate(cands)]
            owner += [i] * len(cands)
        else:  # on a single mesh the candidates are final already: the best is the answer
            chosen[i] = cands if len(sl.spec.mesh) > 1 else cands[:1]
    if jobs:
        say(f"search: {len(jobs)} candidates compared on {slots[owner[0]].spec.mesh[-2]} segments")
        tick = ticker(len(jobs))
        results = run_map(sj.middle_job, jobs, pool, lambda r: say(
            tick() + f"config {r['label']} candidate {r['index']}: {r['stages'][-1].objective:.6g} "
            f"{r['stages'][-1].status}"))
        for i in sorted(set(owner)):
            mine = [r for j, r in zip(owner, results, strict=True) if j == i]
            middle[i] = {r["index"]: r["stages"][-1].objective for r in mine}
            chosen[i] = sorted(mine, key=lambda c: (not c["stages"][-1].success, c["stages"][-1].objective))
    return chosen, middle


def _refine(slots: list[_Slot], pool, common: Callable[[RunSpec], dict], say: Callable[[str], None]) -> None:
    """The candidates refined to the final mesh and verified; the best refined one written.

    Each configuration's best candidate goes first. Where it does not converge, the runner-up of the
    middle mesh is refined. A runner-up that converged on the middle mesh is a fallback good enough
    that the best's release gets its polish only: measured (config 4, seed 1), the release's
    refinement loop crept for 800 iterations (515 s on one core) and failed, and the runner-up then
    converged lower in 46 s. Where the runner-up fails too, the best is refined again in full.
    """
    chosen, middle = _middle(slots, pool, common, say)
    ranked = {i: chosen[i][1:] for i in chosen if i in middle and chosen[i][1:]}  # the middle mesh's runners-up
    handed = {i for i, r in ranked.items() if r[0]["stages"][-1].success}
    first = {i: c[:1] if i in middle else c for i, c in chosen.items()}
    done: dict[int, list] = {i: [] for i in range(len(slots))}
    failed = lambda: {i for i in done if not any(d.attrs["converged"] for d in done[i])}  # noqa: E731
    plan = {i: [(c, 0 if i in handed else RELEASE_ITER) for c in cands] for i, cands in first.items()}
    _refine_round(slots, plan, pool, common, say, "", done)
    plan = {i: [(ranked[i][0], RELEASE_ITER)] for i in ranked if i in failed()}
    _refine_round(slots, plan, pool, common, say, " (runners-up)", done)
    plan = {i: [(first[i][0], RELEASE_ITER)] for i in handed if i in failed()}  # its runner-up failed too
    _refine_round(slots, plan, pool, common, say, " (in full, the runners-up failed)", done)
    for i, sl in enumerate(slots):
        mine = done[i]
        best = mine[0]
        for ds in mine[1:]:
            best = ds if _better(ds, best) else best
        _record_refined(best, {int(d.attrs["candidate"]): d for d in mine}, middle.get(i, {}))
        sl.group.folder.write(best)


def _refine_round(slots: list[_Slot], plan: dict[int, list[tuple[dict, int]]], pool,
                  common: Callable[[RunSpec], dict], say: Callable[[str], None], label: str,
                  done: dict[int, list]) -> None:
    """One round of ``_refine``: the planned (candidate, release budget) pairs, their results added to ``done``."""
    jobs, owner = [], []
    for i, pairs in sorted(plan.items()):  # in the slots' order
        sl = slots[i]
        records = sj.start_records(sl.starts, {}, -1, len(sl.spec.config.muscles))
        jobs += [{**common(sl.spec), "candidate": c, "starts": records, "release_budget": b} for c, b in pairs]
        owner += [i] * len(pairs)
    if not jobs:
        return
    say(f"search: {len(jobs)} candidate(s) refined to the final mesh{label}")
    tick = ticker(len(jobs))
    results = run_map(sj.refine_job, jobs, pool, lambda ds: say(
        tick() + f"config {ds.attrs['configuration']} candidate {ds.attrs['candidate']} refined: "
        f"{_objective(ds):.6g} {ds.attrs['status']}"))
    for i, ds in zip(owner, results, strict=True):
        done[i].append(ds)


def _attr(ds, name: str):
    value = ds.attrs[name]
    return json.loads(value) if isinstance(value, str) else value


def _objective(ds) -> float:
    return float(_attr(ds, "stages")[-1]["objective"])


def _passed(ds) -> bool:
    return bool(ds.attrs["converged"]) and bool(_attr(ds, "verification").get("passed"))


def _better(ds, than) -> bool:
    """Converged and verified first, then the lower objective."""
    return (_passed(ds), -_objective(ds)) > (_passed(than), -_objective(than))


def _record_refined(ds, refined: dict, middle: dict[int, float]) -> None:
    """Each start's middle-mesh and refined objectives in the chosen result's start records."""
    starts = _attr(ds, "starts")
    for rec in starts:
        d = refined.get(rec["index"])
        rec["chosen"] = d is ds
        if rec["index"] in middle:
            rec["middle_objective"] = middle[rec["index"]]
        if d is not None:
            rec.update(refined_objective=_objective(d), refined_converged=bool(d.attrs["converged"]))
    ds.attrs["starts"] = json.dumps(starts)


def _repair(groups: list[Group], pool, common: Callable[[RunSpec], dict], say: Callable[[str], None]) -> None:
    """Where the nesting certificate fails, the contained configuration solved from the result of
    the one it contains; kept when it converges, verifies and is better."""
    for _ in range(REPAIR_ROUNDS):
        jobs, owner = [], []
        for g in groups:
            labels = [s.config.label for s in g.specs]
            entries = {label: e for label, e in g.folder.update_summary(labels).items() if label in labels}
            worst: dict[str, dict] = {}
            for v in violations(entries):
                if v["to"] not in worst or v["objective_from"] < worst[v["to"]]["objective_from"]:
                    worst[v["to"]] = v
            for v in worst.values():
                spec = next(s for s in g.specs if s.config.label == v["to"])
                src = g.folder.read(v["from"])
                starts = g.folder.read(v["to"]).attrs["starts"]
                sj.append({**common(spec), "source": src, "from": v["from"], "objective_from": v["objective_from"],
                             "starts": starts})
                owner.append(g)
                say(f"certificate: config {v['to']} ({v['objective_to']:.6g}) is worse than config {v['from']} "
                    f"({v['objective_from']:.6g}), whose result is a point of it: solving {v['to']} from it")
        if not jobs:
            return
        tick = ticker(len(jobs))
        for g, job, ds in zip(owner, jobs, run_map(sj.repair_job, jobs, pool), strict=True):
            current = g.folder.read(job["spec"].config)
            better = _passed(ds) and _objective(ds) < _objective(current)
            say(f"  {tick()}config {job['spec'].config.label} from {job['from']}: {_objective(ds):.6g} "
                f"{ds.attrs['status']} -> {'kept' if better else 'not better, discarded'}")
            if better:
                g.folder.write(ds)


def reproduce_groups(groups: list[Group], pool: Executor | object | None = None,
                     progress: Callable[[str], None] | None = print, use_cache: bool = True) -> list[dict]:
    """Search every group's configurations (``search``), write their results and summaries.

    Returns one summary (label -> entry) per group. Cached results are not re-solved, but take
    part in the certificate (and may be replaced by a better repaired one).
    """
    t0 = time.perf_counter()
    say = stamped(progress, t0)
    for g in groups:
        g.out = Path(g.out)
        g.todo = _todo(g, use_cache)
        for s in g.specs:
            if s not in g.todo:
                say(f"config {s.config.label}: cached result {g.folder.file(s.config)} (key {s.key()})")

    def common(spec: RunSpec) -> dict:
        g = next(g for g in groups if spec in g.specs)
        job = {"spec": spec, "log_dir": None if hasattr(pool, "gather") else str(g.folder.logs),
               "verbose": progress is not None}
        return {**job, "progress": progress} if pool is None else job

    slots = [_Slot(g, s) for g in groups for s in g.todo]
    if slots:
        _coarse(slots, pool, common, say)
        _seeds(slots, pool, common, say)
        _refine(slots, pool, common, say)
    _repair(groups, pool, common, say)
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
    say(f"search: {time.perf_counter() - t0:.0f} s")
    return out


def search_once(group: Group, pool: Executor | object | None = None,
                progress: Callable[[str], None] | None = print) -> dict[str, dict]:
    """``reproduce_groups`` for one group of a study, at most once: a configuration that did not
    converge is reported from its file, not searched again by every later call (the book's
    notebooks each ask). Summary entries by label."""
    key = digest([s.key() for s in group.specs])
    done = Path(group.out) / "searched.json"
    try:
        fresh = json.loads(done.read_text()).get("key") == key
    except (OSError, ValueError):
        fresh = False
    if not (fresh and all(group.folder.exists(s.config) for s in group.specs)):
        t0 = time.perf_counter()
        reproduce_groups([group], pool, progress)
        write_json({"key": key, "wall_s": time.perf_counter() - t0}, done)
    summary = group.folder.summary()
    return {s.config.label: summary[s.config.label] for s in group.specs}


def reproduce(specs: Sequence[RunSpec], out: str | Path = "results", progress: Callable[[str], None] | None = print,
              use_cache: bool = True, jobs: int | None = None, scheduler: str | None = None) -> dict:
    """Solve, verify and save every specification; returns the summary entries by configuration label.

    ``jobs`` (default: the cores available) local processes, or the Dask cluster at ``scheduler``.
    """
    jobs = default_jobs() if jobs is None else jobs
    group = Group(list(specs), Path(out))
    if scheduler:
        from distributed import Client

        with Client(scheduler) as client:
            return reproduce_groups([group], client, progress, use_cache)[0]
    if jobs > 1:
        with process_pool(jobs) as pool:
            return reproduce_groups([group], pool, progress, use_cache)[0]
    return reproduce_groups([group], None, progress, use_cache)[0]
