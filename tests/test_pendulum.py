"""The teaching chapter's pendulum: the known answers its exercises state."""

import numpy as np
import pytest

from legmodel.book import check_parameters
from legmodel.course.pendulum import Pendulum, resonant_k, solve
from legmodel.model.params import ParameterError


def test_the_co_designed_spring_is_the_resonant_one_and_makes_the_swing_free():
    p = Pendulum()
    free, none = solve(p), solve(p, k_fixed=0.0)
    assert free["status"] == "Solve_Succeeded"
    assert free["k"] == pytest.approx(resonant_k(p), rel=0.02)  # exercise 1: within 2 % at A = 0.3 rad
    assert free["k"] > resonant_k(p)  # sin(theta) < theta: a softer pendulum needs a stiffer spring
    assert free["cost"] < 1e-8 * none["cost"]
    small = Pendulum(A=0.05)
    assert solve(small)["k"] == pytest.approx(resonant_k(small), rel=1e-3)  # the gap closes for small swings


def test_a_slow_swing_has_three_basins_and_the_best_swings_three_times():
    slow = Pendulum(T=1.0)  # exercise 2
    assert resonant_k(slow) < 0
    at_zero, three, at_max = (solve(slow, k0=k0) for k0 in (0.0, 25.0, 45.0))
    assert at_zero["k"] == pytest.approx(0.0, abs=1e-6) and at_zero["cost"] > 0.1
    assert three["k"] == pytest.approx(resonant_k(slow, swings=3), rel=0.02) and three["cost"] < 1e-8
    assert at_max["k"] == pytest.approx(slow.k_max, rel=1e-6) and at_max["cost"] > 1.0
    assert all(r["status"] == "Solve_Succeeded" for r in (at_zero, three, at_max))


def test_hermite_simpson_is_fourth_order():
    c = {n: solve(Pendulum(N=n), k_fixed=5.0)["cost"] for n in (10, 20, 160)}  # exercise 3
    order = np.log2(abs(c[10] - c[160]) / abs(c[20] - c[160]))
    assert 3.5 < order < 4.5


def test_bad_pendulum_parameters_are_refused_in_one_line():
    with pytest.raises(ParameterError, match="Pendulum.T"):
        Pendulum(T=0.0)
    with pytest.raises(ParameterError, match="Pendulum.N"):
        check_parameters("pendulum", {"pendulum_segments": 1})
    with pytest.raises(ParameterError, match="unknown parameter"):
        check_parameters("pendulum", {"configs": [0]})


def test_the_free_swing_takes_half_a_period_and_the_resonant_spring_makes_it_t():
    from legmodel.course.pendulum import animation, free_swing

    small = Pendulum(A=0.01)
    assert free_swing(small)["half_period"] == pytest.approx(np.pi * np.sqrt(small.l / small.g), rel=1e-4)
    assert free_swing(small, k=resonant_k(small))["half_period"] == pytest.approx(small.T, rel=1e-4)
    p = Pendulum()
    fig = animation(p, {"a": solve(p, k_fixed=0.0)}, frames=5)
    assert len(fig.frames) == 5 and fig.layout.updatemenus[0].buttons[0].label == "Play"
