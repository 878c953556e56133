"""Result files written before the package became subpackages still load, and mean what they meant.

``data/v0.9.3/config-2.nc`` was written by legmodel 0.9.3 as a flat package (commit cc73578):
``reproduce --configs 0,2 --tasks short --segments 4 --mesh 4 --starts 1``. Its summary entry of
that run is ``data/v0.9.3/summary.json``.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from legmodel.ocp import ipopt
from legmodel.ocp.verify import energies
from legmodel.results import ResultsFolder, guess_from_dataset, spec_of, summary_entry
from legmodel.solve.stages import stage_problem

OLD = Path(__file__).resolve().parent / "data" / "v0.9.3"
#: Where a solve started at the old file's solution ends, as legmodel 0.9.3 computed it (flat package,
#: commit cc73578, derivatives compiled): 48 iterations, 2.3e-5 above the stored optimum (the start is
#: rebuilt from the stored points, not the solver's own variables). Any change to the model, the
#: transcription or the cost moves it far more than this test allows (1e-7).
RESOLVED_0_9_3 = 4.700728287669502


@pytest.fixture
def old(tmp_path):
    """The old file in a folder of its own (reading never writes beside the committed copy)."""
    shutil.copy(OLD / "config-2.nc", tmp_path / "config-2.nc")
    return ResultsFolder(tmp_path).read(2)


def test_an_old_result_keeps_its_run_specification_and_key(old):
    spec = spec_of(old)
    assert spec.config.label == "2" and spec.settings.segments == 4 and spec.tasks.name == "short"
    assert spec.key() == old.attrs["cache_key"]  # a rerun would find it cached: the key did not move


def test_an_old_result_summarises_as_it_did(old):
    then = json.loads((OLD / "summary.json").read_text())["2"]
    now = summary_entry(old)
    for key in ("objective", "E_total", "E_SEA", "E_MA", "T_total", "k", "n", "converged", "status", "config",
                "problem_key", "verification", "stages"):
        assert now[key] == then[key], key


def test_an_old_result_has_the_same_energy_and_optimum_today(old):
    """Its motion's energy recomputed by today's model, and a solve started at it: both where the file says."""
    spec = spec_of(old)
    guess = guess_from_dataset(old)
    stored = old.attrs["verification"]["energies"]["E_total"]
    problem = stage_problem(spec, "codesign", 4, slack_between=True)
    assert energies(problem, guess)["E_total"] == pytest.approx(stored, rel=1e-9)
    r = problem.solve(guess, options=ipopt.nearby(spec.settings), progress=None)
    assert r.success
    assert r.objective == pytest.approx(RESOLVED_0_9_3, rel=1e-7)  # another CPU may round otherwise
    assert r.objective == pytest.approx(old.attrs["stages"][-1]["objective"], rel=1e-4)
