"""Progress lines of long runs: how many jobs of a step are done, how long it has run, what remains.

A step (the coarse starts, the sweep, the notebooks) counts its own jobs with ``ticker``. A whole
run of several steps (``make book``) opens an ``account`` of all of them: every finished job's line
then also says how many jobs of the whole run are done of those planned, the time since the start
and an estimate of what remains (from this run's pace per step, or the last run's where a step has
not started yet).
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable, Iterator

__all__ = ["clock", "ticker", "stamped", "Account", "account", "phase", "phase_over"]


def clock(seconds: float) -> str:
    """Seconds as m:ss."""
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}:{s:02d}"


class Account:
    """The jobs of a whole run by step: planned (an estimate until the step has run), done and the
    seconds spent. ``history`` is a previous run's ``record()``: its seconds per job of each step
    estimate the steps not yet started, and its steps without jobs (the HTML) their duration.

    Steps may run side by side, one per thread (the book starts each of its steps as soon as those
    it runs after are done, all on one pool): each thread is in its own current step."""

    def __init__(self, plan: dict[str, int], history: dict | None = None) -> None:
        self.plan = dict(plan)
        self.done = dict.fromkeys(plan, 0)
        self.spent = dict.fromkeys(plan, 0.0)
        self.history = history or {}
        self.t0 = time.perf_counter()
        self._active: dict[str, float] = {}  # step -> when it began
        self._here = threading.local()
        self._lock = threading.Lock()

    @property
    def current(self) -> str | None:
        """The step of the calling thread."""
        return getattr(self._here, "step", None)

    def begin(self, step: str) -> None:
        """This thread moves on to ``step``; its step before is closed (its plan becomes what it did)."""
        with self._lock:
            self._close(self.current)
            self._here.step = step
            self.plan.setdefault(step, 0)
            self.done.setdefault(step, 0)
            self.spent.setdefault(step, 0.0)
            self._active[step] = time.perf_counter()

    def end(self) -> None:
        """This thread's step is over."""
        with self._lock:
            self._close(self.current)

    def _close(self, step: str | None) -> None:
        if step is not None and step in self._active:
            self.spent[step] += time.perf_counter() - self._active.pop(step)
            self.plan[step] = self.done[step]
        if step is not None and step == self.current:
            self._here.step = None

    def commit(self, jobs: int, step: str | None = None) -> None:
        """A step's ticker knows its jobs: the plan of its step is at least what is committed."""
        step = step or self.current
        if step is not None:
            self.plan[step] = max(self.plan[step], self.done[step] + jobs)

    def tick(self, step: str | None = None) -> str:
        """One job of ``step`` (default: this thread's) done: the run's line (jobs done of planned,
        elapsed, left)."""
        with self._lock:
            step = step or self.current
            if step is not None:
                self.done[step] += 1
            done, planned = sum(self.done.values()), sum(self.plan.values())
            return (f"run: {done}/{'~' if self._active else ''}{planned} jobs, "
                    f"{clock(time.perf_counter() - self.t0)} in, ~{clock(self.left())} to go")

    def _rate(self, step: str) -> float | None:
        """Seconds per job of ``step``: this run's pace where it has done jobs, else the last run's."""
        spent = self.spent[step] + (time.perf_counter() - self._active[step] if step in self._active else 0.0)
        if self.done[step]:
            return spent / self.done[step]
        past = self.history.get(step, {})
        return past["s"] / past["jobs"] if past.get("jobs") else None

    def left(self) -> float:
        """Estimated seconds to the end: each step's remaining jobs at its pace (the run's mean pace
        where neither this run nor the last has one), shared by the steps running side by side, plus
        the last run's job-less steps."""
        done = sum(self.done.values())
        mean = (time.perf_counter() - self.t0) / done if done else 0.0
        total = 0.0
        for step, planned in self.plan.items():
            rate = self._rate(step)
            total += max(planned - self.done[step], 0) * (mean if rate is None else rate)
        total /= max(1, len(self._active))
        total += sum(p["s"] for s, p in self.history.items() if not p.get("jobs") and s not in self.plan)
        return total

    def record(self) -> dict:
        """Jobs and seconds per step, the ``history`` of the next run."""
        with self._lock:
            for step in list(self._active):
                self._close(step)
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


def phase_over() -> None:
    """The calling thread's step (if any) of the open account is over."""
    if _ACCOUNT:
        _ACCOUNT[-1].end()


def ticker(total: int) -> Callable[[], str]:
    """The prefix of each finished job's line in one step: jobs done of planned and an estimate of
    the step's remaining wall time (from the mean so far); inside an ``account``, the whole run's too."""
    t0, done = time.perf_counter(), [0]
    acc = _ACCOUNT[-1] if _ACCOUNT else None
    step = acc.current if acc is not None else None  # the step of the thread that opened it
    if acc is not None:
        acc.commit(total, step)

    def tick() -> str:
        done[0] += 1
        left = (time.perf_counter() - t0) / done[0] * (total - done[0])
        line = f"{done[0]}/{total}" + (f", ~{clock(left)} left in this step" if done[0] < total else "")
        return f"[{line}" + (f"; {acc.tick(step)}" if acc is not None else "") + "] "
    return tick


def stamped(progress: Callable[[str], None] | None, t0: float | None = None) -> Callable[[str], None]:
    """``progress`` with the elapsed time since ``t0`` (default: now) before every line; silent for None."""
    if progress is None:
        return lambda _: None
    start = time.perf_counter() if t0 is None else t0
    return lambda line: progress(f"[{clock(time.perf_counter() - start)}] {line}")
