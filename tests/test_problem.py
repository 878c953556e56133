"""The transcription against known answers, and the stage problems on small cases."""

import math

import casadi as ca
import numpy as np
import pytest

from legmodel.model.params import Method, ProblemSettings, Weights
from legmodel.model.tasks import TaskError, load_tasks, short_tasks
from legmodel.ocp.collocation import HermiteSimpson, Trapezoidal
from legmodel.ocp.problem import SolveError, StageProblem


@pytest.mark.parametrize("method", [HermiteSimpson, Trapezoidal])
def test_double_integrator_minimum_effort(method):
    """min int u^2, q: 0 -> 1 at rest in 1 s; the optimum u = 6 - 12 t, q = 3t^2 - 2t^3, cost 12."""
    N, h = 5, 0.2
    S, V, U = ca.MX.sym("S", 1, N + 1), ca.MX.sym("V", 1, N + 1), ca.MX.sym("U", 1, N + 1)
    UC = ca.MX.sym("UC", 1, N)
    A = U  # s'' = u
    g, cost = [], 0
    for k in range(N):
        args = (h, S[k], V[k], A[k], S[k + 1], V[k + 1], A[k + 1])
        ds, dv = method.defects(*args, UC[k])
        g += [ds, dv]
        cost += method.quadrature(h, U[k] ** 2, U[k + 1] ** 2, UC[k] ** 2)
    g += [S[0], V[0], S[N] - 1, V[N]]
    x = ca.veccat(S, V, U, UC)
    solver = ca.nlpsol("di", "ipopt", {"x": x, "f": cost, "g": ca.vertcat(*g)},
                       {"ipopt": {"print_level": 0, "sb": "yes"}, "print_time": False})
    sol = solver(x0=0, lbg=0, ubg=0)
    assert solver.stats()["return_status"] == "Solve_Succeeded"
    u = np.array(sol["x"][2 * (N + 1): 3 * (N + 1)]).ravel()
    t = np.linspace(0, 1, N + 1)
    if method is HermiteSimpson:  # exact: the optimum is cubic in time
        np.testing.assert_allclose(u, 6 - 12 * t, atol=1e-6)
        assert float(sol["f"]) == pytest.approx(12.0, rel=1e-8)
    else:  # second order: near, not exact (13.89 at five segments)
        assert 12.5 < float(sol["f"]) < 14.5


def test_unknown_configuration_refused_before_solve():
    with pytest.raises(ValueError, match="valid configurations"):
        StageProblem("fixed", 9, short_tasks())


def test_small_t_max_refused():
    with pytest.raises(SolveError, match="infeasible request: T_max"):
        StageProblem("rigid", 0, short_tasks(), settings=ProblemSettings(T_max=0.2))


def test_fixed_stage_needs_design():
    with pytest.raises(SolveError, match="needs 4 design values"):
        StageProblem("fixed", 2, short_tasks())


def test_codesign_of_config_0_refused():
    with pytest.raises(SolveError, match="nothing to co-design"):
        StageProblem("codesign", 0, short_tasks())


@pytest.mark.parametrize(
    ("waypoints", "words"),
    [
        ([[-1.5, 0.5], [0, 0]], ["waypoint 1", "theta1", "joint limits"]),
        ([[-0.3, 3.5], [0, 0]], ["waypoint 1", "theta2"]),
        ([[-0.3, 0.6], [0.1, 0.1]], ["last waypoint", "upright"]),
        ([[-1.0, 0.0], [0, 0]], ["waypoint 1", "cannot be held statically"]),
    ],
)
def test_invalid_task_sequences_name_waypoint_and_limit(waypoints, words):
    with pytest.raises(TaskError) as err:
        load_tasks(waypoints)
    for w in words:
        assert w in str(err.value)


def test_packaged_sequences():
    paper = load_tasks("paper")
    assert paper.n_tasks == 10
    assert paper.waypoints[-1] == (0.0, 0.0)
    assert load_tasks("short").n_tasks == 3


def test_pack_unpack_roundtrip():
    from legmodel.solve.stages import rigid_guess

    p = StageProblem("rigid", 0, short_tasks(), settings=ProblemSettings(segments=4, T_max=9.0))
    g = rigid_guess(p)
    back = p.unpack(p.pack(g))
    np.testing.assert_allclose(back.S, g.S, atol=1e-12)
    np.testing.assert_allclose(back.U, g.U, atol=1e-12)
    np.testing.assert_allclose(back.T, g.T)


def test_points_are_the_solutions_own():
    """A separated-form solution is reported with its own accelerations and midpoints."""
    from legmodel.solve.stages import rigid_guess

    p = StageProblem("rigid", 0, short_tasks(), settings=ProblemSettings(segments=4, T_max=9.0))
    sol = p.solve(rigid_guess(p)).solution
    assert sol.A is not None and sol.mid is not None
    own = sol.A.copy()
    sol.A[:, 1] += 1.0  # any value: the point of the check is where points() reads it from
    pts = p.points(sol)
    np.testing.assert_array_equal(pts["a"][:, 0::2], sol.A)
    np.testing.assert_array_equal(pts["s"][:, 1::2], sol.mid[0])
    np.testing.assert_array_equal(pts["a"][:, 1::2], sol.mid[2])
    sol.A = None  # without them (compressed form, a guess) they come from the explicit dynamics
    explicit = p.points(sol)
    np.testing.assert_allclose(explicit["a"][:, 2], own[:, 1], atol=1e-5)


def test_held_muscles_are_fixed_and_the_rest_free():
    settings = ProblemSettings(segments=4, T_max=9.0)
    p = StageProblem("codesign", 2, short_tasks(), settings=settings, held={"GAS": (1.5, 2.0)})
    lb, ub = (p.layout.unpack(b)["log_gamma"] for b in (p.lbx, p.ubx))
    gas, m = p.config.muscles.index("GAS"), 2
    np.testing.assert_allclose(lb[gas], np.log10(1.5))
    np.testing.assert_allclose(ub[m + gas], np.log10(2.0))
    np.testing.assert_array_equal(lb[gas], ub[gas])
    vas = p.config.muscles.index("VAS")
    assert np.all(lb[vas] < ub[vas]) and np.all(lb[m + vas] < ub[m + vas])


@pytest.mark.parametrize(("stage", "held", "message"), [
    ("codesign", {"HAM": (1.0, 1.0)}, "has no muscle HAM"),
    ("rigid", {"GAS": (1.0, 1.0)}, "only a codesign stage"),
])
def test_held_muscles_refused_where_they_make_no_sense(stage, held, message):
    with pytest.raises(SolveError, match=message):
        StageProblem(stage, 2, short_tasks(), held=held)


def test_holding_shares_the_built_problem_and_changes_only_bounds():
    settings = ProblemSettings(segments=4, T_max=9.0)
    p = StageProblem("codesign", 2, short_tasks(), settings=settings, held={"GAS": (1.5, 2.0)})
    free = p.holding({})
    assert free.held == {} and p.held == {"GAS": (1.5, 2.0)}
    assert free.nlp is p.nlp
    lb_free, lb_held = (q.layout.unpack(q.lbx)["log_gamma"] for q in (free, p))
    assert np.all(lb_free <= lb_held) and np.any(lb_free < lb_held)
    with pytest.raises(SolveError, match="has no muscle"):
        p.holding({"SOL": (1.0, 1.0)})


def test_slack_hull_is_the_bernstein_form():
    """Inner Bernstein coefficients of 1, sigma and sigma^4 (degree 4): known in closed form."""
    from legmodel.ocp.path import SLACK_SAMPLES, slack_hull

    s = SLACK_SAMPLES
    np.testing.assert_allclose(slack_hull(list(np.ones(5))), [1, 1, 1], atol=1e-12)
    np.testing.assert_allclose(slack_hull(list(s)), [0.25, 0.5, 0.75], atol=1e-12)
    np.testing.assert_allclose(slack_hull(list(s**4)), [0, 0, 0], atol=1e-12)
    # the quartic with samples (0, 1, 0, 0, 0): nonnegative at every sample, negative on (1/2, 3/4)
    fine = np.linspace(0, 1, 401)
    lagrange = np.prod([(fine - x) / (0.25 - x) for x in (0.0, 0.5, 0.75, 1.0)], axis=0)
    assert lagrange.min() < -0.1 and min(slack_hull([0.0, 1.0, 0.0, 0.0, 0.0])) < 0
    # and the other way: nonnegative inner coefficients and knots, nonnegative quartic
    rng = np.random.default_rng(0)
    basis = np.array([[math.comb(4, j) * x**j * (1 - x) ** (4 - j) for j in range(5)] for x in fine])
    for _ in range(200):
        b = rng.uniform(-0.2, 1.0, 5)
        values = basis @ b
        samples = list(basis[::100] @ b)
        if min(b) >= 0:
            assert values.min() >= -1e-12
        np.testing.assert_allclose(slack_hull(samples), b[1:-1], atol=1e-10)


@pytest.mark.parametrize("formulation", ["separated", "compressed"])
def test_muscle_slack_rows_at_knots_midpoints_and_between(formulation):
    """Eq. (44) rows: every knot, midpoint and inner Bernstein coefficient, per muscle (both transcriptions)."""
    from legmodel.model.params import Method
    from legmodel.ocp.path import SLACK_HULL, SLACK_HULL_M

    p = StageProblem("fixed", 2, short_tasks(), settings=ProblemSettings(segments=4, T_max=9.0),
                     gamma_fixed=np.array([1e4, 1e4, 10.0, 10.0]), method=Method(formulation=formulation))
    lbg, ubg = p.nlp.lbg, p.nlp.ubg
    at_points, between = (np.sum(np.isinf(ubg) & cond) for cond in (lbg == 0.0, lbg < 0.0))
    assert at_points == len(p.config.muscles) * ((p.K + 1) + p.K)
    assert between == len(p.config.muscles) * len(SLACK_HULL) * p.K
    assert np.all(lbg[np.isinf(ubg) & (lbg < 0.0)] == -SLACK_HULL_M / 0.01)


def test_muscle_slack_between_points_is_what_the_rows_see():
    """A dip of the interpolant below slack that knots and midpoint cannot see violates a row."""
    p = StageProblem("fixed", 2, short_tasks(), settings=ProblemSettings(segments=4, T_max=9.0),
                     gamma_fixed=np.array([1e4, 1e4, 10.0, 10.0]))
    g = lambda x: ca.Function("g", [p.nlp.x, p.nlp.p], [p.nlp.g])(x, p.parameters())  # noqa: E731
    lbg, ubg = p.nlp.lbg, p.nlp.ubg
    values = p.layout.unpack(np.zeros(p.layout.size))
    values["h"][:] = 0.2
    slack = np.isinf(ubg)  # eq. (44) rows: only they have no upper bound
    assert np.all(np.array(g(p.layout.pack(values))).ravel()[slack] >= lbg[slack])  # all at slack, exactly
    first_ma = 3 + [a.kind for a in p.system.actuators].index("MA")  # its motor coordinate in the state
    values["AC"][first_ma, 2] = -50.0  # the midpoint acceleration: knots and midpoint stay at slack
    dipped = np.array(g(p.layout.pack(values))).ravel()
    violated = slack & (dipped < lbg - 1e-9)
    assert 1 <= np.sum(violated) <= 3  # rows of that segment ...
    assert np.all(lbg[violated] < 0.0)  # ... between the points, not at them


def test_a_summed_path_cost_counts_every_point_once_whatever_the_durations():
    """Eq. (24) as a sum: at a pose held still with constant torques the path cost is nearly one value
    L at every point, so the integral is about L T_total and the sum (50 / N) (2K + 1) L; the sum
    does not change when the same points take twice as long, the integral doubles."""
    import dataclasses

    from legmodel.model.params import Method, Weights
    from legmodel.ocp.layout import Guess
    from legmodel.solve.stages import rigid_guess

    st = ProblemSettings(segments=4, T_max=18.0)
    path = {}
    for cost in ("integral", "sum"):
        p = StageProblem("rigid", 0, short_tasks(), settings=st, weights=Weights(w_time=0.0),
                         method=Method(path_cost=cost))
        g = rigid_guess(p)
        K = g.S.shape[1] - 1
        pose = np.repeat(g.S[:, st.segments:st.segments + 1], K + 1, axis=1)  # the first waypoint, inside the limits
        zero = 0 * pose[:, :K]
        still = Guess(T=np.ones(3), S=pose, V=np.zeros_like(g.V), U=np.full_like(g.U, 3.0),
                      UC=np.full_like(g.UC, 3.0), A=np.zeros_like(pose), mid=(pose[:, :K], zero, zero))
        path[cost] = [float(p.nlp.objective(p.pack(dataclasses.replace(still, T=f * still.T)), p.parameters()))
                      for f in (1.0, 2.0)]
    T = 3.0
    assert path["integral"][1] == pytest.approx(2 * path["integral"][0], rel=1e-12)
    assert path["sum"][1] == pytest.approx(path["sum"][0], rel=1e-12)
    assert path["sum"][0] == pytest.approx(50 / st.segments * (2 * K + 1) * path["integral"][0] / T, rel=1e-5)


@pytest.mark.slow
def test_periodic_pretension_frees_the_muscles_ends_but_keeps_them_equal():
    from legmodel.model.spec import RunSpec, Strategy
    from legmodel.ocp import ipopt
    from legmodel.ocp.verify import verify
    from legmodel.search import run_pipeline

    settings = ProblemSettings(segments=6, T_max=9.0)
    base = run_pipeline(RunSpec(2, short_tasks(), settings=settings, strategy=Strategy(mesh=(6,), starts=1)),
                        progress=None).final
    assert StageProblem("codesign", 2, short_tasks(), settings=settings).periodic_rows == []
    p = StageProblem("codesign", 2, short_tasks(), settings=settings, method=Method(pretension="periodic"))
    muscles = [3 + i for i, a in enumerate(p.system.actuators) if a.kind == "MA"]
    assert p.periodic_rows == muscles and len(muscles) == 2
    r = p.solve(base.solution, options=ipopt.warm(settings))
    assert r.success
    S, V = r.solution.S, r.solution.V
    np.testing.assert_allclose(S[muscles, 0], S[muscles, -1], atol=1e-8)  # free, but equal at both ends
    others = [j for j in range(S.shape[0]) if j not in muscles]
    assert np.abs(S[others][:, [0, -1]]).max() < 1e-9 and np.abs(V[:, [0, -1]]).max() < 1e-9  # at rest, as before
    assert r.objective <= base.objective * (1 + 1e-6)  # zero pretension is one of its points
    checks = verify(p, r.solution)
    assert checks["constraints"]["boundary"] < 1e-6 and "boundary" not in checks["failed_checks"]


def test_the_weights_are_read_by_name_from_the_nlp_parameters():
    from legmodel.ocp import cost

    w = Weights(w_power=2.0, w_time=3.0, w_zmp=5.0, beta_zmp=50.0)
    p = cost.parameters(0.5, w, [7.0, 8.0])
    assert p.size == cost.n_parameters(2) and p[0] == 0.5
    assert cost.named(cost.weights_in(p)) == {name: getattr(w, name) for name in cost.WEIGHTS}
    assert cost.fixed_design(p).tolist() == [7.0, 8.0]
    assert cost.shaping(w) == Weights(beta_zmp=50.0) and cost.shaping(Weights(w_time=9.0)) == Weights()


def test_joint_limits_between_points_are_rows_only_where_asked_for():
    """Eq. (43) between the points: the inner Bernstein coefficients of each finite limit per segment."""
    from legmodel.ocp.path import LIMIT_HULL_RAD, SLACK_HULL

    kw = dict(settings=ProblemSettings(segments=4, T_max=9.0), gamma_fixed=np.zeros(0))
    plain, strict = (StageProblem("fixed", 0, short_tasks(), limits_between=b, **kw) for b in (False, True))
    q_lo, q_hi = strict.q_bounds
    finite = int(np.isfinite(q_lo).sum() + np.isfinite(q_hi).sum())
    assert finite >= 3
    assert strict.nlp.lbg.size - plain.nlp.lbg.size == finite * len(SLACK_HULL) * strict.K
    assert np.sum(strict.nlp.lbg == -LIMIT_HULL_RAD) == finite * len(SLACK_HULL) * strict.K
    assert not np.any(plain.nlp.lbg == -LIMIT_HULL_RAD)


def test_a_joint_bulging_past_its_limit_between_the_points_violates_a_row():
    """Knots and midpoint at the lower limit, the midpoint acceleration pushing below it: only the
    rows between the points see it."""
    from legmodel.ocp.path import LIMIT_HULL_RAD

    p = StageProblem("fixed", 0, short_tasks(), settings=ProblemSettings(segments=4, T_max=9.0),
                     gamma_fixed=np.zeros(0), limits_between=True)
    g = lambda x: ca.Function("g", [p.nlp.x, p.nlp.p], [p.nlp.g])(x, p.parameters())  # noqa: E731
    lbg = p.nlp.lbg
    rows = lbg == -LIMIT_HULL_RAD
    q_lo = p.q_bounds[0]
    values = p.layout.unpack(np.zeros(p.layout.size))
    values["h"][:] = 0.2
    values["S"][0, :] = q_lo[0]
    values["SC"][0, :] = q_lo[0]
    assert np.all(np.array(g(p.layout.pack(values))).ravel()[rows] >= -1e-12)  # at the limit, exactly
    values["AC"][0, 2] = -50.0
    bulged = np.array(g(p.layout.pack(values))).ravel()
    violated = rows & (bulged < lbg - 1e-9)
    assert 1 <= np.sum(violated) <= 3
