"""Hold tasks: the task file's field, the hold held at rest, and the study's table and answer."""

import numpy as np
import pytest

from legmodel.model.params import Method, ProblemSettings
from legmodel.model.spec import ParameterError, RunSpec
from legmodel.model.tasks import TaskError, TaskSequence, load_tasks, short_tasks
from legmodel.ocp.problem import SolveError, StageProblem
from legmodel.ocp.verify import VerifiedSolve, fine_grid, verify
from legmodel.results import guess_from_dataset
from legmodel.solve.stages import rigid_guess
from legmodel.studies import holds

WAY = [[-0.4, 0.9], [-0.15, 0.35], [0.0, 0.0]]


def test_a_hold_is_a_task_of_its_own_and_the_file_round_trips():
    one = load_tasks({"waypoints": WAY, "hold": 1.5})  # a number: every waypoint but the final rest
    assert one.n_tasks == 5 and one.holds == (0.0, 1.5, 0.0, 1.5, 0.0)
    assert one.waypoints[1] == one.waypoints[0] and one.moves == [0, 2, 4] and sum(one.holds) == 3.0
    assert one.to_dict()["hold"] == [1.5, 1.5, 0.0] and load_tasks(one.to_dict()) == one
    listed = load_tasks({"waypoints": WAY, "hold": [0, 2.0, 0.5]})  # a list: one per waypoint, the last too
    assert listed.holds == (0.0, 0.0, 2.0, 0.0, 0.5)
    assert "hold" not in short_tasks().to_dict() and short_tasks().holds == ()  # no holds: keys as before
    assert load_tasks({"waypoints": WAY, "hold": 0}).holds == ()


@pytest.mark.parametrize(("hold", "words"), [
    ("2", "'hold' must be seconds"), ([1.0, 2.0], "'hold' has 2 values for 3 waypoints"),
    ([1.0, -1.0, 0.0], "hold -1.0 s at waypoint 2"), ([1.0, float("inf"), 0.0], "a hold is a finite duration"),
    (True, "'hold' must be seconds")])
def test_bad_holds_are_refused_naming_the_file_and_the_waypoint(hold, words):
    with pytest.raises(TaskError, match=words) as err:
        load_tasks({"waypoints": WAY, "hold": hold, "name": "mine"})
    assert str(err.value).startswith(("mine:", "custom:"))


def test_a_hold_must_follow_a_move_to_its_waypoint():
    with pytest.raises(TaskError, match="task 2 is a hold but does not follow a move to its waypoint"):
        load_tasks(TaskSequence(((-0.4, 0.9), (-0.15, 0.35), (0.0, 0.0)), holds=(0.0, 1.0, 0.0)))


def test_a_sequence_built_in_python_is_checked_too():
    with pytest.raises(TaskError, match="mine: hold -1.0 s at task 2"):
        load_tasks(TaskSequence(((-0.4, 0.9), (-0.4, 0.9), (0.0, 0.0)), "mine", holds=(0.0, -1.0, 0.0)))
    with pytest.raises(TaskError, match="'hold' has 2 values for 3 tasks"):
        load_tasks(TaskSequence(((-0.4, 0.9), (-0.4, 0.9), (0.0, 0.0)), holds=(0.0, 1.0)))
    with pytest.raises(TaskError, match="'hold' has 2 values for 3 tasks"):  # straight into a problem too
        StageProblem("rigid", 0, TaskSequence(((-0.4, 0.9), (-0.4, 0.9), (0.0, 0.0)), holds=(0.0, 1.0)))
    with pytest.raises(TaskError, match="at waypoint 2: a hold is a finite"):
        load_tasks({"waypoints": WAY, "hold": [0.0, float("nan"), 0.0]})


def test_a_hold_at_the_final_rest_is_allowed():
    tasks = load_tasks({"waypoints": WAY, "hold": [0.0, 0.0, 1.0]})
    assert tasks.holds[-1] == 1.0 and tasks.waypoints[-1] == (0.0, 0.0)


def test_holds_need_the_separated_formulation_and_sit_outside_t_max():
    tasks = load_tasks({"waypoints": WAY, "hold": 5.0})
    with pytest.raises(ParameterError, match="needs method.formulation = 'separated'"):
        RunSpec(2, tasks, method=Method(formulation="compressed"))
    with pytest.raises(SolveError, match="needs formulation 'separated'"):
        StageProblem("rigid", 0, tasks, method=Method(formulation="compressed"))
    problem = StageProblem("rigid", 0, tasks, settings=ProblemSettings(segments=4, T_max=2.0))  # 10 s held, 2 s moving
    lo, hi = (problem.layout.unpack(b)["h"][0] for b in (problem.lbx, problem.ubx))
    assert np.allclose(lo[4:8], 5.0 / 4) and np.allclose(hi[4:8], 5.0 / 4)  # the hold's duration fixed
    assert rigid_guess(problem).T[1] == 5.0
    r = problem.solve(rigid_guess(problem))  # feasible only if eq. (42) leaves the 10 s of holds out
    assert r.success and r.solution.T[problem.tasks.moves].sum() <= 2.0 + 1e-6
    assert r.solution.T[[1, 3]] == pytest.approx([5.0, 5.0])


def test_the_search_does_not_retime_a_hold():
    from legmodel.search import fit_time

    spec = RunSpec(0, load_tasks({"waypoints": WAY, "hold": 2.0}), settings=ProblemSettings(T_max=3.0))
    f = fit_time(spec, np.array([1.0, 2.0, 1.0, 2.0, 1.0]), [2.0, 3.0, 2.0, 0.5, 2.0])
    assert f[[1, 3]].tolist() == [1.0, 1.0] and f[0] * 1.0 * 3 <= 0.95 * 3.0 + 1e-9  # the moves fit T_max alone


def test_a_hold_is_held_at_rest_on_the_fine_grid():
    tasks = load_tasks({"waypoints": WAY, "hold": [1.0, 0.0, 0.0]})
    problem = StageProblem("rigid", 0, tasks, settings=ProblemSettings(segments=6, T_max=6.0))
    r = problem.solve(rigid_guess(problem))
    assert r.success
    grid, N, sub = fine_grid(problem, r.solution), problem.N, 8
    span = slice(N * sub, 2 * N * sub + 1)  # task 2, the hold
    assert np.abs(grid["v"][:3, span]).max() < 1e-9
    assert np.abs(grid["s"][:3, span] - r.solution.S[:3, N:N + 1]).max() < 1e-9
    assert r.solution.T[1] == pytest.approx(1.0)
    ver = verify(problem, r.solution)
    assert ver["constraints"]["hold"] < 1e-6 and "hold" in ver["tolerances"]
    pushed = r.solution.copy()
    pushed.U[:, N + 2] += 5.0  # a torque the hold's statics do not balance: the model moves off the pose
    bad = verify(problem, pushed)
    assert "hold" in bad["failed_checks"] and bad["resimulation"]["hold_drift_rad"] > 1e-3
    plain = StageProblem("rigid", 0, short_tasks(), settings=ProblemSettings(segments=6))
    ver = verify(plain, plain.solve(rigid_guess(plain)).solution)
    assert "hold" not in ver["constraints"] and "hold" not in ver["tolerances"]  # no holds: the checks as before


def _rec(energy: float, n: float = 6.3e5, passed: bool = True, **extra) -> dict:
    """A study file's record of one solve (``VerifiedSolve.to_dict``)."""
    failed = () if passed else ("zmp_m",)
    return VerifiedSolve("Solve_Succeeded", True, passed, failed, dict.fromkeys(failed), energy, energy, energy, 0.0,
                         5.0, 30, 2.0, 0.5, {"VAS": 5000.0}, {"VAS": n}, **extra).to_dict()


def test_the_table_prices_the_holds_and_the_answer_names_passive_muscles():
    data = {"hold_s": 2.0, "holds": 9, "n_max": {"1": 6.3e5, "2": 6.3e5},
            "rows": [{"config": "1", "without": _rec(40.0, start_s=1.0), "with": _rec(160.0, E_holds=100.0)},
                     {"config": "2", "without": _rec(35.0, start_s=1.0), "with": _rec(150.0, n=300.0, E_holds=90.0)}]}
    one, two = holds.table(data)
    assert isinstance(one, holds.HoldsRow) and one.config == "1" and one.start_status is None
    assert one.cost_J == pytest.approx(120.0) and one.cost_pct == pytest.approx(300.0) and one.E_holds == 100.0
    assert one.passive == {"VAS": True} and two.passive == {"VAS": False} and one.failed == ()
    assert list(one.to_dict())[:4] == ["config", "E_without", "E_with", "T_without"]  # a pair row's fields first
    assert one.to_dict()["failed"] == [] and one.to_dict()["passive_without"] == {"VAS": True}
    text = holds.answer([one, two], data)
    assert "Holding the bottom of each of the 9 squats 2 s costs config 1 +120 J (+300 %), config 2 +115 J" in text
    assert "config 2 needs the least energy (150 J)" in text
    assert "VAS stays passive (n at its bound) in config 1." in text
    assert "VAS leaves its bound (an active tension) in config 2 (n/n_max 1.000 without, 0.000 with)." in text
    assert "(indicative)" not in text
    assert holds.cost_s(data) == pytest.approx(4 * 2.5 + 2 * 1.0)
    data["rows"][1]["with"] = _rec(150.0, passed=False, E_holds=90.0)
    text = holds.answer(holds.table(data), data)
    assert "config 2 +115 J (+329 %) (indicative: with zmp_m)." in text and "configs 1, 2 (indicative)." in text
    data["rows"][1]["with"] = {**_rec(150.0, E_holds=90.0), "converged": False, "status": "Maximum_Iterations_Exceeded"}
    text = holds.answer(holds.table(data), data)
    assert "config 2 +" not in text and text.endswith("Not converged, left out: config 2.")
    assert holds.answer([], data).endswith("has a converged pair of solves in this build.")


@pytest.fixture
def base(config2_short):
    return config2_short


def test_the_bottom_of_each_squat_is_held():
    assert holds.squat_bottoms(load_tasks("paper")) == [1, 4, 7]  # knee 1.3, 1.7 and 1.1 rad
    assert holds.squat_bottoms(short_tasks()) == [0]
    held = holds.held_tasks(load_tasks("paper"), 2.0)
    assert held.n_tasks == 13 and sum(held.holds) == 6.0 and held.hold(2) == 2.0 and held.waypoints[2] == (-0.6, 1.3)


def test_with_holds_puts_each_hold_in_at_rest(base):
    start = guess_from_dataset(base)
    tasks = holds.held_tasks(short_tasks(), 1.0)  # the squat's bottom, waypoint 1
    g = holds.with_holds(start, tasks, 6)
    assert g.T.tolist() == pytest.approx([start.T[0], 1.0, start.T[1], start.T[2]])
    assert g.S.shape[1] == 4 * 6 + 1 and np.all(g.V[:, 6:12] == 0) and np.all(g.S[:, 6:13] == start.S[:, 6:7])
    assert np.array_equal(g.S[:, 12:], start.S[:, 6:])  # the moves after it as they were
    assert np.all(g.V[:3, 12] == 0) and np.all(g.A[:3, 12] == 0)  # which leave from rest
    with pytest.raises(ValueError, match="the start has 3 moves"):
        holds.with_holds(start, holds.held_tasks(load_tasks("paper")), 6)


@pytest.mark.slow
def test_the_study_holds_every_hold_and_is_cached(base, tmp_path, monkeypatch):
    data = holds.study([base], tmp_path / "holds.json", 6, hold_s=1.0, progress=None)
    (row,) = holds.table(data)
    assert row.passed and row.E_with > row.E_without and row.E_holds > 0
    assert 0 < row.E_holds < row.E_with and data["holds"] == 1 and data["held_waypoints"] == [1]
    for solve in data["rows"][0]["without"], data["rows"][0]["with"]:  # the records of the file, key for key
        assert VerifiedSolve.from_dict(solve).to_dict() == solve
    assert holds.answer([row], data).startswith("**Answer.** Holding the bottom of the squat 1 s costs config 2 +")
    assert holds.squat_bottoms(load_tasks({"waypoints": [[-0.2, 0.3], [-0.2, 0.3], [0.0, 0.0]]})) == []

    def no_solves(*args, **kwargs):
        raise AssertionError("a cached study solved again")

    monkeypatch.setattr("legmodel.studies.common.run_map", no_solves)
    assert holds.study([base], tmp_path / "holds.json", 6, hold_s=1.0, progress=None) == data
    monkeypatch.setattr(holds, "squat_bottoms", lambda tasks: [])
    with pytest.raises(ValueError, match="has no squat to hold"):
        holds.study([base], tmp_path / "other.json", 6, progress=None)


@pytest.mark.slow
def test_the_holds_start_from_the_optimum_without_them(base, monkeypatch):
    """One basin: the solve with the holds starts from the solve without them, the holds put in."""
    import legmodel.studies.robustness as robustness

    seen, pair, put_in = {}, robustness.held_then_free, holds.with_holds

    def recording_pair(*args):
        seen["without"] = out = pair(*args)
        return out

    def recording_put_in(guess, tasks, segments):
        seen["start"] = guess
        return put_in(guess, tasks, segments)

    monkeypatch.setattr(robustness, "held_then_free", recording_pair)
    monkeypatch.setattr(holds, "with_holds", recording_put_in)
    (job,) = holds.jobs([base], 6, hold_s=1.0)
    row = holds.solve(job)
    assert seen["start"] is seen["without"][1][1].solution  # the co-designed optimum without the holds
    without, held = VerifiedSolve.from_dict(row["without"]), VerifiedSolve.from_dict(row["with"])
    assert held.status == "Solve_Succeeded" and held.E_total > without.E_total
    assert held.E_holds is not None and without.E_holds is None and without.start_s is not None
