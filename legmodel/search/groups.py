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
from ..results import ResultsFolder, remove_stale_temps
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
    """Whether ``folder`` holds a sound, converged result of ``spec`` (its arrays checked too)."""
    ds = folder.checked(spec.config)  # None when missing or damaged (then set aside and solved again)
    return ds is not None and ds.attrs.get("cache_key") == spec.key() and bool(ds.attrs.get("converged"))


def todo(group: Group, use_cache: bool) -> list[RunSpec]:
    """The group's specifications without a cached, converged result (the temporary files of
    killed runs are removed from its folder first)."""
    remove_stale_temps(group.out)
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
