"""The configurations of one reproduction, and each one's state while the search runs.

A group is one problem's configurations and its results folder; a slot is one configuration of
it to solve, with the coarse starts found so far. The steps of the search (``driver``,
``refinement``, ``repair``) pass slots and a ``Contexts`` (the context of each job by specification).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

from ..model.spec import RunSpec
from ..results import ResultsFolder, result_attrs
from .jobs import JobContext
from .ranking import Coarse

__all__ = ["Group", "Slot", "Contexts", "cached", "todo"]

#: The context of every job of one specification (its logs and where its progress goes).
Contexts = Callable[[RunSpec], JobContext]


@dataclasses.dataclass
class Group:
    """The configurations of one reproduction (one problem, one results folder), searched together."""

    specs: list[RunSpec]
    out: Path
    todo: list[RunSpec] = dataclasses.field(default_factory=list)

    @property
    def folder(self) -> ResultsFolder:
        return ResultsFolder(self.out)


def cached(folder: ResultsFolder, spec: RunSpec) -> bool:
    """Whether ``folder`` holds a converged result of ``spec`` (decided from its attributes)."""
    path = folder.file(spec.config)
    if not path.exists():
        return False
    try:
        attrs = result_attrs(path)  # the arrays are not needed to decide
    except (OSError, ValueError):
        return False
    return attrs.get("cache_key") == spec.key() and bool(attrs.get("converged"))


def todo(group: Group, use_cache: bool) -> list[RunSpec]:
    """The group's specifications without a cached, converged result."""
    return [s for s in group.specs if not (use_cache and cached(group.folder, s))]


@dataclasses.dataclass
class Slot:
    """One configuration to solve: its group, specification and the starts found so far (grows
    with each step of the search)."""

    group: Group
    spec: RunSpec
    starts: list[Coarse] = dataclasses.field(default_factory=list)

    @property
    def label(self) -> str:
        return self.spec.config.label

    def best(self) -> Coarse | None:
        """The converged start of the lowest objective."""
        ok = [r for r in self.starts if r.last.success]
        return min(ok, key=lambda r: r.last.objective, default=None)
