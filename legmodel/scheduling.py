"""One process pool shared by chains of steps that run side by side, with priorities.

The book's fidelity chain is a sequence of small rounds (a fit tries two searches, waits, then
tries two more), while the reproduction's steps hand the pool dozens of jobs at once. On a plain
first-come pool every round of the fit waits behind a whole batch of sweep points, so the chain
with the longest critical path ends last, alone on a half-idle machine. ``PriorityPool`` keeps at
most one job per worker in flight and always starts the waiting job of the highest priority
(lowest number) next; the priority is the submitting thread's (``priority``).
"""

from __future__ import annotations

import contextlib
import heapq
import itertools
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor

__all__ = ["PriorityPool", "priority", "current_priority"]

_HERE = threading.local()


@contextlib.contextmanager
def priority(level: int) -> Iterator[None]:
    """Jobs submitted from this thread inside the block wait with ``level`` (0 goes first)."""
    old = current_priority()
    _HERE.level = level
    try:
        yield
    finally:
        _HERE.level = old


def current_priority() -> int:
    """The level of jobs this thread submits now (1 unless inside ``priority``)."""
    return getattr(_HERE, "level", 1)


class PriorityPool:
    """A ``ProcessPoolExecutor`` of ``workers`` processes whose waiting jobs start by priority, then
    in the order they came (``submit`` and ``map`` as the executor's)."""

    def __init__(self, workers: int) -> None:
        self._pool = ProcessPoolExecutor(max_workers=workers)
        self._workers = workers
        self._waiting: list = []
        self._running = 0
        self._order = itertools.count()
        self._lock = threading.Lock()

    def submit(self, fn: Callable, *args) -> Future:
        out: Future = Future()
        with self._lock:
            heapq.heappush(self._waiting, (current_priority(), next(self._order), fn, args, out))
        self._dispatch()
        return out

    def map(self, fn: Callable, jobs: Iterable) -> Iterator:
        futures = [self.submit(fn, j) for j in jobs]
        for f in futures:
            yield f.result()

    def _dispatch(self) -> None:
        while True:
            with self._lock:
                if self._running >= self._workers or not self._waiting:
                    return
                _, _, fn, args, out = heapq.heappop(self._waiting)
                self._running += 1
            inner = self._pool.submit(fn, *args)
            inner.add_done_callback(lambda f, out=out: self._finished(f, out))

    def _finished(self, inner: Future, out: Future) -> None:
        with self._lock:
            self._running -= 1
        error = inner.exception()
        if error is not None:
            out.set_exception(error)
        else:
            out.set_result(inner.result())
        self._dispatch()

    def shutdown(self, wait: bool = True) -> None:
        self._pool.shutdown(wait=wait)

    def __enter__(self) -> PriorityPool:
        return self

    def __exit__(self, *exc) -> None:
        self.shutdown()
