"""The ``search`` command's archive: unit files, their keys, the index, the rank agreement, and the
command itself resumed (slow)."""

import json
import time

import numpy as np
import pytest

from legmodel.cli import main
from legmodel.model.params import ParameterError, ProblemSettings
from legmodel.model.spec import RunSpec, Strategy
from legmodel.model.tasks import short_tasks
from legmodel.ocp.layout import Guess
from legmodel.ocp.problem import StageResult
from legmodel.search import Coarse, Group, Slot, StartPlan
from legmodel.search.archive import (
    UNIT_FIELDS,
    DamagedUnit,
    UnitStore,
    read_unit,
    search_key,
    unit_key,
    write_unit,
)
from legmodel.search.deep import distinct_optima, ranking_level
from legmodel.search.index import archive_index, kendall_tau


def spec(config=2, starts=3, seed=0, mesh=(4, 6, 8)):
    return RunSpec(config, short_tasks(), settings=ProblemSettings(segments=mesh[-1], T_max=9.0),
                   strategy=Strategy(mesh=mesh, starts=starts, seed=seed))


def stage(name, segments, objective, rows=5, gamma=4, full=True, rng=None):
    rng = rng or np.random.default_rng(segments)
    K = 3 * segments
    r = lambda *shape: rng.normal(size=shape)  # noqa: E731
    g = Guess(r(3) + 2, r(rows, K + 1), r(rows, K + 1), r(2, K + 1), r(2, K), r(gamma) + 5 if gamma else None,
              r(rows, K + 1) if full else None, (r(rows, K), r(rows, K), r(rows, K)) if full else None)
    return StageResult(name, "Solve_Succeeded", True, 42, 1.5, objective, 1e-9, 2e-9, g, segments=segments,
                       build_s=0.25, held=("SOL",) if full else (), held_gradient=float("nan") if full else 1e-7)


def coarse(index=3, objective=4.5):
    plan = StartPlan("motion", {"GAS": (800.0, 30.0)}, [1.1, 0.9, 1.0])
    return Coarse("2", index, plan, [stage("rigid", 4, 9.0, rows=3, gamma=0, full=False),
                                     stage("codesign", 4, objective)], E_total=12.5)


def same_guess(a: Guess, b: Guess) -> bool:
    eq = lambda x, y: (x is None and y is None) or np.array_equal(x, y, equal_nan=True)  # noqa: E731
    mids = (a.mid is None and b.mid is None) or all(eq(x, y) for x, y in zip(a.mid, b.mid, strict=True))
    return all(eq(getattr(a, f), getattr(b, f)) for f in ("T", "S", "V", "U", "UC", "gamma", "A")) and mids


def test_a_unit_file_reads_back_as_written(tmp_path):
    unit = coarse()
    write_unit(unit, "abc", "start-003", tmp_path / "u.nc")
    back, key = read_unit(tmp_path / "u.nc")
    assert key == "abc"
    assert (back.label, back.index, back.start, back.E_total) == (unit.label, unit.index, unit.start, unit.E_total)
    assert len(back.stages) == 2
    for a, b in zip(unit.stages, back.stages, strict=True):
        for f in UNIT_FIELDS:
            x, y = getattr(a, f), getattr(b, f)
            assert x == y or (x != x and y != y), f  # NaN held_gradient too
        assert same_guess(a.solution, b.solution)
    assert back.stages[0].solution.gamma is None and back.stages[0].solution.mid is None


def test_a_unit_file_writes_while_a_dask_client_is_open(tmp_path):
    """``search --scheduler`` writes its units with a client open: xarray then wants a cluster-wide
    lock named for the target, which an in-memory buffer cannot name (measured: the first unit failed)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0",
                                    protocol="tcp://") as c, \
            distributed.Client(c):
        write_unit(coarse(), "abc", "start-003", tmp_path / "u.nc")
    assert read_unit(tmp_path / "u.nc")[1] == "abc"


def test_a_damaged_unit_is_set_aside_and_counts_as_missing(tmp_path, capsys):
    store = UnitStore(tmp_path, lambda line: None)
    unit = coarse()
    store.save(unit, "2", "start-003", "k1")
    path = store.path("2", "start-003")
    assert store.load("2", "start-003", "k1") is not None
    assert store.load("2", "start-003", "another key") is None  # another specification's: solved again
    path.write_bytes(path.read_bytes()[:path.stat().st_size // 2])  # a write cut off
    assert store.load("2", "start-003", "k1") is None
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "damaged unit" in err and "set aside" in err
    assert not path.exists() and len(list(path.parent.glob("start-003.nc.damaged-*"))) == 1


def test_a_unit_whose_arrays_changed_fails_its_checksum(tmp_path):
    import h5py

    write_unit(coarse(), "k1", "start-003", tmp_path / "u.nc")
    with h5py.File(tmp_path / "u.nc", "r+") as f:
        f["S"][0] += 1.0  # rewritten in place: HDF5's own checksum is recomputed, the file's SHA-256 is not
    with pytest.raises(DamagedUnit, match="checksum of its arrays"):
        read_unit(tmp_path / "u.nc")


def test_the_unit_key_leaves_out_the_number_of_starts_only():
    assert search_key(spec(starts=3)) == search_key(spec(starts=24))
    assert search_key(spec(seed=1)) != search_key(spec(seed=0))
    assert unit_key(spec(), "start-001") != unit_key(spec(), "start-002")
    assert unit_key(spec(2), "fixed") != unit_key(spec(1), "fixed")


def test_a_carry_from_held_muscles_is_another_unit_than_one_that_freed_them(tmp_path):
    from legmodel.search import JobContext, MiddleJob

    store = UnitStore(tmp_path, lambda line: None)
    held = coarse(2)  # its last stage holds SOL
    free = Coarse(held.label, 1, held.start, [*held.stages[:-1], stage("codesign", 4, 4.4, full=False)])
    assert held.last.held and not free.last.held
    for c, name in ((free, "start-001"), (held, "start-002")):
        store.names[c] = ("k", name)
    ctx = JobContext(spec(), str(tmp_path), False)
    (n1, k1), (n2, k2) = (store.unit_of(MiddleJob(ctx, c, 400, 8)) for c in (free, held))
    assert (n1, n2) == ("start-001-L8", "start-002-L8")
    assert k1 == unit_key_of_carry("k", 8, 400) and k2 != unit_key_of_carry("k", 8, 400)  # held: the key says so


def unit_key_of_carry(key, upto, max_iter):
    from legmodel.model.spec import digest

    return digest({"from": key, "upto": upto, "max_iter": max_iter})


def test_kendall_tau_on_known_orders():
    assert kendall_tau([1, 2, 3, 4], [10, 20, 30, 40]) == pytest.approx(1.0)
    assert kendall_tau([1, 2, 3, 4], [4, 3, 2, 1]) == pytest.approx(-1.0)
    assert kendall_tau([1, 2, 3], [1, 3, 2]) == pytest.approx(1 / 3)
    assert kendall_tau([1.0], [2.0]) is None


def test_the_ranking_level_is_a_mesh_size_before_the_last():
    assert ranking_level(spec()) == 6
    assert ranking_level(spec(), 4) == 4
    assert ranking_level(spec(mesh=(4, 8))) == 4
    with pytest.raises(ParameterError, match="--level 8"):
        ranking_level(spec(), 8)


def test_distinct_optima_are_converged_and_one_per_objective():
    a, b, c = coarse(0, 4.5), coarse(1, 4.5 + 1e-7), coarse(2, 4.0)
    failed = coarse(3, 1.0)
    failed.stages[-1].success = False
    assert [s.index for s in distinct_optima([a, b, c, failed])] == [2, 0]


def test_the_archive_index_records_every_start(tmp_path):
    s = spec()
    starts = [coarse(i, obj) for i, obj in enumerate((4.5, 4.0, 4.2))]
    slot = Slot(Group([s], tmp_path), s, starts)
    carried = [Coarse("2", c.index, c.start, [*c.stages, stage("codesign", 6, c.last.objective + d)])
               for c, d in zip(starts, (0.1, 0.3, 0.2), strict=True)]
    index = archive_index([slot], {0: carried}, {0: carried[:2]}, {"2": ["candidates/config-2/x.nc"]}, 6, {},
                          {"2": "key"}, 12.0, ["legmodel", "search"])
    assert {"package_version", "git_commit", "command", "seed", "starts", "level", "wall_s",
            "configurations"} <= set(index)
    e = index["configurations"]["2"]
    assert e["key"] == s.key() and e["kendall_tau"] == pytest.approx(1.0) and e["carried"] == 3
    assert e["best_level"] == pytest.approx(4.3) and e["candidates"] == ["candidates/config-2/x.nc"]
    rec = e["records"][1]
    assert {"kind", "design0", "E_total", "T_total", "T_task", "k", "n", "wall_s", "levels"} <= set(rec)
    assert rec["levels"]["4"]["objective"] == 4.0 and rec["levels"]["6"]["objective"] == pytest.approx(4.3)
    assert [r["candidate"] for r in e["records"]] == [True, True, False]
    assert json.loads((tmp_path / "archive" / "archive.json").read_text())["level"] == 6


ARGS = ["search", "--tasks", "short", "--segments", "8", "--mesh", "4,6,8", "--configs", "0,2", "--starts", "3",
        "--seed", "1", "--jobs", "1"]


@pytest.mark.slow
def test_the_search_writes_an_archive_and_resumes(tmp_path, capsys):
    out = tmp_path / "run"
    assert main([*ARGS, "--out", str(out)]) == 0
    first = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    index = json.loads((out / "archive" / "archive.json").read_text())
    assert sorted(summary) == sorted(index["configurations"]) == ["0", "2"]
    for label, e in index["configurations"].items():
        assert (out / f"config-{label}.nc").exists() and e["final"] == summary[label]["objective"]
        assert e["candidates"] and all((out / "archive" / f).exists() for f in e["candidates"])
        assert f"candidates/config-{label}/final.nc" in e["candidates"]  # the refined result, to solve again
        assert len(e["records"]) >= 3 and all("4" in r["levels"] for r in e["records"])
        assert any(r["levels"].get("8", {}).get("chosen") for r in e["records"])
    assert index["starts"] == 3 and index["seed"] == 1 and index["level"] == 6
    assert "0 units found in the archive" in first

    t0 = time.perf_counter()
    assert main([*ARGS, "--out", str(out)]) == 0  # all found: nothing solved again
    again = capsys.readouterr().out
    assert " 0 solved" in again and "refined result config-2.nc of this search found" in again
    assert json.loads((out / "summary.json").read_text()) == summary
    rerun_s = time.perf_counter() - t0
    again_index = json.loads((out / "archive" / "archive.json").read_text())
    assert len(again_index["runs"]) == 2 and again_index["runs"][0]["wall_s"] == index["wall_s"]  # resumed: added up
    assert again_index["wall_s"] == pytest.approx(sum(r["wall_s"] for r in again_index["runs"]))
    assert again_index["machine"]["cores"] >= 1 and again_index["core_s"] > 0

    (out / "archive" / "units" / "config-2" / "start-001.nc").unlink()
    assert main([*ARGS, "--out", str(out)]) == 0  # the one unit deleted is the one solved
    third = capsys.readouterr().out
    assert " 1 solved" in third and "archive: 2 of 3 found" in third
    objectives = lambda e: [(r["index"], r["objective"]) for r in e["configurations"]["2"]["records"]]  # noqa: E731
    assert objectives(json.loads((out / "archive" / "archive.json").read_text())) == objectives(index)
    print(f"rerun {rerun_s:.1f} s")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--configs", "7"], "valid configurations"),
        (["--w-zmp", "-1"], "w_zmp"),
        (["--starts", "0"], "starts"),
        (["--tasks", "short", "--segments", "8", "--mesh", "4,6,8", "--level", "8"], "--level 8"),
        (["--tasks", "short", "--segments", "8", "--mesh", "4,6,8", "--level", "5"], "--level 5"),
    ],
)
def test_search_refuses_bad_input_before_solving(argv, message, capsys, tmp_path):
    assert main(["search", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "logs").exists() and not (tmp_path / "archive").exists()  # no solve started
