"""The explore page's tables and sentences, from a hand-made sweep."""

import pytest

from legmodel.model.params import ActuatorParams
from legmodel.report.explore import BARELY, influence, step_table


def _point(config: str, weight: str, value: float, e: float, k: dict | None = None) -> dict:
    p = {"config": config, "weight": weight, "value": value, "converged": True, "E_total": e, "T_total": 10.0}
    if k:
        p.update(k=k, n={m: 6.3e5 for m in k})
    return p


SWEEP = {"base_weights": {"w_time": 1.0, "w_zmp": 1.0},
         "points": [_point("0", "w_time", v, e) for v, e in ((0.5, 90.0), (1.0, 100.0), (2.0, 120.0))]
         + [_point("2", "w_time", v, 10.0, {"VAS": 5e3, "GAS": 1.0}) for v in (0.5, 1.0, 2.0)]
         + [_point("0", "w_zmp", v, 100.0 * (1 + 1e-4 * v)) for v in (0.5, 1.0, 2.0)]}


def test_every_step_lists_energy_time_change_and_design():
    html = step_table(SWEEP, "w_time")
    assert html.count("<tr>") == 1 + 3 * 2  # the head, then one row per step and configuration
    assert "(the paper's weight)" in html and "+20\u00a0%" in html and "-10\u00a0%" in html
    assert "VAS\u00a05e3,\u00a06.3e5\u00a0(n\u00a0max)" in html and "GAS\u00a01,\u00a06.3e5\u00a0(off)" in html
    own = step_table(SWEEP, "w_time", {"2": ActuatorParams(n_max=1e6)})  # the flags follow each configuration's bounds
    assert "VAS\u00a05e3,\u00a06.3e5<" in own and "(n\u00a0max)" not in own


def test_the_sentence_says_whether_a_weight_matters():
    assert "it moves the result" in influence(SWEEP, "w_time") and "20 %" in influence(SWEEP, "w_time")
    assert BARELY > 2e-4 and "barely matters" in influence(SWEEP, "w_zmp")


def test_the_slider_figure_stacks_its_panels_and_shows_each_change_in_per_cent():
    from legmodel.report.explore import slider_figure

    pts = [{**p, "t": [0.0, 1.0], "q": [[0, 0, 0], [0, 0.5, 0]]} for p in SWEEP["points"] if p["weight"] == "w_time"]
    fig = slider_figure({**SWEEP, "points": pts, "segments": 10}, "w_time")
    assert fig.layout.yaxis.domain[0] > fig.layout.yaxis2.domain[1]  # the bars above the knee angles
    assert fig.layout.legend.y >= 1.0  # the legend above the panels, over no data
    assert fig.layout.yaxis.type != "log" and "[%]" in fig.layout.yaxis.title.text
    step = {s.label: s.args[0] for s in fig.layout.sliders[0].steps}
    assert list(step["2"]["y"][0]) == pytest.approx([20.0, 0.0])  # config 0 and config 2
    assert list(step["0.5"]["y"][0]) == pytest.approx([-10.0, 0.0])
    assert step["2"]["text"][0] == ["120 J", "10 J"]  # each bar still says its energy
    lo, hi = fig.layout.yaxis.range
    assert lo < -10 and hi > 20  # every change on the axis


def test_two_pages_ending_apart_on_one_problem_are_called_two_local_optima():
    from legmodel.report.explore import other_optimum

    sweep = {"segments": 10, "points": [
        {"config": "0", "weight": "w_time", "value": 0.25, "converged": True, "T_total": 2.23, "E_total": 51.5,
         "objective": 52.0},
        {"config": "0", "weight": "w_time", "value": 4.0, "converged": True, "T_total": 1.44, "E_total": 52.5}]}
    sens = {"segments": 10, "points": [
        {"changes": {}, "converged": True, "T_total": 1.9, "E_total": 50.0, "objective": 54.0},
        {"changes": {"w_time": 0.25}, "converged": True, "verified": True, "T_total": 4.09, "E_total": 51.4,
         "objective": 51.0},
        {"changes": {"w_time": 4.0}, "converged": True, "verified": True, "T_total": 1.441, "E_total": 52.5,
         "objective": 59.0}]}
    said = other_optimum(sweep, sens)
    assert "At w_time = 0.25" in said and "two local optima" in said and "4.09 s" in said
    assert "the fidelity chapter's is the better one: objective 51 against this slider's 52" in said
    assert "w_time = 4" not in said  # the two agree there
    assert other_optimum(sweep, {**sens, "segments": 50}) == ""  # another mesh: not the same problem
    assert other_optimum(sweep, None) == ""
