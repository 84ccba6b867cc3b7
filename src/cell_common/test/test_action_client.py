"""cell_common.action_client.ActionClient: a goal sent from a thread that is not spinning gets its
answer even when the executor would take that answer before rclpy files the request."""
import threading
import time

import pytest
import rclpy
from rclpy.action import ActionServer
from rclpy.action import ActionClient as RclpyActionClient
from rclpy.context import Context
from rclpy.executors import MultiThreadedExecutor

from cell_common.action_client import ActionClient


class _SlowToFile:
    """Stands in for the client's rcl handle: after a request is sent, it holds the sending
    thread for ``hold_s``, which is when rclpy would file the request. The server's answer arrives
    in that gap, so the executor thread takes it before the filing: the interleaving of
    ros2/rclpy#1123, made certain instead of rare."""

    def __init__(self, handle, hold_s):
        self._handle, self._hold_s = handle, hold_s

    def __getattr__(self, name):
        return getattr(self._handle, name)

    def __enter__(self):
        return self._handle.__enter__()

    def __exit__(self, *exc):
        return self._handle.__exit__(*exc)

    def send_goal_request(self, request):
        sequence_number = self._handle.send_goal_request(request)
        time.sleep(self._hold_s)
        return sequence_number


@pytest.fixture
def cell():
    from fixture_msgs.action import Grip
    ctx = Context()
    rclpy.init(context=ctx)
    server_node = rclpy.create_node("race_server", context=ctx)
    client_node = rclpy.create_node("race_client", context=ctx)

    def execute(goal_handle):
        goal_handle.succeed()
        return Grip.Result(success=True, message="held")

    server = ActionServer(server_node, Grip, "race/grip", execute)
    executor = MultiThreadedExecutor(num_threads=2, context=ctx)
    executor.add_node(server_node)
    executor.add_node(client_node)
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()
    try:
        yield client_node, Grip
    finally:
        executor.shutdown()
        server.destroy()
        server_node.destroy_node()
        client_node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        spin.join(5.0)


def _send_from_this_thread(client, goal, wait_s):
    """Send from the test's thread (not the executor's), as the sequencer and cell-ctl do."""
    assert client.wait_for_server(timeout_sec=10.0)
    client._client_handle = _SlowToFile(client._client_handle, hold_s=0.3)
    future = client.send_goal_async(goal)
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    done.wait(wait_s)
    return future


def test_the_goal_response_is_not_lost_and_the_result_comes(cell):
    node, Grip = cell
    client = ActionClient(node, Grip, "race/grip")
    future = _send_from_this_thread(client, Grip.Goal(grip=True), wait_s=10.0)
    assert future.done(), "the goal response was lost"
    handle = future.result()
    assert handle.accepted
    result_done = threading.Event()
    result_future = handle.get_result_async()
    result_future.add_done_callback(lambda _: result_done.set())
    assert result_done.wait(10.0), "the result was lost"
    assert result_future.result().result.message == "held"


def test_control_rclpys_client_loses_the_answer(cell):
    """Fails once an rclpy upgrade brings the upstream fix: the signal to drop the subclass."""
    node, Grip = cell
    client = RclpyActionClient(node, Grip, "race/grip")
    future = _send_from_this_thread(client, Grip.Goal(grip=True), wait_s=2.0)
    assert not future.done()
