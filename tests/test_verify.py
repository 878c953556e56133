"""The checks that do not trust the optimiser: re-simulation against an independent integrator; one
solve verified as the record the studies store."""

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from legmodel.model.params import ProblemSettings
from legmodel.model.tasks import short_tasks
from legmodel.ocp.collocation import quadratic_inputs
from legmodel.ocp.problem import StageProblem
from legmodel.ocp.verify import SUB, VerifiedSolve, failures, resimulate, segment_flow, verified_solve
from legmodel.solve.stages import actuator_guess, rigid_guess


@pytest.fixture(scope="module")
def solved():
    settings = ProblemSettings(segments=12, T_max=9.0)
    rigid = StageProblem("rigid", 0, short_tasks(), settings=settings)
    r = rigid.solve(rigid_guess(rigid))
    fixed = StageProblem("fixed", 0, short_tasks(), settings=settings)
    return fixed, fixed.solve(actuator_guess(rigid, r.solution, fixed, np.zeros(0)))


def test_segment_flow_agrees_with_scipy(solved):
    """CVODES through the quadratic inputs against scipy's LSODA on the same right-hand side."""
    problem, sol = solved[0], solved[1].solution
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
    problem, sol = solved[0], solved[1].solution
    good = resimulate(problem, sol)
    assert good["segment_max_q_error_rad"] < 1e-3
    bad = sol.copy()
    bad.U[1, 6] += 20.0  # N m on the knee SEA motor at one knot: the trajectory no longer follows
    assert resimulate(problem, bad)["segment_max_q_error_rad"] > 10 * good["segment_max_q_error_rad"]


#: Two records as the quick book's study files hold them: holds.json's config 2 with the holds (E_holds)
#: and radii.json's config 2 with Table II's radii (start_s and radii, which the studies add).
RECORDS = """[
{"status": "Solve_Succeeded",
 "converged": true,
 "passed": true,
 "failed_checks": [],
 "violations": {},
 "objective": 8.091805915143485,
 "E_total": 4.146774822442477,
 "E_SEA": 4.012939002475296,
 "E_MA": 0.13383581996718172,
 "T_total": 5.164339974019546,
 "iterations": 31,
 "wall_s": 0.7273397310000291,
 "build_s": 0.24748459700003878,
 "k": {"VAS": 5922.886912430519, "GAS": 99999.91499868006},
 "n": {"VAS": 629999.537017864, "GAS": 1242.4807482480562},
 "E_holds": 1.169647364470216},
{"status": "Solve_Succeeded",
 "converged": true,
 "passed": true,
 "failed_checks": [],
 "violations": {},
 "objective": 4.503979429126253,
 "E_total": 2.479256994316987,
 "E_SEA": 2.3289468457312936,
 "E_MA": 0.15031014858569333,
 "T_total": 2.7652917986123065,
 "iterations": 31,
 "wall_s": 0.783103452999967,
 "build_s": 0.011782498000002306,
 "k": {"VAS": 6041.561691254012, "GAS": 98765.67885709024},
 "n": {"VAS": 619620.8112799103, "GAS": 1173.6381807948521},
 "start_s": 0.7562220590000379,
 "radii": {"VAS": [0.0, 0.075, 0.0], "GAS": [-0.075, -0.035, 0.0]}}
]"""


def test_a_study_record_reads_back_key_for_key():
    for d in json.loads(RECORDS):
        rec = VerifiedSolve.from_dict(d)
        assert rec.to_dict() == d and json.dumps(rec.to_dict()) == json.dumps(d)  # the order too: the same file
    assert rec.radii["GAS"] == [-0.075, -0.035, 0.0] and rec.E_holds is None and rec.failed_checks == ()
    with pytest.raises(ValueError, match=r"unknown keys \['T_max'\]"):
        VerifiedSolve.from_dict({**d, "T_max": 9.0})


def test_a_verified_solve_is_the_studies_record_and_says_what_failed(solved):
    problem, r = solved
    rec = verified_solve(problem, r, [])
    d = rec.to_dict()
    assert list(d) == ["status", "converged", "passed", "failed_checks", "violations", "objective", "E_total",
                       "E_SEA", "E_MA", "T_total", "iterations", "wall_s", "build_s", "k", "n"]  # no holds: no E_holds
    assert d["failed_checks"] == [] and d["k"] == {} and VerifiedSolve.from_dict(d) == rec
    assert rec.converged and rec.E_total == pytest.approx(rec.E_SEA + rec.E_MA) and failures(rec, "fixed") == []
    bad = VerifiedSolve.from_dict({**d, "status": "Maximum_Iterations_Exceeded", "converged": False, "passed": False,
                                   "failed_checks": ["zmp_m", "boundary"], "violations": {"zmp_m": 0.0123,
                                                                                          "boundary": None}})
    assert failures(bad, "held") == ["held not converged (Maximum_Iterations_Exceeded)", "held zmp_m 0.012",
                                     "held boundary"]
