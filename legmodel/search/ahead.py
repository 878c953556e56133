"""The archive's final results solved again ahead: in a thread of their own, beside the paper's own
starts, which they do not depend on (``rebuild`` decides afterwards whether to use them)."""

from __future__ import annotations

import threading
from collections.abc import Callable

from ..runtime.parallel import in_process
from ..runtime.priority import carrying_urgency
from ..runtime.progress import ticker
from .groups import Contexts, Slot
from .jobs import ResolveJob, resolve_job, search_map
from .refinement import result_objective

__all__ = ["Ahead", "resolve_all"]


class Ahead:
    """The archive's final results solved again on the final mesh in a thread of their own, started
    before the paper's own starts (``driver.reproduce_groups``): the re-solve does not depend on
    them, only whether its result is used does (``_paper_wins``), and the two fill the pool's
    processes together (config 4's re-solve alone took 75 s after the rest had finished). On an
    in-process pool (``--jobs 1`` in this process) nothing runs ahead: ``_warm`` solves them then."""

    def __init__(self, slots: list[Slot], matches: dict, pool, contexts: Contexts,
                 say: Callable[[str], None]) -> None:
        self.owner = [i for i in range(len(slots)) if matches[i].final is not None]
        self.done: dict[int, object] = {}
        self._error: BaseException | None = None
        self._thread = None
        if not self.owner or in_process(pool):
            return
        todo = [ResolveJob(contexts(slots[i].spec), matches[i].final, []) for i in self.owner]
        say(f"archive: {len(todo)} final result(s) of the archive solved again on the final mesh, beside the "
            "paper's own starts")
        self._thread = threading.Thread(target=carrying_urgency(self._run), args=(todo, pool, say), daemon=True)
        self._thread.start()

    def _run(self, todo: list, pool, say: Callable[[str], None]) -> None:
        try:
            self.done = dict(zip(self.owner, resolve_all(todo, pool, say), strict=True))
        except BaseException as err:  # noqa: BLE001 (raised again in the main thread by ``results``)
            self._error = err

    def results(self) -> dict[int, object] | None:
        """The re-solved results by slot index, once they are all done; None where nothing ran ahead."""
        if self._thread is None:
            return None
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self.done


def resolve_all(todo: list[ResolveJob], pool, say: Callable[[str], None]) -> list:
    """The archive's final results of ``todo`` solved again on the final mesh, one line each."""
    tick = ticker(len(todo))
    return search_map(resolve_job, todo, pool, lambda ds: say(
        tick() + f"config {ds.attrs['configuration']} from the archive's final result: "
        f"{result_objective(ds):.6g} {ds.attrs['status']}"))
