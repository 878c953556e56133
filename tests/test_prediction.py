"""The prediction from the baseline's fit: the calibrated task file and its reading, the predicting
search on the fitted problem, and what the chapter says about it."""

import json

import numpy as np
import pytest

from legmodel.model.params import ParameterError, ProblemSettings
from legmodel.model.tasks import TaskError, load_tasks
from legmodel.results import ResultsFolder
from legmodel.search.driver import specs_for
from legmodel.studies import prediction as P

SMALL = ProblemSettings(segments=4, T_max=9.0)


def _fit(w_time: float = 300.0, within: float = 0.05, verified: bool = True) -> dict:
    changes = {"path_cost": "sum", "depth": 1.0, "w_time": w_time}
    best = {"changes": changes, "converged": True, "verified": verified, "failed_checks": [], "E_total": 1000.0,
            "T_total": 12.0, "status": "Solve_Succeeded"}
    return {"fixed": {"path_cost": "sum"}, "best": best, "within": within, "target": [1096.0, 12.33], "segments": 4}


def test_a_fit_predicts_only_when_it_meets_its_target():
    assert P.meets_target(_fit())
    assert not P.meets_target(_fit(within=0.2))
    assert not P.meets_target(_fit(verified=False))
    assert not P.meets_target(None)


def test_the_calibrated_task_file_brings_its_reading_and_an_override_wins(tmp_path):
    paper = load_tasks("paper")
    path = P.task_file(paper, _fit(w_time=4000.0), tmp_path / "cal.json")
    seq = load_tasks(path)
    assert dict(seq.reading) == {"method.path_cost": "sum", "weights.w_time": 4000.0}
    spec = specs_for([0], path)[0]
    assert spec.method.path_cost == "sum" and spec.weights.w_time == 4000.0
    assert specs_for([0], path, overrides=["weights.w_time=2"])[0].weights.w_time == 2.0
    assert "reading" not in paper.to_dict()  # sequences without one keep their keys


def test_the_packaged_calibrated_sequence_is_the_paper_scaled_and_valid():
    cal, paper = load_tasks("calibrated"), load_tasks("paper")
    ratio = np.asarray(cal.waypoints)[:-1] / np.asarray(paper.waypoints)[:-1]
    assert np.allclose(ratio, ratio[0, 0], rtol=1e-5) and 1.0 < ratio[0, 0] < 1.4  # one depth scale
    spec = specs_for([2], "calibrated")[0]
    assert spec.method.path_cost == "sum" and spec.weights.w_time > 100


def test_a_bad_reading_is_refused_naming_the_file(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"waypoints": [[-0.3, 0.6], [0.0, 0.0]], "reading": {"w_time": 2}}))
    with pytest.raises(TaskError, match="bad.json: 'reading' must map SECTION.FIELD"):
        load_tasks(bad)
    bad.write_text(json.dumps({"waypoints": [[-0.3, 0.6], [0.0, 0.0]], "reading": {"weights.w_tme": 2}}))
    with pytest.raises(ParameterError, match="tasks bad: its reading: Weights: unknown field"):
        specs_for([0], bad)


def _pred(E: dict, T: dict, gas_k: float = 1.0) -> dict:
    out = {}
    for c in E:
        k = {"GAS": gas_k, "VAS": 5000.0} if c == 2 else {}
        out[c] = {"E_total": E[c], "E_MA": 0.0 if c else None, "T_total": T[c], "k": k, "config": c}
    return out


def test_the_verdict_reads_the_errors_ranking_times_and_gas():
    pred = _pred({0: 1000.0, 1: 245.0, 2: 80.0, 3: 160.0, 4: 400.0}, {0: 12.0, 1: 6.0, 2: 5.9, 3: 7.5, 4: 9.5})
    errors = {r["config"]: r for r in P.errors(pred)}
    assert errors[1]["E_total"] == pytest.approx(0.0) and errors[2]["E_total"] == pytest.approx(100 * (80 / 115 - 1))
    said = P.verdict(pred)
    assert "the prediction's is config 2's too" in said
    assert "none does" in said and "GAS ends at k = 1 N/m (configs 2)" in said
    assert "3 of the 4 that converged within 25 % of the paper's E_total and 0 within" in P.headline(pred)
    pred[4]["converged"] = False
    assert "config(s) 4 did not converge and are left out" in P.verdict(pred)
    assert "of the 3 that converged" in P.headline(pred)


@pytest.mark.slow
def test_the_predicting_search_solves_the_fitted_problem(tmp_path):
    specs = specs_for([0, 2], "short", settings=SMALL)
    pred = P.predict(specs, _fit(), tmp_path / "pred", segments=4, progress=None)
    assert set(pred) == {0, 2} and all(e["converged"] for e in pred.values())
    ds = ResultsFolder(tmp_path / "pred").read(2)
    spec = json.loads(ds.attrs["spec"]) if isinstance(ds.attrs["spec"], str) else ds.attrs["spec"]
    assert spec["method"]["path_cost"] == "sum" and spec["weights"]["w_time"] == 300.0
    assert spec["strategy"]["starts"] == P.PREDICT_STARTS and spec["settings"]["segments"] == 4
    cues = {r["cue"]: r for r in P.cues(ds)}
    assert cues["task 5 ends, the recovery begins"]["predicted [s]"] is None  # three tasks only
    assert cues["the last task ends (T_total)"]["predicted [s]"] == pytest.approx(pred[2]["T_total"], rel=1e-6)
    assert P.predict(specs, _fit(within=0.5), tmp_path / "none", segments=4, progress=None) is None
