"""The book's registry: every step its build runs, the reproduction's search first.

The build (``compute``), its plan of jobs (``planned_jobs``), its progress phases and the
notebooks' accessor (``study``) all read this list. A new study is one module declaring its
``STUDY`` (``studies.protocol.Study``) and one line here; the README's "Adding a study" shows one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

from ..studies import (
    bias_sample,
    calibration,
    holds,
    landscape,
    mechanism,
    prediction,
    pretension,
    radii,
    robustness,
    sensitivity,
    sweep,
)
from ..studies.protocol import SEARCH, Setting, Study

__all__ = ["SEARCH_STEP", "REGISTRY", "search_groups", "step"]


def search_groups(setting: Setting) -> list:
    """The search's groups: the reproduction's first, then (``with_variants``) the reproduction-notes variants'."""
    from ..search.driver import Group

    extra = list(setting.variants.values())[1:] if setting.with_variants else []
    return [Group(list(setting.specs), setting.folder)] + [Group(v["specs"], v["out"]) for v in extra]


def _search(setting: Setting, pool: object | None, progress: Callable[[str], None] | None,
            inputs: Mapping[str, object]) -> Path:
    """The reproduction's search (``search.driver.reproduce_groups``), with the variants where the
    setting has them; the results folder."""
    from ..search.driver import reproduce_groups

    groups = search_groups(setting)
    if progress:
        progress(f"book: search: {len(groups[0].specs)} configurations"
                 + (f", and {len(groups) - 1} variants of the reproduction notes" if len(groups) > 1 else ""))
    reproduce_groups(groups, pool, progress)
    return setting.folder


def _search_jobs(setting: Setting) -> int:
    from ..search.driver import planned_jobs

    return planned_jobs(search_groups(setting))


#: The root step: every configuration searched (Fig. 5 from many starts, the nesting certificate).
SEARCH_STEP = Study(SEARCH, "the reproduction's search", _search, plan=_search_jobs)

#: Every step of the book's build. A step starts when those it runs after are done; among those
#: ready at once, the earlier here is started first (the pretension first: its longest solve takes minutes).
REGISTRY: tuple[Study, ...] = (
    SEARCH_STEP,
    pretension.STUDY,
    sweep.STUDY,
    landscape.STUDY,
    holds.STUDY,
    radii.STUDY,
    robustness.STUDY,
    sensitivity.STUDY,
    calibration.STUDY,
    prediction.STUDY,
    mechanism.STUDY,
    bias_sample.STUDY,
)


def step(name: str, steps: tuple[Study, ...] = REGISTRY) -> Study:
    """The registered step ``name``."""
    found = next((s for s in steps if s.name == name), None)
    if found is None:
        raise ValueError(f"no study {name!r} in the book; registered: {', '.join(s.name for s in steps)}")
    return found
