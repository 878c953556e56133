"""The weight sweep: warm-started solves, cached, locally and on a Dask cluster."""

import pytest

from legmodel.model.params import ProblemSettings
from legmodel.results import ResultsFolder
from legmodel.search.driver import reproduce, specs_for
from legmodel.studies.sweep import energies_at, run_sweep, sweep_jobs

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    reproduce(specs_for([0], "short", settings=ProblemSettings(segments=6, T_max=9.0)), out, progress=None, jobs=1)
    return out


def test_jobs_leave_out_the_base_point(base):
    jobs = sweep_jobs({"0": ResultsFolder(base).read(0)}, ("w_time",), (0.5, 1.0, 2.0))
    assert [j["value"] for j in jobs] == [0.5, 2.0]
    assert not any(isinstance(v, str) and v.endswith(".nc") for j in jobs for v in j.values())  # data, not paths


def test_local_sweep_is_solved_then_cached(base):
    lines = []
    data = run_sweep(base, [0], swept=("w_time",), factors=(0.5, 1.0, 4.0), workers=1, progress=lines.append)
    assert data["converged"]
    assert len(data["points"]) == 3
    e = energies_at(data, "w_time", 4.0)
    assert e["0"] != energies_at(data, "w_time", 1.0)["0"]  # a heavier time weight changes the optimum
    again = run_sweep(base, [0], swept=("w_time",), factors=(0.5, 1.0, 4.0), workers=1, progress=lines.append)
    assert any("cached" in line for line in lines)
    assert again["points"] == data["points"]


def test_dask_scheduler(base, tmp_path):
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0")
    with cluster:
        data = run_sweep(base, [0], out=tmp_path / "sweep.json", swept=("w_zmp",), factors=(1.0, 2.0),
                         scheduler=cluster.scheduler_address, progress=None)
    assert data["converged"]
    assert {p["value"] for p in data["points"]} == {1.0, 2.0}


def test_coarse_sweep_resolves_its_base_on_the_same_mesh(base, tmp_path):
    data = run_sweep(base, [0], out=tmp_path / "coarse.json", swept=("w_time",), factors=(1.0, 2.0), workers=1,
                     progress=None, segments=3)
    assert data["segments"] == 3 and data["converged"]
    at_base = [p for p in data["points"] if p["factor"] == 1.0]
    assert len(at_base) == 1 and at_base[0]["iterations"] > 0  # re-solved, not read from the 6-segment file
    assert len(at_base[0]["t"]) == 3 * 3 + 1  # knots of 3 tasks x 3 segments


def test_coarse_guess_takes_points_of_the_stored_grid(base):
    import numpy as np

    from legmodel.results import guess_from_dataset, read_result

    ds = read_result(base / "config-0.nc")
    fine, coarse = guess_from_dataset(ds), guess_from_dataset(ds, 3)
    assert coarse.S.shape[1] == 3 * 3 + 1
    np.testing.assert_array_equal(coarse.S, fine.S[:, ::2])
    np.testing.assert_array_equal(coarse.UC, fine.U[:, 1:-1:2])  # coarse midpoints are fine knots
    with pytest.raises(ValueError, match="must divide"):
        guess_from_dataset(ds, 4)


def test_sweep_mesh_at_paper_size():
    from legmodel.studies.sweep import sweep_segments

    assert sweep_segments(50) == 10 and sweep_segments(10) == 10 and sweep_segments(20) == 20
