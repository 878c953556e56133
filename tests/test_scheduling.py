"""The shared pool: waiting jobs start by the submitting thread's priority, results as a pool's."""

import threading
import time

import pytest

from legmodel.scheduling import PriorityPool, current_priority, priority


def _sleep(x):
    time.sleep(0.2)
    return x


def _fail(x):
    raise ValueError(f"bad {x}")


def test_waiting_jobs_start_by_priority_and_keep_their_results():
    with PriorityPool(1) as pool:
        first = pool.submit(_sleep, "busy")  # occupies the one worker
        low = [pool.submit(_sleep, f"low {i}") for i in range(3)]
        with priority(0):
            high = pool.submit(_sleep, "high")
        done = []
        for f in [first, *low, high]:
            f.add_done_callback(lambda f: done.append(f.result()))
        assert [f.result() for f in low] == ["low 0", "low 1", "low 2"] and high.result() == "high"
    assert done.index("high") < done.index("low 1")  # it overtook the lower ones still waiting


def test_map_keeps_the_order_and_errors_reach_the_caller():
    with PriorityPool(2) as pool:
        assert list(pool.map(_sleep, [3, 1, 2])) == [3, 1, 2]
        with pytest.raises(ValueError, match="bad 7"):
            pool.submit(_fail, 7).result()


def test_the_priority_belongs_to_the_thread():
    seen = {}

    def other():
        seen["level"] = current_priority()

    with priority(0):
        t = threading.Thread(target=other)
        t.start()
        t.join()
        assert current_priority() == 0
    assert seen["level"] == 1 and current_priority() == 1
