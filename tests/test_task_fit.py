"""The inverse fit of issue 36: the loss against Tables III and IV, the first simplex within the
joint limits, a fit that walks to a known minimum, resumes after an interruption and with a larger
budget without solving a point twice (evaluations stood in for by a smooth function), a real
evaluation on a coarse mesh, and the command's errors before any solve."""

import json
import math

import numpy as np
import pytest

from legmodel.cli import main
from legmodel.model.paper import TABLE_III, TABLE_IV
from legmodel.model.task_family import TaskFamily, limit_excess, member, poses
from legmodel.model.tasks import load_tasks
from legmodel.studies import task_fit


def _paper_configs(factor=1.0):
    out = {}
    for c in range(5):
        k = {m: kn[0] * factor for m, kn in TABLE_III.get(c, {}).items()}
        n = {m: (kn[1] or task_fit.N_MAX) * factor for m, kn in TABLE_III.get(c, {}).items()}
        out[str(c)] = {"E_total": TABLE_IV["E_total"][c] * factor, "T_total": TABLE_IV["T_total"][c] * factor,
                       "k": k, "n": n}
    return out


def test_the_loss_is_zero_on_the_paper_s_numbers_and_reads_none_as_n_max():
    terms = task_fit.loss_terms(_paper_configs(), (0, 2))
    assert task_fit.loss(terms) == 0.0
    assert sorted(terms) == ["E_total 0", "E_total 2", "T_total 0", "T_total 2", "k GAS 2", "k VAS 2", "n GAS 2",
                             "n VAS 2"]
    twice = task_fit.loss_terms(_paper_configs(2.0), (0, 2))
    assert task_fit.loss(twice) == pytest.approx(math.log(2.0) ** 2)
    below = _paper_configs()
    below["2"]["n"]["VAS"] = task_fit.N_MAX / 10  # VAS not at its bound: not passive, as the paper's is
    assert task_fit.loss_terms(below, (2,))["n VAS 2"] == pytest.approx(-math.log(10.0))


def test_a_switched_off_muscle_is_a_miss_of_a_factor_of_100_not_infinity():
    configs = _paper_configs()
    configs["2"]["k"]["GAS"] = 0.0
    assert task_fit.loss_terms(configs, (2,))["k GAS 2"] == pytest.approx(-math.log(100.0))


def test_a_search_that_did_not_converge_is_a_miss_on_each_of_its_terms_not_the_whole_point():
    configs = _paper_configs()
    configs["4"]["converged"] = False
    terms = task_fit.loss_terms(configs, (0, 4))
    assert [terms[t] for t in ("E_total 0", "T_total 0")] == [0.0, 0.0]
    assert {t: v for t, v in terms.items() if t.endswith(" 4")} == dict.fromkeys(
        ["E_total 4", "T_total 4", "k GAS 4", "n GAS 4", "k RF 4", "n RF 4", "k HAM 4", "n HAM 4"], task_fit.CLIP)


@pytest.mark.parametrize("base", ["paper", "ankle-led"])
@pytest.mark.parametrize("path_cost", ["sum", "integral"])
def test_the_first_simplex_keeps_within_the_joint_limits(base, path_cost):
    plan = task_fit.FitPlan(base=base, path_cost=path_cost)
    rows = task_fit.simplex(plan)
    assert rows.shape == (4, 3) and np.linalg.matrix_rank(rows[1:] - rows[0]) == 3
    for x in rows:
        member(task_fit.family_of(x, plan))  # raises where a pose is not a member


def test_a_member_past_the_joint_limits_is_not_solved_and_costs_more_the_further_it_is(tmp_path):
    plan = task_fit.FitPlan(train=(0,), path_cost="integral")
    near, far = (task_fit.evaluate([1.0, lead, 0.0], plan, tmp_path) for lead in (0.62, 0.7))
    assert not near["feasible"] and "joint limits" in near["why"]
    assert task_fit.PENALTY < near["loss"] < far["loss"]
    assert not (tmp_path / "points").exists()


BEST = (1.1, 0.5, math.log(20.0))  # where the stand-in loss is least


class Smooth:
    """A stand-in for an evaluation: a bowl around BEST, counting the points it is asked for and
    stopping the run (as Ctrl-C would) at call ``stop``."""

    def __init__(self, stop=None):
        self.calls, self.stop = [], stop

    def __call__(self, x, plan, out, pool=None, progress=None):
        if self.stop is not None and len(self.calls) == self.stop:
            raise KeyboardInterrupt
        fam = task_fit.family_of(x, plan)
        self.calls.append(fam)
        y = np.array([fam.depth, fam.ankle_lead, math.log(fam.w_time)])
        value = float(np.sum(((y - BEST) / task_fit.STEP) ** 2))
        return {"family": fam.__dict__, "x": y.tolist(), "feasible": True, "good": True, "loss": value,
                "terms": {"all": value}, "configs": {}, "wall_s": 1.0}


def _walk(data):
    return [e["x"] for e in data["evaluations"]]


def test_the_fit_walks_to_the_minimum_and_writes_a_task_file_that_loads(tmp_path, monkeypatch):
    monkeypatch.setattr(task_fit, "evaluate", smooth := Smooth())
    plan = task_fit.FitPlan(train=(0, 2), path_cost="integral", evals=60)
    data = task_fit.fit(plan, tmp_path, progress=None, argv=["test"])
    assert len(smooth.calls) == len(data["evaluations"]) > 20
    assert data["best"]["loss"] < 1e-2 < data["evaluations"][0]["loss"]
    assert json.loads((tmp_path / "fit.json").read_text()) == data
    fitted = load_tasks(tmp_path / "tasks-fit.json")
    assert dict(fitted.reading)["weights.w_time"] == data["best"]["family"]["w_time"]
    assert json.loads((tmp_path / "tasks-fit.json").read_text())["fit"]["command"] == ["test"]


def test_an_interrupted_fit_resumes_on_the_same_walk_solving_no_point_twice(tmp_path, monkeypatch):
    plan = task_fit.FitPlan(train=(0,), path_cost="integral", evals=25)
    monkeypatch.setattr(task_fit, "evaluate", Smooth())
    whole = task_fit.fit(plan, tmp_path / "whole", progress=None)
    monkeypatch.setattr(task_fit, "evaluate", Smooth(stop=9))
    with pytest.raises(KeyboardInterrupt):
        task_fit.fit(plan, tmp_path / "cut", progress=None)
    assert len(json.loads((tmp_path / "cut" / "fit.json").read_text())["evaluations"]) == 9
    monkeypatch.setattr(task_fit, "evaluate", rest := Smooth())
    resumed = task_fit.fit(plan, tmp_path / "cut", progress=None)
    assert _walk(resumed) == _walk(whole) and len(rest.calls) == 25 - 9
    assert resumed["core_s"] == whole["core_s"] == 25.0 and len(resumed["runs"]) == 2
    monkeypatch.setattr(task_fit, "evaluate", more := Smooth())
    longer = task_fit.fit(task_fit.FitPlan(train=(0,), path_cost="integral", evals=40), tmp_path / "cut", progress=None)
    assert _walk(longer)[:25] == _walk(whole) and len(more.calls) == 40 - 25  # a larger budget goes on


def test_another_plan_s_fit_and_a_damaged_one_are_set_aside_with_a_line(tmp_path, monkeypatch):
    monkeypatch.setattr(task_fit, "evaluate", Smooth())
    lines = []
    task_fit.fit(task_fit.FitPlan(train=(0,), path_cost="integral", evals=5), tmp_path, progress=lines.append)
    assert len(lines) == 5 and lines[0].startswith("fit-tasks [1/5] depth 1, ankle lead 0.463711")
    task_fit.fit(task_fit.FitPlan(train=(0, 2), path_cost="integral", evals=5), tmp_path, progress=lines.append)
    assert "holds another plan's fit; set aside (with its task file)" in lines[5]
    assert sorted(p.name.split(".replaced-")[0] for p in tmp_path.glob("*.replaced-*")) == ["fit.json",
                                                                                           "tasks-fit.json"]
    (tmp_path / "fit.json").write_text("{not json")
    task_fit.fit(task_fit.FitPlan(train=(0, 2), path_cost="integral", evals=5), tmp_path, progress=lines.append)
    assert "does not read as a fit; set aside as fit.json.damaged-" in lines[11]


@pytest.mark.slow
def test_an_evaluation_searches_the_training_set_and_is_loaded_the_second_time(tmp_path):
    plan = task_fit.FitPlan(train=(0,), path_cost="integral", segments=3, evals=1)
    e = task_fit.evaluate(task_fit.start(plan), plan, tmp_path)
    assert e["feasible"] and e["configs"]["0"]["converged"] and set(e["terms"]) == {"E_total 0", "T_total 0"}
    assert e["loss"] == pytest.approx(task_fit.loss(e["terms"]))
    fam = TaskFamily(**e["family"])
    assert (fam.depth, fam.w_time, fam.path_cost) == (1.0, 1.0, "integral")
    assert np.allclose(member(fam).waypoints, load_tasks("paper").waypoints, atol=2e-6)  # the start is ours
    again = task_fit.evaluate(task_fit.start(plan), plan, tmp_path)  # loaded, not solved again
    assert again["configs"] == e["configs"] and again["wall_s"] < e["wall_s"]
    assert limit_excess(poses(fam)) == 0.0


@pytest.mark.parametrize(("argv", "message"), [
    (["--train", "0,7"], "error: --train 0,7: give distinct configurations among 0-4"),
    (["--train", "x"], "error: --train 'x': give configurations among 0-4, e.g. 0,1,2"),
    (["--base", "ankle_led"], "error: --base 'ankle_led': choose one of paper, ankle-led"),
    (["--path-cost", "mean"], "error: --path-cost 'mean': choose one of integral, sum"),
    (["--evals", "0"], "error: --evals 0: must be a whole number >= 1"),
    (["--held-out", "--train", "0,2"], "error: --held-out: each split has its own training set; leave out --train"),
])
def test_the_command_refuses_bad_input_in_one_line_before_any_solve(tmp_path, capsys, argv, message):
    assert main(["fit-tasks", *argv, "--out", str(tmp_path / "fit")]) == 2
    assert capsys.readouterr().err.strip() == message
    assert not (tmp_path / "fit").exists()
