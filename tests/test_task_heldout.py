"""The held-out tests of the inverse fit: the splits, a prediction compared with the paper (errors,
switched-off and passive muscles against Table III), and the driver over the splits (the fit and
the prediction stood in for: no solve)."""

import json

import pytest

from legmodel.model.params import ActuatorParams
from legmodel.studies import task_heldout


def test_the_splits_leave_one_of_configs_1_4_out_and_fit_0_2_alone():
    for name, (train, test) in task_heldout.SPLITS.items():
        assert 0 in train and not set(train) & set(test) and set(train) | set(test) == set(range(5)), name
    assert sorted(test for _, test in task_heldout.SPLITS.values()) == [(1,), (1, 3, 4), (2,), (3,), (4,)]


def test_a_muscle_is_switched_off_passive_or_active():
    ap = ActuatorParams()
    assert task_heldout.muscle_state(ap.k_min, 1e4) == "switched off"
    assert task_heldout.muscle_state(5000.0, ap.n_max) == "passive"
    assert task_heldout.muscle_state(5000.0, 1e4) == "active"


def test_a_prediction_is_compared_with_tables_iii_and_iv():
    ap = ActuatorParams()
    entry = {"converged": True, "verification": {"passed": True}, "E_total": 230.0, "T_total": 21.8,
             "k": {"GAS": ap.k_min, "VAS": 5000.0}, "n": {"GAS": 1e4, "VAS": ap.n_max}}
    row = task_heldout.compare("2", entry)
    assert row["E_total"]["paper"] == 115 and row["E_total"]["error_pct"] == pytest.approx(100.0)
    assert row["T_total"]["error_pct"] == pytest.approx(0.0)
    assert row["muscles"]["GAS"]["state"] == "switched off" and not row["muscles"]["GAS"]["same_state"]
    assert row["muscles"]["VAS"] == {"k": 5000.0, "k_paper": 5670, "state": "passive", "state_paper": "passive",
                                     "same_state": True}  # Table III's blank n: at n_max


def test_every_split_is_fitted_then_predicted_and_written_after_each(tmp_path, monkeypatch):
    fits, predictions = [], []

    def fake_fit(plan, out, pool, progress, argv):
        fits.append(plan.train)
        good = plan.train != (0, 2)  # the {0, 2} fit finds nothing good: nothing is predicted
        return {"best": {"loss": 0.1} if good else None, "evaluations": [{}] * 3, "wall_s": 1.0}

    def fake_predict(tasks_file, configs, out, pool, progress, segments):
        predictions.append((configs, segments))
        return [{"config": c, "verified": True, "E_total": {"error_pct": 5.0}, "T_total": {"error_pct": -3.0}}
                for c in configs]

    monkeypatch.setattr(task_heldout, "fit", fake_fit)
    monkeypatch.setattr(task_heldout, "predict", fake_predict)
    from legmodel.studies.task_fit import FitPlan

    done = task_heldout.held_out(FitPlan(evals=3), tmp_path, progress=None)
    assert fits == [train for train, _ in task_heldout.SPLITS.values()]
    assert predictions == [((1,), 50), ((2,), 50), ((3,), 50), ((4,), 50)]
    assert done["from-0-2"]["predicted"] == [] and done["without-3"]["loss"] == 0.1
    assert json.loads((tmp_path / "held-out.json").read_text())["splits"] == done
