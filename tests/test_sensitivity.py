"""The baseline's sensitivity to the paper's unknowns: each reading applied, the map assembled."""

import dataclasses

import numpy as np
import pytest

from legmodel.model.configurations import configuration
from legmodel.model.params import ProblemSettings
from legmodel.model.spec import RunSpec, Strategy
from legmodel.model.tasks import TaskError
from legmodel.studies import sensitivity as S


@pytest.fixture
def spec():
    return RunSpec(0, "paper")


def test_loss_read_literally_makes_the_coefficient_the_torque_constant(spec):
    literal = S.apply(spec, "loss", "literal").config.params
    for m in (literal.sea_motor, literal.ma_motor):
        assert m.loss_coefficient == pytest.approx(m.torque_constant)
    hot = S.apply(spec, "resistance", 1.5).config.params
    assert hot.ma_motor.resistance == pytest.approx(1.5 * spec.config.params.ma_motor.resistance)


def test_depth_scales_every_waypoint_and_keeps_the_last_upright(spec):
    deep = S.apply(spec, "depth", 1.25).tasks.as_array()
    np.testing.assert_allclose(deep, 1.25 * spec.tasks.as_array())
    assert tuple(deep[-1]) == (0.0, 0.0)
    with pytest.raises(TaskError, match="joint limits"):  # the deepest squat passes the ankle's limit
        S.apply(spec, "depth", 1.4)


def test_squats_and_order_rearrange_the_waypoints(spec):
    w = spec.tasks.as_array()[1:-1]
    deepest, nxt = np.argsort(-w[:, 1])[:2]
    more = S.apply(spec, "squats", "more").tasks.as_array()[1:-1]
    fewer = S.apply(spec, "squats", "fewer").tasks.as_array()[1:-1]
    assert more[nxt, 1] == pytest.approx(w[deepest, 1]) and more[deepest, 1] == w[deepest, 1]
    assert fewer[deepest, 1] == pytest.approx(w[nxt, 1]) and fewer.max() <= w.max()
    rev = S.apply(spec, "order", "reversed").tasks.as_array()[1:-1]
    np.testing.assert_allclose(rev, w[::-1])
    srt = S.apply(spec, "order", "sorted").tasks.as_array()[1:-1]
    assert np.all(np.diff(srt[:, 1]) >= 0) and sorted(map(tuple, srt)) == sorted(map(tuple, w))


def test_model_and_cost_readings_change_what_they_name(spec):
    assert S.apply(spec, "J4", 0.25).leg.J4 == 0.25
    rods = spec.leg
    assert S.apply(spec, "links", 2.0).leg.J2 == pytest.approx(2 * rods.m2 * rods.l2**2 / 12)
    assert S.apply(spec, "friction", 1e-2).config.params.d_m == 1e-2
    assert S.apply(spec, "w_time", 4.0).weights.w_time == 4.0
    assert S.apply(spec, "eps_power", 0.3).weights.eps_power == 0.3
    assert S.apply(spec, "zmp", "multibody").method.zmp == "multibody"
    assert S.apply(spec, "zmp_box", [-0.1, 0.4]).settings.zmp_bounds == (-0.1, 0.4)
    with pytest.raises(ValueError, match="unknown 'mass'; choose one of loss, resistance, depth"):
        S.unknown("mass")
    with pytest.raises(ValueError, match="unknown 'mass'"):
        S.apply(spec, "mass", 1.0)


@pytest.mark.parametrize("size", [2, 3, 4, 5])
def test_every_unknown_has_alternatives_and_the_map_axes_hold_ours_and_them(size):
    for u in S.UNKNOWNS:
        assert 1 <= len(u.values) <= 2 and u.why
        if u.scale is not None:
            values = S.axis(u.name, size)
            assert u.ours_value in values and all(v in values for _, v in u.values), (u.name, values)
            assert values == sorted(values) and len(values) >= size


def _fake(changes: dict, E: float, T: float, converged: bool = True, verified: bool = True) -> dict:
    return {"changes": changes, "E_total": E, "T_total": T, "objective": E + T, "converged": converged,
            "verified": verified, "failed_checks": [] if verified else ["zmp_m"], "status": "Solve_Succeeded"}


def test_the_map_takes_the_strongest_on_energy_then_the_strongest_on_time():
    points = [_fake({}, 100, 5), _fake({"depth": 1.25}, 200, 6), _fake({"order": "sorted"}, 400, 5),
              _fake({"w_time": 0.25}, 100, 9), _fake({"friction": 1e-2}, 1000, 50, converged=False),
              _fake({"J4": 0.25}, 101, 5), _fake({"resistance": 1.5}, 150, 5.5),
              _fake({"links": 2.0}, 900, 40, verified=False)]
    assert S.strongest(points) == ["depth", "w_time"]  # not the rearrangement, the unconverged or the unverified


def test_the_grid_takes_its_cells_from_the_map_or_the_single_readings():
    a, b = S.axis("depth", 3), S.axis("w_time", 3)
    points = [_fake({}, 100, 5), _fake({"depth": 0.75}, 50, 4), _fake({"depth": 1.25}, 200, 6),
              _fake({"w_time": 0.25}, 100, 9), _fake({"w_time": 4.0}, 101, 3)]
    cells = [_fake({"depth": x, "w_time": y}, 1000 * x + y, x * y) for x in a for y in b
             if x != 1.0 and y != 1.0]
    data = {"pair": ["depth", "w_time"], "grid": {"depth": a, "w_time": b}, "points": points, "map": cells}
    E = S.grid_values(data, "E_total")
    assert E.shape == (3, 3) and E[1, 1] == 100 and E[0, 1] == 50 and E[1, 0] == 100 and E[2, 2] == 1000 * 1.25 + 4


def test_findings_rest_on_good_points_only():
    points = [_fake({}, 100, 5), _fake({"depth": 1.25}, 170, 5.7), _fake({"w_time": 0.25}, 100, 6.5),
              _fake({"friction": 1e-2}, 900, 30, verified=False)]
    data = {"points": points, "map": [], "pair": [], "segments": 10, "paper": [1096.0, 12.33],
            "unknowns": [dataclasses.asdict(u) for u in S.UNKNOWNS]}
    said = S.findings(data)
    assert "depth of the reconstructed squats set to “every waypoint x 1.25” (x 1.70)" in said["single"]
    assert "beyond x 1.30 of ours" in said["single"] and "friction" not in said["single"]
    assert "1 of 4 searches did not converge or failed a check" in said["failed"]
    slow = {**data, "points": points + [_fake({"path_cost": "sum"}, 130, 30)]}
    said = S.findings(slow)
    assert "only the path cost of eq. (24) set to “summed over the collocation points” (x 6.00) takes as long" \
        in said["single"]


@pytest.mark.parametrize("paper", [True, False])
def test_the_tornado_caption_names_what_the_tornado_draws(paper):
    import matplotlib

    matplotlib.use("Agg")
    from legmodel.report.plots_fidelity import plot_tornado, tornado_caption

    points = [_fake({}, 100, 5), _fake({"depth": 1.25}, 170, 5.7), _fake({"w_time": 0.25}, 100, 6.5),
              _fake({"friction": 1e-2}, 900, 30, verified=False), _fake({"J4": 0.25}, 90, 5, converged=False)]
    data = {"points": points, "paper": [1096.0, 12.33], "unknowns": [dataclasses.asdict(u) for u in S.UNKNOWNS]}
    fig = plot_tornado(data, paper=paper)
    said = tornado_caption(data, paper)
    lines = [ln for ax in fig.axes for ln in ax.lines if ln.get_color() == "magenta" and ln.get_linestyle() == "--"]
    assert bool(lines) is paper and ("magenta" in said) is paper
    for ln, ax in zip(lines, fig.axes, strict=False):  # the paper's line lies on the axes that name it
        lo, hi = ax.get_xlim()
        assert lo <= ln.get_xdata()[0] <= hi
    hatches = [b.get_hatch() for ax in fig.axes for b in ax.patches if b.get_hatch()]
    assert set(hatches) == {"//", "xx"} and "1 did not converge (hatched)" in said
    assert "1 converged and failed a check of the verification (cross-hatched)" in said
    good_only = {**data, "points": points[:3]}
    assert "hollow" not in tornado_caption(good_only, paper)
    import matplotlib.pyplot as plt

    plt.close(fig)


@pytest.mark.slow
def test_a_small_map_solves_each_reading_and_is_cached(tmp_path, monkeypatch):
    keep = tuple(u for u in S.UNKNOWNS if u.name in ("depth", "w_time", "order"))
    monkeypatch.setattr(S, "UNKNOWNS", keep)
    spec = RunSpec(0, "short", settings=ProblemSettings(segments=6, T_max=9.0), strategy=Strategy(starts=1))
    data = S.sensitivity_map(spec, tmp_path / "s.json", segments=4, size=2, progress=None)
    assert len(data["points"]) == 1 + 6 and data["pair"] == ["depth", "w_time"]
    assert len(data["map"]) == 4  # the 3 x 3 grid (ends and ours) less ours and the four single readings
    assert all(p["converged"] and p["verified"] for p in data["points"] + data["map"])
    ours = data["points"][0]
    w = next(p for p in data["points"] if p["changes"] == {"w_time": 0.25})
    assert w["T_total"] > ours["T_total"]  # time is cheaper: the motion slows down
    assert S.grid_values(data, "E_total").shape == (3, 3)
    said = S.findings(data)
    assert "E_total spans" in said["map"] and "nearest the paper" in said["map"] and not said["failed"]
    assert "nearest the paper" not in S.findings(data, paper=False)["map"]
    again = S.sensitivity_map(spec, tmp_path / "s.json", segments=4, size=2, progress=None)
    assert again["wall_s"] == data["wall_s"]  # read back, not solved again


def test_the_map_runs_the_baseline_whatever_configuration_it_is_given():
    base = S.baseline_spec(RunSpec(2, "short"), 5)
    assert base.config == configuration(0) and base.strategy.mesh == (5,) and base.settings.segments == 5
    assert dataclasses.asdict(base.weights) == dataclasses.asdict(RunSpec(2, "short").weights)
