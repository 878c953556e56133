"""The configurations of one reproduction, and each one's state while the search runs.

A group is one problem's configurations and its results folder; a slot is one configuration of
it to solve, with the coarse starts found so far (of an archived one: the paper's own start, then
the archive's candidates). The steps of the search (``driver``,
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

__all__ = ["Group", "Slot", "Contexts", "SOURCE_ATTR", "cached", "todo"]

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


#: The result file's attribute that says where its optimum came from: ``archive:<digest>`` when
#: rebuilt from an archive (``rebuild``); absent: found by a search.
SOURCE_ATTR = "optimum_source"


def cached(folder: ResultsFolder, spec: RunSpec, source: str | None = None) -> bool:
    """Whether ``folder`` holds a sound, converged result of ``spec`` (its arrays checked too).
    ``source``: where this run takes its optima from (``"search"``, or an archive's ``archive:...``):
    a result rebuilt from another archive, or from one at all when the run searches, is not its."""
    ds = folder.checked(spec.config)  # None when missing or damaged (then set aside and solved again)
    if ds is None or ds.attrs.get("cache_key") != spec.key() or not bool(ds.attrs.get("converged")):
        return False
    made = str(ds.attrs.get(SOURCE_ATTR, "search"))
    return source is None or not made.startswith("archive:") or made == source


def todo(group: Group, use_cache: bool, sources: dict[str, str] | None = None) -> list[RunSpec]:
    """The group's specifications without a cached, converged result (of the source ``sources``
    gives its configuration's label, where it gives one; the temporary files of killed runs are
    removed first)."""
    remove_stale_temps(group.out)
    sources = sources or {}
    return [s for s in group.specs if not (use_cache and cached(group.folder, s, sources.get(s.config.label)))]


@dataclasses.dataclass
class Slot:
    """One configuration to solve: its group, specification and the starts found so far (grows
    with each step of the search)."""

    group: Group
    spec: RunSpec
    starts: list[Coarse] = dataclasses.field(default_factory=list)
    archived: bool = False  # covered by an archive: only the paper's own start is searched (``rebuild``)

    @property
    def label(self) -> str:
        return self.spec.config.label

    def best(self) -> Coarse | None:
        """The converged start of the lowest objective."""
        ok = [r for r in self.starts if r.last.success]
        return min(ok, key=lambda r: r.last.objective, default=None)
