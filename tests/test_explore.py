"""The explore page's tables and sentences, from a hand-made sweep."""

from legmodel.explore import BARELY, influence, step_table
from legmodel.params import ActuatorParams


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
    assert "(the paper's)" in html and "+20\u00a0%" in html and "-10\u00a0%" in html
    assert "VAS\u00a05e3,\u00a06.3e5\u00a0(n\u00a0max)" in html and "GAS\u00a01,\u00a06.3e5\u00a0(off)" in html
    own = step_table(SWEEP, "w_time", {"2": ActuatorParams(n_max=1e6)})  # the flags follow each configuration's bounds
    assert "VAS\u00a05e3,\u00a06.3e5<" in own and "(n\u00a0max)" not in own


def test_the_sentence_says_whether_a_weight_matters():
    assert "it moves the result" in influence(SWEEP, "w_time") and "20 %" in influence(SWEEP, "w_time")
    assert BARELY > 2e-4 and "barely matters" in influence(SWEEP, "w_zmp")
