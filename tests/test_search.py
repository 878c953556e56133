"""The global search's parts: the starts, retiming, the choice of candidates, the job map."""

from concurrent.futures import ThreadPoolExecutor
from types import SimpleNamespace

import numpy as np
import pytest

from legmodel.model.params import ActuatorParams, ParameterError, ProblemSettings
from legmodel.model.spec import RunSpec, Strategy
from legmodel.model.tasks import short_tasks
from legmodel.ocp.problem import Guess, StageResult
from legmodel.runtime.parallel import run_map
from legmodel.search import (
    REFINE_MAX,
    Coarse,
    Group,
    JobContext,
    RefineJob,
    Slot,
    StartPlan,
    candidates,
    motion_apart,
    refine_job,
    refine_step,
    start_plan,
)
from legmodel.solve.stages import RELEASE_ITER, retimed


def spec(config, starts=8, seed=0):
    return RunSpec(config, short_tasks(), settings=ProblemSettings(segments=10, T_max=9.0),
                   strategy=Strategy(starts=starts, seed=seed))


def test_start_plan_explores_designs_and_motions_reproducibly():
    plan = start_plan(spec(2))
    assert len(plan) == 8
    assert [p.kind for p in plan[:3]] == ["paper", "design", "design"]
    assert all(p.kind == "motion" and len(p.retime) == 3 for p in plan[3:])
    b = ActuatorParams()
    for p in plan:
        for k, n in p.design0.values():
            assert b.k_min <= k <= b.k_max and b.n_min <= n <= b.n_max
    assert start_plan(spec(2)) == plan  # the same seed, the same starts
    other = start_plan(spec(2, seed=1))
    assert other[:3] == plan[:3] and other[3:] != plan[3:]
    assert start_plan(spec(1))[3:] != plan[3:]  # each configuration draws its own


def test_the_baseline_searches_the_motion_only():
    plan = start_plan(spec(0))
    assert [p.kind for p in plan] == ["paper", "motion", "motion"]
    assert all(p.design0 == {} for p in plan)


def test_strategy_refuses_a_bad_seed():
    with pytest.raises(ParameterError, match="Strategy.seed"):
        Strategy(seed=-1)


def test_retimed_scales_rates_and_accelerations_per_task():
    K, N = 6, 2
    g = Guess(np.array([1.0, 2.0, 3.0]), np.ones((4, K + 1)), np.ones((4, K + 1)), np.zeros((3, K + 1)),
              np.zeros((3, K)), A=np.ones((4, K + 1)), mid=(np.ones((4, K)), np.ones((4, K)), np.ones((4, K))))
    r = retimed(g, np.array([2.0, 1.0, 0.5]), N)
    np.testing.assert_allclose(r.T, [2.0, 2.0, 1.5])
    np.testing.assert_allclose(r.V[0], [0.5, 0.5, 1, 1, 2, 2, 2])
    np.testing.assert_allclose(r.A[0], [0.25, 0.25, 1, 1, 4, 4, 4])
    np.testing.assert_allclose(r.mid[1][0], [0.5, 0.5, 1, 1, 2, 2])
    np.testing.assert_allclose(r.S, g.S)  # the path is kept


def start(index, objective, success=True, T=(1.0, 2.0)):
    r = StageResult("codesign", "Solve_Succeeded" if success else "Maximum_Iterations_Exceeded", success, 10, 1.0,
                    objective, 0.0, 0.0, SimpleNamespace(T=np.array(T)))
    return Coarse("2", index, StartPlan("motion"), [r])


def test_candidates_are_the_best_few_distinct_converged_optima():
    starts = [start(0, 10.0), start(1, 10.0000001), start(2, 10.2), start(3, 9.0, success=False), start(4, 10.25),
              start(5, 11.0)]
    chosen = candidates(starts)
    assert [c.index for c in chosen] == [0, 2, 4][:REFINE_MAX]  # 10.0 twice is one optimum; then the best three
    # always three, also beyond 3 % of the best (which may be the coarse mesh's own), one optimum counted once
    artefact = [start(0, 7.0), start(1, 8.5), start(2, 8.5000001), start(3, 8.6), start(4, 8.7)]
    assert [c.index for c in candidates(artefact)] == [0, 1, 3]
    straddling = [start(0, 10.0), start(1, 10.2999), start(2, 10.3001), start(3, 10.5)]  # 1 and 2 are one optimum
    assert [c.index for c in candidates(straddling)] == [0, 1, 3]
    assert [c.index for c in candidates([start(0, 5.0, False), start(1, 4.0, False)])] == [1]


def test_the_candidates_add_the_start_whose_motion_is_most_unlike_the_best_ones():
    assert REFINE_MAX == 3
    best = [start(0, 10.0, T=(1.0, 6.0)), start(1, 10.1, T=(1.0, 3.0)), start(2, 10.2, T=(2.0, 6.0))]
    near = start(7, 10.22, T=(1.2, 5.5))  # within a factor 1.25 of start 0
    apart = start(8, 10.24, T=(1.0, 2.3))  # 2.6 from starts 0 and 2, but only 1.30 from start 1
    farthest = start(9, 10.28, T=(1.6, 4.0))  # 1.6, 1.6 and 1.5 from them: the farthest from all three
    assert [c.index for c in candidates([*best, near, apart, farthest])] == [0, 1, 2, 9]
    assert motion_apart(near, best[0]) == pytest.approx(1.2)
    assert motion_apart(apart, best[1]) == pytest.approx(3.0 / 2.3)
    # apart from each of the best ones by no more than REFINE_APART, or beyond REFINE_WITHIN: not refined
    assert [c.index for c in candidates([*best, near])] == [0, 1, 2]
    assert [c.index for c in candidates([*best, start(9, 11.0, T=(5.0, 2.0))])] == [0, 1, 2]
    # the motion-distinct one is drawn from within 3 % of the best only, even where the best three reach beyond
    assert [c.index for c in candidates([start(0, 7.0), start(1, 7.1), start(2, 8.5), start(3, 8.6, T=(5.0, 2.0))])
            ] == [0, 1, 2]


def square(job):
    return job["x"] ** 2


def test_run_map_keeps_the_order_of_the_jobs():
    jobs = [{"x": x} for x in range(6)]
    seen = []
    assert run_map(square, jobs, None, seen.append) == [0, 1, 4, 9, 16, 25] == seen
    with ThreadPoolExecutor(2) as pool:
        seen = []
        assert run_map(square, jobs, pool, seen.append) == [0, 1, 4, 9, 16, 25]
        assert sorted(seen) == [0, 1, 4, 9, 16, 25]


@pytest.mark.parametrize(("case", "refined_then", "budgets_then", "written"), [
    ("the best fails", [1, 0], [0, RELEASE_ITER], 0),
    ("both fail after the hand-over", [1, 0, 1], [0, RELEASE_ITER, RELEASE_ITER], 1),
    ("the runner-up failed on the middle mesh", [1, 0], [RELEASE_ITER, RELEASE_ITER], 0),
])
def test_the_runner_up_is_refined_when_the_best_does_not_converge(tmp_path, monkeypatch, case, refined_then,
                                                                  budgets_then, written):
    """On three meshes the best candidate of the middle mesh goes on; if its final solve fails,
    the runner-up is refined and written instead (never the unconverged one). With a runner-up that
    converged on the middle mesh, the best's release gets its polish only (budget 0); where the
    runner-up then fails too, the best is refined again in full."""
    import dataclasses
    import json

    import xarray as xr

    from legmodel.search import refinement

    s = RunSpec(2, short_tasks(), settings=ProblemSettings(segments=12, T_max=9.0), strategy=Strategy(mesh=(4, 8, 12)))
    slot = Slot(Group([s], tmp_path), s, [start(0, 10.0), start(1, 10.1), start(2, 10.2)])
    refined, budgets = [], []

    def middle(job):  # candidate 1 is the best on the middle mesh, then 0, then 2
        c = job.candidate
        ok = not (case == "the runner-up failed on the middle mesh" and c.index != 1)  # (0 and 2)
        objective = {0: 9.6, 1: 9.5, 2: 9.7}[c.index]
        return dataclasses.replace(c, stages=[start(c.index, objective, ok).last])

    def final(job):
        i, budget = job.candidate.index, job.release_budget
        refined.append(i)
        budgets.append(budget)
        # the middle mesh's best fails on the final one; in the second case only the best refined in full converges
        both = case == "both fail after the hand-over"
        ok = (i == 1 and budget == RELEASE_ITER) if both else i != 1
        status = "Solve_Succeeded" if ok else "Maximum_Iterations_Exceeded"
        stages = [{"stage": "codesign", "objective": 9.0 + i, "status": status}]
        design = {"k": ("actuator", [1.0]), "n": ("actuator", [1.0])}  # what every result file holds
        attrs = {"configuration": "2", "candidate": i, "converged": int(ok), "status": status,
                 "stages": json.dumps(stages), "verification": json.dumps({"passed": ok}),
                 "starts": json.dumps([{"index": j} for j in range(3)])}
        return xr.Dataset(design, coords={"actuator": ["GAS"]}, attrs=attrs)

    monkeypatch.setattr(refinement, "middle_job", middle)
    monkeypatch.setattr(refinement, "refine_job", final)
    monkeypatch.setattr(refinement, "start_records", lambda starts, refined, chosen, muscles: [])
    refine_step([slot], None, JobContext, lambda line: None)
    assert refined == refined_then  # the best of the middle mesh, then the runner-up (then the best in full)
    assert budgets == budgets_then
    result = xr.open_dataset(tmp_path / "config-2.nc", engine="h5netcdf")
    assert int(result.attrs["candidate"]) == written and result.attrs["converged"] == 1


def test_a_refinement_job_passes_its_release_budget_down_to_the_release(monkeypatch):
    """The budget of ``refine_step`` reaches ``release`` through ``refine_job`` and ``continue_mesh``."""
    import legmodel.solve.stages as pipeline
    from legmodel.search import jobs

    seen = {}

    def continue_mesh(*args, release_budget, **kwargs):
        seen["refine_job"] = release_budget
        raise StopIteration

    s = RunSpec(2, short_tasks(), settings=ProblemSettings(segments=8, T_max=9.0), strategy=Strategy(mesh=(4, 8)))
    monkeypatch.setattr(jobs, "continue_mesh", continue_mesh)
    monkeypatch.setattr(jobs, "problem_at", lambda spec, last: None)
    with pytest.raises(StopIteration):
        refine_job(RefineJob(JobContext(s), start(0, 1.0), [], release_budget=0))
    assert seen["refine_job"] == 0

    class Problem:  # on the last mesh already, with VAS held and not converged: only the release is left
        N, stage, gamma_fixed = 8, "codesign", None

        def holding(self, held):
            return self

    def release(problem, held, scale, log, progress=None, budget=None):
        seen["release"] = budget
        return held

    monkeypatch.setattr(pipeline, "release", release)
    last = start(0, 1.0, success=False).last
    pipeline.continue_mesh(s, Problem(), last, lambda name: None, None, held={"VAS": (1.0, 1.0)}, release_budget=0)
    assert seen["release"] == 0


class Recorder:
    """A pool that runs each job when it is submitted and records the order it received them."""

    def __init__(self):
        self.received = []

    def submit(self, fn, job):
        from concurrent.futures import Future

        self.received.append(job)
        f = Future()
        f.set_result(fn(job))
        return f


def test_run_map_gives_a_pool_the_heaviest_jobs_first_and_keeps_the_order_of_results():
    jobs = [SimpleNamespace(x=x, weight=w) for x, w in enumerate([0, 2, 1, 2, 0])]
    pool = Recorder()
    assert run_map(lambda j: j.x, jobs, pool) == [0, 1, 2, 3, 4]
    assert [j.x for j in pool.received] == [1, 3, 2, 0, 4]  # by weight, ties in their order
    pool = Recorder()
    run_map(lambda j: j["x"], [{"x": 0, "w": 1}, {"x": 1, "w": 3}], pool, weight=lambda j: j["w"])
    assert [j["x"] for j in pool.received] == [1, 0]  # a caller's weight for its own jobs


def test_search_jobs_pickle_and_weigh_their_muscles():
    import pickle

    s = spec(4)
    job = RefineJob(JobContext(s, "logs", True), start(0, 1.0), [{"index": 0}], release_budget=0)
    again = pickle.loads(pickle.dumps(job))
    assert again.spec == s and again.context.log_dir == "logs" and again.release_budget == 0
    assert job.weight == len(s.config.muscles) == 3  # GAS, RF, HAM


def test_start_records_say_a_seed_as_the_file_always_has():
    from legmodel.search import start_records

    r = StageResult("codesign", "Solve_Succeeded", True, 10, 1.0, 4.0, 0.0, 0.0,
                    SimpleNamespace(T=np.array([1.0, 3.0]), gamma=None))
    seed = Coarse("2", 8, StartPlan("seed", source="1"), [r], 12.5)
    [rec] = start_records([seed], {}, 8, ("GAS", "VAS"))
    assert rec["kind"] == "from config 1" and rec["design0"] == {} and rec["retime"] is None
    assert rec["chosen"] and rec["E_total"] == 12.5 and rec["T_task"] == [1.0, 3.0] and rec["T_total"] == 4.0
    assert list(rec) == ["index", "kind", "design0", "retime", "objective", "status", "converged", "T_total",
                         "T_task", "E_total", "wall_s", "chosen", "k", "n"]


def label_and_weight(job):
    return job.spec.config.label, job.weight


def test_run_map_on_dask_returns_the_jobs_order():
    distributed = pytest.importorskip("distributed")
    jobs = [RefineJob(JobContext(spec(c)), start(i, 1.0), []) for i, c in enumerate([0, 4, 2])]
    with (distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0") as c,
          distributed.Client(c) as client):
        seen = []
        assert run_map(label_and_weight, jobs, client, seen.append) == [("0", 0), ("4", 3), ("2", 2)]
    assert sorted(seen) == [("0", 0), ("2", 2), ("4", 3)]  # each as it arrived


def test_the_executor_runs_one_worker_here_and_more_on_local_processes():
    from concurrent.futures import ProcessPoolExecutor

    from legmodel.runtime import executor, in_process, on_cluster
    from legmodel.runtime.priority import PriorityPool

    with executor(1) as pool:
        assert pool is None and in_process(pool) and not on_cluster(pool)
    with executor(2) as pool:  # local processes, fed the most urgent job first
        assert isinstance(pool, PriorityPool) and isinstance(pool.pool, ProcessPoolExecutor)
        assert not in_process(pool) and not on_cluster(pool)
