"""Hold tasks (Section V-C: "tasking the model to stay fixed in an orientation for some seconds
should force these MAs to adjust their tensions").

The paper's sequence with the bottom of each squat held ``HOLD_S`` seconds (a squat with a pause): a
hold is a task of its own whose duration is fixed and in which the whole pose stays at rest
(``tasks.py``). Holding every waypoint but the last instead (nine holds) cost 545 core-s at 10
segments per task against 198 for the three bottoms (measured at the paper's size, the solves with
the holds then started from the reproduction's motion), more than the book's budget has.
Each configuration is solved twice on one mesh: on the sequence as it is, from its reproduction
result (the design held first, then co-designed from there, as the robustness study does), and
with the holds, co-designed from that optimum with the holds put in at rest. Started from the
optimum without them, the solve with the holds compares from one basin rather than from the
reproduction's motion; measured at the paper's size, configs 1-4 took 70 core-s instead of 181
(config 2: 218 iterations instead of 1022) and ended lower in configs 1, 3 and 4 (config 2 within
0.02 %). The energy spent during the holds alone is integrated on the fine grid. A muscle whose n
stays at its bound (eq. 46) holds its tension as a passive spring with a locked motor; one whose n
leaves it adjusts its tension with its motor.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from ..model.actuators import is_sea
from ..model.spec import digest
from ..model.tasks import TaskSequence
from ..ocp import ipopt
from ..ocp.layout import Guess
from ..ocp.verify import failures, verified_solve
from ..results import ResultsFolder, cached_json, guess_from_dataset, spec_of, write_json
from .common import (
    AT_BOUND,
    NO_PAIR,
    PairRow,
    converged,
    left_out,
    mark,
    pair_line,
    run_study,
    solve_pairs,
    study_cost_s,
)
from .protocol import SEARCH, Setting, Study

__all__ = ["HOLD_S", "squat_bottoms", "held_tasks", "with_holds", "jobs", "solve", "study", "HoldsRow", "table",
           "answer", "cost_s", "from_setting", "STUDY"]

#: Seconds the bottom of each squat is held (the paper names no duration: "some seconds").
HOLD_S = 2.0


def squat_bottoms(tasks: TaskSequence) -> list[int]:
    """The waypoints (0-based, as the task file lists them) where the knee is bent further than at
    the waypoints either side (the upright start and end included): the bottom of each squat."""
    knee = [0.0] + [w[1] for w in tasks.per_waypoint()[0]]
    return [i - 1 for i in range(1, len(knee) - 1) if knee[i] > max(knee[i - 1], knee[i + 1])]


def held_tasks(tasks: TaskSequence, hold_s: float = HOLD_S) -> TaskSequence:
    """``tasks`` (its moves; any holds it has are replaced) with the bottom of each squat
    (``squat_bottoms``) held ``hold_s`` seconds."""
    way, bottoms = tasks.per_waypoint()[0], squat_bottoms(tasks)
    return TaskSequence.with_holds(way, [hold_s if i in bottoms else 0.0 for i in range(len(way))],
                                   f"{tasks.name}, held {hold_s:g} s", tasks.description, tasks.reading)


def with_holds(guess: Guess, tasks: TaskSequence, segments: int) -> Guess:
    """A start for ``tasks`` (with holds) from a solution of its moves alone (``segments`` per task):
    each hold put in at rest at the state and inputs of the knot where its move arrives."""
    N, (sc, vc, ac) = segments, guess.mid
    if len(tasks.moves) != guess.T.size:
        raise ValueError(f"with_holds: the start has {guess.T.size} moves, the held sequence {len(tasks.moves)}")
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("S", "V", "A", "U", "SC", "VC", "AC", "UC")}
    T, j = [], 0
    for i in range(tasks.n_tasks):
        if tasks.hold(i):
            s, u = guess.S[:, j * N:j * N + 1], guess.U[:, j * N:j * N + 1]
            z = np.zeros_like(s)
            for key, x in (("S", s), ("V", z), ("A", z), ("U", u), ("SC", s), ("VC", z), ("AC", z), ("UC", u)):
                parts[key].append(np.repeat(x, N, axis=1))
            T.append(tasks.hold(i))
            continue
        span = slice(j * N, (j + 1) * N)
        for key, x in (("S", guess.S), ("V", guess.V), ("A", guess.A), ("U", guess.U), ("SC", sc), ("VC", vc),
                       ("AC", ac), ("UC", guess.UC)):
            parts[key].append(x[:, span])
        T.append(guess.T[j])
        j += 1
    knot = {key: np.hstack(parts[key] + [getattr(guess, key)[:, -1:]]) for key in ("S", "V", "A", "U")}
    for i in (i for i in range(tasks.n_tasks) if tasks.hold(i)):  # the next move leaves from rest
        knot["V"][:3, (i + 1) * N] = knot["A"][:3, (i + 1) * N] = 0.0
    mid = tuple(np.hstack(parts[key]) for key in ("SC", "VC", "AC"))
    return Guess(np.array(T), knot["S"], knot["V"], knot["U"], np.hstack(parts["UC"]),
                 None if guess.gamma is None else guess.gamma.copy(), knot["A"], mid)


def jobs(results: list[xr.Dataset], segments: int, hold_s: float = HOLD_S) -> list[dict]:
    """One job per configuration: its specification with and without the holds, and the start (its
    reproduction result on ``segments`` per task). Data, not paths."""
    out = []
    for ds in results:
        spec = spec_of(ds)
        out.append({"config": str(ds.attrs["configuration"]), "spec": spec,
                    "held_spec": spec.replace(tasks=held_tasks(spec.tasks, hold_s)),
                    "start": guess_from_dataset(ds, segments), "segments": segments,
                    "names": [str(a) for a in ds.actuator.values if not is_sea(a)]})
    return out


def solve(job: dict) -> dict:
    """One configuration without the holds (its design held, then co-designed from there, as the
    robustness study's ``held_then_free``; the baseline has no design) and with them (co-designed
    from the optimum without, the holds put in), each verified, eq. (44) between the points too."""
    from .robustness import held_then_free
    from .sweep import cached_problem

    spec, held, seg, names = job["spec"], job["held_spec"], job["segments"], job["names"]
    out = {"config": job["config"]}
    if spec.config.codesigned:
        (_, start), without = held_then_free(spec, job["start"], seg)
        out["start_status"], start_s = start.status, start.wall_s + start.build_s
        stage = "codesign"
    else:
        problem, stage, start_s = cached_problem(spec, "fixed", seg, True), "fixed", 0.0
        without = problem, problem.solve(job["start"], options=ipopt.nearby(spec.settings))
    out["without"] = dataclasses.replace(verified_solve(*without, names), start_s=start_s).to_dict()
    start = with_holds(without[1].solution, held.tasks, seg)
    problem = cached_problem(held, stage, seg, True, start.gamma)
    # nearby: from the optimum without, config 1 took 165 iterations and ended at 40.4 J; cold, 304 and 43.7 J
    out["with"] = verified_solve(problem, problem.solve(start, options=ipopt.nearby(held.settings)), names).to_dict()
    return out


def study(results: list[xr.Dataset], out: str | Path, segments: int, hold_s: float = HOLD_S,
          pool: object | None = None, progress: Callable[[str], None] | None = print) -> dict:
    """Every configuration of ``results`` solved without and with the holds (``solve``) into
    ``out`` (JSON), cached by the results it starts from, the holds and the mesh."""
    from .. import __version__

    if not results:
        raise ValueError("holds.study: no results given; give at least one configuration's")
    first = spec_of(results[0])
    if not squat_bottoms(first.tasks):
        raise ValueError(f"holds.study: the sequence {first.tasks.name!r} has no squat to hold "
                         "(no waypoint where the knee bends further than at both neighbours)")
    out = Path(out)
    key = digest({"results": [ds.attrs.get("cache_key") for ds in results], "hold_s": hold_s, "segments": segments,
                  "version": __version__, "ipopt": ipopt.nearby(first.settings), "slack_between": True,
                  "method": "without: held, then co-designed; with: co-designed from the optimum without, holds put in",
                  "held": "the bottom of each squat"})
    if (cached := cached_json(out, key)) is not None:
        if progress:
            progress(f"holds: cached {out}")
        return cached
    todo = jobs(results, segments, hold_s)
    line = pair_line(lambda row: f"config {row['config']}", ("without", "with"), ("without", "with the holds"))
    rows, wall = run_study(solve, todo, pool, progress, f"holds of {hold_s:g} s: {len(todo)} configurations, "
                           f"without and with, on {segments} segments per task", line)
    held = todo[0]["held_spec"].tasks
    data = {"key": key, "hold_s": hold_s, "segments": segments, "holds": held.holds.count(hold_s),
            "held_waypoints": [i + 1 for i in squat_bottoms(todo[0]["spec"].tasks)],
            "n_max": {job["config"]: job["spec"].config.params.n_max for job in todo},
            "rows": rows, "wall_s": wall}
    write_json(data, out)
    return data


@dataclass(frozen=True)
class HoldsRow(PairRow):
    """One configuration of ``table``: E_total [J] (Table IV's measure) without and with the holds,
    what the holds cost [J, %], the energy spent during them [J], T_total [s], whether each solve and
    both passed (converged, every check) and what failed, and per muscle k [N/m], n [rad/m] with the
    holds (``n_without`` without) and whether n stayed at its bound (passive), with and without.
    ``start_status``: the held solve's that started the one without (None for the baseline)."""

    cost_J: float
    cost_pct: float
    E_holds: float
    k: dict[str, float]
    n: dict[str, float]
    n_without: dict[str, float]
    passive: dict[str, bool]
    passive_without: dict[str, bool]



def table(data: dict) -> list[HoldsRow]:
    """Per configuration of the study's ``data`` (``study``), its ``HoldsRow``."""
    out = []
    for row, a, b in solve_pairs(data):
        n_max = data["n_max"][row["config"]]
        out.append(HoldsRow(
            config=row["config"], E_without=a.E_total, E_with=b.E_total, cost_J=b.E_total - a.E_total,
            cost_pct=100 * (b.E_total / a.E_total - 1), E_holds=b.E_holds, T_without=a.T_total, T_with=b.T_total,
            passed=a.passed and b.passed, without_passed=a.passed, with_passed=b.passed,
            failed=tuple(failures(a, "without") + failures(b, "with")), k=b.k, n=b.n, n_without=a.n,
            passive={m: v * AT_BOUND >= n_max for m, v in b.n.items()},
            passive_without={m: v * AT_BOUND >= n_max for m, v in a.n.items()},
            start_status=row.get("start_status")))
    return out


def _passive(m: str, done: list[HoldsRow], n_max: dict[str, float]) -> str:
    """Whether muscle ``m`` stays at its bound, becomes passive or leaves it with the holds; where it
    moves, by how much (n / n_max without and with: a figure on a log axis cannot show 0.98 from 1)."""
    have = [r for r in done if m in r.passive]
    if not have:
        return f" {m} is in none of these configurations."
    groups = {"stays passive (n at its bound)": [], "becomes passive (n at its bound only with the holds)": [],
              "leaves its bound (an active tension)": [], "stays off its bound": []}
    for r in have:
        now, before = r.passive[m], r.passive_without[m]
        key = ("stays passive (n at its bound)" if now and before else
               "becomes passive (n at its bound only with the holds)" if now else
               "leaves its bound (an active tension)" if before else "stays off its bound")
        moved = "" if now == before else (f" (n/n_max {r.n_without[m] / n_max[r.config]:.3f} without, "
                                          f"{r.n[m] / n_max[r.config]:.3f} with)")
        groups[key].append(r.config + moved + ("" if r.passed else " (indicative)"))
    return "".join(f" {m} {key} in config{'s' * (len(cs) > 1)} {', '.join(cs)}." for key, cs in groups.items() if cs)


def answer(rows: list[HoldsRow], data: dict, muscles: tuple[str, ...] = ("VAS", "GMAX")) -> str:
    """The section's answer in one paragraph, from ``table``: what the holds cost each configuration
    whose solves converged (marked indicative where one failed a verification check), which is
    cheapest with them, and whether ``muscles`` stay passive; unconverged rows are named."""
    done = converged(rows)
    if not done:
        return NO_PAIR
    squats = "the squat" if data["holds"] == 1 else f"each of the {data['holds']} squats"
    text = (f"Holding the bottom of {squats} {data['hold_s']:g} s costs "
            + ", ".join(f"config {r.config} {r.cost_J:+.3g} J ({r.cost_pct:+.0f} %){mark(r)}" for r in done)
            + ".")
    if any(r.cost_J < 0 for r in done):
        text += (" A negative cost is two local optima apart: the solve with the holds found a better motion "
                 "for the moves than the one without.")
    best = min(done, key=lambda r: r.E_with)
    text += f" With the holds config {best.config} needs the least energy ({best.E_with:.3g} J){mark(best)}."
    text += "".join(_passive(m, done, data["n_max"]) for m in muscles) + left_out(rows, done)
    return "**Answer.** " + text


def cost_s(data: dict) -> float:
    """The study's solver time [core-s]: IPOPT, the builds and the starts, summed over every solve."""
    return study_cost_s(data["rows"])


def from_setting(setting: Setting, pool: object | None, progress: Callable[[str], None] | None, inputs: dict) -> dict:
    """Every shown configuration of the book on its tasks with holds and without, on the studies' mesh."""
    folder = ResultsFolder(setting.folder)
    return study([folder.read(c) for c in setting.configs], folder.path / "holds.json", setting.mesh, pool=pool,
                 progress=progress)


STUDY = Study("holds", "every configuration on the tasks with the holds and without", from_setting,
              plan=lambda setting: len(setting.specs), after=(SEARCH,), cost=cost_s, notebook="beyond")
