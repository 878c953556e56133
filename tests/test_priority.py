"""The shared pool runs the most urgent waiting job first, keeps the order among equals, and
loses no job: what waits at a normal shutdown still runs, what waits at a cancelling one is
cancelled; a step's urgency follows the longest chain of steps through it."""

import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from legmodel.book.scheduler import chain_lengths
from legmodel.runtime.priority import PriorityPool, carrying_urgency, current_urgency, urgency
from legmodel.studies.protocol import Study, ordered


def _pool(ran: list, gate: threading.Event) -> PriorityPool:
    pool = PriorityPool(ThreadPoolExecutor(1), workers=1)
    pool.submit(gate.wait)  # holds the one worker while the rest queue up
    return pool


def test_the_most_urgent_waiting_job_goes_first_and_equals_keep_their_order():
    ran: list[str] = []
    gate = threading.Event()
    pool = _pool(ran, gate)
    for name in ("sweep 1", "sweep 2"):
        pool.submit(ran.append, name)
    with urgency(2.0):
        for name in ("prediction 1", "prediction 2"):
            pool.submit(ran.append, name)
    assert pool.waiting() == 4
    gate.set()
    pool.shutdown(wait=True)  # the waiting ones run before the pool closes
    assert ran == ["prediction 1", "prediction 2", "sweep 1", "sweep 2"]


def test_results_and_errors_come_back_and_a_cancelling_shutdown_cancels_what_waits():
    gate = threading.Event()
    pool = _pool([], gate)
    ok, bad, late = pool.submit(pow, 2, 10), pool.submit(int, "x"), pool.submit(time.sleep, 0)
    pool.shutdown(wait=False, cancel_futures=True)
    gate.set()
    assert ok.cancelled() and bad.cancelled() and late.cancelled()
    pool = PriorityPool(ThreadPoolExecutor(2), workers=2)
    assert pool.submit(pow, 2, 10).result(5) == 1024
    with pytest.raises(ValueError, match="invalid literal"):
        pool.submit(int, "x").result(5)
    pool.shutdown()


def test_a_thread_started_by_a_step_carries_its_urgency():
    seen = []
    with urgency(3.0):
        worker = threading.Thread(target=carrying_urgency(lambda: seen.append(current_urgency())))
    worker.start()
    worker.join()
    assert seen == [3.0] and current_urgency() == 0.0


def test_the_longest_chain_of_steps_is_the_most_urgent():
    def step(name, *after):
        return Study(name, name, lambda *a: None, plan=lambda s: 0, after=after)

    steps = ordered([step("search"), step("leaf", "search"), step("map"), step("fit", "map"),
                     step("predict", "fit"), step("alone")])
    level = chain_lengths(steps)
    assert level["map"] > level["fit"] > level["predict"] > level["search"] > level["leaf"] > level["alone"]
    assert [math.ceil(level[n]) for n in ("predict", "search", "alone")] == [3, 2, 1]  # the chains' lengths
