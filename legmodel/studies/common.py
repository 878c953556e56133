"""What every study shares: its jobs mapped with progress lines, and its solver time."""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import Executor

import numpy as np

from ..runtime.parallel import run_map
from ..runtime.progress import ticker

__all__ = ["run_study", "study_cost_s"]


def run_study(fn: Callable[[dict], object], jobs: list[dict], pool: Executor | object | None,
              progress: Callable[[str], None] | None, header: str, line: Callable[[object], str]) -> tuple[list, float]:
    """``run_map`` for a study: ``header`` first, then ``line`` of each result as it arrives, with the
    count and the time to go; returns the results and the wall time [s]."""
    say, tick, t0 = progress or (lambda _: None), ticker(len(jobs)), time.perf_counter()
    say(header)
    rows = run_map(fn, jobs, pool, lambda row: say(f"  {tick()}{line(row)}"), weight=_muscles)
    return rows, time.perf_counter() - t0


def _muscles(job: dict) -> int:
    """A study job's weight for ``run_map``: its configuration's muscles (the longest solves first)."""
    return len(job["spec"].config.muscles) if "spec" in job else 0


def study_cost_s(rows: list[dict], solves: tuple[str, ...] = ("without", "with")) -> float:
    """A study's solver time [core-s]: IPOPT, the builds and any starts (``start_s``), summed over the
    ``solves`` of every row (each a ``verify.summary``)."""
    return float(np.sum([row[s]["wall_s"] + row[s]["build_s"] + row[s].get("start_s", 0.0) for row in rows
                         for s in solves]))
