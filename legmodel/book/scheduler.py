"""The book's solves: every registered step started as soon as what it runs after is done, all
feeding one pool of processes; the plan of their jobs; and one study's result for a notebook.

Each step runs in its own thread and only submits jobs to the pool, so a core that one step's
stragglers leave idle takes another step's next job, and no step waits for one it does not need
(measured before the steps ran side by side: 93 % of both cores busy over a paper-size build).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from pathlib import Path

from ..runtime.priority import urgency
from ..runtime.progress import phase, phase_over
from ..studies.protocol import SEARCH, Setting, Study, needed, ordered
from .notebooks import NOTEBOOKS
from .params import setting_for
from .registry import REGISTRY

__all__ = ["compute", "run_steps", "planned_jobs", "study", "whole_lines", "chain_lengths"]


def compute(params: dict, jobs: int | None = None, progress: Callable[[str], None] | None = print,
            with_variants: bool = False, steps: Sequence[Study] = REGISTRY) -> Path:
    """Solve what is not cached for a parameter set: every step of the registry (the search, with
    ``with_variants`` the reproduction-notes variants too, and every study), on one pool of
    ``jobs`` processes (default: the cores). Returns the results folder."""
    from ..runtime.parallel import default_jobs
    from ..runtime.pool import process_pool

    setting = setting_for(params, with_variants)
    with process_pool(jobs or default_jobs()) as pool:
        run_steps(steps, setting, pool, whole_lines(progress))
    return setting.folder


def whole_lines(progress: Callable[[str], None] | None) -> Callable[[str], None] | None:
    """``progress`` for many threads: one line at a time (``print`` writes a line and its newline
    apart, so two steps' lines ran into one)."""
    if progress is None:
        return None
    lock = threading.Lock()

    def say(line: str) -> None:
        with lock:
            progress(line)

    return say


def run_steps(steps: Sequence[Study], setting: Setting, pool: object | None,
              progress: Callable[[str], None] | None = print) -> dict[str, object]:
    """Each step in its own thread, started when every step it runs after is done (their results
    are its ``inputs``); a step whose input failed is not started. Returns the results by step;
    raises the first failure once every step that could run has finished."""
    order = ordered(steps)
    chains = chain_lengths(order)
    say = progress or (lambda _: None)
    results: dict[str, object] = {}
    failed: dict[str, BaseException] = {}
    waiting = list(order)
    with ThreadPoolExecutor(max_workers=max(1, len(order))) as threads:
        running: dict[Future, Study] = {}
        while waiting or running:
            while lost := next((s for s in waiting if any(a in failed for a in s.after)), None):  # transitively
                waiting.remove(lost)
                failed[lost.name] = _Skipped(lost.name)
                say(f"book: solves, {lost.name}: not started "
                    f"({', '.join(a for a in lost.after if a in failed)} failed)")
            for s in [s for s in waiting if all(a in results for a in s.after)]:
                waiting.remove(s)
                say(f"book: solves, {s.name}: {s.title}")
                inputs = {a: results[a] for a in s.after}
                running[threads.submit(_step, s, setting, pool, progress, inputs, chains[s.name])] = s
            if not running:
                break
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                s = running.pop(future)
                try:
                    results[s.name] = future.result()
                except Exception as err:  # the others go on; raised at the end
                    failed[s.name] = err
                    say(f"book: solves, {s.name}: FAILED ({type(err).__name__}: {err})")
                else:
                    _ready(s, results[s.name], say)
    errors = [e for e in failed.values() if not isinstance(e, _Skipped)]
    if errors:
        raise errors[0]
    return results


class _Skipped(Exception):
    """A step not started because a step it runs after failed."""


def chain_lengths(order: Sequence[Study]) -> dict[str, float]:
    """Each step's urgency on the shared pool: the number of steps in the longest chain of steps
    that wait on each other through it (what runs before it, it, what runs after it), less a
    fraction by its place in ``order`` among equals. The jobs of the longest chain go first: its
    rounds of solves wait on each other, while the other steps' jobs can fill any core."""
    before: dict[str, int] = {}
    for s in order:  # ``order`` has every step after those it runs after
        before[s.name] = 1 + max((before[a] for a in s.after), default=0)
    below: dict[str, int] = {}
    for s in reversed(order):
        below[s.name] = 1 + max((below[t.name] for t in order if s.name in t.after), default=0)
    return {s.name: before[s.name] + below[s.name] - 1 - i / (len(order) + 1) for i, s in enumerate(order)}


def _step(s: Study, setting: Setting, pool: object | None, progress: Callable[[str], None] | None,
          inputs: Mapping[str, object], level: float = 0.0) -> object:
    """One step in its own thread, counted in the build's account under its name, its jobs on the
    shared pool at its ``level`` of urgency (``chain_lengths``)."""
    phase(s.name)
    try:
        with urgency(level):
            return s.compute(setting, pool, progress, inputs)
    finally:
        phase_over()


def _ready(s: Study, result: object, say: Callable[[str], None]) -> None:
    """The line of a finished step: its solver time where it records one."""
    if s.cost is not None and result is not None:
        say(f"book: solves, {s.name}: ready (its solves: {s.cost(result):.0f} core s)")


def planned_jobs(params: dict, with_variants: bool = True, steps: Sequence[Study] = REGISTRY) -> dict[str, int]:
    """An estimate of the whole build's jobs per step, before it starts (cached results not
    counted; a cached sweep or landscape is found out when its step begins), and the notebooks."""
    setting = setting_for(params, with_variants)
    return {**{s.name: s.plan(setting) for s in ordered(steps)}, "notebooks": len(NOTEBOOKS)}


def study(name: str, params: dict, pool: object | None = None, progress: Callable[[str], None] | None = None,
          steps: Sequence[Study] = REGISTRY) -> object:
    """The result of the registered step ``name`` for a parameter set, what a notebook shows:
    computed where not cached, after the studies it runs after (in this process unless ``pool``;
    cached in a built book, so read back). The search is not run again: its results are read from
    the folder ``compute`` solved them into (a failed certificate's repair would be tried again by
    every call)."""
    setting = setting_for(params)
    results: dict[str, object] = {}
    for s in needed(steps, name):
        if s.name == SEARCH:
            results[s.name] = setting.folder
            continue
        results[s.name] = s.compute(setting, pool, progress, {a: results[a] for a in s.after})
    return results[name]
