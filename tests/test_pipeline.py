"""The Fig. 5 pipeline and one configuration's search: starting designs, starts, mesh continuation."""

import numpy as np
import pytest

from legmodel.model.params import ActuatorParams, ProblemSettings
from legmodel.model.spec import RunSpec, Strategy
from legmodel.model.tasks import short_tasks
from legmodel.ocp import ipopt
from legmodel.search import run_pipeline, starting_designs
from legmodel.solve.stages import estimated_design


def spec(config, settings, mesh=None, starts=1):
    return RunSpec(config, short_tasks(), settings=settings, strategy=Strategy(mesh=mesh, starts=starts))


def test_starting_designs_start_from_table_iii_and_respect_bounds():
    designs = starting_designs(2, 5)
    assert designs[0] == estimated_design(2)
    b = ActuatorParams()
    for d in designs:
        for k, n in d.values():
            assert b.k_min <= k <= b.k_max
            assert b.n_min <= n <= b.n_max
    assert len({tuple(sorted(d.items())) for d in designs}) == 5


@pytest.mark.slow
def test_multistart_keeps_the_best_and_records_every_start():
    r = run_pipeline(spec(2, ProblemSettings(segments=12, T_max=9.0), (6, 12), 2), progress=None)
    assert len(r.starts) == 2
    chosen = [s for s in r.starts if s["chosen"]]
    assert len(chosen) == 1
    refined = [s for s in r.starts if "refined_objective" in s]
    assert chosen[0]["refined_objective"] == min(s["refined_objective"] for s in refined) == r.final.objective
    best_coarse = min(s["objective"] for s in r.starts if s["converged"])
    assert any(s["objective"] == best_coarse for s in refined)  # the best coarse optimum is among the refined
    assert all({"kind", "design0", "T_total", "k", "n", "wall_s"} <= set(s) for s in r.starts)
    assert [s.segments for s in r.stages] == [6, 6, 6, 12]  # rigid, fixed, codesign, then refined
    assert r.converged


@pytest.mark.slow
def test_refinement_alternates_attempts_and_counts_them_all(monkeypatch):
    lines = []
    monkeypatch.setattr(ipopt, "APPROACH_ITER", 4)  # force the approach to stop early
    r = run_pipeline(spec(0, ProblemSettings(segments=12, T_max=9.0), (6, 12)), progress=lines.append)
    assert r.converged
    assert any("polish next" in line for line in lines), lines
    refined = r.stages[-1]
    assert refined.segments == 12 and refined.iterations >= 4  # the approach's iterations are counted


def test_actuator_guess_is_dynamically_consistent():
    """Stage (b) keeps the rigid accelerations: no ZMP blow-up at the midpoints (was 5e6 J)."""
    import numpy as np

    from legmodel.ocp.problem import StageProblem
    from legmodel.solve.stages import actuator_guess, rigid_guess

    settings = ProblemSettings(segments=8, T_max=9.0)
    rigid = StageProblem("rigid", 2, short_tasks(), settings=settings)
    r = rigid.solve(rigid_guess(rigid))
    d = estimated_design(2)
    gamma = np.array([d["VAS"][0], d["GAS"][0], d["VAS"][1], d["GAS"][1]])
    fixed = StageProblem("fixed", 2, short_tasks(), settings=settings, gamma_fixed=gamma)
    guess = actuator_guess(rigid, r.solution, fixed, gamma)
    assert guess.A is not None and guess.mid is not None
    sys_ = fixed.system
    inner = (guess.S[:, 1:-1], guess.V[:, 1:-1], guess.A[:, 1:-1], guess.U[:, 1:-1])  # x(0) = x(T) = 0 aside
    for S, V, A, U in (inner, (*guess.mid, guess.UC)):
        res = np.array(sys_.residual.map(S.shape[1])(S, V, A, U, gamma))
        assert np.abs(res[:3]).max() < 1e-5  # the leg rows [N m] hold to the rigid solve's tolerance
    f0 = float(fixed.nlp.objective(fixed.pack(guess), fixed.parameters()))
    assert f0 < 10 * r.objective


def test_switched_off_finds_muscles_at_k_min():
    import numpy as np

    from legmodel.ocp.problem import StageProblem
    from legmodel.solve.stages import switched_off

    p = StageProblem("codesign", 2, short_tasks(), settings=ProblemSettings(segments=4, T_max=9.0))
    gamma = np.array([5600.0, 1.65, 6.3e5, 1.06])  # VAS on, GAS at k_min (config 2, paper size)
    assert switched_off(p, gamma) == {"GAS": (1.65, 1.06)}
    assert switched_off(p, np.array([5600.0, 2.2e4, 6.3e5, 1e3])) == {}


@pytest.mark.slow
def test_refinement_holds_switched_off_muscles_then_releases_them(monkeypatch):
    import legmodel.solve.stages as pipeline

    monkeypatch.setattr(pipeline, "OFF_K_FACTOR", 1e4)  # on short tasks VAS ends near 6e3, GAS near 1.8e4
    lines = []
    settings = ProblemSettings(segments=12, T_max=9.0)
    r = run_pipeline(spec(2, settings, (6, 12)), progress=lines.append)
    coarse, held = r.stages[2], r.stages[3]
    assert (coarse.segments, held.segments, held.held) == (6, 12, ("VAS",))
    assert held.solution.gamma[0] == pytest.approx(coarse.solution.gamma[0])  # k_VAS as on the coarse mesh
    assert held.solution.gamma[2] == pytest.approx(coarse.solution.gamma[2])
    assert any("holding the switched-off VAS" in line for line in lines)
    assert r.converged and r.problem.held == {}  # the result belongs to the problem as posed
    if len(r.stages) == 4:  # the held point already solves it ...
        assert held.held_gradient <= settings.tol
    else:  # ... or a last solve released VAS
        assert r.stages[4].held == () and r.stages[4].segments == 12


@pytest.mark.slow
def test_held_gradient_tells_a_held_optimum_from_a_held_guess():
    """At a free optimum the held design's gradient is zero; one held elsewhere is not."""
    import numpy as np

    from legmodel.ocp.problem import StageProblem

    settings = ProblemSettings(segments=6, T_max=9.0)
    r = run_pipeline(spec(2, settings), progress=None)
    free = r.final
    gamma = free.solution.gamma  # (k_VAS, k_GAS, n_VAS, n_GAS)
    # GAS is held too, at its optimum: along its design a warm re-solve of this small case drifted
    # (k_GAS 9e3 -> 1.6 N/m for 1e-5 J), and the certificate was then read wherever the drift ended
    gas = (gamma[1], gamma[3])
    p = StageProblem("codesign", 2, short_tasks(), settings=settings, held={"VAS": (gamma[0], gamma[2]), "GAS": gas})
    at_optimum = p.solve(free.solution, options=ipopt.warm(settings))
    assert at_optimum.success and at_optimum.held_gradient < 1e-4
    q = p.holding({"VAS": (2 * gamma[0], gamma[2]), "GAS": gas})
    start = free.solution.copy()
    start.gamma = np.array(gamma)
    start.gamma[0] = 2 * gamma[0]
    elsewhere = q.solve(start, options=ipopt.warm(settings))
    assert elsewhere.success and elsewhere.held_gradient > 1e3 * at_optimum.held_gradient  # measured 1.0


def test_stage_c_cold_solve_hands_over_to_the_refinement_loop(monkeypatch):
    """Stage (c)'s cold solve stops at ``ipopt.COLD_ITER`` and the loop goes on from where it stopped."""
    from legmodel.ocp.problem import StageProblem

    calls, solve = [], StageProblem.solve

    def recording(self, guess, log_file=None, options=None, **kw):
        calls.append((self.stage, (options or ipopt.cold(self.settings))["max_iter"]))
        return solve(self, guess, log_file, options, **kw)

    monkeypatch.setattr(StageProblem, "solve", recording)
    monkeypatch.setattr(ipopt, "COLD_ITER", 3)  # far too few to converge: the loop must take over
    r = run_pipeline(spec(0, ProblemSettings(segments=6, T_max=9.0)), progress=None)
    fixed = [cap for stage, cap in calls if stage == "fixed"]
    assert fixed[0] == 3 and len(fixed) > 1  # the cold solve, then the loop's attempts
    assert r.converged and r.stages[-1].iterations > 3  # the loop's iterations are counted with the cold one's


def test_a_release_without_budget_stops_after_its_polish(monkeypatch):
    """With a runner-up ready (``budget`` 0) a release whose polish fails is not refined further;
    with the default budget the refinement loop takes over from the held solution."""
    import legmodel.solve.stages as pipeline
    from legmodel.ocp.problem import StageResult

    def result(ok: bool) -> StageResult:
        return StageResult(stage="codesign", status="Solve_Succeeded" if ok else "Maximum_Iterations_Exceeded",
                           success=ok, iterations=100, wall_s=1.0, objective=1.0, infeasibility=0.0,
                           dual_infeasibility=0.0, solution=None)

    class Problem:
        settings = ProblemSettings()

        def solve(self, guess, log_file=None, options=None, objective_scale=None, progress=None):
            return result(False)

    loops = []
    monkeypatch.setattr(pipeline, "refine", lambda *a, budget=None, **k: loops.append(budget) or result(True))
    held, lines = result(True), []
    stopped = pipeline.release(Problem(), held, 1.0, lambda tag: None, lines.append, budget=0)
    assert not stopped.success and loops == [] and "next candidate" in lines[-1]
    assert pipeline.release(Problem(), held, 1.0, lambda tag: None).success and loops == [pipeline.RELEASE_ITER]


@pytest.mark.slow
def test_a_joint_limit_broken_between_the_points_is_held_there_and_solved_again(monkeypatch):
    """``limits_step``: nothing when the fine grid finds the limits kept; else the final solve again
    with eq. (43) between the points, converged, its rows in the NLP."""
    from legmodel.ocp import verify
    from legmodel.ocp.path import LIMIT_HULL_RAD
    from legmodel.solve.stages import limits_step

    s = spec(0, ProblemSettings(segments=6, T_max=9.0))
    result = run_pipeline(s, progress=None)
    problem, r = result.problem, result.final
    assert r.success and not problem.limits_between
    same, none = limits_step(s, problem, r, lambda tag: None, None)
    assert same is problem and none == [] and verify.limits_broken(problem, r.solution) <= 1e-3
    monkeypatch.setattr(verify, "limits_broken", lambda p, sol: 3.1e-3)  # as config 4's on the paper's tasks
    lines = []
    strict, more = limits_step(s, problem, r, lambda tag: None, lines.append)
    assert strict.limits_between and len(more) == 1 and more[0].success
    assert np.sum(strict.nlp.lbg == -LIMIT_HULL_RAD) > 0
    assert "solved again with eq. (43) held there" in lines[0]
    assert more[0].objective >= r.objective - 1e-6 * abs(r.objective)  # more constraints: not lower


def test_the_limits_re_solve_has_its_budget_and_a_failed_one_leaves_the_result(monkeypatch):
    """The re-solve with eq. (43) between the points stops at ``LIMITS_ITER`` (config 4 with
    pretension crept to the 3,000-iteration cap without converging); then the result stands."""
    from types import SimpleNamespace

    from legmodel.ocp import verify
    from legmodel.solve import stages

    seen = {}
    monkeypatch.setattr(verify, "limits_broken", lambda p, sol: 3.1e-3)
    monkeypatch.setattr(stages, "stage_problem", lambda *a, **k: "strict")
    monkeypatch.setattr(stages, "refine", lambda *a, **k: seen.update(k) or SimpleNamespace(
        success=False, status="Maximum_Iterations_Exceeded"))
    problem = SimpleNamespace(limits_between=False, stage="codesign", N=50, gamma_fixed=None)
    last = SimpleNamespace(success=True, solution=None, objective=203.4)
    lines = []
    same, more = stages.limits_step(spec(4, ProblemSettings()), problem, last, lambda tag: None, lines.append)
    assert seen["budget"] == stages.LIMITS_ITER <= 1000 and same is problem and more == []
    assert "the result stands" in lines[-1]


def test_a_re_solve_from_nearby_stops_after_a_first_approach_that_is_not_even_acceptable():
    """``refine(near_first=True)``: a first approach at its cap without the acceptable level ends the
    loop (config 4 with pretension crept 3,000 iterations from there); an acceptable one goes on."""
    from legmodel.ocp.problem import StageResult
    from legmodel.solve.stages import refine

    class Problem:
        settings = ProblemSettings()

        def __init__(self, statuses):
            self.statuses, self.calls = list(statuses), 0

        def solve(self, guess, log_file=None, options=None, objective_scale=None, progress=None):
            self.calls += 1
            status = self.statuses.pop(0)
            return StageResult(stage="codesign", status=status, success=status == "Solve_Succeeded",
                               iterations=options["max_iter"],
                               wall_s=1.0, objective=1.0, infeasibility=0.0, dual_infeasibility=0.0, solution=None)

    creeping = Problem(["Maximum_Iterations_Exceeded"] * 8)
    lines = []
    r = refine(creeping, None, 1.0, lambda tag: None, lines.append, converged_start=True, budget=800,
               near_first=True)
    assert creeping.calls == 1 and not r.success and "not continued" in lines[-1]
    nearly = Problem(["Solved_To_Acceptable_Level", "Maximum_Iterations_Exceeded", "Maximum_Iterations_Exceeded",
                      "Solve_Succeeded"])
    assert refine(nearly, None, 1.0, lambda tag: None, None, converged_start=True, budget=800,
                  near_first=True).success and nearly.calls == 4
