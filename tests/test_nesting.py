"""Which configuration contains which: a result embedded in another and the nesting certificate."""

import numpy as np
import pytest

from legmodel.model.configurations import configuration
from legmodel.model.design import Design
from legmodel.model.params import ActuatorParams, ProblemSettings
from legmodel.model.spec import RunSpec
from legmodel.model.tasks import short_tasks
from legmodel.ocp.nesting import NESTING_RTOL, certificate, maps_into, used_muscles, violations
from legmodel.search import embed_solution
from legmodel.solve.stages import stage_problem


def entry(c, objective, k):
    return {"objective": objective, "k": k, "config": configuration(c).to_dict()}


def paper_like():
    """Configs 0-2 as the paper-size runs ended: SOL and GAS switched off, VAS on."""
    return {"0": entry(0, 469.6, {}), "1": entry(1, 44.07, {"SOL": 1.0, "VAS": 5852.0}),
            "2": entry(2, 49.09, {"VAS": 5535.0, "GAS": 1.7})}


def test_used_muscles_are_those_above_k_min():
    assert used_muscles(configuration(2), {"VAS": 5535.0, "GAS": 1.7}) == {"VAS"}
    assert used_muscles(configuration(3), {"GAS": 2e4, "RF": 9.0, "GMAX": 11.0}) == {"GAS", "GMAX"}


def test_maps_into_needs_every_used_muscle_and_the_same_machine():
    assert maps_into(0, set(), 4)  # the baseline is a point of every configuration
    assert maps_into(2, {"VAS"}, 1) and not maps_into(2, {"VAS", "GAS"}, 1)
    assert maps_into(4, {"RF"}, 3) and not maps_into(3, {"RF", "GMAX"}, 4)
    assert not maps_into(2, {"VAS"}, 2)  # not onto itself
    stiffer = configuration(1, ActuatorParams(sea_k=800.0))
    assert not maps_into(2, {"VAS"}, stiffer)  # other SEAs: another machine
    wider = configuration({"name": "wide-vas", "muscles": {"VAS": [0, 0.09, 0]}})
    assert not maps_into(2, {"VAS"}, wider) and maps_into(2, set(), wider)


def test_certificate_fails_when_a_result_is_made_worse():
    entries = paper_like()
    pairs = {(p["from"], p["to"]) for p in certificate(entries)}
    assert pairs == {("0", "1"), ("0", "2"), ("1", "2"), ("2", "1")}
    assert [(v["from"], v["to"]) for v in violations(entries)] == [("1", "2")]  # 49.09 > 44.07
    entries["2"]["objective"] = 44.07 * (1 + 0.5 * NESTING_RTOL)  # within the certificate's slack
    assert violations(entries) == []
    entries["2"]["objective"] = 44.07 * (1 + 2 * NESTING_RTOL)
    assert len(violations(entries)) == 1
    entries["2"]["objective"] = 470.0  # worse than the baseline too
    assert {(v["from"], v["to"]) for v in violations(entries)} == {("0", "2"), ("1", "2")}


@pytest.fixture(scope="module")
def baseline():
    spec = RunSpec(0, short_tasks(), settings=ProblemSettings(segments=4, T_max=9.0))
    from legmodel.search import FixedJob, JobContext, fixed_job, rigid_job

    r = fixed_job(FixedJob(JobContext(spec), rigid_job(spec))).last
    assert r.success
    return spec, r


@pytest.mark.parametrize("target", [1, 2, 4])
def test_a_transferred_result_is_a_feasible_point_with_the_same_objective(baseline, target):
    """Config 0's result, every muscle entering switched off, is a point of the target."""
    spec0, r0 = baseline
    p0 = stage_problem(spec0, "fixed", 4, gamma_fixed=np.zeros(0))
    spec = spec0.replace(config=configuration(target))
    p = stage_problem(spec, "codesign", 4)
    guess = embed_solution(p0, r0.solution, spec.config)
    x = p.pack(guess)
    g, _ = p.nlp.jac_g(x, p.parameters())
    g = np.array(g).ravel()
    # dynamics, eq. (44), ZMP, waypoints; the muscle rows keep ~1e-6 from the mean midpoint torque
    assert np.max(np.maximum(p.nlp.lbg - g, g - p.nlp.ubg)) < 1e-5
    f = float(p.nlp.objective(x, p.parameters()))
    # above by the smoothed positive power of the idle entering motors (eps_power / 2 each), within the slack
    assert r0.objective <= f <= r0.objective * (1 + NESTING_RTOL)
    assert all(k == spec.config.params.k_min for k in Design.of(spec.config, guess.gamma).k)
