"""An rclpy ``ActionClient`` whose goal, cancel and result requests cannot lose their answer.

The pinned Jazzy wheel (rclpy 7.1.6) sends a request and only then files its sequence number
under the future it returns. A thread that is not spinning (the sequencer's stage runner, the
demo, cell-ctl, the tests) can lose that race to the executor thread: the answer is taken and
dropped with "Ignoring unexpected goal response. There may be more than one action server", and
the future never completes (ros2/rclpy#1123; fixed upstream by ros2/rclpy#1308, backported to
Jazzy in ros2/rclpy#1519, not in the wheel on PyPI). Seen here as a 30 s "waiting for the Grip
goal response" in the fixture's cross-process test on a loaded machine.

The fix is the upstream one in shape: one lock held while a request is sent and filed, and while
the executor takes answers out of the middleware, so an answer can only be taken once its request
is filed. ``test/test_action_client.py`` forces the interleaving and shows rclpy's own client
losing the answer; when an rclpy upgrade brings the fix, that control test fails and this class
can go.
"""
from __future__ import annotations

import threading

from rclpy.action import ActionClient as _RclpyActionClient


class ActionClient(_RclpyActionClient):
    """Drop-in for ``rclpy.action.ActionClient`` (same constructor and methods)."""

    def __init__(self, *args, **kwargs):
        # before super().__init__: the executor may call take_data as soon as the waitable exists
        self._request_lock = threading.RLock()
        super().__init__(*args, **kwargs)

    def take_data(self):
        with self._request_lock:
            return super().take_data()

    def send_goal_async(self, goal, feedback_callback=None, goal_uuid=None):
        with self._request_lock:
            return super().send_goal_async(goal, feedback_callback=feedback_callback, goal_uuid=goal_uuid)

    def _cancel_goal_async(self, goal_handle):
        with self._request_lock:
            return super()._cancel_goal_async(goal_handle)

    def _get_result_async(self, goal_handle):
        with self._request_lock:
            return super()._get_result_async(goal_handle)
