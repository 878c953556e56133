"""Student notebooks: a chapter's graded exercises (``course.exercises``) as a notebook to work in.

``python -m legmodel exercises CHAPTER --out DIR`` writes one: the chapter's parameters and setup,
then per exercise its question, a blank to fill and a self-check that computes the answer itself and
says how far off the student's value is. No answer is written into it.
"""

from __future__ import annotations

import json
import re
import uuid
from pathlib import Path

from ..course.exercises import LEVELS, exercises_of
from .params import ROOT

__all__ = ["student_notebook"]


def _cell(kind: str, text: str) -> dict:
    cell = {"cell_type": kind, "id": uuid.uuid4().hex[:8], "metadata": {}, "source": text.splitlines(True)}
    if kind == "code":
        cell.update(execution_count=None, outputs=[])
    return cell


def student_notebook(chapter: str, out: str | Path, solved: bool = False, quick: bool = False) -> Path:
    """The chapter's student notebook written to the folder ``out`` (atomically), its path returned:
    the book's parameters for the chapter (``quick``: the quick build's; its results folder as an
    absolute path, so the notebook runs from any folder), the chapter's setup, the exercises.
    ``solved``: the blanks filled with the reference solutions (what the tests run)."""
    from .notebooks import check_parameters

    exs = exercises_of(chapter)  # ValueError naming the chapters that have exercises
    source = json.loads((ROOT / "notebooks" / f"{chapter}.ipynb").read_text())
    setup = [c for c in source["cells"] if c["cell_type"] == "code"][1]
    params = check_parameters(chapter, {}, quick)
    lines = "\n".join(f"{k} = {v!r}" for k, v in params.items())
    # a chapter that shows results passes its folder and the book's accessors to the checks
    # (``course.drills_studies``); the parameters are taken before the setup, which may reuse a name
    shows = re.search(r"^out = (book\.)?compute\(", "".join(setup["source"]), re.M)
    after = ("import legmodel.book\n\nchapter_params.update(results_folder=str(out), book=legmodel.book)\n"
             if shows else "")
    cells = [_cell("markdown", f"# Exercises: {chapter}\n\nFill in each blank and run the check under it: it "
                               "computes the answer itself and says how far off yours is. The levels: "
                   + "; ".join(f"*{k}*, {v}" for k, v in LEVELS.items()) + "."),
             {**_cell("code", "# Parameters (the book's" + (" quick build's" if quick else "") + ")\n" + lines),
              "metadata": {"tags": ["parameters"]}},
             _cell("code", f"chapter_params = dict({', '.join(f'{k}={k}' for k in params)})"),
             {**_cell("code", "".join(setup["source"]))},
             _cell("code", after + "from legmodel.course.exercises import check")]
    for e in exs:
        cells.append(_cell("markdown", f"## {e.number}. {e.title} ({e.level})\n\n{e.question}"))
        cells.append(_cell("code", e.solution if solved else e.blank))
        cells.append(_cell("code", f"check({chapter!r}, {e.number}, {e.name}, chapter_params)"))
    nb = {"cells": cells, "metadata": source.get("metadata", {}), "nbformat": 4, "nbformat_minor": 5}
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{chapter}-exercises.ipynb"
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n")
    tmp.replace(path)
    return path
