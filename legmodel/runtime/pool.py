"""Local process pools whose workers start from a clean process.

Why: the book runs its steps in threads of one process, and they build CasADi objects there. A
worker forked from that process while another thread held one of CasADi's locks waited for it
forever (measured: a quick book hung with one worker idle from its start, blocked in
``casadi::Sparsity::cachingmap_mtx``). ``forkserver`` workers are forked from a server process that
runs no other thread.

The server starts with the first pool and keeps that moment's environment and imports: a change to
``os.environ`` made later in the parent (``LEGMODEL_COMPILED``, a test's monkeypatch) does not reach
the workers, and nothing in ``PRELOAD`` may start threads.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor

__all__ = ["process_pool"]


#: imported once by the server, so that its workers start with them loaded (about 1 s each otherwise)
PRELOAD = ["legmodel.search.driver", "legmodel.studies.sweep", "legmodel.book.builder"]


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes, each forked from the clean forkserver process."""
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(PRELOAD)
    return ProcessPoolExecutor(max_workers=workers, mp_context=context)
