"""A run owns its processes: a pool's server and workers die with the run, however it ends.

Why: the workers of a pool are forked by the forkserver, not by the run's process, and each holds
the server's "alive" pipe, so neither noticed the run's death (measured on 0.9.3: after SIGTERM or
kill -9 of a run, the server and both workers went on solving, then idled for good, about 330 MB a
run). Linux can send a process a signal when its parent dies (``PR_SET_PDEATHSIG``), and two such
links close the chain: the server dies with the run's main thread (``start_server`` arms it as the
server starts), each worker with the server (``worker_started``, the pools' initializer). A
worker also ignores Ctrl-C, which the terminal sends the whole process group: the run kills it
(``stopping``), so it prints no traceback of its own.

Elsewhere than Linux the links are skipped; a thread of each worker that waits for the run's
end (``worker_started``) then ends it (measured with the links disabled: every process gone 0.26 s
after a kill -9 of the run, its workers solving; the server, left without workers, ends itself).
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable

__all__ = ["die_with_parent", "owned_by_run", "worker_started", "start_server"]

#: set while this process starts the forkserver: its pid, so that the server knows it was meant
_OWNER = "LEGMODEL_SERVER_OWNER"
_PR_SET_PDEATHSIG = 1


def _prctl() -> Callable[..., int] | None:
    if not sys.platform.startswith("linux"):
        return None
    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


_PRCTL = _prctl()  # looked up once: ``die_with_parent`` may run between a fork and an exec


def die_with_parent() -> bool:
    """This process gets SIGKILL when the thread that started it ends (Linux ``prctl``); False
    where that cannot be asked."""
    return _PRCTL is not None and _PRCTL(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0


def owned_by_run() -> None:
    """A ``preexec_fn`` for a subprocess of the run (jupyter-book): it dies with the thread that
    started it, and leaves Ctrl-C to the run (else it printed its own traceback as the run ended)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent()


def worker_started() -> None:
    """The initializer of a pool's workers: dies with the server that forked it, ignores Ctrl-C,
    ends at once if the run is already gone (it may have died before the link was made), and
    else watches the run from a thread: the one link where ``prctl`` is missing, or where the
    server started unlinked (from a thread other than the main one)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent()
    run = multiprocessing.parent_process()  # the run's process, whose pipe closes when it dies
    if run is None:
        return
    if not run.is_alive():
        os._exit(1)
    threading.Thread(target=_end_with, args=(run,), name="legmodel-lifeline", daemon=True).start()


def _end_with(run: multiprocessing.process.BaseProcess) -> None:
    run.join()  # waits, without the GIL, until the run's end of the pipe closes
    os._exit(1)


def start_server(context: multiprocessing.context.BaseContext) -> None:
    """Start ``context``'s forkserver now, linked to this process's main thread (a server started
    lazily by a pool's first job would be linked to whichever thread submitted it, and die with it:
    the book's steps each run in their own thread), and ignoring Ctrl-C from its first instruction
    (it ignores it only after its imports, and its workers inherit that). From another thread it
    starts unlinked."""
    if context.get_start_method() != "forkserver" or threading.current_thread() is not threading.main_thread():
        return
    from multiprocessing import forkserver  # POSIX only
    os.environ[_OWNER] = str(os.getpid())
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)  # inherited: a Ctrl-C during its imports is ignored
    try:
        forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler if before is None else before)
        os.environ.pop(_OWNER, None)


def _link_server() -> None:
    """In the forkserver (this module is its first preload): die with the run that started it."""
    owner = os.environ.pop(_OWNER, None)
    if owner != str(os.getppid()):
        return  # not a server started by ``start_server`` (any other process importing this module)
    if die_with_parent() and str(os.getppid()) != owner:
        os._exit(1)  # the run died before the link was made


with contextlib.suppress(Exception):
    _link_server()
