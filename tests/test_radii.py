"""Pulley radii as design variables: the configuration's field, the model's symmetry, the bounds held,
and the study's table and answer."""

import dataclasses
import json

import numpy as np
import pytest

from legmodel.model.configurations import Configuration, ConfigurationError, configuration
from legmodel.model.params import ActuatorParams, ParameterError, ProblemSettings
from legmodel.model.spec import RunSpec
from legmodel.model.system import get_system
from legmodel.ocp import ipopt
from legmodel.results import guess_from_dataset, spec_of
from legmodel.solve.stages import stage_problem
from legmodel.studies import radii

FREE = dataclasses.replace(configuration(2), free_radii=("VAS", "GAS"))


def test_free_radii_are_data_and_leave_the_paper_configurations_keys_alone():
    assert FREE.radius_slots == ((3, 1), (4, 0), (4, 1))  # VAS on the knee, GAS on ankle and knee
    assert FREE.radius_tail() == [0.075, 0.075, 0.035]
    lo, hi = FREE.design_bounds()
    assert lo[-3:].tolist() == [0.02] * 3 and hi[-3:].tolist() == [0.12] * 3 and lo.size == 7
    assert "free_radii" not in configuration(2).to_dict()  # the paper's: the keys written before stand
    data = json.loads(json.dumps(FREE.to_dict()))
    assert data["free_radii"] == ["VAS", "GAS"] and configuration(data) == FREE
    assert "r co-designed" in str(FREE)


@pytest.mark.parametrize(("change", "words"), [
    ({"free_radii": ("SOL",)}, "must name each of its muscles at most once; its muscles are VAS, GAS"),
    ({"free_radii": ("GAS", "GAS")}, "at most once"),
    ({"params": ActuatorParams(radius_min=0.05)}, "GAS's radius -0.035 m is outside the co-design bounds 0.05-0.12"),
])
def test_bad_free_radii_are_refused_naming_the_muscle(change, words):
    with pytest.raises(ConfigurationError, match=words):
        dataclasses.replace(FREE, **change)


def test_bad_radius_bounds_and_fields_are_refused():
    with pytest.raises(ParameterError, match="radius_min = 0.2 must be below radius_max = 0.12"):
        ActuatorParams(radius_min=0.2)
    with pytest.raises(ParameterError, match="radius_min"):
        ActuatorParams(radius_min=-0.01)
    with pytest.raises(ConfigurationError, match="free_radii must be a list of muscle names, not the string 'VAS'"):
        dataclasses.replace(FREE, free_radii="VAS")
    with pytest.raises(ConfigurationError, match="'free_radii' must be a list"):
        configuration({"name": "x", "muscles": {"VAS": [0, 0.075, 0]}, "free_radii": "VAS"})


def _point(sys_, seed=0):
    rng = np.random.default_rng(seed)
    s, v = rng.normal(0, 0.3, sys_.n_s), rng.normal(0, 0.3, sys_.n_s)
    return s, v, rng.normal(0, 0.2, sys_.n_u)


def test_at_table_ii_radii_the_free_model_is_the_paper_model():
    fixed, free = get_system(2), get_system(FREE)
    s, v, u = _point(fixed)
    g = np.array([5000.0, 2e4, 1e5, 9e3])
    g_free = np.concatenate([g, FREE.radius_tail()])
    for name in ("acceleration", "power"):
        assert np.allclose(np.array(getattr(free, name)(s, v, u, g_free)), np.array(getattr(fixed, name)(s, v, u, g)),
                           rtol=1e-13)
    assert np.allclose(np.array(free.radius(g_free)), np.array([a.r for a in fixed.actuators]))


@pytest.mark.parametrize("a", [0.4, 1.5])
def test_scaling_a_muscles_radii_with_k_over_a2_and_n_over_a_is_the_same_machine(a):
    """The symmetry the study's answer rests on: r -> a r, k -> k / a^2, n -> n / a, p -> a p leaves the
    joint accelerations (eqs. 1, 12), the motor's (eq. 4, in motor angle) and the power (eq. 32) as they were;
    only the elongation rate, eq. (35)'s term, scales with a."""
    sys_ = get_system(FREE)
    s, v, u = _point(sys_, 1)
    g = np.array([5000.0, 2e4, 1e5, 9e3, 0.075, 0.075, 0.035])
    s2, v2, g2 = s.copy(), v.copy(), g.copy()
    gas = 4  # actuator index; its pretension row is 3 + 4 in s
    s2[3 + gas] *= a
    v2[3 + gas] *= a
    g2[1], g2[3], g2[5:] = g[1] / a**2, g[3] / a, g[5:] * a
    acc, acc2 = (np.array(sys_.acceleration(*x)).ravel() for x in ((s, v, u, g), (s2, v2, u, g2)))
    assert np.allclose(acc2[:3], acc[:3], rtol=1e-10)  # the leg's motion
    assert acc2[3 + gas] == pytest.approx(a * acc[3 + gas], rel=1e-10)  # the motor's, in cable length
    assert np.allclose(np.array(sys_.power(s2, v2, u, g2)), np.array(sys_.power(s, v, u, g)), rtol=1e-10)
    rate, rate2 = (np.array(sys_.elongation_rate(x, y)).ravel() for x, y in ((v, g), (v2, g2)))
    assert rate2[gas] == pytest.approx(a * rate[gas], rel=1e-10)
    k, k2 = g[1], g2[1]
    r, r2 = FREE.radii_at(g)["GAS"], FREE.radii_at(g2)["GAS"]
    assert radii.stiffness(k2, r2) == pytest.approx(radii.stiffness(k, r), rel=1e-12)
    assert radii.gearing(g2[3], r2) == pytest.approx(radii.gearing(g[3], r), rel=1e-12)


def test_split_design_reads_k_and_n_past_a_radius_tail():
    g = np.array([5600.0, 1.7, 6.3e5, 1.1, 0.05, 0.1, 0.02])  # k VAS, GAS; n VAS, GAS; three radii
    assert FREE.split_design(g) == {"VAS": (5600.0, 6.3e5), "GAS": (1.7, 1.1)}
    assert configuration(2).split_design(g[:4]) == FREE.split_design(g)
    assert configuration(0).split_design(None) == {} == configuration(0).split_design(np.zeros(0))


def test_radii_at_keeps_the_signs_of_table_ii():
    g = np.array([1.0, 1.0, 1.0, 1.0, 0.05, 0.1, 0.02])
    assert FREE.radii_at(g) == {"VAS": [0.0, 0.05, 0.0], "GAS": [-0.1, -0.02, 0.0]}
    assert radii.stiffness(100.0, [-0.1, -0.02, 0.0]) == pytest.approx(
        {"ankle": 1.0, "knee": 0.04, "coupling": 0.2})


def test_a_solve_with_free_radii_keeps_them_within_their_bounds_and_ends_no_higher(config2_short):
    """Table II's radii are a point of the problem with free radii: from that optimum it ends no higher."""
    spec = spec_of(config2_short)
    free = radii.free_spec(spec)
    start = guess_from_dataset(config2_short)
    p0 = stage_problem(spec, "codesign", 6)
    r0 = p0.solve(start, options=ipopt.nearby(spec.settings))
    problem = stage_problem(free, "codesign", 6)
    guess = r0.solution.copy()
    guess.gamma = np.concatenate([guess.gamma, free.config.radius_tail()])
    r = problem.solve(guess)
    assert r.success and r.objective <= r0.objective * (1 + 1e-8)
    found = free.config.radii_at(r.solution.gamma)
    magnitudes = [abs(x) for m in found.values() for x in m if x]
    assert len(magnitudes) == 3 and all(0.02 - 1e-9 <= x <= 0.12 + 1e-9 for x in magnitudes)
    assert found["GAS"][0] < 0 and found["GAS"][1] < 0 and found["VAS"][1] > 0


def test_a_result_with_free_radii_stores_them_and_restarts_from_them(tmp_path):
    from legmodel.model.spec import Strategy
    from legmodel.model.tasks import short_tasks
    from legmodel.results import ResultsFolder
    from legmodel.search.driver import reproduce

    spec = RunSpec(FREE, short_tasks(), settings=ProblemSettings(segments=4, T_max=9.0),
                   strategy=Strategy(mesh=(4,), starts=1))
    reproduce([spec], out=tmp_path, progress=None, jobs=1)
    ds = ResultsFolder(tmp_path).read("single-bi")
    assert spec_of(ds) == spec
    g = guess_from_dataset(ds).gamma
    assert g.size == 7 and np.allclose(FREE.radii_at(g)["GAS"], ds.r.sel(actuator="GAS").values)


def _row(config, e0, e1, r0, r1, k=(5000.0, 1.5), converged=True):
    names = ("VAS", "GAS")
    base = {"status": "Solve_Succeeded", "converged": converged, "passed": converged, "failed_checks": [],
            "violations": {}, "E_SEA": 0.0, "E_MA": 0.0, "iterations": 20, "wall_s": 1.0, "build_s": 0.5,
            "T_total": 9.0}
    return {"config": config, "start_status": "Solve_Succeeded",
            "without": {**base, "objective": e0, "E_total": e0, "start_s": 1.0, "converged": True, "passed": True,
                        "k": dict(zip(names, k, strict=True)), "n": {"VAS": 6.3e5, "GAS": 1e4}, "radii": r0},
            "with": {**base, "objective": e1, "E_total": e1, "k": dict(zip(names, k, strict=True)),
                     "n": {"VAS": 6.3e5, "GAS": 1e4}, "radii": r1}}


def test_the_table_prices_the_radii_and_the_answer_names_bounds_and_ratios():
    bounds = {"radius_min": 0.02, "radius_max": 0.12, "k_min": 1.0, "k_max": 1e5, "n_min": 1.0, "n_max": 6.3e5}
    r0 = {"VAS": [0, 0.075, 0], "GAS": [-0.075, -0.035, 0]}
    r1 = {"VAS": [0, 0.02, 0], "GAS": [-0.09, -0.03, 0]}
    data = {"bounds": {"2": bounds, "3": bounds},
            "rows": [_row("2", 40.0, 38.0, r0, r1), _row("3", 50.0, 49.0, r0, r1, converged=False)]}
    rows = radii.table(data)
    assert isinstance(rows[0], radii.RadiiRow) and rows[0].config == "2" and rows[0].failed == ()
    assert rows[0].saved_J == pytest.approx(2.0) and rows[0].saved_pct == pytest.approx(5.0)
    vas, gas = rows[0].muscles["VAS"], rows[0].muscles["GAS"]
    assert vas.r_bound == ("min",) and vas.n_bound == "max" and vas.k_bound is None
    assert gas.r_bound == (None, None) and not rows[0].higher
    assert gas.off and gas.off0  # k = 1.5 N/m
    assert rows[1].failed == ("free radii not converged (Solve_Succeeded)",)
    as_dict = rows[0].to_dict()  # the table's columns as plain data
    assert list(as_dict)[:2] == ["config", "E_without"] and as_dict["failed"] == []
    assert as_dict["muscles"]["VAS"]["r_bound"] == ["min"]
    small = radii.table({**data, "rows": [_row("2", 40.0, 38.0, r0, {**r1, "GAS": [-0.0075, -0.0035, 0]},
                                               k=(5000.0, 500.0))]})
    assert small[0].muscles["GAS"].off  # k r^2 as at 5 N/m with Table II's radii: judged by the machine
    text = radii.answer(rows)
    assert text.startswith("**Answer.** With the radii co-designed, E_total changes by -5.0 % in config 2 against")
    assert "ran to a bound, of muscles that carry force (not switched off): VAS (config 2)." in text
    assert "GAS (config 2)" not in text  # switched off in both: its radii mean nothing
    assert "least E_total" not in text  # one configuration converged: nothing to rank
    assert text.endswith("Not converged, left out: config 3.")
    on = radii.table({**data, "rows": [_row("2", 40.0, 41.0, r0, r1, k=(5000.0, 2e4))]})
    text = radii.answer(on)
    assert "+2.5 % in config 2" in text and "energy given up for time" in text
    assert "GAS (config 2) 2.14 → 3.00" in text
    two = radii.table({**data, "rows": [_row("2", 40.0, 41.0, r0, r1, k=(5000.0, 2e4)),
                                        _row("3", 50.0, 30.0, r0, r1, k=(5000.0, 2e4))]})
    assert ("the least E_total is config 2's (40 J) with Table II's radii and config 3's (30 J) with the radii free"
            in radii.answer(two))
    tie = radii.table({"bounds": {"1": bounds, "2": bounds}, "rows": [_row("2", 40.0, 41.0, r0, r1, k=(5000.0, 2e4)),
                                        _row("1", 40.01, 30.0, r0, r1, k=(5000.0, 2e4))]})
    assert "configs 2 and 1's (40 J, within 0.1 % of each other) with Table II's radii" in radii.answer(tie)
    assert radii.cost_s(data) == pytest.approx(2 * (1.5 + 1.5 + 1.0))
    assert radii.answer(rows[1:]).startswith("**Answer.** No configuration")


@pytest.mark.slow
def test_the_study_starts_from_the_optimum_with_table_ii_radii_and_is_cached(config2_short, tmp_path, monkeypatch):
    data = radii.study([config2_short], tmp_path / "radii.json", 6, progress=None)
    (row,) = radii.table(data)
    assert row.passed and row.objective_with <= row.objective_without * (1 + 1e-6)
    assert row.muscles["VAS"].r0 == [0.0, 0.075, 0.0]  # Table II's, as the file holds them

    def no_solves(*args, **kwargs):
        raise AssertionError("a cached study solved again")

    monkeypatch.setattr("legmodel.studies.common.run_map", no_solves)
    assert radii.study([config2_short], tmp_path / "radii.json", 6, progress=None) == data
    with pytest.raises(ValueError, match="no configuration with muscles"):
        radii.study([], tmp_path / "none.json", 6, progress=None)


def test_a_source_with_other_radii_is_not_a_point_of_the_configuration(config2_short):
    from legmodel.search import embed_result

    other = Configuration("other", ("VAS", "GAS"), ActuatorParams(radii=(("VAS", (0, 0.05, 0)),
                                                                         ("GAS", (-0.075, -0.035, 0)))))
    with pytest.raises(ValueError, match="VAS's pulley radii differ"):
        embed_result(config2_short, other)
    assert embed_result(config2_short, FREE).gamma.size == 7


def test_the_equivalent_start_is_the_same_machine_away_from_the_bounds(config2_short):
    start = guess_from_dataset(config2_short)
    start.gamma[1] = 1e5  # GAS at k_max: only larger radii bring it inside
    moved = radii.equivalent_start(FREE, start)
    as_given = np.concatenate([start.gamma, FREE.radius_tail()])
    sys_ = get_system(FREE)
    lo, hi = FREE.design_bounds()
    assert np.all(moved.gamma >= lo) and np.all(moved.gamma <= hi) and moved.gamma[1] < 1e5
    assert moved.gamma[5] == pytest.approx(0.12)  # GAS's ankle radius as far as its bound allows
    for k in (0, 3, 7):
        a0 = np.array(sys_.acceleration(start.S[:, k], start.V[:, k], start.U[:, k], as_given)).ravel()
        a1 = np.array(sys_.acceleration(moved.S[:, k], moved.V[:, k], moved.U[:, k], moved.gamma)).ravel()
        assert np.allclose(a1[:3], a0[:3], rtol=1e-9, atol=1e-9)
        assert np.allclose(np.array(sys_.power(moved.S[:, k], moved.V[:, k], moved.U[:, k], moved.gamma)),
                           np.array(sys_.power(start.S[:, k], start.V[:, k], start.U[:, k], as_given)), atol=1e-9)


def test_a_result_with_free_radii_maps_only_into_a_configuration_that_frees_them_too():
    from legmodel.ocp.nesting import maps_into

    fixed = configuration(2)
    assert maps_into(fixed, {"VAS", "GAS"}, dataclasses.replace(FREE, name="free", number=None))
    assert not maps_into(dataclasses.replace(FREE, name="free", number=None), {"VAS"}, fixed)  # its radii moved
    only_gas = dataclasses.replace(FREE, name="free-gas", number=None, free_radii=("GAS",))
    assert maps_into(only_gas, {"VAS"}, fixed)  # VAS's radii are Table II's in both


def test_transfer_carries_the_results_radii_into_a_configuration_that_frees_them(config2_short):
    from legmodel.search import embed_result

    ds = config2_short.copy(deep=True)
    ds["r"].loc[{"actuator": "GAS"}] = [-0.1, -0.03, 0.0]  # as if co-designed
    ds["k"].loc[{"actuator": "GAS"}] = 2e4  # and used: a switched-off muscle would enter anew
    with pytest.raises(ValueError, match="GAS's pulley radii differ"):
        embed_result(ds, configuration(2))
    g = embed_result(ds, FREE).gamma
    assert g[-3:].tolist() == pytest.approx([0.075, 0.1, 0.03])  # VAS as it was, GAS's as the file's
    ds["k"].loc[{"actuator": "GAS"}] = 1.0  # switched off: it enters anew with configuration 2's radii
    g = embed_result(ds, configuration(2)).gamma
    assert g[1] == 1.0 and g[3] == 1.0  # GAS at k_min and n_min
