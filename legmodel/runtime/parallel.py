"""One parallel map for every computation: in this process, on local processes or on a Dask cluster.

A job is data (a specification and a starting point, no file paths and no built problems), so
the same job runs on any of them. This module is the one place that decides where a map runs
(``executor``), what a job may carry there (``in_process``, ``on_cluster``) and in what order a
pool receives the jobs (``run_map``: the heaviest first, by the job's ``weight``).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, as_completed
from typing import Any, TypeVar

from .pool import process_pool

__all__ = ["run_map", "weight_of", "executor", "default_jobs", "in_process", "on_cluster", "SchedulerUnreachable",
           "CONNECT_TIMEOUT"]

J = TypeVar("J")


def default_jobs() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def in_process(pool: Executor | object | None) -> bool:
    """Whether a map on ``pool`` runs its jobs in this process (they may then carry callables,
    such as a progress function)."""
    return pool is None


def on_cluster(pool: Executor | object | None) -> bool:
    """Whether ``pool`` is a Dask client: its workers need not share this machine's files or
    console (a search job's logs and lines then come back with its result)."""
    return hasattr(pool, "gather")


def weight_of(job: object) -> float:
    """How long a job is expected to take, in no unit (only the order counts): its ``weight``
    attribute (a search job's muscles), else 0."""
    return float(getattr(job, "weight", 0.0))


@contextlib.contextmanager
def executor(workers: int | None = None, scheduler: str | None = None) -> Iterator[Executor | object | None]:
    """Where a map runs: the Dask cluster at ``scheduler``, else ``workers`` local processes
    (default: the cores this process may use), else (one worker) this process (None)."""
    if scheduler:
        with _client(scheduler) as client:
            yield client
        return
    workers = default_jobs() if workers is None else workers
    if workers > 1:
        with process_pool(workers) as pool:
            yield pool
        return
    yield None


class SchedulerUnreachable(ConnectionError):
    """No Dask scheduler answered at the address given."""


#: seconds to wait for a scheduler (distributed's default, 30 s, was the wait for a typo)
CONNECT_TIMEOUT = 4.0


def _client(address: str) -> object:
    """A Dask client of the scheduler at ``address``, or one line naming it."""
    from distributed import Client

    try:
        return Client(address, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as err:
        reason = str(err).split("\n")[0].strip() or type(err).__name__
    except Exception as err:  # something answered, not a scheduler (measured: a proxy's reply read as a size)
        reason = f"something answered, not as one: {type(err).__name__}: {(str(err).splitlines() or [''])[0]}"
    raise SchedulerUnreachable(f"no Dask scheduler at {address}: {reason}")


def run_map(fn: Callable[[J], Any], jobs: Sequence[J], pool: Executor | object | None,
            done: Callable[[Any], None] | None = None, weight: Callable[[J], float] = weight_of) -> list:
    """``fn`` over ``jobs``, results in the jobs' order: in this process (``pool`` None), on a
    process pool, or on a Dask ``Client``; ``done`` sees each result as it arrives. A pool or
    cluster gets the heaviest jobs first (``weight``; a search job's is its muscles: the longest
    solves), jobs of equal weight in their order, so that no core idles at the end."""
    if not jobs:
        return []
    if in_process(pool):
        out = []
        for j in jobs:
            out.append(fn(j))
            if done:
                done(out[-1])
        return out
    order = sorted(range(len(jobs)), key=lambda i: -weight(jobs[i]))
    if on_cluster(pool):
        from distributed import as_completed as arrived

        futures = dict(zip(pool.map(fn, [jobs[i] for i in order], pure=False), order, strict=True))
        results = [None] * len(jobs)
        for f in arrived(list(futures)):
            results[futures[f]] = f.result()
            if done:
                done(results[futures[f]])
        return results
    submitted = {i: pool.submit(fn, jobs[i]) for i in order}
    futures = [submitted[i] for i in range(len(jobs))]
    for f in as_completed(futures):
        if done:
            done(f.result())
    return [f.result() for f in futures]
