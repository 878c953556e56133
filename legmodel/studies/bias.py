"""The paper's bias test (Section V): are its tasks biased towards config 2?

The paper: "it was found that the tasks were best performed by configuration 2 every time. It
could mean that this set of tasks is biased towards this config." We test the remark on task
sequences the paper did not choose: ``draw_tasks`` draws squat poses of the paper's kind, each
sequence is co-designed for all five configurations by the reproduction's own search (``reproduce``
without an archive: stages (a)-(c), the starts, the seeds between configurations, the nesting
certificate), every result verified, and the answers kept in an archive (``DIR/bias.json``) that
ships with the package, as the search's archive does. The paper's tasks (our reconstruction) and
the fidelity chapter's ``ankle-led`` sequence are solved the same way, so that they can be placed
in the distributions.

The draw: ``WAYPOINTS`` poses, each with theta1 (ankle) uniform on ``THETA1`` and theta2 (knee)
uniform on ``THETA2`` [rad], redrawn until the pose can be held statically (``tasks.validate``) and
differs from the one before (and the last from upright) by at least ``MIN_STEP`` at some joint;
then upright. The ranges are
those of the reconstructed Fig. 6, so the knee-to-ankle ratio of a pose is free: some poses stretch
GAS, some do not. T_max is ``T_PER_TASK`` per task, the paper's 30 s over 10 tasks.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from importlib import resources
from pathlib import Path

import numpy as np

from ..model.params import LegParams, ProblemSettings
from ..model.spec import RunSpec, Strategy
from ..model.tasks import TaskError, TaskSequence, load_tasks, validate

__all__ = ["THETA1", "THETA2", "MIN_STEP", "WAYPOINTS", "T_PER_TASK", "SIZE", "TIE", "SHIPPED", "RERUN_RTOL", "Plan",
           "draw_tasks", "sequences", "specs", "record", "run", "rerun", "shipped", "plan_of", "tasks_of"]

#: The draw's ranges [rad]: the reconstructed Fig. 6's (``data/tasks-paper.json``), a little wider.
THETA1 = (-0.85, 0.10)
THETA2 = (0.0, 1.75)
#: A drawn pose differs from the one before by at least this much at some joint [rad].
MIN_STEP = 0.2
#: Drawn poses per sequence (then upright): 5 tasks.
WAYPOINTS = 4
#: The bound on the total time per task [s] (eq. 42): the paper's 30 s over its 10 tasks.
T_PER_TASK = 3.0
#: Named sequences solved beside the drawn ones, to place them in the distributions.
NAMED = ("paper", "ankle-led")
#: Why 25 segments per task, from 10: measured on the paper's tasks (the shipped search archives,
#: seed 1), 10 segments rank the configurations 1, 2, 3, 4, 0 with config 3 at 70.9, 16 % below its
#: optimum on 25 (84.8: the coarse mesh's own); 25 and 50 both rank them 2, 1, 3, 4, 0.
SIZE = "10 segments per task misrank configs 1-3 on the paper's tasks; 25 and 50 agree"
#: Configurations within this fraction of the best's E_total share the best place (configs 1
#: and 2 end 0.001 % apart in the objective on the paper's tasks).
TIE = 0.01
#: The archive shipped with the package.
SHIPPED = "bias-archive.json"
#: A rerun of the study agrees with the archive on a result whose objective is within this fraction.
RERUN_RTOL = 1e-3


@dataclasses.dataclass(frozen=True)
class Plan:
    """The study's size: ``sequences`` drawn with ``seed``, each of ``waypoints`` poses, solved on
    ``segments`` per task (from 10, as the reproduction's mesh continuation: see ``SIZE``) from
    ``starts`` starts per configuration (the search's seed 0), and the ``named`` sequences beside them."""

    sequences: int = 12
    seed: int = 0
    segments: int = 25
    starts: int = 6
    waypoints: int = WAYPOINTS
    named: tuple[str, ...] = NAMED

    def __post_init__(self) -> None:
        for name, least in (("sequences", 0), ("segments", 2), ("starts", 1), ("waypoints", 1)):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < least:
                raise ValueError(f"bias: {name} = {v!r}: must be a whole number >= {least}")
        if self.seed < 0:
            raise ValueError(f"bias: seed = {self.seed!r}: must be a whole number >= 0")

    def key(self) -> dict:
        """What the archive's answers depend on, besides the code."""
        key = {**dataclasses.asdict(self), "theta1": THETA1, "theta2": THETA2, "min_step": MIN_STEP,
               "t_per_task": T_PER_TASK}
        return json.loads(json.dumps(key))  # as the archive stores it


def draw_tasks(seed: int, index: int, waypoints: int = WAYPOINTS, leg: LegParams | None = None) -> TaskSequence:
    """Sequence ``index`` of the draw with ``seed`` (the same whatever the number drawn)."""
    leg = leg or LegParams()
    rng = np.random.default_rng([seed, index])
    poses: list[tuple[float, float]] = []
    apart = lambda a, b: max(abs(x - y) for x, y in zip(a, b, strict=True)) >= MIN_STEP  # noqa: E731
    while len(poses) < waypoints:
        pose = (round(float(rng.uniform(*THETA1)), 3), round(float(rng.uniform(*THETA2)), 3))
        if not apart(pose, poses[-1] if poses else (0.0, 0.0)) or (len(poses) == waypoints - 1
                                                                    and not apart(pose, (0.0, 0.0))):
            continue  # every task moves, the last one back to upright too
        try:
            validate(TaskSequence((*poses, pose, (0.0, 0.0))), leg)
        except TaskError:
            continue  # not holdable statically
        poses.append(pose)
    return TaskSequence((*poses, (0.0, 0.0)), name=f"random-{index:02d}",
                        description=f"bias test: draw {index} of seed {seed}")


def sequences(plan: Plan) -> list[TaskSequence]:
    """The plan's sequences in the order they are solved: two drawn ones, the named ones (so that a
    run stopped early can already place them), then the other drawn ones."""
    drawn = [draw_tasks(plan.seed, i, plan.waypoints) for i in range(plan.sequences)]
    return drawn[:2] + [load_tasks(n) for n in plan.named] + drawn[2:]


def specs(tasks: TaskSequence, plan: Plan) -> list[RunSpec]:
    """All five configurations on ``tasks`` at the plan's size, the paper's weights."""
    from ..search.driver import specs_for

    settings = ProblemSettings(segments=plan.segments, T_max=T_PER_TASK * tasks.n_tasks)
    mesh = (10, plan.segments) if plan.segments > 10 else (plan.segments,)
    return specs_for([0, 1, 2, 3, 4], tasks, settings=settings,
                     strategy=Strategy(mesh=mesh, starts=plan.starts, seed=0))


def record(tasks: TaskSequence, summary: dict, wall_s: float) -> dict:
    """One sequence's archive entry: its waypoints, and per configuration what ``reproduce`` found."""
    configs = {}
    for label, e in summary.items():
        v = e.get("verification") or {}
        configs[label] = {"objective": e["objective"], "E_total": e["E_total"], "T_total": e["T_total"],
                          "converged": bool(e["converged"]), "status": e["status"],
                          "passed": bool(v.get("passed")), "failed": list(v.get("failed_checks") or []),
                          "k": e["k"], "n": e["n"], "total_s": e.get("total_s"),
                          "nesting_holds": all(p["holds"] for p in e.get("nesting", []))}
    return {"name": tasks.name, "waypoints": [list(w) for w in tasks.waypoints],
            "T_max": T_PER_TASK * tasks.n_tasks, "wall_s": wall_s, "configs": configs}


def _provenance(argv: Sequence[str], wall_s: float, old: dict | None, commit: str | None) -> dict:
    """The archive's provenance: every run (``results.run_entry``), the last run's commit and command
    on top."""
    from .. import __version__
    from ..results.store import run_entry

    runs = [*(old or {}).get("runs", []), run_entry(wall_s, list(argv), commit)]
    return {"package_version": __version__, "git_commit": runs[-1]["git_commit"], "command": list(argv),
            "written": runs[-1]["written"], "runs": runs, "wall_s": sum(r["wall_s"] for r in runs)}


def _read(path: Path) -> dict | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("sequences"), list) else None


#: The fields of the plan an archive's entries depend on: a rerun with more sequences or other
#: named ones keeps the entries it shares (a draw is the same whatever the number drawn).
SHARED = ("seed", "segments", "starts", "waypoints", "theta1", "theta2", "min_step", "t_per_task")


def _resumed(path: Path, plan: Plan, todo: list[TaskSequence], say: Callable[[str], None]) -> tuple[dict, dict | None]:
    """The entries of an earlier ``bias.json`` this plan shares (by name, with the same waypoints)
    and that file's data (None where there is none or it is of another plan, which is then set aside
    with a line)."""
    old = _read(path)
    if old is None:
        return {}, None
    key = plan.key()
    if any(old.get("plan", {}).get(k) != key[k] for k in SHARED):
        from ..results.store import set_aside

        aside = set_aside(path, why="replaced")
        say(f"bias: {path} holds another plan's archive; set aside as {aside.name if aside else '-'}")
        return {}, None
    want = {t.name: [list(w) for w in t.waypoints] for t in todo}
    return {e["name"]: e for e in old["sequences"] if want.get(e["name"]) == e.get("waypoints")}, old


def run(plan: Plan, out: str | Path, pool: Executor | object | None = None,
        progress: Callable[[str], None] | None = print, argv: Sequence[str] = (), batch: int = 2) -> dict:
    """Every sequence of ``plan`` solved into ``out/NAME/`` (``reproduce``'s folders, so a rerun loads
    what is done) ``batch`` sequences at a time, the archive ``out/bias.json`` rewritten after each
    batch; an earlier archive's entries that the plan shares are kept, not solved again. Returns the
    archive. Each entry's ``wall_s`` [s] is its share of its batch's wall time."""
    from ..results import write_json
    from ..results.store import git_commit
    from ..search.driver import Group, reproduce_groups

    out, todo = Path(out), sequences(plan)
    path = out / "bias.json"
    done, old = _resumed(path, plan, todo, progress or (lambda line: None))
    t0, commit = time.perf_counter(), git_commit()  # the code that runs, not the commit when it ends

    def archive(wall: float) -> dict:
        return {"plan": plan.key(), **_provenance(argv, wall, old, commit),
                "sequences": [done[t.name] for t in todo if t.name in done]}

    for i in range(0, len(todo), batch):
        chunk = [t for t in todo[i:i + batch] if t.name not in done]
        if not chunk:
            continue
        if progress:
            progress(f"bias: sequences {', '.join(t.name for t in chunk)} "
                     f"({sum(t.name in done for t in todo)} of {len(todo)} done)")
        t1 = time.perf_counter()
        summaries = reproduce_groups([Group(specs(t, plan), out / t.name) for t in chunk], pool, progress, archives=())
        for t, s in zip(chunk, summaries, strict=True):
            done[t.name] = record(t, s, (time.perf_counter() - t1) / len(chunk))
        write_json(archive(time.perf_counter() - t0), path)
    if old is not None and all(t.name in done for t in todo) and len(old["sequences"]) == len(done) \
            and old.get("plan") == plan.key():
        return old  # nothing solved: the archive as it was
    data = archive(time.perf_counter() - t0)
    write_json(data, path)
    return data


def rerun(archive: dict, again: dict) -> dict:
    """``archive`` with ``again`` (the same plan run once more from scratch, another executor say)
    recorded under ``reruns``: its wall time [s], command, commit and machine, and on how many of the
    results both hold the objectives agree within ``RERUN_RTOL`` (the largest difference beside it)."""
    if again.get("plan") != archive.get("plan"):
        raise ValueError("bias: a rerun must be of the archive's own plan")
    old = {e["name"]: e for e in archive["sequences"]}
    diffs = [abs(c["objective"] - old[e["name"]]["configs"][lb]["objective"])
             / abs(old[e["name"]]["configs"][lb]["objective"])
             for e in again["sequences"] if e["name"] in old for lb, c in e["configs"].items()]
    runs = again.get("runs") or []
    entry = {"wall_s": again["wall_s"], "commands": [r.get("command") for r in runs],
             "git_commits": [r.get("git_commit") for r in runs], "machine": (runs[-1] if runs else {}).get("machine"),
             "results": len(diffs), "agree": sum(d <= RERUN_RTOL for d in diffs), "rtol": RERUN_RTOL,
             "largest_rel_diff": max(diffs, default=None)}
    return {**archive, "reruns": [*archive.get("reruns", []), entry]}


def shipped(say: Callable[[str], None] = print) -> dict | None:
    """The archive shipped with the package (None where this copy has none, or where it does not
    read: said in one line, so that a damaged file never stops a build)."""
    try:
        text = resources.files("legmodel.studies").joinpath("data", SHIPPED).read_text()
    except (FileNotFoundError, OSError):
        return None
    try:
        data = json.loads(text)
    except ValueError as err:
        say(f"bias: the shipped archive {SHIPPED} does not read ({err}); left out")
        return None
    if not (isinstance(data, dict) and isinstance(data.get("sequences"), list) and isinstance(data.get("plan"), dict)):
        say(f"bias: the shipped archive {SHIPPED} is not an archive of the bias test; left out")
        return None
    return data


def plan_of(archive: dict) -> Plan:
    """The plan an archive was computed for."""
    p = archive["plan"]
    return Plan(p["sequences"], p["seed"], p["segments"], p["starts"], p["waypoints"], tuple(p["named"]))


def tasks_of(entry: dict, plan: Plan) -> TaskSequence | None:
    """The sequence of an archive entry as this code makes it (drawn again, or the packaged file);
    None where that gives other waypoints than the archive holds, or no longer exists (the draw or
    the file changed)."""
    name = entry["name"]
    try:
        tasks = draw_tasks(plan.seed, int(name.split("-")[1]), plan.waypoints) if name.startswith("random-") \
            else load_tasks(name)
    except (TaskError, ValueError, OSError):
        return None
    return tasks if [list(w) for w in tasks.waypoints] == entry["waypoints"] else None
