"""How far tasks stretch a muscle, and what a biarticular spring moves between the joints."""

import numpy as np
import pytest
import xarray as xr

from legmodel.model.params import ActuatorParams
from legmodel.model.tasks import load_tasks
from legmodel.studies import mechanism as M


def test_our_squats_keep_gas_at_its_length_and_the_designed_ones_stretch_it():
    paper = M.stretch(load_tasks("paper"), "GAS")
    squats = np.asarray(load_tasks("paper").waypoints)[:, 1] > 0.25  # the knee well flexed
    assert np.all(np.abs(paper[squats]) < 0.005)  # within 5 mm of its upright length
    assert np.all(M.stretch(load_tasks("paper"), "VAS")[squats] > 0.02)  # a one-joint muscle is stretched
    designed = M.stretch(load_tasks(M.DESIGNED), "GAS")[:-1]
    assert np.all(designed > 0.008)
    r = ActuatorParams().radius("GAS")
    t1, t2 = load_tasks(M.DESIGNED).waypoints[1]
    assert designed[1] == pytest.approx(r[0] * t1 + r[1] * t2, abs=1e-12)  # GAS spans no hip: theta3 drops out


def _swing(knee_factor: float) -> xr.Dataset:
    """A GAS spring held at a constant stretch while the ankle and knee swing together."""
    t = np.linspace(0, 2 * np.pi, 801)
    r = np.array(ActuatorParams().radius("GAS"))
    q = np.column_stack([-0.3 * np.sin(t), knee_factor * 0.3 * np.sin(t), 0 * t])
    qd = np.gradient(q, t, axis=0)
    p = 0.01 - q @ r  # the motor keeps Delta = 1 cm
    return xr.Dataset({"q": (("time", "joint"), q), "qd": (("time", "joint"), qd),
                       "p": (("time", "actuator"), p[:, None]), "k": (("actuator",), [1000.0]),
                       "r": (("actuator", "joint"), r[None, :]), "T_task": (("task_index",), [t[-1]])},
                      coords={"time": t, "actuator": ["GAS"]})


def test_a_spring_at_constant_force_moves_energy_between_the_joints_it_spans():
    ds = _swing(knee_factor=1.0)
    t, P = M.joint_powers(ds, "GAS")
    force = 1000.0 * 0.01
    r = ActuatorParams().radius("GAS")
    np.testing.assert_allclose(P[0], -r[0] * force * ds.qd.values[:, 0], atol=1e-12)
    assert np.all(P[0] * P[1] <= 1e-12)  # ankle and knee powers always of opposite sign: pure transfer
    moved = M.transfer(ds, "GAS")
    assert moved["peak spring force [N]"] == pytest.approx(force)
    # the smaller side, |r_knee| F |qd_knee|, integrated over the swing
    expect = np.trapezoid(np.abs(r[1] * force * ds.qd.values[:, 1]), t)
    assert moved["to the ankle [J]"] + moved["to the knee [J]"] == pytest.approx(expect, rel=1e-3)
