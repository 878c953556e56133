"""Starting with pretension: periodic results from the zero-pretension ones, never worse, cached."""

import numpy as np
import pytest

from legmodel.model.params import ProblemSettings
from legmodel.model.spec import RunSpec, Strategy
from legmodel.model.tasks import short_tasks
from legmodel.results import ResultsFolder
from legmodel.search.driver import reproduce
from legmodel.studies import pretension


@pytest.fixture(scope="module")
def zero(tmp_path_factory):
    out = tmp_path_factory.mktemp("zero")
    spec = RunSpec(2, short_tasks(), settings=ProblemSettings(segments=6, T_max=9.0),
                   strategy=Strategy(mesh=(6,), starts=1))
    reproduce([spec, spec.replace(config=RunSpec(0, "short").config)], out=out, progress=None, jobs=1)
    return ResultsFolder(out)


@pytest.mark.slow
def test_pretension_is_solved_from_the_zero_result_and_never_worse(zero, tmp_path):
    lines = []
    folder = pretension.study(zero, tmp_path / "periodic", ["0", "2"], progress=lines.append)
    assert not folder.exists(0)  # no muscles, nothing to pretension
    ds = folder.read(2)
    assert ds.attrs["converged"] and "periodic" in str(ds.attrs["spec"])
    muscles = ["VAS", "GAS"]
    p = ds.p.sel(actuator=muscles).values
    np.testing.assert_allclose(p[0], p[-1], atol=1e-6)  # equal at both ends
    [row] = pretension.rows(pretension.pairs(zero, folder, ["0", "2"]))
    assert row.config == "2" and row.periodic.objective <= row.zero.objective * (1 + 1e-6)
    assert list(row.zero.F0_N) == muscles and all(abs(row.zero.F0_N[m]) < 1e-6 for m in muscles)  # slack without
    assert all(row.periodic.F0_N[m] >= -1e-6 for m in muscles)  # a cable only pulls (eq. 44)
    start = pretension.startup(folder.read(2))
    assert {k: row.periodic.to_dict()[k] for k in start} == start  # startup's keys, flat, and its values
    assert row.periodic.P_peak_first_task_W > -np.inf and len(lines) == 1 and "pretension: config 2" in lines[0]
    assert pretension.jobs(zero, folder, ["2"]) == []  # cached by specification


def test_a_row_is_the_records_of_both_results_startups_keys_flat():
    def solve(force: float) -> pretension.PretensionSolve:
        return pretension.PretensionSolve(4.5, 2.4, 0.1, 2.3, 2.7, True, True, {"VAS": 0.0, "GAS": force}, 0.006,
                                          0.02, 0.003)

    row = pretension.PretensionRow("2", solve(0.0), solve(7.9))
    assert list(row.periodic.to_dict()) == ["objective", "E_total", "E_MA", "E_SEA", "T_total", "converged", "passed",
                                            "F0_VAS_N", "F0_GAS_N", "E0_J", "P_peak_first_task_W", "P_peak_rest_W"]
    assert row.to_dict()["periodic"]["F0_GAS_N"] == 7.9 and row.to_dict()["config"] == "2"
    assert pretension.PretensionRow("2", solve(0.0), None).to_dict()["periodic"] is None
