"""The book's build helpers that need no solve: the source archive and its note."""

import subprocess
import tarfile

import pytest

from legmodel import book


def test_the_source_archive_names_the_commit_it_was_made_from(tmp_path):
    out = book.source_archive(tmp_path / "vendor", tmp_path / "source.md")
    head = subprocess.run(["git", "log", "-1", "--format=%h"], cwd=book.ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()
    assert f"commit `{head} (" in (tmp_path / "source.md").read_text()
    with tarfile.open(out) as tar:
        assert "legmodel/legmodel/book/build.py" in tar.getnames()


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


def test_the_inputs_key_follows_the_results_folder(tmp_path):
    params = {**book.defaults(quick=True), "results": str(tmp_path)}
    merged = book.check_parameters("results", params, quick=True)
    before = book.inputs_key("results", merged)
    folder = book.results_dir(merged)
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text("{}")
    assert book.inputs_key("results", merged) != before
    assert book.inputs_key("results", merged) == book.inputs_key("results", merged)
