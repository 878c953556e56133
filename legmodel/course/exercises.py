"""Graded exercises with self-checks, and the student notebooks that carry them.

An exercise (``exercise.Exercise``) is data: its chapter, its level (read a number, compute one,
design: change a parameter or write code), the question, the cell the student fills (a blank), the
reference solution that fills it, and the variable the self-check compares with the value the
package computes itself (``reference``, from the chapter's parameters, never from the student's
cell). The chapters' exercises live in ``drills_model`` and ``drills_results``; this module gathers
them, checks a student's value, and writes a chapter's section: the questions with their answers
folded. ``book.student.student_notebook`` writes the chapter's setup and, per exercise, the question,
the blank and a check that says how far off the student's value is.
"""

from __future__ import annotations

import numpy as np

from .drills_model import MODELLING, PENDULUM, TRAJOPT
from .drills_results import RESULTS, SEARCH
from .drills_studies import BEYOND, EXPLORE, FIDELITY, NOTES
from .exercise import LEVELS, Exercise, Level

__all__ = ["Level", "Exercise", "EXERCISES", "exercises_of", "check", "section", "LEVELS"]

#: Every graded exercise, chapter by chapter in the book's order.
EXERCISES: tuple[Exercise, ...] = (PENDULUM + MODELLING + TRAJOPT + RESULTS + SEARCH + FIDELITY + BEYOND + EXPLORE
                                   + NOTES)

def exercises_of(chapter: str) -> list[Exercise]:
    """The chapter's exercises in order; ``ValueError`` naming the chapters that have some."""
    found = [e for e in EXERCISES if e.chapter == chapter]
    if not found:
        have = sorted({e.chapter for e in EXERCISES})
        raise ValueError(f"chapter {chapter!r} has no graded exercises; choose one of {', '.join(have)}")
    return found


def _find(chapter: str, number: int) -> Exercise:
    for e in exercises_of(chapter):
        if e.number == number:
            return e
    raise ValueError(f"{chapter} has no exercise {number}")


def check(chapter: str, number: int, value: object, params: dict) -> bool:
    """The self-check of a student notebook: the student's ``value`` against the package's own,
    computed from ``params``; prints how far off it is and returns whether it is within tolerance."""
    ex = _find(chapter, number)
    if value is Ellipsis or value is None:
        print(f"Exercise {number}: fill in {ex.name} first.")
        return False
    ref = float(ex.reference(params))
    try:
        got = float(value)
    except (TypeError, ValueError):
        print(f"Exercise {number}: {ex.name} should be a number, not {type(value).__name__}.")
        return False
    ok = bool(np.isclose(got, ref, rtol=ex.rtol, atol=ex.atol))
    off = abs(got - ref) / abs(ref) if ref else abs(got - ref)
    print(f"Exercise {number}: " + (f"✓ {got:.6g}, within {100 * ex.rtol:g} % of the computed {ref:.6g}." if ok
                                    else f"✗ {got:.6g} is {100 * off:.3g} % off the computed value; try again."))
    return ok


def _value(e: Exercise, params: dict) -> str:
    """The reference value as the page shows it; where this page's selection lacks what it needs
    (a configuration not shown), said so instead."""
    try:
        return f"{float(e.reference(params)):.6g}"
    except (KeyError, FileNotFoundError, StopIteration, IndexError):
        return "(not computed on this page: it needs a configuration or a study this page does not show)"


def section(chapter: str, params: dict) -> tuple[str, str]:
    """The chapter's graded exercises for its page: the questions (Markdown, each with its level) and
    the answers (HTML, folded behind one summary line), computed from ``params``."""
    from html import escape

    exs = exercises_of(chapter)
    questions = "\n".join(f"{e.number}. **{e.title}** *({e.level})*. {e.question}" for e in exs)  # levels: the intro
    answers = "".join(f"<li>{escape(e.name)} = {_value(e, params)}, from "
                      f"<code>{escape(e.solution.splitlines()[-1])}</code></li>" for e in exs)
    return questions, (f'<details class="answers"><summary><b>Answers (click to show)</b></summary>'
                       f'<ol start="{exs[0].number}">{answers}</ol></details>')
