"""A design held for other loads: priced against one co-designed from there, never below it, cached."""

import pytest

from legmodel.ocp.verify import VerifiedSolve
from legmodel.studies import robustness


def test_conditions_are_loads_and_the_alternative_waypoints():
    conds = robustness.conditions((5.0, 12.5))
    assert [c["name"] for c in conds] == ["5 kg", "12.5 kg", "alternative waypoints"]
    assert conds[1]["override"] == ["leg.m4=12.5"] and conds[2]["override"] == []
    assert [c["tasks"] for c in robustness.conditions((5.0,), alternative=False)] == ["own"]


def _record(objective: float, energy: float, checks: tuple = (), converged: bool = True) -> dict:
    """A study file's record of one solve (``VerifiedSolve.to_dict``)."""
    return VerifiedSolve("Solve_Succeeded" if converged else "Maximum_Iterations_Exceeded", converged,
                         converged and not checks, checks, {c: 0.02 for c in checks}, objective, energy, energy, 0.0,
                         5.0, 25, 2.0, 0.5, {"VAS": 5000.0}, {"VAS": 2.0}).to_dict()


def _row(load, held, free, passed=True, k=5000.0):
    """A row of ``penalties`` from the (objective, E_total) of the held and the co-designed solve."""
    return robustness.RobustnessRow(
        condition=f"{load:g} kg" if load else "alternative waypoints", load_kg=load, E_held=held[1],
        E_codesigned=free[1], penalty_E_pct=100 * (held[1] / free[1] - 1), objective_held=held[0],
        objective_codesigned=free[0], penalty_objective_pct=100 * (held[0] / free[0] - 1), T_held=5.0,
        T_codesigned=5.0, passed=passed, held_passed=passed, codesigned_passed=True,
        failed=() if passed else ("held zmp_m 0.02",), codesign_higher=free[0] > held[0], k={"VAS": k},
        n={"VAS": 2.0})


def test_the_answer_names_good_prices_the_indicative_ones_and_the_trend():
    table = [_row(5.0, (30, 25), (20, 15), k=3000.0), _row(10.0, (20, 15), (20, 15), k=5000.0),
             _row(15.0, (50, 45), (30, 25), passed=False, k=7000.0), _row(None, (22, 16), (20, 16.5))]
    text = robustness.answer(table, 10.0)
    assert text.startswith("**Answer.** Holding config 2's design costs") and "5 kg +67 %, 10 kg +0 %" in text
    assert "Indicative only, as the box says: 15 kg +80 %" in text  # failed: named, not priced
    assert "alternative waypoints the price is -3.0 % in energy" in text and "A negative price" in text
    assert "VAS's from 3e+03 to 7e+03 N/m (rising with the load)" in text  # the failed held solve's co-design counts
    assert robustness.stiffness_line(table, "VAS") == pytest.approx((400.0, 2.5))  # k = 400 (m4 + 2.5)
    one = robustness.answer([_row(10.0, (20, 15), (20, 15))], 10.0)
    assert "rising" not in one and "From" not in one  # one load: no trend
    assert robustness.stiffness_line(table[:2], "VAS") is None  # two loads: no line
    assert robustness.answer([], 10.0).endswith("has a good pair of solves in this build.")


def test_penalties_price_the_held_design_and_name_what_failed():
    data = {"rows": [{"name": "15 kg", "load_kg": 15.0, "tasks": "own",
                      "fixed": _record(30.0, 20.0, ("joint_limits_rad",)), "codesign": _record(20.0, 10.0)},
                     {"name": "5 kg", "load_kg": 5.0, "tasks": "own", "fixed": _record(10.0, 8.0),
                      "codesign": _record(11.0, 9.0, converged=False)}]}
    heavy, light = robustness.penalties(data)
    assert heavy.penalty_E_pct == pytest.approx(100.0) and heavy.penalty_objective_pct == pytest.approx(50.0)
    assert not heavy.passed and heavy.failed == ("held joint_limits_rad 0.02",) and not heavy.codesign_higher
    assert light.codesign_higher and light.failed == ("co-designed not converged (Maximum_Iterations_Exceeded)",)
    assert heavy.condition == "15 kg" and heavy.load_kg == 15.0 and heavy.k == {"VAS": 5000.0}
    as_dict = heavy.to_dict()  # the table's columns as plain data
    assert as_dict["failed"] == ["held joint_limits_rad 0.02"]
    assert list(as_dict)[:3] == ["condition", "load_kg", "E_held"]
    assert robustness.cost_s(data) == pytest.approx(10.0)


@pytest.fixture
def base(config2_short):
    return config2_short


@pytest.mark.slow
def test_the_held_design_costs_nothing_at_its_own_load_and_co_design_never_ends_above_it(base, tmp_path, monkeypatch):
    lines = []
    data = robustness.study(base, None, tmp_path / "robustness.json", 6, loads=(10.0, 13.0), progress=lines.append)
    own, heavy = robustness.penalties(data)
    assert own.passed and abs(own.penalty_objective_pct) < 1e-3  # its own load, its own mesh: the same optimum
    assert heavy.passed and heavy.objective_codesigned < heavy.objective_held  # co-design improves on it
    assert heavy.k != pytest.approx(data["design"]["k"], rel=1e-3)  # by moving the design
    assert heavy.E_held > own.E_held  # a heavier load, the same springs: more work for the motors
    assert len(lines) == 3 and "13 kg" in lines[-1]

    def no_solves(*args, **kwargs):
        raise AssertionError("a cached study solved again")

    monkeypatch.setattr("legmodel.studies.common.run_map", no_solves)
    assert robustness.study(base, None, tmp_path / "robustness.json", 6, loads=(10.0, 13.0), progress=None) == data
