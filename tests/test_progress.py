"""The progress lines: a step's ticker and the whole run's account of jobs, time and what remains."""

import re

import pytest

from legmodel import book
from legmodel.runtime.progress import Account, account, clock, phase, ticker


def test_a_ticker_counts_its_step_and_estimates_what_remains():
    tick = ticker(3)
    first = tick()
    assert first.startswith("[1/3, ~") and first.endswith("left in this step] ")
    tick()
    assert tick() == "[3/3] "


def test_the_account_counts_every_step_of_the_run(monkeypatch):
    now = [0.0]
    monkeypatch.setattr("legmodel.runtime.progress.time.perf_counter", lambda: now[0])
    history = {"sweep": {"jobs": 10, "s": 50.0}, "html": {"jobs": 0, "s": 30.0}}
    with account({"search": 4, "sweep": 10}, history) as acc:
        phase("search")
        tick = ticker(6)  # the step knows more jobs than estimated: the plan grows
        assert acc.plan["search"] == 6
        now[0] = 20.0
        line = tick()
        # one job in 20 s: 5 more search jobs at that pace, 10 sweep jobs at the last run's 5 s, the HTML's 30 s
        assert line == "[1/6, ~1:40 left in this step; run: 1/~16 jobs, 0:20 in, ~3:00 to go] "
        assert acc.left() == pytest.approx(5 * 20 + 10 * 5 + 30)
        phase("sweep")  # the search ended after one job: its plan is what it did
        assert acc.plan["search"] == 1
        assert acc.record()["search"] == {"jobs": 1, "s": 20.0}
    assert ticker(1)() == "[1/1] "  # outside the account, a step counts alone


def test_the_account_without_history_paces_unstarted_steps_by_the_run_so_far(monkeypatch):
    now = [0.0]
    monkeypatch.setattr("legmodel.runtime.progress.time.perf_counter", lambda: now[0])
    acc = Account({"a": 2, "b": 3})
    acc.begin("a")
    now[0] = 10.0
    acc.tick()
    assert acc.left() == pytest.approx(1 * 10 + 3 * 10)


def test_clock():
    assert clock(0) == "0:00"
    assert clock(61.4) == "1:01"
    assert clock(3600) == "60:00"


def test_the_book_plans_its_jobs_before_it_starts(tmp_path):
    params = {**book.defaults(quick=True), "results": str(tmp_path)}
    plan = book.planned_jobs(params)
    assert set(plan) == {s.name for s in book.REGISTRY} | {"notebooks"}
    assert set(plan) >= {"search", "pretension", "sweep", "landscapes", "sensitivity", "calibration", "prediction",
                         "mechanism", "robustness", "holds", "radii"}
    # five configurations and three variant groups of two, none cached: every one has its starts and refinement
    assert plan["search"] >= 5 + 3 * 2
    assert plan["sweep"] == 5 * 3 * 4
    assert plan["landscapes"] == 2 * 5
    assert plan["pretension"] == 4  # configs 1-4 have muscles
    assert plan["robustness"] == 5 + 1  # config 2's design at five loads and on the alternative waypoints
    assert plan["holds"] == 5  # every configuration with and without the holds
    assert plan["radii"] == 4  # configs 1-4 with Table II's radii and free ones
    assert plan["sensitivity"] == 1 + 21 + 3 * 3 - 5  # ours, the alternatives, the 3 x 3 map less those
    assert plan["calibration"] == 2 * (1 + 1) + 4  # per reading the start and one step; the summed cost's probes
    assert plan["prediction"] == 0  # the quick book's fit aims at the paper's numbers with other tasks: it misses
    assert plan["mechanism"] == 2 * 3  # configs 0 and 2 on the designed tasks: stage (c), a start, a refinement
    assert plan["notebooks"] == len(book.NOTEBOOKS)
    cached = book.planned_jobs(book.defaults(quick=True))
    assert cached["search"] <= plan["search"]


def test_a_ticker_line_inside_an_account_has_the_runs_share():
    with account({"x": 2}):
        phase("x")
        line = ticker(2)()
    assert re.fullmatch(r"\[1/2, ~0:00 left in this step; run: 1/~2 jobs, 0:00 in, ~0:00 to go\] ", line)
