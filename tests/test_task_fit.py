"""The inverse fit of issue 36: the loss against Tables III and IV, a fit that walks to a known
minimum and resumes (evaluations stood in for by a smooth function: no solve), a real evaluation
on a coarse mesh written as a task file that loads, and the command's errors before any solve."""

import json
import math

import numpy as np
import pytest

from legmodel.cli import main
from legmodel.model.paper import TABLE_III, TABLE_IV
from legmodel.model.task_family import TaskFamily, member
from legmodel.model.tasks import load_tasks
from legmodel.studies import task_fit


def _paper_configs(factor=1.0):
    out = {}
    for c in range(5):
        k = {m: kn[0] * factor for m, kn in TABLE_III.get(c, {}).items()}
        n = {m: (kn[1] or 1.0) * factor for m, kn in TABLE_III.get(c, {}).items()}
        out[str(c)] = {"E_total": TABLE_IV["E_total"][c] * factor, "T_total": TABLE_IV["T_total"][c] * factor,
                       "k": k, "n": n}
    return out


def test_the_loss_is_zero_on_the_paper_s_numbers_and_counts_what_it_prints():
    terms = task_fit.loss_terms(_paper_configs(), (0, 2))
    assert task_fit.loss(terms) == 0.0
    assert sorted(terms) == ["E_total 0", "E_total 2", "T_total 0", "T_total 2", "k GAS 2", "k VAS 2", "n GAS 2"]
    twice = task_fit.loss_terms(_paper_configs(2.0), (0, 2))
    assert task_fit.loss(twice) == pytest.approx(math.log(2.0) ** 2)


def test_a_switched_off_muscle_is_a_miss_of_a_factor_of_100_not_infinity():
    configs = _paper_configs()
    configs["2"]["k"]["GAS"] = 0.0
    assert task_fit.loss_terms(configs, (2,))["k GAS 2"] == pytest.approx(-math.log(100.0))


BEST = (1.1, 0.5, math.log(20.0))  # where the stand-in loss is least


def _smooth(calls, best=BEST):
    def evaluate(x, plan, out, pool=None, progress=None):
        fam = task_fit.family_of(x, plan)
        calls.append(fam)
        y = np.array([fam.depth, fam.ankle_lead, math.log(fam.w_time)])
        value = float(np.sum(((y - best) / task_fit.STEP) ** 2))
        return {"family": fam.__dict__, "x": y.tolist(), "feasible": True, "good": True, "loss": value,
                "terms": {"all": value}, "configs": {}, "wall_s": 0.0}
    return evaluate


def test_the_fit_walks_to_the_minimum_records_every_evaluation_and_resumes(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(task_fit, "evaluate", _smooth(calls))
    plan = task_fit.FitPlan(train=(0, 2), path_cost="integral", evals=60)
    data = task_fit.fit(plan, tmp_path, progress=None, argv=["test"])
    assert len(data["evaluations"]) == len(calls) <= 60
    assert data["best"]["loss"] < 1e-2 < data["evaluations"][0]["loss"]
    on_disk = json.loads((tmp_path / "fit.json").read_text())
    assert on_disk["plan"] == plan.key() and len(on_disk["runs"]) == 1
    again = task_fit.fit(plan, tmp_path, progress=None, argv=["test"])  # deterministic: the same walk
    assert again["best"] == data["best"] and len(again["runs"]) == 2
    fitted = load_tasks(tmp_path / "tasks-fit.json")
    assert dict(fitted.reading)["weights.w_time"] == data["best"]["family"]["w_time"]
    other = task_fit.FitPlan(train=(0,), path_cost="integral", evals=3)
    task_fit.fit(other, tmp_path, progress=None)
    assert [p.name.startswith("fit.json.damaged-") for p in tmp_path.iterdir()].count(True) == 1  # set aside


def test_a_member_past_the_joint_limits_is_not_solved(tmp_path):
    plan = task_fit.FitPlan(train=(0,), path_cost="integral")
    e = task_fit.evaluate([1.0, 0.7, 0.0], plan, tmp_path)
    assert not e["feasible"] and e["loss"] == task_fit.PENALTY and "joint limits" in e["why"]
    assert not (tmp_path / "points").exists()


@pytest.mark.slow
def test_an_evaluation_searches_the_training_set_and_its_member_loads_as_a_task_file(tmp_path):
    plan = task_fit.FitPlan(train=(0,), path_cost="integral", segments=3, evals=1)
    e = task_fit.evaluate(task_fit.start(plan), plan, tmp_path)
    assert e["feasible"] and e["configs"]["0"]["converged"] and set(e["terms"]) == {"E_total 0", "T_total 0"}
    assert e["loss"] == pytest.approx(task_fit.loss(e["terms"]))
    fam = TaskFamily(**e["family"])
    assert (fam.depth, fam.w_time, fam.path_cost) == (1.0, 1.0, "integral")
    assert np.allclose(member(fam).waypoints, load_tasks("paper").waypoints, atol=2e-6)  # the start is ours
    again = task_fit.evaluate(task_fit.start(plan), plan, tmp_path)  # loaded, not solved again
    assert again["configs"] == e["configs"] and again["wall_s"] < e["wall_s"]


@pytest.mark.parametrize(("argv", "message"), [
    (["--train", "0,7"], "error: --train 0,7: give distinct configurations among 0-4"),
    (["--train", "x"], "error: --train 'x': give configurations among 0-4, e.g. 0,1,2"),
    (["--base", "alt"], "error: --base 'alt': choose one of paper, ankle-led"),
    (["--path-cost", "mean"], "error: --path-cost 'mean': choose one of integral, sum"),
    (["--evals", "0"], "error: --evals 0: must be a whole number >= 1"),
])
def test_the_command_refuses_bad_input_in_one_line_before_any_solve(tmp_path, capsys, argv, message):
    assert main(["fit-tasks", *argv, "--out", str(tmp_path / "fit")]) == 2
    assert capsys.readouterr().err.strip() == message
    assert not (tmp_path / "fit").exists()
