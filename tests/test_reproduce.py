"""Small end-to-end reproductions (3 tasks x 10 segments): solve, verify, save, reload."""

import json
import re

import numpy as np
import pytest

from legmodel.cli import main
from legmodel.model.params import ActuatorParams, ProblemSettings
from legmodel.results import read_result, write_dataset
from legmodel.search.driver import reproduce as _reproduce
from legmodel.search.driver import specs_for

pytestmark = pytest.mark.slow

SETTINGS = ProblemSettings(segments=10, T_max=9.0)


def reproduce(configs, tasks, settings, out, progress, **kw):
    """In this process (progress lines captured), keyed by configuration number."""
    summary = _reproduce(specs_for(configs, tasks, settings=settings, **kw), out, progress, jobs=1)
    return {int(k): v for k, v in summary.items()}


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    lines = []
    summary = reproduce([0, 1, 2], "short", settings=SETTINGS, out=out, progress=lines.append)
    return out, summary, lines


def test_every_stage_converges(small_run):
    _, summary, lines = small_run
    for c in (0, 1, 2):
        assert summary[c]["converged"]
        assert all(s["status"] == "Solve_Succeeded" for s in summary[c]["stages"])
    assert [s["stage"] for s in summary[2]["stages"]] == ["rigid", "fixed", "codesign"]
    assert [s["stage"] for s in summary[0]["stages"]] == ["rigid", "fixed"]
    starts = [line for line in lines if "config 2 start" in line]
    assert len(starts) >= 6  # a line per start, with the elapsed time and the step's progress
    assert re.match(r"\[\d+:\d\d\] \[\d+/\d+(, ~\d+:\d\d left in this step)?\] config 2 start", starts[0]), starts[0]
    assert any(re.search(r"\[(\d+)/\1\] ", line) for line in lines)  # a step's last job: no estimate
    assert any("search: " in line and "starts of stage (d)" in line for line in lines)


def test_every_start_is_recorded(small_run):
    out, summary, _ = small_run
    starts = read_result(out / "config-2.nc").attrs["starts"]
    assert len(starts) >= 6 and sum(s["chosen"] for s in starts) == 1
    kinds = {s["kind"] for s in starts}
    assert {"paper", "design", "motion"} <= kinds  # seeds only where another result is below its best
    for s in starts:
        assert {"objective", "E_total", "T_total", "T_task", "k", "n", "design0", "status"} <= set(s)
        assert sum(s["T_task"]) == pytest.approx(s["T_total"])
    chosen = next(s for s in starts if s["chosen"])
    assert chosen["refined_objective"] == pytest.approx(summary[2]["objective"])


def test_the_certificate_holds_and_names_its_pairs(small_run):
    _, summary, _ = small_run
    pairs = {(p["from"], p["to"]): p["holds"] for c in summary for p in summary[c]["nesting"]}
    assert ("0", "1") in pairs and ("0", "2") in pairs
    assert all(pairs.values())


def test_design_within_bounds(small_run):
    _, summary, _ = small_run
    b = ActuatorParams()
    for m in ("VAS", "GAS"):
        assert b.k_min <= summary[2]["k"][m] <= b.k_max
        assert b.n_min <= summary[2]["n"][m] <= b.n_max


def test_codesign_saves_energy(small_run):
    _, summary, _ = small_run
    assert summary[2]["E_total"] < 0.5 * summary[0]["E_total"]
    assert summary[0]["E_MA"] == 0.0


def test_verification_within_tolerance(small_run):
    _, summary, _ = small_run
    for c in (0, 1, 2):
        v = summary[c]["verification"]
        assert v["passed"], v["failed_checks"]
        for name, tol in v["tolerances"].items():
            assert v["constraints"][name] <= tol, name
        assert v["resimulation"]["segment_max_q_error_rad"] < 1e-2
        assert v["energy_balance"]["relative_residual"] < v["energy_balance"]["tolerance"]
        assert all(s > 0 for s in v["resimulation"]["open_loop_within_1deg_s"])


def test_energy_bookkeeping_adds_up(small_run):
    out, summary, _ = small_run
    e = summary[2]
    assert e["E_total"] == pytest.approx(e["E_SEA"] + e["E_MA"])
    assert e["P_mean_total"] == pytest.approx(e["E_total"] / e["T_total"])
    assert sum(e["E_per_actuator"].values()) == pytest.approx(e["E_total"])


def test_result_file_layout(small_run):
    out, _, _ = small_run
    ds = read_result(out / "config-2.nc")
    assert list(ds.actuator.values) == ["SEA1", "SEA2", "SEA3", "VAS", "GAS"]
    assert list(ds.joint.values) == ["ankle", "knee", "hip"]
    assert ds.q.dims == ("time", "joint")
    assert ds.tau.dims == ("time", "actuator", "joint")
    assert ds.time.size == 2 * 3 * 10 + 1  # knots and midpoints
    assert np.all(np.diff(ds.time.values) > 0)
    assert int(ds.knot.sum()) == 31
    for name in ("p", "pd", "u", "power", "x_zmp", "x_com", "task", "k", "n", "r"):
        assert name in ds
    for key in ("configuration", "weights", "tasks", "stages", "package_version", "git_commit", "cache_key", "spec"):
        assert key in ds.attrs
    assert ds.attrs["stages"][-1]["stage"] == "codesign"
    # joint torques sum to what the dynamics used: tau = sum_a -r_a k_a Delta_a (eq. 12)
    delta = ds.p + (ds.r * ds.q).sum("joint")
    np.testing.assert_allclose(ds.tau.values, (-ds.r * ds.k * delta).transpose("time", "actuator", "joint").values,
                               atol=1e-9)


def test_rerun_is_cached(small_run):
    out, summary, _ = small_run
    lines = []
    again = reproduce([2], "short", settings=SETTINGS, out=out, progress=lines.append)
    assert any("cached" in line for line in lines)
    assert again[2]["E_total"] == pytest.approx(summary[2]["E_total"])
    assert json.loads((out / "summary.json").read_text())["0"]["converged"]


def test_unconverged_never_replaces_converged(small_run, tmp_path):
    out, _, _ = small_run
    ds = read_result(out / "config-0.nc")
    target = tmp_path / "config-0.nc"
    for key in ("stages", "verification", "weights", "settings", "tasks", "starts", "spec"):
        ds.attrs[key] = json.dumps(ds.attrs[key])
    write_dataset(ds, target)
    bad = ds.copy()
    bad.attrs["converged"] = 0
    written = write_dataset(bad, target)
    assert written.name == "config-0.unconverged.nc"
    assert read_result(target).attrs["converged"] == 1
    assert not list(tmp_path.glob("*.tmp"))


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--configs", "7"], "valid configurations"),
        (["--w-zmp", "-1"], "w_zmp"),
        (["--segments", "0"], "segments"),
        (["--tasks", "short", "--t-max", "0.2"], "infeasible request: T_max"),
        (["--tasks", "/nonexistent.json"], "does not exist"),
    ],
)
def test_cli_refuses_bad_input_before_solving(argv, message, capsys, tmp_path):
    assert main(["reproduce", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
    assert not (tmp_path / "logs").exists()  # no solve started


def worse_on_purpose(folder, spec):
    """Config 2's result replaced by a converged point of it with both muscles held switched off
    (the baseline's machine): feasible, verified, and worse than config 1's result."""
    from legmodel.ocp.verify import verify
    from legmodel.results import PipelineResult, ResultsFolder, to_dataset
    from legmodel.search import embed_result
    from legmodel.solve.stages import stage_problem

    f = ResultsFolder(folder)
    ap = spec.config.params
    problem = stage_problem(spec, "codesign", 10).holding({m: (ap.k_min, ap.n_min) for m in spec.config.muscles})
    r = problem.solve(embed_result(f.read(0), spec.config))
    assert r.success
    ds = to_dataset(PipelineResult("2", [r], problem, None, r.wall_s, []), verify(problem, r.solution), spec)
    f.write(ds)
    return r.objective


def test_a_worse_result_fails_the_certificate_and_reproduce_repairs_it(small_run, tmp_path, monkeypatch, capsys):
    import shutil

    import legmodel.search.repair as rep
    from legmodel.results import ResultsFolder

    out, summary, _ = small_run
    folder = tmp_path / "results"
    shutil.copytree(out, folder)
    spec = specs_for([2], "short", settings=SETTINGS)[0]
    bad = worse_on_purpose(folder, spec)
    assert bad > summary[1]["objective"]
    data = ResultsFolder(folder).update_summary(["0", "1", "2"])
    assert any(p["from"] == "1" and not p["holds"] for p in data["2"]["nesting"])
    argv = ["reproduce", "--configs", "0,1,2", "--tasks", "short", "--segments", "10", "--t-max", "9",
            "--out", str(folder), "--jobs", "1"]
    monkeypatch.setattr(rep, "REPAIR_ROUNDS", 0)  # no repair: the failure is reported
    assert main(argv) == 1
    assert "NESTING CERTIFICATE FAILED: config 2" in capsys.readouterr().err
    monkeypatch.setattr(rep, "REPAIR_ROUNDS", 2)
    assert main(argv) == 0  # repaired: config 2 solved from config 1's result
    fixed = ResultsFolder(folder).summary()["2"]
    assert fixed["objective"] <= summary[1]["objective"] * (1 + 5e-4)
    assert fixed["seeded_from"] == "1" and fixed["converged"]
