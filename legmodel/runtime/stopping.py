"""Ctrl-C and SIGTERM end a run at once, with one line saying what it kept.

Why not unwind with KeyboardInterrupt: CasADi catches an interrupt raised inside a solve (it
prints a warning and the solve returns as stopped), so the run went on to its next solve, and the
pools waited for their workers' jobs (measured on 0.9.3: exit after 9-14 s, a 30-line traceback and
CasADi's warnings). Nothing unfinished is lost by a hard exit: the results are written atomically,
a file at a time, and a rerun resumes from those written.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator

from .pool import kill_workers

__all__ = ["stopping", "EXIT_STATUS"]

#: the shell's convention: 128 + the signal's number
EXIT_STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143}
_WORDS = {signal.SIGINT: "interrupted", signal.SIGTERM: "terminated"}


@contextlib.contextmanager
def stopping(describe: Callable[[str], str]) -> Iterator[None]:
    """Inside, SIGINT and SIGTERM kill the pools' workers, print ``describe(word)`` (word:
    "interrupted" or "terminated") on stderr and exit with 130 or 143. Outside the main thread,
    where no handler can be set, nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, _frame: object) -> None:
        for s in EXIT_STATUS:
            signal.signal(s, signal.SIG_IGN)  # a second Ctrl-C changes nothing
        kill_workers()
        with contextlib.suppress(Exception):  # the lines printed so far (a reentrant call fails)
            sys.stdout.flush()
        try:
            line = describe(_WORDS[signum])
        except Exception as err:  # the exit must not fail on its message
            line = f"{_WORDS[signum]} ({type(err).__name__} while listing what was kept)"
        os.write(2, (line.rstrip("\n") + "\n").encode(errors="replace"))
        _release_semaphores()
        os._exit(EXIT_STATUS[signum])

    before = {s: signal.signal(s, stop) for s in EXIT_STATUS}
    try:
        yield
    finally:
        for s, handler in before.items():
            signal.signal(s, handler)


def _release_semaphores(timeout: float = 0.5) -> None:
    """Run multiprocessing's exit finalizers of priority >= 0, which unlink the pools' semaphores
    (else the resource tracker prints a warning of them after a hard exit); in a thread of their
    own, given ``timeout`` seconds: one may wait for a lock the interrupted code holds."""
    from multiprocessing import util

    def run() -> None:
        with contextlib.suppress(Exception):
            util._run_finalizers(0)

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(timeout)
