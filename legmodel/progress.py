"""Progress lines of long runs: how many jobs of a step are done, how long it has run, what remains."""

from __future__ import annotations

import time
from collections.abc import Callable

__all__ = ["clock", "ticker", "stamped"]


def clock(seconds: float) -> str:
    """Seconds as m:ss."""
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}:{s:02d}"


def ticker(total: int) -> Callable[[], str]:
    """The prefix of each finished job's line in one step: jobs done of planned and an estimate of
    the step's remaining wall time (from the mean so far)."""
    t0, done = time.perf_counter(), [0]

    def tick() -> str:
        done[0] += 1
        left = (time.perf_counter() - t0) / done[0] * (total - done[0])
        return f"[{done[0]}/{total}" + (f", ~{clock(left)} left in this step] " if done[0] < total else "] ")
    return tick


def stamped(progress: Callable[[str], None] | None, t0: float | None = None) -> Callable[[str], None]:
    """``progress`` with the elapsed time since ``t0`` (default: now) before every line; silent for None."""
    if progress is None:
        return lambda _: None
    start = time.perf_counter() if t0 is None else t0
    return lambda line: progress(f"[{clock(time.perf_counter() - start)}] {line}")
