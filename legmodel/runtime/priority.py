"""Which waiting job a shared pool runs next: the most urgent step's, not the first submitted.

Why: the book's steps run side by side in threads and all submit to one pool of processes. A
process pool serves its queue first come, first served, so a step whose solves wait on each other
(the prediction: stage (c), then its starts, then its seeds, each round on the last) queued every
round behind the hundreds of independent solves the sweep and the landscapes had submitted at
once (measured: its four starts, 128 s of solving, took 14 minutes of wall). ``PriorityPool``
holds the jobs itself and hands the processes only as many as they can run, the highest
``urgency`` first (a thread's, set by ``urgency``), in the order submitted among equals.
"""

from __future__ import annotations

import contextlib
import heapq
import itertools
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future
from typing import Any

__all__ = ["PriorityPool", "urgency", "current_urgency", "carrying_urgency"]

_HERE = threading.local()


@contextlib.contextmanager
def urgency(level: float) -> Iterator[None]:
    """Jobs this thread submits inside go before those of lower ``level`` (default 0)."""
    before = current_urgency()
    _HERE.level = level
    try:
        yield
    finally:
        _HERE.level = before


def current_urgency() -> float:
    """The calling thread's urgency."""
    return getattr(_HERE, "level", 0.0)


def carrying_urgency(target: Callable[..., Any]) -> Callable[..., Any]:
    """``target`` for a new thread, run with the urgency of the thread that makes it (a thread
    does not inherit another's locals)."""
    level = current_urgency()

    def run(*args: Any, **kwargs: Any) -> Any:
        with urgency(level):
            return target(*args, **kwargs)
    return run


class PriorityPool(Executor):
    """``pool`` (a process pool of ``workers``) fed at most ``workers`` jobs at a time, the most
    urgent waiting job first. ``submit`` returns at once; ``shutdown`` cancels what never started
    where asked to, and passes on to ``pool``."""

    def __init__(self, pool: Executor, workers: int) -> None:
        self.pool, self.workers = pool, max(1, workers)
        self._waiting: list[tuple[float, int, Future, Callable, tuple, dict]] = []
        self._order = itertools.count()
        self._running = 0
        self._lock = threading.Lock()
        self._idle = threading.Condition(self._lock)  # notified when nothing waits or runs

    def submit(self, fn: Callable, /, *args: Any, **kwargs: Any) -> Future:
        outer: Future = Future()
        with self._lock:
            heapq.heappush(self._waiting, (-current_urgency(), next(self._order), outer, fn, args, kwargs))
        self._feed()
        return outer

    def waiting(self) -> int:
        """Jobs not yet handed to the processes."""
        with self._lock:
            return len(self._waiting)

    def _feed(self) -> None:
        while True:
            with self._lock:
                if self._running >= self.workers or not self._waiting:
                    if not self._running and not self._waiting:
                        self._idle.notify_all()
                    return
                *_, outer, fn, args, kwargs = heapq.heappop(self._waiting)
                if not outer.set_running_or_notify_cancel():
                    continue
                self._running += 1
            try:
                inner = self.pool.submit(fn, *args, **kwargs)
            except BaseException as err:  # a broken or shut pool: this job fails, the next is tried
                self._done(outer, None, err)
                continue
            inner.add_done_callback(lambda f, outer=outer: self._done(outer, f))

    def _done(self, outer: Future, inner: Future | None, error: BaseException | None = None) -> None:
        with self._lock:
            self._running -= 1
        if inner is not None:
            error = inner.exception() if not inner.cancelled() else RuntimeError("the job was cancelled")
        if error is not None:
            outer.set_exception(error)
        else:
            outer.set_result(inner.result())
        self._feed()

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        if cancel_futures:
            with self._lock:
                left, self._waiting = self._waiting, []
            for *_, outer, _fn, _args, _kwargs in left:
                outer.cancel()
        elif wait:  # what still waits here goes to the processes before they are shut
            with self._idle:
                self._idle.wait_for(lambda: not self._running and not self._waiting)
        self.pool.shutdown(wait=wait, cancel_futures=cancel_futures)
