"""The study protocol: what a study declares so that the book's build, its plan of jobs and its
progress lines come from one registry (``legmodel.book.registry``).

A study is one module. Its computation follows ``holds.py``: ``jobs`` (data, not paths), ``solve``
(one job, on any worker), ``study`` (every job mapped with ``common.run_study``, cached as JSON under
a digest of what it depends on), ``table``, ``answer`` and ``cost_s``. To the book it declares a
``Study``: its name, the steps it runs after (the reproduction's ``SEARCH``, or another study), its
planned jobs for a ``Setting``, how it computes from one, and its cost. The book starts each step
as soon as what it runs after is done, every step feeding one pool, so no step waits for another
it does not need.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import Executor
from pathlib import Path

from ..model.spec import RunSpec

__all__ = ["SEARCH", "Setting", "Study", "Progress", "ordered", "needed"]

#: The root step: the reproduction's search (with the reproduction-notes variants), whose results
#: most studies start from.
SEARCH = "search"

Progress = Callable[[str], None] | None


@dataclasses.dataclass(frozen=True)
class Setting:
    """What a study is computed for: the book's parameter set and what follows from it.

    ``folder`` holds the reproduction's results (one per parameter set); ``specs`` are its run
    specifications, one per shown configuration; ``baseline`` is config 0's whether shown or not;
    ``mesh`` is the studies' segments per task (the slider sweep's, 10 at paper size);
    ``variants`` are the reproduction notes' (name -> ``{"specs", "out"}``, ours first), searched
    with the reproduction only where ``with_variants``."""

    params: Mapping[str, object]
    folder: Path
    specs: tuple[RunSpec, ...]
    baseline: RunSpec
    mesh: int
    variants: Mapping[str, Mapping]
    with_variants: bool = False

    @property
    def configs(self) -> list:
        """The shown configurations as the parameters name them."""
        return list(self.params["configs"])

    @property
    def quick(self) -> bool:
        """The quick book (test sizes)."""
        return bool(self.params.get("quick"))


@dataclasses.dataclass(frozen=True)
class Study:
    """One step of the book's build.

    ``compute(setting, pool, progress, inputs)`` returns the step's result (cached by the study
    itself), ``inputs`` holding the results of the steps named in ``after``; ``plan(setting)`` is
    its jobs estimated before it starts (cached ones not counted where that is known then); ``cost(result)`` its solver
    time [core-s] where it records one. ``title`` says what it computes in its progress line.
    ``notebook`` and ``parameters`` (name -> (default, accepted types)) add parameters of the
    study to its chapter's notebook."""

    name: str
    title: str
    compute: Callable[[Setting, Executor | object | None, Progress, Mapping[str, object]], object]
    plan: Callable[[Setting], int]
    after: tuple[str, ...] = ()
    cost: Callable[[object], float] | None = None
    notebook: str | None = None
    parameters: Mapping[str, tuple[object, tuple[type, ...]]] = dataclasses.field(default_factory=dict)


def ordered(steps: Iterable[Study]) -> list[Study]:
    """``steps`` with every step after those it runs after (else in the given order); refused when
    two share a name, a step runs after one that is not among them, or the steps wait in a circle."""
    steps = list(steps)
    names = [s.name for s in steps]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"steps registered twice: {', '.join(twice)}")
    for s in steps:
        missing = [a for a in s.after if a not in names]
        if missing:
            raise ValueError(f"step {s.name!r} runs after {', '.join(map(repr, missing))}, which is not registered; "
                             f"registered: {', '.join(names)}")
    out: list[Study] = []
    while len(out) < len(steps):
        done = {s.name for s in out}
        ready = [s for s in steps if s.name not in done and all(a in done for a in s.after)]
        if not ready:
            raise ValueError("steps that wait for each other: "
                             + ", ".join(s.name for s in steps if s.name not in done))
        out.append(ready[0])
    return out


def needed(steps: Iterable[Study], name: str) -> list[Study]:
    """The step ``name`` and every step it runs after, directly or not, in an order to run them."""
    steps = ordered(steps)
    by_name = {s.name: s for s in steps}
    if name not in by_name:
        raise ValueError(f"no step {name!r}; registered: {', '.join(by_name)}")
    want, todo = set(), [name]
    while todo:
        n = todo.pop()
        if n not in want:
            want.add(n)
            todo += list(by_name[n].after)
    return [s for s in steps if s.name in want]
