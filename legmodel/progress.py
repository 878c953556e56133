"""Progress lines of long runs: how many jobs of a step are done, how long it has run, what remains.

A step (the coarse starts, the sweep, the notebooks) counts its own jobs with ``ticker``. A whole
run of several steps (``make book``) opens an ``account`` of all of them: every finished job's line
then also says how many jobs of the whole run are done of those planned, the time since the start
and an estimate of what remains (from this run's pace per step, or the last run's where a step has
not started yet).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator

__all__ = ["clock", "ticker", "stamped", "Account", "account", "phase"]


def clock(seconds: float) -> str:
    """Seconds as m:ss."""
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}:{s:02d}"


class Account:
    """The jobs of a whole run by step: planned (an estimate until the step has run), done and the
    seconds spent. ``history`` is a previous run's ``record()``: its seconds per job of each step
    estimate the steps not yet started, and its steps without jobs (the HTML) their duration."""

    def __init__(self, plan: dict[str, int], history: dict | None = None) -> None:
        self.plan = dict(plan)
        self.done = dict.fromkeys(plan, 0)
        self.spent = dict.fromkeys(plan, 0.0)
        self.history = history or {}
        self.t0 = time.perf_counter()
        self.current: str | None = None
        self._since = self.t0

    def begin(self, step: str) -> None:
        """The run moves on to ``step``; the step before it is closed (its plan becomes what it did)."""
        self._close()
        self.current = step
        self.plan.setdefault(step, 0)
        self.done.setdefault(step, 0)
        self.spent.setdefault(step, 0.0)
        self._since = time.perf_counter()

    def _close(self) -> None:
        if self.current is not None:
            self.spent[self.current] += time.perf_counter() - self._since
            self.plan[self.current] = self.done[self.current]
            self.current = None

    def commit(self, jobs: int) -> None:
        """A step's ticker knows its jobs: the plan of the current step is at least what is committed."""
        if self.current is not None:
            self.plan[self.current] = max(self.plan[self.current], self.done[self.current] + jobs)

    def tick(self) -> str:
        """One job of the current step done: the run's line (jobs done of planned, elapsed, left)."""
        if self.current is not None:
            self.done[self.current] += 1
        done, planned = sum(self.done.values()), sum(self.plan.values())
        return (f"run: {done}/{'~' if self.current else ''}{planned} jobs, {clock(time.perf_counter() - self.t0)} "
                f"in, ~{clock(self.left())} to go")

    def _rate(self, step: str) -> float | None:
        """Seconds per job of ``step``: this run's pace where it has done jobs, else the last run's."""
        spent = self.spent[step] + (time.perf_counter() - self._since if step == self.current else 0.0)
        if self.done[step]:
            return spent / self.done[step]
        past = self.history.get(step, {})
        return past["s"] / past["jobs"] if past.get("jobs") else None

    def left(self) -> float:
        """Estimated seconds to the end: each step's remaining jobs at its pace (the run's mean pace
        where neither this run nor the last has one), plus the last run's job-less steps."""
        done = sum(self.done.values())
        mean = (time.perf_counter() - self.t0) / done if done else 0.0
        total = 0.0
        for step, planned in self.plan.items():
            rate = self._rate(step)
            total += max(planned - self.done[step], 0) * (mean if rate is None else rate)
        total += sum(p["s"] for s, p in self.history.items() if not p.get("jobs") and s not in self.plan)
        return total

    def record(self) -> dict:
        """Jobs and seconds per step, the ``history`` of the next run."""
        self._close()
        return {s: {"jobs": self.done[s], "s": round(self.spent[s], 1)} for s in self.plan}


_ACCOUNT: list[Account] = []


@contextlib.contextmanager
def account(plan: dict[str, int], history: dict | None = None) -> Iterator[Account]:
    """Every ticker opened inside counts its jobs in one account of the whole run."""
    acc = Account(plan, history)
    _ACCOUNT.append(acc)
    try:
        yield acc
    finally:
        _ACCOUNT.remove(acc)


def phase(step: str) -> None:
    """The open account (if any) moves on to ``step``."""
    if _ACCOUNT:
        _ACCOUNT[-1].begin(step)


def ticker(total: int) -> Callable[[], str]:
    """The prefix of each finished job's line in one step: jobs done of planned and an estimate of
    the step's remaining wall time (from the mean so far); inside an ``account``, the whole run's too."""
    t0, done = time.perf_counter(), [0]
    acc = _ACCOUNT[-1] if _ACCOUNT else None
    if acc is not None:
        acc.commit(total)

    def tick() -> str:
        done[0] += 1
        left = (time.perf_counter() - t0) / done[0] * (total - done[0])
        step = f"{done[0]}/{total}" + (f", ~{clock(left)} left in this step" if done[0] < total else "")
        return f"[{step}" + (f"; {acc.tick()}" if acc is not None else "") + "] "
    return tick


def stamped(progress: Callable[[str], None] | None, t0: float | None = None) -> Callable[[str], None]:
    """``progress`` with the elapsed time since ``t0`` (default: now) before every line; silent for None."""
    if progress is None:
        return lambda _: None
    start = time.perf_counter() if t0 is None else t0
    return lambda line: progress(f"[{clock(time.perf_counter() - start)}] {line}")
