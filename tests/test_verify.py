"""The checks that do not trust the optimiser: re-simulation against an independent integrator."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from legmodel.model.params import ProblemSettings
from legmodel.model.tasks import short_tasks
from legmodel.ocp.collocation import quadratic_inputs
from legmodel.ocp.problem import StageProblem
from legmodel.ocp.verify import SUB, resimulate, segment_flow
from legmodel.solve.stages import actuator_guess, rigid_guess


@pytest.fixture(scope="module")
def solved():
    settings = ProblemSettings(segments=12, T_max=9.0)
    rigid = StageProblem("rigid", 0, short_tasks(), settings=settings)
    r = rigid.solve(rigid_guess(rigid))
    fixed = StageProblem("fixed", 0, short_tasks(), settings=settings)
    sol = fixed.solve(actuator_guess(rigid, r.solution, fixed, np.zeros(0))).solution
    return fixed, sol


def test_segment_flow_agrees_with_scipy(solved):
    """CVODES through the quadratic inputs against scipy's LSODA on the same right-hand side."""
    problem, sol = solved
    sys_, k = problem.system, 5
    t = problem.time_grid(sol.T)
    h, n_s = t[k + 1] - t[k], sys_.n_s

    def rhs(tau, x):
        u = quadratic_inputs(sol.U[:, k], sol.UC[:, k], sol.U[:, k + 1], tau / h)
        return np.concatenate([x[n_s:], np.asarray(sys_.acceleration(x[:n_s], x[n_s:], u, [])).ravel()])

    x0 = np.concatenate([sol.S[:, k], sol.V[:, k]])
    ref = solve_ivp(rhs, (0, h), x0, method="LSODA", rtol=1e-10, atol=1e-11, t_eval=h * np.arange(1, SUB + 1) / SUB).y
    p = np.concatenate([[h], sol.U[:, k], sol.UC[:, k], sol.U[:, k + 1]])
    got = np.array(segment_flow(sys_)(x0=x0, p=p)["xf"])
    np.testing.assert_allclose(got, ref, atol=1e-7)


def test_resimulation_detects_controls_that_do_not_match(solved):
    problem, sol = solved
    good = resimulate(problem, sol)
    assert good["segment_max_q_error_rad"] < 1e-3
    bad = sol.copy()
    bad.U[1, 6] += 20.0  # N m on the knee SEA motor at one knot: the trajectory no longer follows
    assert resimulate(problem, bad)["segment_max_q_error_rad"] > 10 * good["segment_max_q_error_rad"]
