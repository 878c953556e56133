"""``reproduce`` from an archive of ``search``: which archives cover a run, the rebuild itself and
its lines, the cache across sources, a damaged candidate, and a run no archive covers (slow)."""

import json
import shutil

import pytest
import xarray as xr

from legmodel.cli import main
from legmodel.model.params import ProblemSettings, Weights
from legmodel.model.spec import RunSpec, Strategy
from legmodel.model.tasks import short_tasks
from legmodel.search import ARCHIVES, SOURCE_ATTR, archive_folders, archive_key, find, shipped
from legmodel.search.archive import search_key


def spec(config=2, starts=3, seed=0, mesh=(4, 6, 8)):
    return RunSpec(config, short_tasks(), settings=ProblemSettings(segments=mesh[-1], T_max=9.0),
                   strategy=Strategy(mesh=mesh, starts=starts, seed=seed))

SIZE = ["--tasks", "short", "--segments", "8", "--mesh", "4,6,8", "--configs", "0,2", "--jobs", "1"]


def test_the_archive_key_leaves_out_the_breadth_of_the_search_only():
    a = spec(starts=3, seed=0)
    assert archive_key(a) == archive_key(spec(starts=24, seed=3))  # another search of the same problem
    assert search_key(a) != search_key(spec(starts=3, seed=3))
    assert archive_key(a) != archive_key(spec(mesh=(4, 8)))
    assert archive_key(a) != archive_key(a.replace(weights=Weights(w_time=0.5)))
    assert archive_key(a) != archive_key(spec(config=3))


def test_archive_folders_finds_a_search_output_an_archive_and_a_folder_of_them(tmp_path):
    for name in ("one/archive", "many/a", "many/b"):
        (tmp_path / name).mkdir(parents=True)
        (tmp_path / name / "archive.json").write_text("{}")
    (tmp_path / "many" / "not-one").mkdir()
    assert archive_folders([tmp_path / "one"]) == [tmp_path / "one" / "archive"]
    assert archive_folders([tmp_path / "many"]) == [tmp_path / "many" / "a", tmp_path / "many" / "b"]
    assert archive_folders([tmp_path / "missing"]) == []
    assert shipped() == archive_folders([ARCHIVES])


def test_a_damaged_index_is_one_line_and_covers_nothing(tmp_path):
    (tmp_path / "archive.json").write_text('{"configurations": [')
    lines = []
    assert find(spec(), [tmp_path], lines.append) is None
    assert len(lines) == 1 and "does not read" in lines[0]


@pytest.fixture(scope="module")
def archive(tmp_path_factory):
    """A small search (3 starts, seed 1) of configs 0 and 2 on the short tasks."""
    out = tmp_path_factory.mktemp("search") / "run"
    assert main(["search", *SIZE, "--starts", "3", "--seed", "1", "--out", str(out)]) == 0
    return out


def entries(out):
    return json.loads((out / "summary.json").read_text())


@pytest.mark.slow
def test_reproduce_rebuilds_from_the_archive_and_checks_it_against_the_paper_start(archive, tmp_path, capsys):
    capsys.readouterr()
    out = tmp_path / "rep"
    assert main(["reproduce", *SIZE, "--archive", str(archive), "--out", str(out)]) == 0
    said = capsys.readouterr().out
    searched, rebuilt = entries(archive), entries(out)
    for label in ("0", "2"):
        assert f"config {label}: rebuilt from the archive (run: " in said
        assert f"config {label}: optimum from the " in said  # the archive or the paper's own start, which one said
        assert rebuilt[label]["converged"] and rebuilt[label]["verification"]["passed"]
        assert rebuilt[label]["objective"] <= searched[label]["objective"] * (1 + 1e-6)
        with xr.open_dataset(out / f"config-{label}.nc", engine="h5netcdf") as ds:
            assert ds.attrs[SOURCE_ATTR].startswith("archive:") and ds.attrs["optimum_origin"]
            starts, seeds = json.loads(ds.attrs["starts"]), json.loads(ds.attrs["search_archives"])
        index = json.loads((archive / "archive" / "archive.json").read_text())["configurations"][label]
        from_archive = [r for r in starts if r["archive"] == "run"]
        assert [r["index"] for r in from_archive] == [r["index"] for r in index["records"]]  # the search behind it
        assert sum(r["chosen"] for r in starts) == 1 and any(r.get("middle_objective") for r in from_archive)
        assert [(s["seed"], s["starts"], s["final"]) for s in seeds] == [(1, 3, index["final"])]
    assert "archive: 2 final result(s) of the archive solved again on the final mesh" in said
    assert said.count("); its final result solved again: ") == 2  # the warm path, not a refinement
    assert "stages (a)-(c) on the first mesh, 2 solves" in said and "1 starts of stage (d)" in said  # start 0 only
    assert "cross-configuration seeds" in said and "0 cross-configuration seeds" in said

    assert main(["reproduce", *SIZE, "--archive", str(archive), "--out", str(out)]) == 0
    assert capsys.readouterr().out.count("cached result") == 2  # the same archive: its rebuild is cached

    assert main(["reproduce", *SIZE, "--fresh", "--out", str(out)]) == 0
    cap = capsys.readouterr()
    assert "--fresh: no archive read" in cap.err and "cached result" not in cap.out  # a rebuild is not a search
    assert "6 starts of stage (d)" in cap.out
    for label in ("0", "2"):
        with xr.open_dataset(out / f"config-{label}.nc", engine="h5netcdf") as ds:
            assert SOURCE_ATTR not in ds.attrs


@pytest.mark.slow
def test_a_run_the_archive_does_not_cover_is_searched_and_says_so(archive, tmp_path, capsys):
    capsys.readouterr()
    out = tmp_path / "other"
    assert main(["reproduce", *SIZE, "--w-time", "0.5", "--starts", "2", "--archive", str(archive),
                 "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert said.count("no archive covers its specification (they hold: tasks short at 8 segments, seed 1); "
                      "searched as without one, from 2 starts") == 2
    assert "rebuilt from the archive" not in said and all(e["converged"] for e in entries(out).values())


@pytest.mark.slow
def test_a_damaged_candidate_is_named_and_left_out(archive, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(archive / "archive", copy / "archive", ignore=shutil.ignore_patterns("units"))
    index = json.loads((copy / "archive" / "archive.json").read_text())
    for rel in index["configurations"]["2"]["candidates"]:
        path = copy / "archive" / rel
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    capsys.readouterr()
    out = tmp_path / "rep"
    assert main(["reproduce", *SIZE, "--configs", "2", "--starts", "2", "--archive", str(copy),
                 "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "archive copy: candidate candidates/config-2/" in said and "; not used" in said
    assert "config 2: its candidates do not read; searched as without one, from 2 starts" in said
    assert entries(out)["2"]["converged"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [(["--archive", "nowhere"], "--archive nowhere: no archive.json"),
     (["--fresh", "--archive", "x"], "--fresh and --archive")],
)
def test_reproduce_refuses_a_bad_archive_before_solving(argv, message, tmp_path, capsys):
    assert main(["reproduce", *SIZE, "--out", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "o" / "logs").exists()



@pytest.mark.slow
def test_the_search_chapter_reads_where_each_optimum_came_from(archive, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from legmodel.report import plots_search, provenance
    from legmodel.search import seeds_table

    out = tmp_path / "rep"
    assert main(["reproduce", *SIZE, "--archive", str(archive), "--out", str(out)]) == 0
    attrs = {}
    for label in ("0", "2"):
        with xr.open_dataset(out / f"config-{label}.nc", engine="h5netcdf") as ds:
            attrs[label] = dict(ds.attrs)
    text = provenance.provenance_text(attrs)
    assert "seed 1, 3 starts per configuration, carried to 6 segments and ranked on 8 (archive run" in text
    assert "- config 2: from the archive: run start" in text or "- config 2: from the paper's own start" in text
    table = seeds_table(attrs)
    assert list(table.config) == ["0", "2"] and set(table.seed) == {1}
    records, first, level = provenance.ranked_levels(attrs)
    assert (first, level) == (4, 6)
    fig = plots_search.plot_levels(records, first, level)
    assert len(fig.axes) == 2
    stars = [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_marker() == "*"]
    assert len(stars) == sum(any(r.get("chosen") and str(level) in r.get("levels", {}) for r in recs)
                             for recs in records.values())  # the caption's star: the reported start, drawn
    caption = provenance.levels_caption(records, first, level, 2)
    assert "Figure 2." in caption and "(seed 1)" in caption  # one seed: not "seeds together"
    searched = provenance.provenance_text({label: {} for label in attrs})
    assert "No archive covers this build's problem" in searched


def test_the_shipped_archive_covers_the_paper_size_book():
    """Every shipped archive reads, and covers the five configurations of the paper-size book as its
    specifications stand: a change of a default (a weight, the mesh, the model) that would make every
    build search again fails here, with what to do."""
    from legmodel.book.params import ROOT, defaults, specs
    from legmodel.report.provenance import shipped_text
    from legmodel.search.archive import read_unit

    folders = shipped()
    assert folders, "no archive is shipped (legmodel/search/archives/): every paper-size build searches again"
    assert not archive_folders([ROOT / "archives"])  # none kept beside the package's
    book = {s.config.label: s for s in specs(defaults())}
    for folder in folders:
        index = json.loads((folder / "archive.json").read_text())
        for label, spec in book.items():
            entry = index["configurations"][label]
            assert entry["archive_key"] == archive_key(spec), (
                f"{folder.name} no longer covers config {label} of the paper-size book: rerun `legmodel search` "
                "at the paper's size and ship its archive (legmodel/search/README.md)")
            assert any(rel.endswith("final.nc") for rel in entry["candidates"])
            for rel in entry["candidates"]:
                unit, _ = read_unit(folder / rel)  # checksums checked
                assert unit.label == label and (unit.last.success or not rel.endswith("final.nc"))
        assert f"`{folder.name}`" in shipped_text() and "core-hours" in shipped_text()


def test_the_seeds_agreement_names_the_seed_that_misses():
    import pandas as pd

    from legmodel.report.provenance import seeds_text

    rows = [{"config": c, "seed": s, "the search's final": v} for c, s, v in
            (("3", 0, 83.0138), ("3", 1, 83.87), ("4", 0, 206.954), ("4", 1, 206.96))]
    said = seeds_text(pd.DataFrame(rows))
    assert "Do the 2 seeds agree?" in said and "config 4 every seed's search ends within 0.1 %" in said
    assert "config 3 (seed 1: 1 % above)" in said
    assert seeds_text(pd.DataFrame(rows[:1])) == ""
