"""Candidate definitions of Table IV's mean power, against hand-computed answers."""

import numpy as np
import pytest
import xarray as xr

from legmodel.studies import power_mean as pm


def _dataset(T_task, power, points_per_task=5, ma=0.5):
    """Two actuators (SEA1, VAS), VAS at ``ma`` times SEA1's power ``power(t)``; knots and midpoints
    as a result file has them (a task owns its closing knot)."""
    t, task, knot = [0.0], [0], [1]
    t0 = 0.0
    for j, T in enumerate(T_task):
        for i in range(1, 2 * points_per_task + 1):
            t.append(t0 + T * i / (2 * points_per_task))
            task.append(j)
            knot.append(1 - i % 2)
        t0 += T
    P = np.array([power(x) for x in t], float)
    power = np.stack([P, ma * P], axis=1)
    return xr.Dataset({"power": (("time", "actuator"), power), "task": ("time", np.array(task)),
                       "knot": ("time", np.array(knot, np.int8)), "T_task": ("task_index", np.array(T_task, float))},
                      coords={"time": np.array(t), "actuator": ["SEA1", "VAS"]},
                      attrs={"weights": '{"eps_power": 1.0}'})


def test_constant_power_gives_one_mean_for_every_averaging():
    c = pm.candidates(_dataset([1.0, 3.0], lambda t: 10.0))
    for name in ("E / T", "mean of the tasks' means", "mean over the points", "mean over the knots",
                 "mean while drawing", "P+ of the summed power"):
        assert c[name] == pytest.approx(15.0), name


def test_short_tasks_weigh_more_when_tasks_count_once():
    ds = _dataset([1.0, 3.0], lambda t: t)  # P = t: the tasks' means 0.5 and 2.5 W
    c = pm.candidates(ds, "SEA")
    assert c["E / T"] == pytest.approx((0.5 * 1 + 2.5 * 3) / 4)
    assert c["mean of the tasks' means"] == pytest.approx((0.5 + 2.5) / 2)
    assert c["mean over the knots"] < c["E / T"]
    assert pm.candidates(ds, "MA")["E / T"] == pytest.approx(0.5 * 2.0)


def test_negative_power_counts_as_zero_and_drawing_time_is_where_it_is_positive():
    ds = _dataset([1.0, 1.0], lambda t: 1.0 - t, points_per_task=20)  # draws in task 1, recovers in task 2
    c = pm.candidates(ds)
    assert c["E / T"] == pytest.approx(1.5 * 0.5 / 2, rel=1e-3)
    assert c["P+ of the summed power"] == pytest.approx(c["E / T"], rel=1e-3)
    assert c["mean while drawing"] == pytest.approx(0.75 / (1 - 0.1 / 1.5), rel=0.03)  # above 0.1 W until t = 0.93


def test_the_paper_row_is_table_iv_and_the_errors_follow():
    ratios = pm.paper_ratios()
    assert ratios["0"] == pytest.approx(138.3 / (1096 / 12.33))
    table = pm.ratio_table({"0": _dataset([1.0, 3.0], lambda t: t)})
    assert table.loc["E / T", "config 0"] == 1.0
    assert table.loc["E / T", "largest error [%]"] == pytest.approx(100 * (1 - 1 / ratios["0"]))
    assert table.loc["the paper's P_mean", "config 0"] == pytest.approx(ratios["0"])
    assert pm.verdict(table).startswith("No candidate reproduces the paper's ratios within 10 %")
    table.loc["mean of the tasks' means", "largest error [%]"] = 4.0
    assert pm.verdict(table).startswith("'mean of the tasks' means' reproduces the paper's ratios within 4 %")


def test_a_shared_supply_recovers_what_another_actuator_returns():
    ds = _dataset([1.0], lambda t: 2.0, ma=-0.5)  # SEA1 draws 2 W while VAS returns 1 W
    c = pm.candidates(ds)
    assert c["E / T"] == pytest.approx(2.0) and c["P+ of the summed power"] == pytest.approx(1.0)
    smooth = 0.5 * 2.0 * (1 + np.tanh(2.0)) + 0.5 * -1.0 * (1 + np.tanh(-1.0))
    assert c["the cost's smoothed P+"] == pytest.approx(smooth)
    with pytest.raises(ValueError, match="choose SEA, MA or total"):
        pm.candidates(ds, "motor")


def test_the_papers_sea_and_ma_means_add_up_to_its_total_as_the_chapter_says():
    from legmodel.model.paper import TABLE_IV

    for c in (1, 2, 3, 4):
        assert TABLE_IV["P_mean_SEA"][c] + TABLE_IV["P_mean_MA"][c] == pytest.approx(TABLE_IV["P_mean_total"][c])
    assert TABLE_IV["P_mean_total"][0] != pytest.approx(TABLE_IV["E_total"][0] / TABLE_IV["T_total"][0], rel=0.1)
