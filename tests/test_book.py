"""The book's build helpers that need no solve: the source archive and its note, the registry's plan
and scheduler run with toy studies, and the notebooks' parameters."""

import subprocess
import tarfile
import threading

import pytest

from legmodel import book
from legmodel.model.params import ParameterError
from legmodel.studies.protocol import SEARCH, Study, needed, ordered


def test_the_source_archive_names_the_commit_it_was_made_from(tmp_path):
    out = book.source_archive(tmp_path / "vendor", tmp_path / "source.md")
    head = subprocess.run(["git", "log", "-1", "--format=%h"], cwd=book.ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()
    assert f"commit `{head} (" in (tmp_path / "source.md").read_text()
    with tarfile.open(out) as tar:
        assert "legmodel/legmodel/book/builder.py" in tar.getnames()


@pytest.mark.slow
def test_a_notebook_with_unchanged_inputs_is_kept_and_a_changed_one_runs_again(tmp_path):
    out = book.execute("pendulum", {"pendulum_segments": 8}, out_dir=tmp_path, quick=True, reuse=True)
    stamp = out.stat().st_mtime_ns
    assert book.execute("pendulum", {"pendulum_segments": 8}, out_dir=tmp_path, quick=True, reuse=True) == out
    assert out.stat().st_mtime_ns == stamp  # kept
    book.execute("pendulum", {"pendulum_segments": 9}, out_dir=tmp_path, quick=True, reuse=True)
    assert out.stat().st_mtime_ns != stamp  # another parameter: executed again
    stamp = out.stat().st_mtime_ns
    book.execute("pendulum", {"pendulum_segments": 9}, out_dir=tmp_path, quick=True)
    assert out.stat().st_mtime_ns != stamp  # without reuse (the CLI): always executed


def test_a_kernel_that_dies_while_starting_is_started_again_and_other_errors_are_not(tmp_path, monkeypatch, capsys):
    import papermill

    from legmodel.book import notebooks

    calls = []

    def flaky(src, out, **kw):  # the port race, once; then the notebook runs
        calls.append(out)
        if len(calls) == 1:
            raise RuntimeError("Kernel died before replying to kernel_info")
        (tmp_path / "pendulum.ipynb").write_text((book.ROOT / "notebooks" / "pendulum.ipynb").read_text())

    monkeypatch.setattr(papermill, "execute_notebook", flaky)
    monkeypatch.setattr(notebooks.time, "sleep", lambda s: None)
    assert notebooks.execute("pendulum", out_dir=tmp_path, quick=True) == tmp_path / "pendulum.ipynb"
    assert len(calls) == 2 and "its kernel died while starting (try 1 of 3" in capsys.readouterr().out

    def broken(src, out, **kw):
        calls.append(out)
        raise RuntimeError("a cell failed")

    monkeypatch.setattr(papermill, "execute_notebook", broken)
    with pytest.raises(RuntimeError, match="a cell failed"):
        notebooks.execute("pendulum", out_dir=tmp_path, quick=True)
    assert len(calls) == 3  # not tried again


def test_the_inputs_key_follows_the_results_folder(tmp_path):
    params = {**book.defaults(quick=True), "results": str(tmp_path)}
    merged = book.check_parameters("results", params, quick=True)
    before = book.inputs_key("results", merged)
    folder = book.results_dir(merged)
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text("{}")
    assert book.inputs_key("results", merged) != before
    assert book.inputs_key("results", merged) == book.inputs_key("results", merged)


def _toy(name, after=(), jobs=1, compute=None):
    """A study that solves nothing: its result is its name and its inputs' results."""
    def run(setting, pool, progress, inputs):
        return {"name": name, "inputs": dict(inputs), "folder": setting.folder}
    return Study(name, f"the toy {name}", compute or run, plan=lambda setting: jobs, after=after)


@pytest.fixture
def quick(tmp_path):
    return {**book.defaults(quick=True), "results": str(tmp_path)}


def test_a_registered_toy_study_is_in_the_books_plan(quick):
    toy = _toy("toy", after=(SEARCH,), jobs=7)
    plan = book.planned_jobs(quick, steps=book.REGISTRY + (toy,))
    assert plan["toy"] == 7
    assert set(plan) == {s.name for s in book.REGISTRY} | {"toy", "notebooks"}
    assert {k: v for k, v in plan.items() if k != "toy"} == book.planned_jobs(quick)
    assert book.step("holds").after == (SEARCH,) and book.step("prediction").after == ("calibration",)


def test_the_scheduler_hands_each_step_its_inputs_and_starts_none_it_need_not_wait_for(quick):
    released = threading.Event()

    def slow(setting, pool, progress, inputs):  # holds its thread until the independent step has run
        assert released.wait(30), "the independent step waited for a step it does not need"
        return "slow"

    def independent(setting, pool, progress, inputs):
        released.set()
        return "independent"

    steps = [_toy("root"), _toy("after root", after=("root",)), Study("slow", "slow", slow, plan=lambda s: 1),
             _toy("after both", after=("after root", "slow")),
             Study("independent", "independent", independent, plan=lambda s: 1)]
    lines = []
    results = book.run_steps(steps, book.setting_for(quick), None, lines.append)
    assert results["after root"]["inputs"] == {"root": results["root"]}
    assert results["after both"]["inputs"] == {"after root": results["after root"], "slow": "slow"}
    assert results["root"]["folder"] == book.results_dir(quick)
    assert "book: solves, after both: the toy after both" in lines


def test_a_failed_step_stops_what_runs_after_it_and_nothing_else(quick):
    def broken(setting, pool, progress, inputs):
        raise RuntimeError("no result")

    ran = []
    steps = [Study("broken", "broken", broken, plan=lambda s: 1), _toy("after broken", after=("broken",)),
             _toy("after that", after=("after broken",)),
             _toy("on its own", compute=lambda *args: ran.append("on its own"))]
    lines = []
    with pytest.raises(RuntimeError, match="no result"):
        book.run_steps(steps, book.setting_for(quick), None, lines.append)
    assert ran == ["on its own"]
    assert "book: solves, after broken: not started (broken failed)" in lines
    assert "book: solves, after that: not started (after broken failed)" in lines


def test_the_steps_are_refused_when_one_runs_after_an_unknown_one_or_they_wait_in_a_circle():
    with pytest.raises(ValueError, match="runs after 'nowhere', which is not registered"):
        ordered([_toy("a", after=("nowhere",))])
    with pytest.raises(ValueError, match="wait for each other: a, b"):
        ordered([_toy("a", after=("b",)), _toy("b", after=("a",))])
    with pytest.raises(ValueError, match="registered twice: a"):
        ordered([_toy("a"), _toy("a")])
    assert [s.name for s in ordered([_toy("b", after=("a",)), _toy("a")])] == ["a", "b"]


def test_a_notebook_reads_a_study_with_the_steps_it_runs_after_only(quick):
    steps = (_toy("a"), _toy("b", after=("a",)), _toy("c"))
    assert [s.name for s in needed(steps, "b")] == ["a", "b"]
    got = book.study("b", quick, steps=steps)
    assert got["inputs"]["a"]["name"] == "a"
    with pytest.raises(ValueError, match="no step 'z'"):
        book.study("z", quick, steps=steps)


def test_the_chapters_come_from_the_toc_and_a_study_adds_its_parameters_to_its_notebook(quick):
    toc = (book.ROOT / "_toc.yml").read_text()
    assert book.NOTEBOOKS and all(f"book/generated/{n}\n" in toc for n in book.NOTEBOOKS)
    assert book.check_parameters("search", {"landscape_size": 3}, quick=True)["landscape_size"] == 3
    assert "map_size" in book.chapter_parameters("fidelity") and "map_size" not in book.chapter_parameters("search")
    with pytest.raises(ParameterError, match="map_size = 'big' must be int or NoneType"):
        book.check_parameters("fidelity", {"map_size": "big"}, quick=True)


def test_the_accessor_reads_the_search_from_its_folder_and_does_not_run_it_again(quick):
    def searched(*args):
        raise AssertionError("the search ran again")

    root = Study(SEARCH, "the search", searched, plan=lambda s: 0)
    got = book.study("after", quick, steps=(root, _toy("after", after=(SEARCH,))))
    assert got["inputs"] == {SEARCH: book.results_dir(quick)}


def test_the_build_prints_one_line_at_a_time_from_many_steps():
    """Steps run in threads: a line is written whole before another starts (the lines of two steps ran
    into one when each wrote its text and its newline apart)."""
    import threading
    import time

    out: list[str] = []

    def slow_print(line: str) -> None:  # writes a character at a time, as a stream may
        for ch in line + "\n":
            out.append(ch)
            time.sleep(0)

    say = book.whole_lines(slow_print)
    threads = [threading.Thread(target=lambda i=i: [say(f"step {i} line {j}") for j in range(50)]) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    lines = "".join(out).splitlines()
    assert len(lines) == 200 and all(line.startswith("step ") and line.count("line") == 1 for line in lines)
    assert book.whole_lines(None) is None
