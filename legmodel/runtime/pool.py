"""Local process pools whose workers start from a clean process and end with the run.

Why: the book runs its steps in threads of one process, and they build CasADi objects there. A
worker forked from that process while another thread held one of CasADi's locks waited for it
forever (measured: a quick book hung with one worker idle from its start, blocked in
``casadi::Sparsity::cachingmap_mtx``). ``forkserver`` workers are forked from a server process that
runs no other thread.

The server starts with the first pool and keeps that moment's environment and imports: a change to
``os.environ`` made later in the parent (``LEGMODEL_COMPILED``, a test's monkeypatch) does not reach
the workers, and nothing in ``PRELOAD`` may start threads.

A pool left by an exception kills its workers rather than wait for their jobs (the jobs are lost
either way; a Ctrl-C waited 9-14 s for them), and the server and workers die with the run
(``lifeline``); ``kill_workers`` ends every live pool's workers at once, for a signal's exit.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor

from .lifeline import start_server, worker_started
from .priority import PriorityPool

__all__ = ["process_pool", "kill_workers"]


#: imported once by the server, so that its workers start with them loaded (about 1 s each
#: otherwise); ``lifeline`` first, which links the server to the run as early as it can
PRELOAD = ["legmodel.runtime.lifeline", "legmodel.search.driver", "legmodel.studies.sweep", "legmodel.book.builder"]

_LIVE: list[ProcessPoolExecutor] = []


@contextlib.contextmanager
def process_pool(workers: int) -> Iterator[PriorityPool]:
    """A pool of ``workers`` processes, each forked from the clean forkserver process, that runs the
    most urgent waiting job first (``priority``); on leaving, waits for its jobs, or after an
    exception kills its workers."""
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(PRELOAD)
    start_server(context)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=worker_started)
    fed = PriorityPool(pool, workers)
    _LIVE.append(pool)
    try:
        yield fed
    except BaseException:
        _kill(pool)
        fed.shutdown(wait=True, cancel_futures=True)
        raise
    else:
        fed.shutdown(wait=True)
    finally:
        _LIVE.remove(pool)


def _pids(pool: ProcessPoolExecutor) -> list[int]:
    """The pool's worker processes (CPython keeps them by pid; 3.14 adds ``kill_workers``)."""
    return list(getattr(pool, "_processes", None) or {})


def _kill(pool: ProcessPoolExecutor) -> None:
    for pid in _pids(pool):
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)


def kill_workers() -> None:
    """SIGKILL to every worker of every pool open in this process (safe in a signal handler)."""
    for pool in list(_LIVE):
        _kill(pool)
