import numpy as np
import pytest

import legmodel as lm
from legmodel.model.actuators import (
    actuator_acceleration,
    actuator_torque,
    electrical_power,
    elongation,
    muscle,
    sea,
)
from legmodel.model.params import MA_MOTOR, SEA_MOTOR

# design.md section 1: what a positive pull (Delta > 0) does to each joint.
# +1: positive torque (ankle: resists forward shank tilt / plantar-flexes; knee: flexes;
# hip: extends), -1: negative torque (knee: extends; hip: flexes), 0: not spanned.
SIGNS = {
    "SOL": (+1, 0, 0),
    "VAS": (0, -1, 0),
    "GMAX": (0, 0, +1),
    "GAS": (+1, +1, 0),
    "RF": (0, -1, -1),
    "HAM": (0, +1, +1),
}


@pytest.mark.parametrize("name", list(SIGNS))
def test_muscle_sign_table(name):
    a = muscle(name)
    tau = actuator_torque(a.r, 1000.0, 0.01)
    assert tuple(int(np.sign(t)) for t in tau) == SIGNS[name]
    # a pose that moves against the torque direction stretches the spring (r . dq > 0)
    dq = -np.sign(tau) * 0.1
    assert elongation(0.0, dq, a.r) > 0 or not any(tau)


def test_muscle_roles_in_words():
    assert "knee" in muscle("VAS").role and "extends" in muscle("VAS").role
    assert muscle("GAS").biarticular and not muscle("SOL").biarticular
    with pytest.raises(ValueError, match="valid muscles are"):
        muscle("BICEPS")


def test_sea_equations_8_9():
    a = sea(1)
    assert a.r == (0.0, -1.0, 0.0)
    p, q, k = 0.3, np.array([0.1, 0.2, -0.4]), 1000.0
    delta = elongation(p, q, a.r)
    assert delta == pytest.approx(p - q[1])  # eq. (8)
    assert actuator_torque(a.r, k, delta) == pytest.approx([0.0, k * (p - q[1]), 0.0])  # eq. (9)


def test_mono_and_bi_equations_10_11():
    q = np.array([-0.2, 0.5, -0.3])
    k, p = 2e4, 0.04
    sol = muscle("SOL")
    r1 = sol.r[0]
    assert actuator_torque(sol.r, k, elongation(p, q, sol.r)) == pytest.approx(
        [-r1 * k * (p + r1 * q[0]), 0.0, 0.0])  # eq. (10)
    gas = muscle("GAS")
    ri, rj = gas.r[0], gas.r[1]
    d = p + ri * q[0] + rj * q[1]
    assert actuator_torque(gas.r, k, elongation(p, q, gas.r)) == pytest.approx(
        [-ri * k * d, -rj * k * d, 0.0])  # eq. (11)


def test_system_sums_torques_eq_12():
    sys2 = lm.get_system(2)
    gamma = sys2.design_vector({"VAS": 5000.0, "GAS": 2e4}, {"VAS": 1e5, "GAS": 9e3})
    s = np.array([-0.2, 0.5, -0.3, 0.01, -0.02, 0.03, 0.05, 0.06])
    tau_each = np.array(sys2.torques(s, gamma))
    k, _ = sys2.full_design(gamma)
    for i, a in enumerate(sys2.actuators):
        delta = elongation(s[3 + i], s[:3], a.r)
        np.testing.assert_allclose(tau_each[:, i], actuator_torque(a.r, k[i], delta), rtol=1e-12)


def test_actuator_dynamics_eq_4_at_rest():
    # a spring stretched by Delta is held at rest exactly by n tau_m = k Delta
    k, n, delta = 2e4, 9e3, 0.02
    tau_m = k * delta / n
    assert actuator_acceleration(tau_m, 0.0, delta, k, n, MA_MOTOR.inertia, 1e-3) == pytest.approx(0.0, abs=1e-9)
    assert actuator_acceleration(0.0, 0.0, delta, k, n, MA_MOTOR.inertia, 1e-3) < 0


@pytest.mark.parametrize("motor", [SEA_MOTOR, MA_MOTOR])
def test_holding_torque_draws_copper_loss(motor):
    tau = 0.7
    expected = motor.resistance / motor.torque_constant**2 * tau**2
    assert electrical_power(tau, 0.0, 25.0, motor) == pytest.approx(expected, rel=1e-14)
    assert electrical_power(-tau, 0.0, 25.0, motor) == pytest.approx(expected, rel=1e-14)


def test_system_power_at_zero_speed():
    sys0 = lm.get_system(0)
    u = np.array([0.5, -1.0, 2.0])
    power = np.array(sys0.power(np.zeros(6), np.zeros(6), u, [])).ravel()
    np.testing.assert_allclose(power, SEA_MOTOR.loss_coefficient * u**2, rtol=1e-14)


@pytest.mark.parametrize("n", [1.0, 25.0, 6.3e5])
def test_force_residual_vanishes_at_the_explicit_acceleration(n):
    from legmodel.model.actuators import actuator_acceleration, actuator_force_residual

    args = (0.3, 0.02, 0.01, 5000.0, n, 4.09e-7, 1e-3)  # tau_m, pd, Delta, k, n, I_m, d_m
    pdd = actuator_acceleration(*args)
    assert abs(actuator_force_residual(pdd, *args)) < 1e-9 * max(1.0, n * 0.3, 5000.0 * 0.01)
    assert actuator_force_residual(pdd + 1.0, *args) == pytest.approx(n**2 * 4.09e-7)  # slope n^2 I_m


def test_is_sea_tells_the_seas_by_name():
    import numpy as np

    from legmodel.model.actuators import is_sea
    from legmodel.model.configurations import configuration

    names = configuration(3).names
    assert [n for n in names if not is_sea(n)] == list(configuration(3).muscles)
    assert is_sea(np.array(["SEA2"])[0]) and not is_sea("GAS")  # a result file's names are numpy strings
