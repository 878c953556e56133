"""The bias test: the draw (seeded, holdable, every task moves), the archive's records and
statistics, a run that resumes, and the command's errors before any solve."""

import json

import pytest

from legmodel.cli import main
from legmodel.model.params import LegParams
from legmodel.model.tasks import validate
from legmodel.studies import bias, bias_stats


def test_a_draw_is_seeded_holdable_and_every_task_moves():
    a, b = bias.draw_tasks(0, 3), bias.draw_tasks(0, 3)
    assert a == b and a != bias.draw_tasks(1, 3) and a != bias.draw_tasks(0, 4)
    for i in range(20):
        t = bias.draw_tasks(0, i)
        validate(t, LegParams())  # joint limits, holdable statically, upright at the end
        assert t.n_tasks == bias.WAYPOINTS + 1 and t.waypoints[-1] == (0.0, 0.0)
        way = [(0.0, 0.0), *t.waypoints]
        steps = [max(abs(x - y) for x, y in zip(p, q, strict=True)) for p, q in zip(way[:-1], way[1:], strict=True)]
        assert min(steps) >= bias.MIN_STEP
        assert all(bias.THETA1[0] <= p[0] <= bias.THETA1[1] and bias.THETA2[0] <= p[1] <= bias.THETA2[1]
                   for p in t.waypoints)


def test_a_sequence_is_the_same_whatever_the_number_drawn():
    few, many = bias.sequences(bias.Plan(2, named=())), bias.sequences(bias.Plan(5, named=("paper",)))
    assert few == many[:2] and [t.name for t in many[2:]] == ["paper", "random-02", "random-03", "random-04"]


def test_the_specs_bound_the_time_per_task_and_search_on_one_mesh():
    specs = bias.specs(bias.draw_tasks(0, 0), bias.Plan(segments=8, starts=3))
    assert [s.config.label for s in specs] == list("01234")
    assert {s.settings.T_max for s in specs} == {bias.T_PER_TASK * 5}
    assert {tuple(s.mesh) for s in specs} == {(8,)} and {s.strategy.starts for s in specs} == {3}


@pytest.mark.parametrize(("field", "value"), [("sequences", -1), ("segments", 1), ("starts", 0), ("seed", -2)])
def test_a_plan_out_of_range_is_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"bias: {field} = {value}"):
        bias.Plan(**{field: value})


def _entry(name, energies, passed=None, holds=True):
    """An archive entry with the given E_total per configuration (objective = E_total + 1)."""
    passed = passed or {}
    return {"name": name, "waypoints": [[0, 0]], "T_max": 15.0, "wall_s": 10.0,
            "configs": {lb: {"objective": e + 1, "E_total": e, "T_total": 5.0, "converged": True,
                             "status": "Solve_Succeeded", "passed": passed.get(lb, True),
                             "failed": [] if passed.get(lb, True) else ["zmp_m"], "k": {}, "n": {}, "total_s": 5.0,
                             "nesting_holds": holds}
                        for lb, e in zip("01234", energies, strict=True)}}


def test_best_counts_leave_out_what_is_not_fully_verified():
    archive = {"sequences": [_entry("random-00", [100, 30, 20, 25, 50]),
                             _entry("random-01", [100, 30, 40, 25, 50]),
                             _entry("random-04", [100, 30, 25.2, 25, 50]),  # 2 and 3 within 1 %: both best
                             _entry("random-02", [100, 10, 40, 25, 50], passed={"1": False}),  # left out
                             _entry("random-03", [100, 10, 40, 25, 50], holds=False),  # left out
                             _entry("paper", [100, 30, 10, 25, 50])]}  # named: not drawn
    assert bias_stats.best_counts(archive) == {"0": 0, "1": 0, "2": 2, "3": 2, "4": 0}
    tied = archive["sequences"][2]
    assert bias_stats.best(tied) == ["2", "3"] and bias_stats.best(tied, tie=0) == ["3"]
    assert bias_stats.best_counts(archive, drawn=False) == {"0": 0, "1": 0, "2": 1, "3": 0, "4": 0}
    assert not any(bias_stats.fully_verified(e) for e in archive["sequences"][3:5])


def test_savings_are_against_config_0_and_none_where_unverified():
    s = bias_stats.savings(_entry("random-00", [100, 30, 20, 25, 150], passed={"3": False}))
    assert s == pytest.approx({"1": 70.0, "2": 80.0, "3": None, "4": -50.0})
    assert bias_stats.savings(_entry("random-00", [100, 30, 20, 25, 50], passed={"0": False})) == dict.fromkeys("1234")


def _summary(tasks, plan):
    """What ``reproduce_groups`` returns for one sequence: an entry per configuration."""
    return {s.config.label: {"objective": 10.0 + i, "E_total": 5.0 + i, "T_total": 3.0, "converged": True,
                             "status": "Solve_Succeeded", "k": {}, "n": {}, "total_s": 1.0, "nesting": [],
                             "verification": {"passed": True, "failed_checks": []}}
            for i, s in enumerate(bias.specs(tasks, plan))}


def test_a_run_writes_the_archive_after_each_batch_and_resumes(tmp_path, monkeypatch):
    import legmodel.search.driver as driver

    plan, calls = bias.Plan(3, segments=4, starts=1, named=()), []

    def fake(groups, pool, progress, archives=None):
        calls.append([g.out.name for g in groups])
        if len(calls) == 2:
            raise KeyboardInterrupt  # the run stops in its second batch
        return [_summary(g.specs[0].tasks, plan) for g in groups]

    monkeypatch.setattr(driver, "reproduce_groups", fake)
    with pytest.raises(KeyboardInterrupt):
        bias.run(plan, tmp_path, progress=None, batch=2)
    kept = json.loads((tmp_path / "bias.json").read_text())
    assert [e["name"] for e in kept["sequences"]] == ["random-00", "random-01"]
    archive = bias.run(plan, tmp_path, progress=None, batch=2)  # resumed: only the third is solved
    assert calls == [["random-00", "random-01"], ["random-02"], ["random-02"]]
    assert [e["name"] for e in archive["sequences"]] == ["random-00", "random-01", "random-02"]
    assert len(archive["runs"]) == 2 and archive["plan"] == plan.key()
    assert all(bias_stats.fully_verified(e) for e in archive["sequences"])
    more = bias.run(bias.Plan(4, segments=4, starts=1, named=()), tmp_path, progress=None, batch=2)
    assert calls[-1] == ["random-03"] and len(more["sequences"]) == 4 and len(more["runs"]) == 3  # the three kept
    said = []
    other = bias.run(bias.Plan(1, seed=1, segments=4, starts=1, named=()), tmp_path, progress=said.append)
    assert [e["name"] for e in other["sequences"]] == ["random-00"] and len(other["runs"]) == 1  # another plan
    aside = [p.name for p in tmp_path.glob("bias.json.replaced-*")]
    assert len(aside) == 1 and said[0] == f"bias: {tmp_path / 'bias.json'} holds another plan's archive; set " \
                                          f"aside as {aside[0]}"


@pytest.mark.parametrize(("argv", "message"), [
    (["--named", "nope"], "--named 'nope': not a packaged task sequence; choose from alt, ankle-led"),
    (["--sequences", "-1"], "--sequences -1: must be a whole number >= 0"),
    (["--segments", "1"], "--segments 1: must be a whole number >= 2"),
    (["--jobs", "0"], "--jobs 0: must be a whole number >= 1"),
])
def test_the_command_refuses_bad_input_in_one_line_before_any_solve(tmp_path, capsys, argv, message):
    assert main(["bias", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {message}") and "\n" not in err
    assert not (tmp_path / "bias.json").exists()


@pytest.mark.slow
def test_the_command_solves_a_small_plan_and_says_what_is_verified(tmp_path, capsys):
    """Two tiny sequences (4 segments, one start): every configuration solved, the archive written;
    4 segments do not pass verification on the drawn tasks, so it exits 1 and names them."""
    argv = ["bias", "--sequences", "1", "--segments", "4", "--starts", "1", "--named", "short", "--jobs", "1",
            "--out", str(tmp_path)]
    code = main(argv)
    archive = json.loads((tmp_path / "bias.json").read_text())
    assert [e["name"] for e in archive["sequences"]] == ["random-00", "short"]
    assert all(set(e["configs"]) == set("01234") for e in archive["sequences"])
    assert bias_stats.fully_verified(archive["sequences"][1])  # the short tasks pass at 4 segments
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert code == (0 if bias_stats.fully_verified(archive["sequences"][0]) else 1)
    assert last.startswith(f"{tmp_path / 'bias.json'}: 2 sequences")
    assert main(argv) == code  # resumed: nothing solved again
    assert "bias: sequences" not in capsys.readouterr().out
    from legmodel.studies import bias_sample

    data = bias_sample.sample(archive, tmp_path / "sample", labels=("0", "2"), progress=None)
    assert data["name"] == bias_stats.cheapest(archive)["name"] and set(data["configs"]) == {"0", "2"}
    assert data["agrees"], data  # the same code on the same tasks: the archive's objectives again
    assert bias_sample.sample_line(data).startswith(f"This build solved {data['name']} again (configs 0, 2, on the "
                                                    "archive's 4 segments per task): their objectives agree with "
                                                    "the archive's")


def _archive(wins, n, paper_best2=True, alone=True, plan_sequences=12):
    """``n`` counted drawn sequences, config 2 best on the first ``wins`` (alone, or tied with config
    1 within 1 %), and the paper's tasks (config 2 best there, or config 3)."""
    seqs = [_entry(f"random-{i:02d}", [100, 30 if alone else 20.1, 20 if i < wins else 40, 25, 50]) for i in range(n)]
    return {"plan": bias.Plan(plan_sequences).key(),
            "sequences": seqs + [_entry("paper", [100, 30, 20 if paper_best2 else 40, 25, 50])]}


def test_the_verdict_follows_the_counts_and_the_paper_tasks():
    v = bias_stats.verdict
    assert v(_archive(8, 8)).key == "refuted" and v(_archive(3, 8)).key == "reproduced"
    assert v(_archive(4, 8)).key == "partly" and v(_archive(6, 8)).key == "partly"  # half is not fewer than half
    assert v(_archive(1, 8, paper_best2=False)).key == "not tested"  # the premise fails on the paper's tasks
    assert v(_archive(5, 5)).key == "not tested"  # too few
    assert v(_archive(8, 8, alone=False)) == bias_stats.Verdict(8, 8, 0, ("2",), "refuted")
    text = bias_stats.answer(_archive(8, 8))
    assert "Config 2 is best on every one of them." in text and "suspected bias is not there" in text
    assert "On our reconstruction of the paper's tasks config 2 is best." in text
    assert "(0 of them alone, the others shared within 1 %)" in bias_stats.answer(_archive(8, 8, alone=False))
    assert ("Config 2 is among the best on only 3 of the 8, yet among the best on our reconstruction of the paper's "
            "tasks: those tasks favour it more than most draws do, so the paper's suspicion of a bias is borne out."
            ) in bias_stats.answer(_archive(3, 8))
    tied = _archive(3, 8)
    tied["sequences"][-1]["configs"]["1"]["E_total"] = tied["sequences"][-1]["configs"]["2"]["E_total"]
    assert "reconstruction of the paper's tasks (tied with config 1): those" in bias_stats.answer(tied)
    assert "other tasks favour it often, but not always" in bias_stats.answer(_archive(6, 8))
    text = bias_stats.answer(_archive(1, 8, paper_best2=False))
    assert "config 2 is not best (config 3): the remark's premise does not hold here" in text
    assert "Of 8 (of 12 planned) drawn sequences, 8 have" in text
    assert "5 counted sequences are too few for a verdict" in bias_stats.answer(_archive(5, 5))
    none = {"plan": bias.Plan(1).key(), "sequences": [_entry("random-00", [1, 1, 1, 1, 1], passed={"2": False})]}
    assert bias_stats.answer(none) == ("**Answer.** None of the 1 drawn sequences has every result verified, so "
                                       "this archive gives no verdict.")


def test_a_named_sequence_that_does_not_count_is_named_with_what_failed():
    archive = _archive(8, 8)
    archive["sequences"][-1]["configs"]["4"]["passed"] = False
    archive["sequences"][-1]["configs"]["4"]["failed"] = ["joint_limits_rad"]
    text = bias_stats.answer(archive)
    assert text.endswith("Our reconstruction of the paper's tasks did not count (config 4 joint_limits_rad).")
    assert bias_stats.verdict(archive).key == "not tested"


def test_a_sample_whose_tasks_changed_says_so_without_solving(tmp_path):
    from legmodel.studies import bias_sample

    entry = _entry("random-00", [100, 30, 20, 25, 50])  # waypoints [[0, 0]]: not what the draw gives
    archive = {"plan": bias.Plan(1, named=()).key(), "sequences": [entry]}
    data = bias_sample.sample(archive, tmp_path, progress=None)
    assert not data["agrees"] and not data["configs"] and not any(tmp_path.iterdir())
    assert bias_sample.sample_line(data) == ("The archive could not be tested here: this code makes other "
                                             "waypoints for random-00 than the archive holds.")


@pytest.mark.parametrize("paper_ok", [True, False])
def test_the_bias_caption_names_only_the_markers_the_figure_draws(paper_ok):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from legmodel.report.plots_beyond import bias_caption, plot_bias

    archive = {"sequences": [_entry("random-00", [100, 30, 20, 25, 50]), _entry("random-01", [100, 30, 40, 25, 50]),
                             _entry("paper", [100, 30, 20, 25, 50], passed=None if paper_ok else {"2": False}),
                             _entry("ankle-led", [100, 30, 20, 25, 50])]}
    fig = plot_bias(archive)
    said = bias_caption(archive)
    markers = {ln.get_marker() for ax in fig.axes for ln in ax.lines}
    assert ("*" in markers) is paper_ok and ("black star" in said) is paper_ok
    assert "D" in markers and "the ankle-led sequence (blue diamond)" in said
    assert "of the 2 fully verified drawn sequences" in said
    bars = [b.get_height() for b in fig.axes[0].patches]
    assert bars == [0, 0, 1, 1, 0]  # config 2 on random-00, config 3 on random-01
    plt.close(fig)


def test_the_chapter_takes_bias_rerun_as_a_checked_parameter():
    from legmodel.book import check_parameters
    from legmodel.model.params import ParameterError

    assert check_parameters("beyond", {"bias_rerun": True}, quick=True)["bias_rerun"] is True
    with pytest.raises(ParameterError, match="parameter bias_rerun = 'yes' must be bool"):
        check_parameters("beyond", {"bias_rerun": "yes"}, quick=True)


def test_the_step_plans_the_whole_study_only_when_asked_to_run_it_again(tmp_path):
    from types import SimpleNamespace

    from legmodel.studies import bias_sample

    read = lambda rerun, quick: bias_sample.STUDY.plan(  # noqa: E731
        SimpleNamespace(params={"bias_rerun": rerun}, folder=tmp_path, quick=quick))
    from legmodel.search.driver import Group, planned_jobs

    quick, paper, rerun = read(False, True), read(False, False), read(True, False)
    assert 0 < quick < paper  # config 0 alone, then all five
    plan = bias.plan_of(bias.shipped())
    every = [Group(bias.specs(t, plan), tmp_path / "bias" / t.name) for t in bias.sequences(plan)]
    assert len(every) == 14 and rerun == paper + planned_jobs(every)  # every sequence besides the sample


def test_a_rerun_from_scratch_is_recorded_with_how_many_objectives_came_back():
    plan = bias.Plan(2, named=()).key()
    runs = lambda cmd: [{"wall_s": 600.0, "command": cmd, "git_commit": "abcdef123", "machine": {"cores": 2}}]  # noqa: E731
    archive = {"plan": plan, "runs": runs(["legmodel", "bias", "--scheduler", "tcp://x"]), "wall_s": 600.0,
               "sequences": [_entry("random-00", [100, 30, 20, 25, 50]), _entry("random-01", [100, 30, 40, 25, 50])]}
    again = {"plan": plan, "runs": runs(["legmodel", "bias", "--jobs", "2"]), "wall_s": 1200.0,
             "sequences": [_entry("random-00", [100, 30, 20, 25, 50]), _entry("random-01", [100, 30, 40, 25, 51])]}
    out = bias.rerun(archive, again)
    r = out["reruns"][0]
    assert (r["results"], r["agree"]) == (10, 9) and r["largest_rel_diff"] == pytest.approx(1 / 51)
    line = bias_stats.experiment_line(out)
    assert "in 10 min of wall on a local Dask cluster." in line
    assert ("Run again from scratch on local processes at commit abcdef12 (2 cores), the study took 20 min of wall "
            "and gave the archive's objectives on 9 of its 10 results, within 0.1 % (at most 2 % apart).") in line
    with pytest.raises(ValueError, match="a rerun must be of the archive's own plan"):
        bias.rerun(archive, {**again, "plan": bias.Plan(3, named=()).key()})


def test_the_sample_line_says_agreement_and_verification_apart():
    from legmodel.studies import bias_sample

    def data(rel, ok=True, labels="0"):
        return {"name": "random-03", "configs": {lb: {"rel_diff": rel, "verified": ok} for lb in labels}}

    assert bias_sample.sample_line(data(0.0)) == ("This build solved random-03 again (config 0): its objective "
                                                  "agrees with the archive's exactly (the test: 0.1 %).")
    assert "their objectives differ from the archive's by up to 5 %" in bias_sample.sample_line(data(0.05, labels="02"))
    line = bias_sample.sample_line(data(2e-4, ok=False))
    assert "agrees with the archive's within 0.02 %" in line and line.endswith("; config 0 failed verification here.")


def test_the_shipped_archive_is_what_this_code_draws_and_meets_the_issue_s_floor():
    """The archive in the package: at least 12 drawn sequences and the named ones, each sequence's
    waypoints what this code draws (or loads) for it, every configuration on each, and at least 80 %
    of the results verified."""
    archive = bias.shipped()
    assert archive is not None, "no bias archive is shipped (legmodel/studies/data/bias-archive.json)"
    plan = bias.plan_of(archive)
    names = [e["name"] for e in archive["sequences"]]
    assert names == [t.name for t in bias.sequences(plan)] and plan.sequences >= 12
    assert all(bias.tasks_of(e, plan) is not None for e in archive["sequences"])
    assert all(set(e["configs"]) == set("01234") for e in archive["sequences"])
    results = [bias_stats.verified(e, lb) for e in archive["sequences"] for lb in "01234"]
    assert sum(results) >= 0.8 * len(results)
    assert archive["runs"] and archive["git_commit"] and archive["package_version"]
