"""One parallel map for every computation: in this process, on local processes or on a Dask cluster.

A job is data (a specification and a starting point, no file paths and no built problems), so
the same job runs on any of them.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor, as_completed

__all__ = ["run_map"]


def run_map(fn: Callable[[dict], object], jobs: list[dict], pool: Executor | object | None,
            done: Callable[[object], None] | None = None) -> list:
    """``fn`` over ``jobs``, results in the jobs' order: in this process (``pool`` None), on a
    process pool, or on a Dask ``Client``; ``done`` sees each result as it arrives. A pool gets the
    jobs with the most muscles first (the longest solves), so that no core idles at the end."""
    if not jobs:
        return []
    if pool is None:
        out = []
        for j in jobs:
            out.append(fn(j))
            if done:
                done(out[-1])
        return out
    if hasattr(pool, "gather"):  # a Dask client
        results = pool.gather(pool.map(fn, jobs, pure=False))
        for r in results if done else ():
            done(r)
        return results
    order = sorted(range(len(jobs)), key=lambda i: -len(jobs[i]["spec"].config.muscles) if "spec" in jobs[i] else 0)
    submitted = {i: pool.submit(fn, jobs[i]) for i in order}
    futures = [submitted[i] for i in range(len(jobs))]
    for f in as_completed(futures):
        if done:
            done(f.result())
    return [f.result() for f in futures]
