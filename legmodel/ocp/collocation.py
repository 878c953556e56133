"""Direct collocation schemes for second-order systems s'' = a(s, s', u) (Section III-C).

A scheme is a small object with a fixed interface; the problem builder never asks which one it
holds, so schemes swap with one argument:

- ``has_midpoint``: whether each segment carries a midpoint with its own control;
- ``midpoint_state(h, s0, v0, a0, s1, v1, a1)``: the midpoint (s_c, v_c) implied by the knots;
- ``defects(h, s0, v0, a0, s1, v1, a1, ac)``: the residuals that must vanish;
- ``quadrature(h, L0, L1, Lc)``: the integral of a path cost over the segment;
- ``dense(h, s0, v0, a0, s1, v1, a1, ac, sigma)``: the interpolant at sigma in [0, 1].

Everything is plain arithmetic, so it works on numbers, numpy arrays (one column per segment)
and CasADi symbols alike.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

__all__ = ["HermiteSimpson", "Trapezoidal", "scheme", "step", "integrate", "convergence_study", "quadratic_inputs"]


class HermiteSimpson:
    """Second-order Hermite-Simpson of Moreno-Martin, Ros and Celaya (RSS 2022), design.md section 5.

    The acceleration is quadratic on each segment through a0, a_c, a1, so s is quartic and the
    scheme is exact for quartic-in-time trajectories and fourth-order accurate.
    """

    name = "hermite-simpson"
    has_midpoint = True
    #: Simpson's weights of a knot (towards each of its segments) and of the midpoint, per unit h
    knot_weight, mid_weight = 1.0 / 6.0, 4.0 / 6.0

    @staticmethod
    def midpoint_state(h: Any, s0: Any, v0: Any, a0: Any, s1: Any, v1: Any, a1: Any) -> tuple[Any, Any]:
        v_c = (v0 + v1) / 2 + h / 8 * (a0 - a1)
        s_c = s0 + h / 32 * (13 * v0 + 3 * v1) + h**2 / 192 * (11 * a0 - 5 * a1)
        return s_c, v_c

    @staticmethod
    def defects(h: Any, s0: Any, v0: Any, a0: Any, s1: Any, v1: Any, a1: Any, ac: Any) -> tuple[Any, Any]:
        dv = v1 - v0 - h / 6 * (a0 + 4 * ac + a1)
        ds = s1 - s0 - h * v0 - h**2 / 6 * (a0 + 2 * ac)
        return ds, dv

    @staticmethod
    def quadrature(h: Any, L0: Any, L1: Any, Lc: Any = None) -> Any:
        return h / 6 * (L0 + 4 * Lc + L1)  # Simpson

    @staticmethod
    def dense(h: Any, s0: Any, v0: Any, a0: Any, s1: Any, v1: Any, a1: Any, ac: Any, sigma: float) -> tuple:
        """(s, v, a) at t = sigma h from the quadratic acceleration through (a0, ac, a1)."""
        t = sigma
        # Lagrange basis on (0, 1/2, 1) and its first and second antiderivatives
        l0, lc, l1 = 2 * (t - 0.5) * (t - 1), -4 * t * (t - 1), 2 * t * (t - 0.5)
        i0 = 2 * t**3 / 3 - 1.5 * t**2 + t
        ic = -4 * t**3 / 3 + 2 * t**2
        i1 = 2 * t**3 / 3 - 0.5 * t**2
        j0 = t**4 / 6 - t**3 / 2 + t**2 / 2
        jc = -t**4 / 3 + 2 * t**3 / 3
        j1 = t**4 / 6 - t**3 / 6
        a = l0 * a0 + lc * ac + l1 * a1
        v = v0 + h * (i0 * a0 + ic * ac + i1 * a1)
        s = s0 + h * t * v0 + h**2 * (j0 * a0 + jc * ac + j1 * a1)
        return s, v, a


class Trapezoidal:
    """Trapezoidal collocation on the first-order form (Kelly 2017), for comparison.

    Linear acceleration, quadratic velocity; second-order accurate.
    """

    name = "trapezoidal"
    has_midpoint = False
    knot_weight, mid_weight = 0.5, 0.0

    @staticmethod
    def midpoint_state(h: Any, s0: Any, v0: Any, a0: Any, s1: Any, v1: Any, a1: Any) -> tuple[Any, Any]:
        return (s0 + s1) / 2 + h / 8 * (v0 - v1), (v0 + v1) / 2

    @staticmethod
    def defects(h: Any, s0: Any, v0: Any, a0: Any, s1: Any, v1: Any, a1: Any, ac: Any = None) -> tuple[Any, Any]:
        return s1 - s0 - h / 2 * (v0 + v1), v1 - v0 - h / 2 * (a0 + a1)

    @staticmethod
    def quadrature(h: Any, L0: Any, L1: Any, Lc: Any = None) -> Any:
        return h / 2 * (L0 + L1)

    @staticmethod
    def dense(h: Any, s0: Any, v0: Any, a0: Any, s1: Any, v1: Any, a1: Any, ac: Any, sigma: float) -> tuple:
        t = sigma
        a = (1 - t) * a0 + t * a1
        v = v0 + h * (t * a0 + t**2 / 2 * (a1 - a0))
        s = s0 + h * (t * v0 + t**2 / 2 * (v1 - v0))
        return s, v, a


SCHEMES = {"hermite-simpson": HermiteSimpson, "trapezoidal": Trapezoidal}


def scheme(name: str) -> type[HermiteSimpson] | type[Trapezoidal]:
    """A collocation scheme by name."""
    try:
        return SCHEMES[name]
    except KeyError:
        raise ValueError(f"unknown collocation scheme {name!r}; choose from {', '.join(SCHEMES)}") from None


def quadratic_inputs(u0: Any, uc: Any, u1: Any, sigma: Any) -> Any:
    """Inputs between collocation points: the quadratic through knot, midpoint and knot (sigma in [0, 1])."""
    l0, lc, l1 = 2 * (sigma - 0.5) * (sigma - 1), -4 * sigma * (sigma - 1), 2 * sigma * (sigma - 0.5)
    return l0 * u0 + lc * uc + l1 * u1


def step(method: Any, acceleration: ca.Function, h: float, s0: np.ndarray, v0: np.ndarray,
         u0: np.ndarray, uc: np.ndarray, u1: np.ndarray, gamma: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """Solve one segment's defects for the end state: the scheme used as an implicit integrator."""
    n = s0.size
    gamma = np.zeros(acceleration.size1_in(3)) if gamma is None else gamma
    x1 = ca.SX.sym("x1", 2 * n)
    s1, v1 = x1[:n], x1[n:]
    a0 = acceleration(s0, v0, u0, gamma)
    a1 = acceleration(s1, v1, u1, gamma)
    ac = None
    if method.has_midpoint:
        sc, vc = method.midpoint_state(h, s0, v0, a0, s1, v1, a1)
        ac = acceleration(sc, vc, uc, gamma)
    ds, dv = method.defects(h, s0, v0, a0, s1, v1, a1, ac)
    solver = ca.rootfinder("segment", "newton", ca.Function("r", [x1], [ca.vertcat(ds, dv)]),
                           {"abstol": 1e-14, "max_iter": 50})
    # explicit Euler-like predictor as the starting point
    guess = np.concatenate([s0 + h * v0, v0 + h * np.array(a0).ravel()])
    x = np.array(solver(guess)).ravel()
    return x[:n], x[n:]


def integrate(method: Any, acceleration: ca.Function, s0: np.ndarray, v0: np.ndarray,
              inputs: Any, duration: float, segments: int,
              gamma: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """March the scheme over ``segments`` equal steps; returns the final (s, v).

    Used to measure the order of accuracy against a tight reference (the book's convergence plot).
    """
    h = duration / segments
    s, v = np.asarray(s0, float), np.asarray(v0, float)
    for k in range(segments):
        t0 = k * h
        s, v = step(method, acceleration, h, s, v, inputs(t0), inputs(t0 + h / 2), inputs(t0 + h), gamma)
    return s, v


def convergence_study(segments: tuple[int, ...] = (5, 10, 20, 40, 80), duration: float = 2.0) -> dict:
    """Both schemes used as integrators on a damped, driven pendulum against a tight reference.

    Returns the step sizes h, the final-state errors per scheme and the order measured on the
    two finest meshes.
    """
    from scipy.integrate import solve_ivp

    s, v, u, g = ca.SX.sym("s"), ca.SX.sym("v"), ca.SX.sym("u"), ca.SX.sym("g", 0)
    acc = ca.Function("pendulum", [s, v, u, g], [-9.81 * ca.sin(s) - 0.1 * v + u])

    def drive(t: float) -> np.ndarray:
        return np.array([0.5 * np.sin(2 * t)])

    ref = solve_ivp(lambda t, x: [x[1], float(acc(x[0], x[1], drive(t), []))], (0, duration), [1.0, 0.0],
                    method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
    errors, orders = {}, {}
    for method in (HermiteSimpson, Trapezoidal):
        err = []
        for n in segments:
            sf, vf = integrate(method, acc, np.array([1.0]), np.array([0.0]), drive, duration, n)
            err.append(float(np.hypot(sf[0] - ref[0], vf[0] - ref[1])))
        errors[method.name] = np.array(err)
        orders[method.name] = float(np.log2(err[-2] / err[-1]))
    return {"h": duration / np.array(segments), "errors": errors, "orders": orders}
