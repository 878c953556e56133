"""Small end-to-end reproductions (3 tasks x 10 segments): solve, verify, save, reload."""

import json

import numpy as np
import pytest

from legmodel.cli import main
from legmodel.params import ActuatorParams, ProblemSettings
from legmodel.reproduce import reproduce as _reproduce
from legmodel.reproduce import specs_for
from legmodel.results import read_result, write_dataset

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
    summary = reproduce([0, 2], "short", settings=SETTINGS, out=out, progress=lines.append)
    return out, summary, lines


def test_every_stage_converges(small_run):
    _, summary, lines = small_run
    for c in (0, 2):
        assert summary[c]["converged"]
        assert all(s["status"] == "Solve_Succeeded" for s in summary[c]["stages"])
    assert [s["stage"] for s in summary[2]["stages"]] == ["rigid", "fixed", "codesign"]
    assert [s["stage"] for s in summary[0]["stages"]] == ["rigid", "fixed"]
    assert sum("[codesign" in line for line in lines) == 3  # one progress line per stage and start
    assert any("3 starts on 10 segments" in line and "refining start" in line for line in lines)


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
    for c in (0, 2):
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
