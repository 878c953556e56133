"""One graded exercise, as data: what the student is asked, the blank they fill, the reference
solution, and how the package computes the answer itself to check theirs against.

The chapters' exercises are in ``drills_model`` (the pendulum, the model, the transcription: no
result file needed) and ``drills_results`` (read from a build's results and studies);
``exercises`` gathers them, checks a student's value and writes a chapter's section.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Literal

__all__ = ["Level", "LEVELS", "Exercise"]

Level = Literal["read", "compute", "design"]
#: The levels in the reader's words: what a student does at each.
LEVELS = {"read": "read it off the page", "compute": "compute it", "design": "change a parameter or write code"}


@dataclasses.dataclass(frozen=True)
class Exercise:
    """One exercise: ``chapter`` (a notebook's name), ``number`` within it, ``level``, ``title`` and
    ``question`` (Markdown), the student's ``blank`` cell and the ``solution`` that fills it, the
    variable ``name`` the check reads, ``reference`` (the chapter's parameters -> the value) and the
    relative tolerance ``rtol`` of the check (``atol`` for values near zero).

    ``reference`` never reads the student's cells: it computes from the chapter's parameters (and,
    for a chapter that shows results, the folder and the studies its setup computed)."""

    chapter: str
    number: int
    level: Level
    title: str
    question: str
    blank: str
    solution: str
    name: str
    reference: Callable[[dict], float]
    rtol: float = 0.01
    atol: float = 0.0
