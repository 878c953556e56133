"""The baseline fitted to the paper's: the fit's bounds, its start and its iteration (on an analytic
stand-in for the searches, whose answer is known), and what it says."""

import math

import pytest

from legmodel.model.spec import RunSpec
from legmodel.model.tasks import TaskError
from legmodel.studies import calibration as C
from legmodel.studies import sensitivity as S


def _analytic(changes: dict) -> dict:
    """E and T of a made-up baseline: energy grows with depth (faster than log-linear, so the fit
    must iterate), time with a smaller time weight."""
    d, w = changes.get("depth", 1.0), changes.get("w_time", 1.0)
    return {"changes": changes, "E_total": 400.0 * math.exp(1.8 * (d - 1) + 2.0 * (d - 1) ** 2) * w**-0.01,
            "T_total": 6.0 * w**-0.25 * (1 + 0.2 * (d - 1)), "objective": 0.0, "converged": True, "verified": True,
            "failed_checks": [], "status": "Solve_Succeeded", "wall_s": 0.0}


def _map(size: int = 3) -> dict:
    grid = {n: S.axis(n, size) for n in C.FIT}
    points = [_analytic({})] + [_analytic({u.name: v}) for u in S.UNKNOWNS for _, v in u.values
                                if u.name in C.FIT]
    cells = [_analytic({"depth": a, "w_time": b}) for a in grid["depth"] for b in grid["w_time"]
             if a != 1.0 and b != 1.0]
    return {"key": "k", "pair": list(C.FIT), "grid": grid, "points": points, "map": cells}


def test_the_depth_bound_is_the_deepest_valid_reconstruction():
    spec = RunSpec(0, "paper")
    bound = C.depth_bound(spec)
    assert 1.25 < bound < 1.4
    S.apply(spec, "depth", bound)
    with pytest.raises(TaskError):
        S.apply(spec, "depth", bound + 0.01)


def test_the_start_solves_the_maps_log_linear_fit():
    x, J = C.start_from_map(_map(), (600.0, 9.0))
    assert J[0, 0] == pytest.approx(1.8, rel=0.1) and J[1, 1] == pytest.approx(-0.25, rel=0.05)
    e = _analytic({"depth": x[0], "w_time": math.exp(x[1])})
    assert e["E_total"] == pytest.approx(600, rel=0.1) and e["T_total"] == pytest.approx(9.0, rel=0.05)


def test_the_fit_reaches_a_reachable_target_and_says_so(monkeypatch, tmp_path):
    monkeypatch.setattr(S, "point_job", lambda job: _analytic(job["changes"]))
    cal = C.calibrate(RunSpec(0, "paper"), _map(), tmp_path / "c.json", target=(700.0, 11.0), progress=None)
    assert cal["within"] <= C.TARGET_WITHIN and 2 <= len(cal["evaluations"]) <= C.MAX_EVALS + 1  # it iterated
    assert "meets the target" in C.verdict(cal)


def test_a_target_beyond_the_depth_bound_stops_there_and_is_reported_missed(monkeypatch, tmp_path):
    monkeypatch.setattr(S, "point_job", lambda job: _analytic(job["changes"]))
    cal = C.calibrate(RunSpec(0, "paper"), _map(), tmp_path / "c.json", target=(4000.0, 8.0), progress=None)
    assert cal["best"]["changes"]["depth"] == pytest.approx(cal["depth_bound"])
    assert cal["within"] > C.TARGET_WITHIN
    said = C.verdict(cal)
    assert "misses the 10 % target" in said and "joint limit" in said
    rows = C.evaluations(cal)
    assert len(rows) == len(cal["evaluations"]) and rows[0]["converged"] == "✓"


def test_searches_at_the_time_bound_are_said_to_stop_there_not_to_prefer_speed(monkeypatch, tmp_path):
    """A motion that ends at T_max is stopped by the bound: the verdict says so, and only then."""
    def capped(job):
        p = _analytic(job["changes"])
        p["T_total"] = min(p["T_total"], 9.0)  # the bound of a build whose T_max is 9 s
        return p

    monkeypatch.setattr(S, "point_job", capped)
    spec = RunSpec(0, "paper").override({"settings.T_max": 9.0})
    cal = C.calibrate(spec, _map(), tmp_path / "c.json", target=(700.0, 30.0), progress=None)
    said = C.verdict(cal)
    assert cal["T_max"] == 9.0 and "the bound T_max of eq. (42)" in said and "almost free" not in said
    assert "does not slow" not in said
    cal["T_max"] = 60.0  # the same searches under a bound far away: now the motion itself stays fast
    said = C.verdict(cal)
    assert "the bound T_max of eq. (42)" not in said and "does not slow to 30 s" in said


def test_an_unverified_evaluation_is_never_the_answer(monkeypatch, tmp_path):
    def flaky(job):
        p = _analytic(job["changes"])
        if job["changes"]["depth"] > 1.1:  # the deep ones fail a check
            p.update(verified=False, failed_checks=["zmp_m"])
        return p

    monkeypatch.setattr(S, "point_job", flaky)
    cal = C.calibrate(RunSpec(0, "paper"), _map(), tmp_path / "c.json", target=(700.0, 11.0), progress=None)
    assert cal["best_good"] and cal["best"]["changes"]["depth"] <= 1.1
    assert "meets the target" not in C.verdict(cal)


def test_a_map_over_another_pair_is_refused():
    m = _map()
    m["pair"] = ["depth", "friction"]
    with pytest.raises(ValueError, match="needs a map over"):
        C.start_from_map(m, (1.0, 1.0))


def _with_sum_point(m: dict) -> dict:
    p = _analytic({"path_cost": "sum"})
    p.update(objective=16030.0, T_total=30.0)  # a summed path cost of 16000 leaves time nearly free
    return {**m, "points": m["points"] + [p]}


def test_the_probes_of_the_summed_cost_span_depth_and_the_time_weight_where_time_matters():
    spec = RunSpec(0, "paper")
    probes = C.probe_design(_with_sum_point(_map()), "sum", 1.3, (1096.0, 12.33))
    assert len(probes) == C.PROBES and all(p["path_cost"] == "sum" for p in probes)
    w_ref = 16000.0 / 12.33  # the time cost at the paper's T_total equals the path cost
    assert sorted({p["w_time"] for p in probes}) == pytest.approx([w_ref, 4 * w_ref], rel=1e-4)
    assert sorted({p["depth"] for p in probes}) == [1.0, 1.24]
    S.apply(spec, "depth", 1.24)  # every probe is a valid reconstruction


def test_the_fit_under_the_summed_cost_starts_from_its_probes_and_holds_the_reading(monkeypatch, tmp_path):
    seen = []

    def job(j):
        seen.append(j["changes"])
        return _analytic(j["changes"])

    monkeypatch.setattr(S, "point_job", job)
    monkeypatch.setattr(S, "point_job", job)
    cal = C.calibrate(RunSpec(0, "paper"), _with_sum_point(_map()), tmp_path / "c.json", target=(700.0, 2.0),
                      progress=None, reading="sum")
    assert len(cal["probes"]) == C.PROBES and cal["reading"] == "sum" and cal["fixed"] == {"path_cost": "sum"}
    assert all(c["path_cost"] == "sum" for c in seen) and len(seen) == C.PROBES + len(cal["evaluations"])
    assert cal["within"] <= C.TARGET_WITHIN and "meets the target" in C.verdict(cal)


def test_an_unknown_reading_is_refused_before_any_search(tmp_path):
    with pytest.raises(ValueError, match="choose one of integral, sum"):
        C.calibrate(RunSpec(0, "paper"), _map(), tmp_path / "c.json", reading="mean")


def test_probes_that_fail_give_a_record_without_a_fit_not_an_error(monkeypatch, tmp_path):
    def failing(job):
        return {**_analytic(job["changes"]), "verified": False, "failed_checks": ["joint_limits_rad"]}

    monkeypatch.setattr(S, "point_job", failing)
    cal = C.calibrate(RunSpec(0, "paper"), _with_sum_point(_map()), tmp_path / "c.json", target=(700.0, 2.0),
                      progress=None, reading="sum")
    assert cal["evaluations"] == [] and len(cal["probes"]) == C.PROBES and not cal["best_good"]
    assert "No evaluation converged and passed every check" in C.verdict(cal)
