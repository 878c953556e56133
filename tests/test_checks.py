"""Checks before the solve (issue 37): a bad output folder, a bad value in a configuration file, a
task file or ``--set``, a bad ``--mesh``, ``--jobs`` or ``--configs``, each refused in one line naming
the culprit, exit 2, no traceback, before any solve (within seconds, nothing written); the notebook
command's paths and its single configuration."""

from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import sys
import time
from collections import namedtuple
from pathlib import Path

import pytest

from legmodel import book
from legmodel.cli import main
from legmodel.model.configurations import ConfigurationError, configuration, distinct
from legmodel.model.params import ProblemSettings
from legmodel.report.tables import reductions, table_iii
from legmodel.search.driver import specs_for

QUICK = ["reproduce", "--tasks", "short", "--segments", "10", "--configs", "0"]
ROOT = Path(__file__).resolve().parent.parent


def _refused(capsys, argv: list[str], *words: str) -> str:
    """``main(argv)`` exits 2 at once with one line ``error: ...`` holding ``words`` (besides notes); what
    it printed to stderr."""
    t0 = time.perf_counter()
    assert main(argv) == 2
    assert time.perf_counter() - t0 < 10, "refused only after a solve"
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if not line.startswith("note:")]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return err


def _nothing_written(folder: Path) -> None:
    assert not folder.exists() or not [p for p in folder.rglob("*") if p.is_file()], list(folder.rglob("*"))


# -- the output folder ------------------------------------------------------------------------------


def test_an_out_that_names_a_file_or_lies_under_one_or_under_proc_is_refused(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("keep")
    _refused(capsys, [*QUICK, "--out", str(afile)], "--out", str(afile), "is a file")
    _refused(capsys, [*QUICK, "--out", str(afile / "sub")], str(afile / "sub"), "cannot create")
    _refused(capsys, [*QUICK, "--out", "/proc/legmodel-out"], "/proc/legmodel-out")
    assert afile.read_text() == "keep"


def test_a_folder_that_takes_no_file_is_refused_before_any_solve(tmp_path, capsys, monkeypatch):
    import tempfile

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", denied)  # as a folder of another user (the tests may run as root)
    out = tmp_path / "out"
    _refused(capsys, [*QUICK, "--out", str(out)], str(out), "cannot write in it", "Permission denied")
    _nothing_written(out)


def test_a_disk_without_room_for_the_results_is_refused(tmp_path, capsys, monkeypatch):
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda path: usage(10**6, 10**6 - 5000, 5000))
    out = tmp_path / "out"
    _refused(capsys, [*QUICK, "--out", str(out)], str(out), "free", "needs about")
    _nothing_written(out)


def test_a_file_size_limit_below_a_result_file_is_one_line_and_nothing_written(tmp_path):
    """``ulimit -f 30`` ended in a segfault, tracebacks and a stray .tmp."""
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    limit = lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (30 * 1024, resource.RLIM_INFINITY))  # noqa: E731
    run = subprocess.run([sys.executable, "-m", "legmodel", *QUICK, "--out", str(out)], capture_output=True,
                         text=True, env=env, cwd=tmp_path, preexec_fn=limit, timeout=120)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("\n") == 1 and "ulimit -f" in run.stderr and str(out) in run.stderr, run.stderr
    _nothing_written(out)


# -- configuration files, task files and --set ----------------------------------------------------

CONFIG_FILES = [
    ('{"name": "x", "muscles": {"SOL": [NaN, 0, 0]}}', ["muscle SOL", "finite number"]),
    ('{"name": "x", "muscles": {"SOL": [-0.075, 0, 0]}, "actuators": {"sea_k": Infinity}}', ["sea_k = inf"]),
    ('{"name": "x", "muscles": {"SOL": [-5, 0, 0]}}', ["-5 m", "0.001-0.25 m"]),
    ('{"name": "x", "muscles": {"SOL": [true, 0, 0]}}', ["muscle SOL", "True"]),
    ('{"name": "x", "muscles": {"SOL": -0.075}}', ["muscle SOL = -0.075", "three radii"]),
    ('{"name": "x", "muscles": {"SOLL": [-0.075, 0, 0]}}', ["unknown muscle 'SOLL'", "SOL, VAS, GMAX, GAS, RF, HAM",
                                                             "new_muscles"]),
    ('{"name": "x", "muscles": {"SOL": [0.075, 0, 0]}}', ["Table II's signs", "new_muscles"]),
    ('{"name": "x", "muscles": {"SOL": [-0.075, 0, 0]}, "actuators": {"k_max": true}}', ["k_max = True"]),
]


@pytest.mark.parametrize(("text", "words"), CONFIG_FILES)
def test_a_bad_configuration_file_is_refused_naming_the_file_and_field(text, words, tmp_path, capsys):
    path = tmp_path / "mine.json"
    path.write_text(text)
    out = tmp_path / "out"
    _refused(capsys, ["reproduce", "--tasks", "short", "--segments", "10", "--configs", str(path), "--out", str(out)],
             str(path), *words)
    _nothing_written(out)


def test_a_file_that_says_it_defines_a_new_muscle_gets_it(tmp_path):
    path = tmp_path / "mine.json"
    path.write_text(json.dumps({"name": "mine", "muscles": {"SOLL": [-0.05, 0, 0]}, "new_muscles": ["SOLL"]}))
    assert configuration(str(path)).muscles == ("SOLL",)
    path.write_text(json.dumps({"name": "mine", "muscles": {"SOL": [-0.05, 0, 0]}, "new_muscles": ["SOL"]}))
    with pytest.raises(ConfigurationError, match="not one of Table II's"):
        configuration(str(path))


TASK_FILES = [
    ('{"waypoints": [[-0.3, NaN], [0, 0]]}', ["waypoint 1", "finite number"]),
    ('{"waypoints": [[-0.3, true], [0, 0]]}', ["waypoint 1", "True"]),
    ('{"waypoints": [-0.3, [0, 0]]}', ["waypoint 1 = -0.3", "two angles"]),
    ('{"waypoints": [[-3, 0.6], [0, 0]]}', ["theta1 = -3 rad", "joint limits"]),
]


@pytest.mark.parametrize(("text", "words"), TASK_FILES)
def test_a_bad_task_file_is_refused_naming_the_file_and_waypoint(text, words, tmp_path, capsys):
    path = tmp_path / "tasks.json"
    path.write_text(text)
    _refused(capsys, ["reproduce", "--tasks", str(path), "--segments", "10", "--configs", "0",
                      "--out", str(tmp_path / "out")], f"task file {path}", *words)


@pytest.mark.parametrize(("assignment", "words"), [
    ("leg.m4=True", ["LegParams.m4 = True"]),
    ("actuators.radii={'VAS': 0.07}", ["radii['VAS'] = 0.07", "three radii"]),
    ("actuators.radii={'VAS': (0, float('nan'), 0)}", ["radii"]),
    ("leg.x_toe=1e999", ["LegParams.x_toe = inf", "finite"]),
    ("settings.zmp_bounds=(-1e999, 0.5)", ["zmp_bounds"]),
    ("settings.theta2_min=1e999", ["theta2_min"]),
    ("strategy.mesh=(10, 10)", ["must increase"]),
])
def test_a_bad_set_value_is_refused(assignment, words, tmp_path, capsys):
    _refused(capsys, [*QUICK, "--configs", "2", "--set", assignment, "--out", str(tmp_path / "out")], *words)


# -- --mesh, --jobs, --configs --------------------------------------------------------------------


@pytest.mark.parametrize(("argv", "words"), [
    (["--mesh", "abc"], ["--mesh 'abc'", "e.g. --mesh 10,25,50"]),
    (["--mesh", "25,10"], ["--mesh 25,10", "must increase"]),
    (["--mesh", "5,8"], ["--mesh 5,8", "must end at segments = 10"]),
    (["--jobs", "0"], ["--jobs 0", ">= 1"]),
    (["--jobs", "-2"], ["--jobs -2", ">= 1"]),
    (["--t-max", "nan"], ["T_max = nan"]),
    (["--w-time", "inf"], ["w_time = inf"]),
])
def test_a_bad_mesh_or_jobs_is_refused_naming_the_option(argv, words, tmp_path, capsys):
    out = tmp_path / "out"
    _refused(capsys, [*QUICK, *argv, "--out", str(out)], *words)
    _nothing_written(out)


def test_jobs_below_one_are_refused_by_every_command(tmp_path, capsys):
    _refused(capsys, ["book", "--quick", "--jobs", "0"], "--jobs 0")
    _refused(capsys, ["landscape", "--results", str(tmp_path), "--jobs", "-1"], "--jobs -1")
    _refused(capsys, ["landscape", "--results", str(tmp_path), "--size", "0"], "--size 0", ">= 2")


def test_a_configuration_named_twice_is_solved_once_with_a_note(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("")
    err = _refused(capsys, [*QUICK, "--configs", "2,single-bi,0,0", "--out", str(afile)], "is a file")
    assert "note: --configs 2,single-bi,0,0: configuration 2 is named 2 times (2, single-bi): solved once" in err
    configs, notes = distinct(["2", "single-bi", 0, "0"])
    assert [c.label for c in configs] == ["2", "0"] and len(notes) == 2 and "(0, 0)" in notes[1]
    assert [s.config.label for s in specs_for(["2", "single-bi"], "short")] == ["2"]


def test_two_different_configurations_with_one_label_are_refused(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps({"name": "mine", "muscles": {"VAS": [0, 0.075, 0]}}))
    b.write_text(json.dumps({"name": "mine", "muscles": {"VAS": [0, 0.05, 0]}}))
    assert len(distinct([str(a), str(a)])[0]) == 1
    with pytest.raises(ConfigurationError, match="labelled 'mine'.*share config-mine.nc"):
        distinct([str(a), str(b)])


def test_the_checks_move_no_cache_key():
    """The key of ``reproduce --tasks short --segments 10 --configs 0`` as 0.9.3 wrote it."""
    spec = specs_for(["0"], "short", settings=ProblemSettings(segments=10))[0]
    assert spec.key() == "9675a341c4cb9c1e"


# -- the notebook command -------------------------------------------------------------------------


def test_the_notebook_help_lists_every_notebook(capsys):
    with pytest.raises(SystemExit):
        main(["notebook", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert len(book.NOTEBOOKS) >= 9 and all(n in text for n in book.NOTEBOOKS)


def test_the_notebook_parameters_are_paths_from_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    got = book.absolute_paths({"results": "res", "tasks": "my.json", "configs": [0, "c.json"], "w_time": 2.0})
    assert got == {"results": str(tmp_path / "res"), "tasks": str(tmp_path / "my.json"),
                   "configs": [0, str(tmp_path / "c.json")], "w_time": 2.0}
    Path("short").write_text("{}")
    assert book.absolute_paths({"tasks": "short"}) == {"tasks": "short"}  # a packaged sequence, by name
    Path("mine").write_text("{}")
    assert book.absolute_paths({"tasks": "mine"}) == {"tasks": str(tmp_path / "mine")}


def test_a_notebook_results_folder_that_cannot_be_made_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("afile").write_text("")
    _refused(capsys, ["notebook", "results", "--quick", "-p", "results", "afile", "--out", "gen"],
             "-p results", str(tmp_path / "afile"))
    _refused(capsys, ["notebook", "results", "--quick", "--out", "afile"], "--out", str(tmp_path / "afile"))


def test_the_tables_take_config_0_alone():
    """``notebook results -p configs "[0]"`` ended in KeyError: None of ['config', 'muscle']."""
    entry = {"k": {}, "n": {}, "E_SEA": 50.0, "E_total": 50.0, "P_mean_SEA": 20.0, "P_mean_total": 20.0}
    assert table_iii({0: entry}, paper=False).empty and table_iii({0: entry}).empty
    assert reductions({0: entry}, paper=False).empty and reductions({0: entry})["E_total [%]"].empty


@pytest.mark.slow
def test_the_results_notebook_runs_for_one_configuration_into_the_working_directory(tmp_path, monkeypatch):
    """Config 0 alone (the one that failed; the quick studies take minutes), results in the working directory."""
    config = 0
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PYTHONPATH", str(ROOT))  # the kernel imports this clone's package
    assert main(["notebook", "results", "--quick", "-p", "configs", f"[{config}]", "-p", "results", "res",
                 "--out", "gen"]) == 0
    assert (tmp_path / "gen" / "results.ipynb").is_file()
    assert list((tmp_path / "res").glob(f"*/config-{config}.nc"))
    assert not (ROOT / "notebooks" / "res").exists()


def test_a_file_that_claims_a_paper_number_must_be_that_configuration(tmp_path):
    path = tmp_path / "two.json"
    path.write_text(json.dumps(configuration(2).to_dict()))
    assert configuration(str(path)) == configuration(2)
    other = {"VAS": [0, 0.05, 0], "GAS": [-0.075, -0.035, 0]}
    path.write_text(json.dumps({**configuration(2).to_dict(), "muscles": other}))
    with pytest.raises(ConfigurationError, match="'number' 2 names the paper's configuration 2"):
        configuration(str(path))
    untitled = {k: v for k, v in configuration(2).to_dict().items() if k != "title"}
    path.write_text(json.dumps(untitled))  # the title is no part of what it computes
    assert configuration(str(path)).muscles == configuration(2).muscles
    path.write_text(json.dumps({**untitled, "number": 7}))  # not one of the paper's: labelled by it, as before
    assert configuration(str(path)).label == "7"
    path.write_text(json.dumps({**untitled, "number": True}))
    with pytest.raises(ConfigurationError, match="'number' True must be a whole number"):
        configuration(str(path))


def test_a_missing_result_for_the_landscape_is_one_line(tmp_path, capsys):
    _refused(capsys, ["landscape", "--results", str(tmp_path), "--config", "2"], "no result for configuration 2")
