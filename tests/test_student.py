"""Graded exercises and student notebooks: every reference solution passes its own check, a blank
does not, and the student notebook runs whole with its blanks filled by the solutions."""

import json

import pytest

from legmodel.book.student import student_notebook
from legmodel.course.exercises import EXERCISES, LEVELS, check, exercises_of, section

PARAMS = {"amplitude": 0.3, "swing_time": 0.5, "pendulum_segments": 30}
#: The chapters whose exercises need no result file (``course.drills_model``).
MODEL_ONLY = ("pendulum", "modelling", "trajectory_optimisation")


def test_every_exercise_is_graded_numbered_and_names_what_its_solution_sets():
    for chapter in {e.chapter for e in EXERCISES}:
        exs = exercises_of(chapter)  # numbered on from the chapter's other exercises, without a gap
        assert [e.number for e in exs] == list(range(exs[0].number, exs[0].number + len(exs)))
        for e in exs:
            assert e.level in LEVELS and e.name in e.solution and e.name in e.blank and "..." in e.blank
    assert {e.level for e in EXERCISES} == set(LEVELS)


def test_the_check_accepts_the_computed_value_and_says_how_far_off_another_is(capsys):
    e = exercises_of("pendulum")[1]  # k* by hand
    ref = e.reference(PARAMS)
    assert check("pendulum", 2, ref, PARAMS) and "✓" in capsys.readouterr().out
    assert not check("pendulum", 2, 1.1 * ref, PARAMS) and "10 % off" in capsys.readouterr().out
    assert not check("pendulum", 2, ..., PARAMS) and "fill in k_star" in capsys.readouterr().out


def test_the_page_shows_questions_with_levels_and_folds_the_answers():
    questions, answers = section("pendulum", PARAMS)
    assert "*(design)*" in questions and "1. **The free swing**" in questions
    assert "(compute: compute it)" not in questions  # the intro says what a level asks, once
    assert answers.startswith('<details class="answers">') and "k_star = 4.96" in answers


def test_a_chapter_without_exercises_is_refused_naming_those_with():
    with pytest.raises(ValueError, match="'glossary' has no graded exercises; choose one of beyond, explore, fidelity"):
        student_notebook("glossary", "/tmp")


def _run(path, tmp_path) -> str:
    import papermill

    out = tmp_path / "run.ipynb"
    papermill.execute_notebook(str(path), str(out), kernel_name="python3", progress_bar=False, cwd=str(tmp_path))
    return "".join(o.get("text", "") if isinstance(o.get("text"), str) else "".join(o.get("text", []))
                   for c in json.loads(out.read_text())["cells"] for o in c.get("outputs", []))


@pytest.mark.parametrize("solved", [True, False])
def test_the_student_notebook_runs_and_its_checks_pass_only_when_filled(tmp_path, solved):
    path = student_notebook("pendulum", tmp_path, solved=solved)
    text = path.read_text()
    assert all(e.solution not in text for e in exercises_of("pendulum")) is not solved  # no answer shipped
    printed = _run(path, tmp_path)
    n = len(exercises_of("pendulum"))
    assert printed.count("✓") == (n if solved else 0)
    assert printed.count("fill in") == (0 if solved else n)


@pytest.mark.parametrize("chapter", sorted({e.chapter for e in EXERCISES} - {"pendulum"}))
def test_every_chapter_s_student_notebook_passes_with_the_reference_solutions(tmp_path, chapter):
    """On the quick build's results (``make test`` builds them first; a chapter that reads results
    cannot run without them)."""
    from legmodel.book import defaults, results_dir

    if chapter not in MODEL_ONLY and not (results_dir(defaults(quick=True)) / "summary.json").exists():
        pytest.skip("the quick build's results are not computed (make book QUICK=1)")
    printed = _run(student_notebook(chapter, tmp_path, solved=True, quick=True), tmp_path)
    assert printed.count("✓") == len(exercises_of(chapter)), printed


def test_the_course_has_enough_exercises_at_every_level():
    """The issue's floor: 40 graded exercises, 15 of which change a parameter or ask for code."""
    levels = [e.level for e in EXERCISES]
    assert len(levels) >= 40 and levels.count("design") >= 15 and levels.count("read") >= 5
    assert len({e.chapter for e in EXERCISES}) >= 9  # every chapter with a notebook has some
