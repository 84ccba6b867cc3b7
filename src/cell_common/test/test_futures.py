"""wait_for_future: the result of a future another thread completes, or a named timeout."""
import threading

import pytest
from rclpy.task import Future

from cell_common.futures import wait_for_future


def test_returns_the_result_set_from_another_thread():
    future = Future()
    threading.Timer(0.05, future.set_result, args=("answer",)).start()
    assert wait_for_future(future, 5.0, "the answer") == "answer"


def test_an_already_done_future_returns_at_once():
    future = Future()
    future.set_result(3)
    assert wait_for_future(future, 0.01, "three") == 3


def test_timeout_names_what_was_awaited():
    with pytest.raises(TimeoutError, match="timed out after 0 s waiting for fixture/grip"):
        wait_for_future(Future(), 0.05, "fixture/grip")


def test_a_long_wait_says_what_it_waits_for():
    future = Future()
    threading.Timer(0.35, future.set_result, args=("late",)).start()
    notes = []
    assert wait_for_future(future, 5.0, "the removal's result", log=notes.append, progress_s=0.1) == "late"
    assert 2 <= len(notes) <= 4
    assert all(n.startswith("waiting ") and n.endswith("of 5 s for the removal's result") for n in notes)


def test_a_short_wait_is_not_reported():
    future = Future()
    threading.Timer(0.02, future.set_result, args=(1,)).start()
    notes = []
    wait_for_future(future, 5.0, "one", log=notes.append, progress_s=1.0)
    assert notes == []
