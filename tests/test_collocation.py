import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from legmodel.ocp.collocation import HermiteSimpson, Trapezoidal, integrate, scheme

SCHEMES = [HermiteSimpson, Trapezoidal]


def quartic(t):
    c = np.array([0.3, -1.2, 0.7, 2.0, -0.5])  # s = sum c_i t^i
    s = sum(ci * t**i for i, ci in enumerate(c))
    v = sum(i * ci * t ** (i - 1) for i, ci in enumerate(c) if i)
    a = sum(i * (i - 1) * ci * t ** (i - 2) for i, ci in enumerate(c) if i > 1)
    return s, v, a


def test_hermite_simpson_exact_on_quartic():
    t0, h = 0.4, 0.7
    s0, v0, a0 = quartic(t0)
    s1, v1, a1 = quartic(t0 + h)
    sm, vm, am = quartic(t0 + h / 2)
    sc, vc = HermiteSimpson.midpoint_state(h, s0, v0, a0, s1, v1, a1)
    assert sc == pytest.approx(sm, abs=1e-13)
    assert vc == pytest.approx(vm, abs=1e-13)
    ds, dv = HermiteSimpson.defects(h, s0, v0, a0, s1, v1, a1, am)
    assert abs(ds) < 1e-13
    assert abs(dv) < 1e-13
    for sigma in (0.1, 0.37, 0.8):
        s, v, a = HermiteSimpson.dense(h, s0, v0, a0, s1, v1, a1, am, sigma)
        np.testing.assert_allclose([s, v, a], quartic(t0 + sigma * h), atol=1e-12)


def test_trapezoidal_not_exact_on_quartic():
    s0, v0, a0 = quartic(0.0)
    s1, v1, a1 = quartic(0.7)
    ds, dv = Trapezoidal.defects(0.7, s0, v0, a0, s1, v1, a1)
    assert abs(ds) + abs(dv) > 1e-3


@pytest.mark.parametrize("method", SCHEMES)
def test_quadrature_matches_rule(method):
    # Simpson integrates cubics exactly, the trapezoid only lines
    h = 0.5
    f = lambda t: 1 + 2 * t - t**2 + 3 * t**3  # noqa: E731
    exact = h + h**2 - h**3 / 3 + 3 * h**4 / 4
    approx = method.quadrature(h, f(0), f(h), f(h / 2))
    if method is HermiteSimpson:
        assert approx == pytest.approx(exact, rel=1e-14)
    else:
        assert approx != pytest.approx(exact, rel=1e-3)


def pendulum():
    s, v, u, g = ca.SX.sym("s"), ca.SX.sym("v"), ca.SX.sym("u"), ca.SX.sym("g", 0)
    return ca.Function("acc", [s, v, u, g], [-9.81 * ca.sin(s) - 0.1 * v + u])


@pytest.mark.parametrize(("method", "order"), [(HermiteSimpson, 4), (Trapezoidal, 2)])
def test_convergence_order_on_pendulum(method, order):
    acc = pendulum()
    u = lambda t: np.array([0.5 * np.sin(2 * t)])  # noqa: E731
    duration, s0, v0 = 2.0, np.array([1.0]), np.array([0.0])
    ref = solve_ivp(lambda t, x: [x[1], float(acc(x[0], x[1], u(t), []))], (0, duration), [1.0, 0.0],
                    method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
    errors = []
    for n in (10, 20, 40, 80):
        s, v = integrate(method, acc, s0, v0, u, duration, n)
        errors.append(np.hypot(s[0] - ref[0], v[0] - ref[1]))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert rates[-1] == pytest.approx(order, abs=0.3)


def test_unknown_scheme():
    with pytest.raises(ValueError, match="hermite-simpson"):
        scheme("euler")
