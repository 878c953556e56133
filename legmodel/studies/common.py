"""What every study shares: its jobs mapped with progress lines, its solver time, and the words of
its answer for rows that did not converge or failed a check."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor

import numpy as np

from ..ocp.verify import VerifiedSolve
from ..runtime.parallel import run_map
from ..runtime.progress import ticker

__all__ = ["run_study", "study_cost_s", "pair_line", "AT_BOUND", "solve_pairs", "TableRow", "PairRow", "mark",
           "converged", "left_out", "NO_PAIR"]

#: A design value counts as at its bound when within this factor of it (eq. 46).
AT_BOUND = 1.01
#: The answer of a study none of whose rows converged.
NO_PAIR = "**Answer.** No configuration of this study has a converged pair of solves in this build."


def run_study(fn: Callable[[dict], object], jobs: list[dict], pool: Executor | object | None,
              progress: Callable[[str], None] | None, header: str, line: Callable[[object], str]) -> tuple[list, float]:
    """``run_map`` for a study: ``header`` first, then ``line`` of each result as it arrives, with the
    count and the time to go; returns the results and the wall time [s]."""
    say, tick, t0 = progress or (lambda _: None), ticker(len(jobs)), time.perf_counter()
    say(header)
    rows = run_map(fn, jobs, pool, lambda row: say(f"  {tick()}{line(row)}"), weight=_muscles)
    return rows, time.perf_counter() - t0


def pair_line(label: Callable[[dict], str], solves: tuple[str, str], words: tuple[str, str]) -> Callable[[dict], str]:
    """The progress line of a row of two solves (``solves``, each a ``VerifiedSolve.to_dict``): its
    ``label``, each solve's E_total with its ``words``, and both statuses."""
    def line(row: dict) -> str:
        a, b = row[solves[0]], row[solves[1]]
        return (f"{label(row)}: E_total {a['E_total']:.4g} J {words[0]}, {b['E_total']:.4g} J {words[1]} "
                f"({a['status']}, {b['status']})")
    return line


def _muscles(job: dict) -> int:
    """A study job's weight for ``run_map``: its configuration's muscles (the longest solves first)."""
    return len(job["spec"].config.muscles) if "spec" in job else 0


def study_cost_s(rows: list[dict], solves: tuple[str, ...] = ("without", "with")) -> float:
    """A study's solver time [core-s]: IPOPT, the builds and any starts (``start_s``), summed over the
    ``solves`` of every row (each a ``VerifiedSolve.to_dict``)."""
    return float(np.sum([row[s]["wall_s"] + row[s]["build_s"] + row[s].get("start_s", 0.0) for row in rows
                         for s in solves]))


def solve_pairs(data: dict, solves: tuple[str, str] = ("without", "with")) -> Iterator[tuple[dict, VerifiedSolve,
                                                                                          VerifiedSolve]]:
    """Each row of a study's cached ``data`` with its two verified solves, typed (``solves`` names them)."""
    for row in data["rows"]:
        yield row, VerifiedSolve.from_dict(row[solves[0]]), VerifiedSolve.from_dict(row[solves[1]])


class TableRow:
    """A study's table row (a frozen dataclass) that reads as a plain dict, field for field, its
    ``failed`` checks as a list: the columns of the book's tables."""

    def to_dict(self) -> dict:
        return {**dataclasses.asdict(self), "failed": list(self.failed)}


@dataclasses.dataclass(frozen=True)
class PairRow(TableRow):
    """A study's table row of one configuration solved twice, without and with what the study
    changes (``holds.HoldsRow``, ``radii.RadiiRow``): E_total [J] and T_total [s] of each, whether
    both passed (converged, every check), each on its own, what failed in words, and the status of
    the solve that started the one without (None where none did)."""

    config: str
    E_without: float
    E_with: float
    T_without: float
    T_with: float
    passed: bool
    without_passed: bool
    with_passed: bool
    failed: tuple[str, ...]
    start_status: str | None


def mark(row: PairRow) -> str:
    """' (indicative: ...)' for a table row whose solves converged but failed a check."""
    return "" if row.passed else f" (indicative: {', '.join(row.failed)})"


def converged(rows: list[PairRow]) -> list[PairRow]:
    """The table rows whose solves converged (those that failed a check only stay, marked)."""
    return [r for r in rows if not any("not converged" in f for f in r.failed)]


def left_out(rows: list[PairRow], done: list[PairRow]) -> str:
    """The answer's last sentence: the configurations of ``rows`` not in ``done`` (empty if none)."""
    lost = [r for r in rows if r not in done]
    return (" Not converged, left out: " + ", ".join(f"config {r.config}" for r in lost) + ".") if lost else ""
