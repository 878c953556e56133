"""Design landscapes: one muscle held on a grid, everything else re-optimised."""

import numpy as np
import pytest

from legmodel.model.params import ActuatorParams, ProblemSettings
from legmodel.model.spec import RunSpec, Strategy
from legmodel.results import ResultsFolder
from legmodel.search.driver import reproduce
from legmodel.studies.landscape import grid, landscape

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def config2(tmp_path_factory):
    out = tmp_path_factory.mktemp("landscape")
    spec = RunSpec(2, "short", settings=ProblemSettings(segments=6, T_max=9.0), strategy=Strategy(starts=1))
    reproduce([spec], out, progress=None, jobs=1)
    return out, ResultsFolder(out).read(2)


def test_grid_spans_the_bounds_in_log_steps():
    k, n = grid(ActuatorParams(), 4)
    assert k[0] == 1.0 and k[-1] == pytest.approx(1e5) and n[-1] == pytest.approx(6.3e5)
    np.testing.assert_allclose(np.diff(np.log(k)), np.log(k[1] / k[0]))


def test_landscape_holds_the_muscle_and_reoptimises_the_rest(config2):
    out, ds = config2
    data = landscape(ds, "GAS", out / "l.json", size=2, segments=6, progress=None)
    assert len(data["points"]) == len(data["k"]) * len(data["n"]) and data["config"] == "2"
    own = data["result_design"]["GAS"]  # the result's own design is a grid point (unless one is within 20 %)
    assert min(abs(np.log(np.array(data["k"]) / own[0]))) < np.log(1.2)
    assert min(abs(np.log(np.array(data["n"]) / own[1]))) < np.log(1.2)
    assert sum(p["converged"] for p in data["points"]) >= len(data["points"]) - 1
    for p in data["points"]:
        k, n = p["design"]["GAS"]
        assert k == pytest.approx(p["k"], rel=1e-6) and n == pytest.approx(p["n"], rel=1e-6)  # held
    vas = {tuple(np.round(p["design"]["VAS"], 3)) for p in data["points"] if p["converged"]}
    assert len(vas) > 1  # VAS re-optimised per point
    again = landscape(ds, "GAS", out / "l.json", size=2, segments=6, progress=None)
    assert again == data  # cached


def test_landscape_refuses_a_muscle_the_configuration_lacks(config2):
    out, ds = config2
    with pytest.raises(ValueError, match="has no muscle SOL"):
        landscape(ds, "SOL", out / "x.json", size=2, segments=6, progress=None)


def test_landscape_and_search_run_on_a_dask_cluster(config2, tmp_path):
    distributed = pytest.importorskip("distributed")
    from legmodel.cli import main

    out, _ = config2
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0")
    with cluster:
        argv = ["landscape", "--results", str(out), "--muscle", "VAS", "--size", "2", "--segments", "6",
                "--scheduler", cluster.scheduler_address]
        assert main(argv) in (0, 1)  # 1: a point did not converge (counted, never dropped)
        spec = RunSpec(0, "short", settings=ProblemSettings(segments=6, T_max=9.0), strategy=Strategy(starts=2))
        summary = reproduce([spec], tmp_path, progress=None, scheduler=cluster.scheduler_address)
    data = ResultsFolder(out).path / "landscape-2-VAS.json"
    assert data.exists()
    assert summary["0"]["converged"] and len(ResultsFolder(tmp_path).read(0).attrs["starts"]) == 2
