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

__all__ = ["THETA1", "THETA2", "MIN_STEP", "WAYPOINTS", "T_PER_TASK", "Plan", "draw_tasks", "sequences",
           "run", "record", "verified", "fully_verified", "best", "counted", "best_counts", "savings", "shipped",
           "SHIPPED", "table", "answer", "plan_of", "cheapest", "tasks_of",
           "config_names", "experiment_line"]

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


def verified(entry: dict, label: str) -> bool:
    """A configuration's result on a sequence converged and passed every check."""
    c = entry["configs"].get(label)
    return bool(c and c["converged"] and c["passed"])


def fully_verified(entry: dict) -> bool:
    """Every configuration verified and the nesting certificate holding: the sequence counts."""
    return all(verified(entry, lb) for lb in "01234") and all(c["nesting_holds"] for c in entry["configs"].values())


def best(entry: dict, measure: str = "E_total", tie: float = TIE) -> list[str]:
    """The configurations best on a sequence by ``measure``: the lowest and those within ``tie`` of it."""
    low = min(entry["configs"][lb][measure] for lb in "01234")
    return [lb for lb in "01234" if entry["configs"][lb][measure] <= low + tie * abs(low)]


def counted(archive: dict, drawn: bool = True) -> list[dict]:
    """The sequences the statistics count: fully verified (the drawn ones where ``drawn``, else the named)."""
    return [e for e in archive["sequences"] if fully_verified(e) and e["name"].startswith("random-") == drawn]


def best_counts(archive: dict, measure: str = "E_total", drawn: bool = True) -> dict[str, int]:
    """On how many of the counted sequences each configuration is best by ``measure`` (``objective``
    or ``E_total``; a tie within ``TIE`` counts for each)."""
    counts = dict.fromkeys("01234", 0)
    for e in counted(archive, drawn):
        for lb in best(e, measure):
            counts[lb] += 1
    return counts


def savings(entry: dict) -> dict[str, float | None]:
    """Each muscle configuration's saving of E_total against config 0 [%] (Table IV's), None where
    either result is not verified."""
    if not verified(entry, "0"):
        return dict.fromkeys("1234")
    e0 = entry["configs"]["0"]["E_total"]
    return {lb: 100.0 * (1.0 - entry["configs"][lb]["E_total"] / e0) if verified(entry, lb) else None
            for lb in "1234"}


def _provenance(argv: Sequence[str], wall_s: float, old: dict | None) -> dict:
    from .. import __version__
    from ..results.store import git_commit
    from ..search.index import machine

    written = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    runs = [*(old or {}).get("runs", []), {"wall_s": wall_s, "command": list(argv), "git_commit": git_commit(),
                                           "written": written, "machine": machine()}]
    return {"package_version": __version__, "git_commit": runs[-1]["git_commit"], "command": list(argv),
            "written": written, "runs": runs, "wall_s": sum(r["wall_s"] for r in runs)}


def _read(path: Path) -> dict | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("sequences"), list) else None


def run(plan: Plan, out: str | Path, pool: Executor | object | None = None,
        progress: Callable[[str], None] | None = print, argv: Sequence[str] = (), batch: int = 2) -> dict:
    """Every sequence of ``plan`` solved into ``out/NAME/`` (``reproduce``'s folders, so a rerun loads
    what is done) ``batch`` sequences at a time, the archive ``out/bias.json`` rewritten after each
    batch. Returns the archive."""
    from ..results import write_json
    from ..search.driver import Group, reproduce_groups

    out = Path(out)
    path = out / "bias.json"
    old = _read(path)
    old = old if old and old.get("plan") == plan.key() else None
    done = {e["name"]: e for e in (old or {}).get("sequences", [])}
    t0 = time.perf_counter()
    todo = sequences(plan)
    for i in range(0, len(todo), batch):
        chunk = [t for t in todo[i:i + batch] if t.name not in done]
        if not chunk:
            continue
        if progress:
            progress(f"bias: sequences {', '.join(t.name for t in chunk)} ({i + len(chunk)} of {len(todo)})")
        t1 = time.perf_counter()
        groups = [Group(specs(t, plan), out / t.name) for t in chunk]
        summaries = reproduce_groups(groups, pool, progress, archives=())
        wall = (time.perf_counter() - t1) / len(chunk)
        for t, s in zip(chunk, summaries, strict=True):
            done[t.name] = record(t, s, wall)
        archive = {"plan": plan.key(), **_provenance(argv, time.perf_counter() - t0, old),
                   "sequences": [done[t.name] for t in todo if t.name in done]}
        write_json(archive, path)
    archive = _read(path) or {"plan": plan.key(), **_provenance(argv, 0.0, old), "sequences": []}
    return archive


def shipped() -> dict | None:
    """The archive shipped with the package (None where this copy has none)."""
    try:
        text = resources.files("legmodel.studies").joinpath("data", SHIPPED).read_text()
    except (FileNotFoundError, OSError):
        return None
    data = json.loads(text)
    return data if isinstance(data, dict) and isinstance(data.get("sequences"), list) else None


def config_names(labels: Sequence[str]) -> str:
    return ("config " if len(labels) == 1 else "configs ") + ", ".join(labels) if labels else "none"


def _failures(entry: dict) -> str:
    """What keeps a sequence out of the statistics, in words."""
    parts = [f"config {lb} " + ("not converged" if not c["converged"] else ", ".join(c["failed"]) or "failed")
             for lb, c in entry["configs"].items() if not verified(entry, lb)]
    if not all(c["nesting_holds"] for c in entry["configs"].values()):
        parts.append("the nesting certificate")
    return "; ".join(parts)


def table(archive: dict) -> list[dict]:
    """One row per sequence: its poses, the best configurations by E_total and by the objective, the
    savings against config 0 [%] and whether it counts (else what failed)."""
    rows = []
    for e in archive["sequences"]:
        ok, save = fully_verified(e), savings(e)
        rows.append({"sequence": e["name"], "tasks": len(e["waypoints"]),
                     "poses (theta1, theta2) [rad]": " ".join(f"({a:.2f}, {b:.2f})" for a, b in e["waypoints"][:-1]),
                     "best by E_total": ", ".join(best(e)) if ok else "",
                     "best by objective": ", ".join(best(e, "objective")) if ok else "",
                     **{f"saving {lb} [%]": save[lb] for lb in "1234"},
                     "counted": "yes" if ok else f"no: {_failures(e)}"})
    return rows


def _verdict(wins: int, n: int, paper: list[str] | None) -> str:
    """The sentence on the paper's remark: config 2 best on ``wins`` of ``n`` drawn sequences, and
    the configurations best on the paper's tasks (None: not counted here)."""
    on_paper = paper is not None and "2" in paper
    where = ("" if paper is None else " It is best on our reconstruction of the paper's tasks too." if on_paper
             else f" On our reconstruction of the paper's tasks it is not best either ({config_names(paper)}).")
    if wins == n:
        return (f"Config 2 is best on every one of them: its advantage is not the doing of the paper's tasks, so on "
                f"these draws the suspected bias is not there.{where}")
    if on_paper and 2 * wins < n:
        return (f"Config 2 is best on {wins} of {n}, yet on the paper's tasks: those tasks favour it, so the paper's "
                "suspicion of a bias is borne out.")
    if on_paper:
        return (f"Config 2 is best on {wins} of {n}, more often than not, and on the paper's tasks: they favour it "
                "somewhat, but other tasks mostly do as well.")
    return (f"Config 2 is best on {wins} of {n}: which configuration is best depends on the tasks, so one sequence "
            f"cannot settle the ranking.{where}")


def answer(archive: dict) -> str:
    """The verdict on the paper's remark, from the counted drawn sequences; where the named ones fall."""
    drawn = [e for e in archive["sequences"] if e["name"].startswith("random-")]
    good = counted(archive)
    if not good:
        return (f"**Answer.** None of the {len(drawn)} drawn sequences has every result verified, so this archive "
                "gives no verdict.")
    n, counts = len(good), best_counts(archive)
    text = (f"Of {len(drawn)} drawn sequences, {n} have all five results verified and the nesting certificate "
            f"holding" + (f" ({len(drawn) - n} left out: see the table)" if n < len(drawn) else "") + ". ")
    order = sorted((lb for lb in counts if counts[lb]), key=lambda lb: -counts[lb])
    text += ("Best by E_total (within 1 %): " + ", ".join(f"config {lb} on {counts[lb]}" for lb in order) + ". ")
    named = {e["name"]: best(e) for e in counted(archive, drawn=False)}
    paper = named.get("paper")
    text += _verdict(counts["2"], n, paper)
    for name, labels in named.items():
        text += f" On the {name} tasks {config_names(labels)} {'is' if len(labels) == 1 else 'are'} best."
    return "**Answer.** " + text


def plan_of(archive: dict) -> Plan:
    p = archive["plan"]
    return Plan(p["sequences"], p["seed"], p["segments"], p["starts"], p["waypoints"], tuple(p["named"]))


def cheapest(archive: dict) -> dict | None:
    """The fully verified sequence (drawn or named) whose solves cost least (core-s summed), None if none is."""
    good = counted(archive) + counted(archive, drawn=False)
    return min(good, key=lambda e: sum(c["total_s"] or 0.0 for c in e["configs"].values())) if good else None


def tasks_of(entry: dict, plan: Plan) -> TaskSequence | None:
    """The sequence of an archive entry as this code makes it (drawn again, or the packaged file);
    None where that gives other waypoints than the archive holds (the draw or the file changed)."""
    name = entry["name"]
    tasks = draw_tasks(plan.seed, int(name.split("-")[1]), plan.waypoints) if name.startswith("random-") \
        else load_tasks(name)
    return tasks if [list(w) for w in tasks.waypoints] == entry["waypoints"] else None


def experiment_line(archive: dict, source: str = "shipped") -> str:
    """What the archive holds and how it was made, in one sentence."""
    plan, runs = plan_of(archive), archive.get("runs") or [{}]
    named = [e["name"] for e in archive["sequences"] if not e["name"].startswith("random-")]
    mesh = f"{plan.segments} segments per task" + (" (from 10)" if plan.segments > 10 else "")
    m = runs[-1].get("machine") or {}
    made = ("run again by this build" if source == "rerun" else
            f"computed once by `{' '.join(runs[-1].get('command') or ['legmodel bias'])}` at commit "
            f"{str(archive.get('git_commit'))[:8]}")
    drawn = sum(e["name"].startswith("random-") for e in archive["sequences"])
    return (f"The archive: {drawn} drawn sequences of {plan.waypoints + 1} tasks (seed {plan.seed})"
            + (f" and the {' and '.join(named)} tasks" if named else "")
            + f", every configuration on {mesh} from {plan.starts} starts, {made}, on {m.get('cores', '?')} cores "
            f"({m.get('cpu', '?')}) in {archive.get('wall_s', 0) / 60:.0f} min of wall"
            + (f" over {len(runs)} runs" if len(runs) > 1 else "") + ".")
