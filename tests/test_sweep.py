"""The weight sweep: warm-started solves, cached, locally and on a Dask cluster."""

import pytest

from legmodel.params import ProblemSettings
from legmodel.reproduce import reproduce
from legmodel.sweep import energies_at, run_sweep, sweep_jobs

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    reproduce([0], "short", settings=ProblemSettings(segments=6, T_max=9.0), out=out, progress=None)
    return out


def test_jobs_leave_out_the_base_point(base):
    jobs = sweep_jobs(base, [0], ("w_time",), (0.5, 1.0, 2.0))
    assert [j["value"] for j in jobs] == [0.5, 2.0]


def test_local_sweep_is_solved_then_cached(base):
    lines = []
    data = run_sweep(base, [0], swept=("w_time",), factors=(0.5, 1.0, 4.0), workers=1, progress=lines.append)
    assert data["converged"]
    assert len(data["points"]) == 3
    e = energies_at(data, "w_time", 4.0)
    assert e[0] != energies_at(data, "w_time", 1.0)[0]  # a heavier time weight changes the optimum
    again = run_sweep(base, [0], swept=("w_time",), factors=(0.5, 1.0, 4.0), workers=1, progress=lines.append)
    assert any("cached" in line for line in lines)
    assert again["points"] == data["points"]


def test_dask_scheduler(base, tmp_path):
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None)
    with cluster:
        data = run_sweep(base, [0], out=tmp_path / "sweep.json", swept=("w_zmp",), factors=(1.0, 2.0),
                         scheduler=cluster.scheduler_address, progress=None)
    assert data["converged"]
    assert {p["value"] for p in data["points"]} == {1.0, 2.0}
