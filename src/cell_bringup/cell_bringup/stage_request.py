"""Requesting a stage and waiting for the sequencer's answer, for `cell-ctl` and the demo.

A StageRequest on /cell/stage is a topic message: it can go unheard (no sequencer yet, or only
another subscriber such as the recorder matched). So the sequencer answers every request on
/cell/stage_status (latched) with ``accepted`` or ``rejected``, carrying the request's stamp
(`request_stamp`), and the requester publishes the same request again until that answer comes.
The sequencer takes a repeated request (same stamp) once.

The caller's node must be spun by an executor in another thread.
"""
from __future__ import annotations

import threading
import time

from cell_description import topics
from cell_description.qos import latched, reliable

from fixture_msgs.msg import StageRequest, StageStatus

STAGE_TOPIC = topics.CELL_STAGE
STATUS_TOPIC = topics.CELL_STAGE_STATUS
REQUEST_QOS = reliable(10)
#: deeper than the publisher's 1: `accepted` and the first `running` follow each other closely
STATUS_QOS = latched(10)


class StageRejected(RuntimeError):
    """The sequencer refused the request; the message is its reason."""


def same_stamp(a, b) -> bool:
    return (a.sec, a.nanosec) == (b.sec, b.nanosec)


class StageRequester:
    """Publishes StageRequests and follows the answers to them.

    Args:
        node: the caller's node (spun elsewhere).
        on_status: called with every StageStatus received (e.g. to print progress).
    """

    def __init__(self, node, on_status=None):
        self.node = node
        self._on_status = on_status
        self._cond = threading.Condition()
        self.latest: StageStatus | None = None
        self._answers: list[StageStatus] = []
        self.pub = node.create_publisher(StageRequest, STAGE_TOPIC, REQUEST_QOS)
        node.create_subscription(StageStatus, STATUS_TOPIC, self._status, STATUS_QOS)

    def _status(self, msg: StageStatus) -> None:
        with self._cond:
            self.latest = msg
            self._answers.append(msg)
            del self._answers[:-200]
            self._cond.notify_all()
        if self._on_status is not None:
            self._on_status(msg)

    def _answer_to(self, stamp) -> StageStatus | None:
        return next((m for m in reversed(self._answers) if same_stamp(m.request_stamp, stamp)), None)

    def request(self, obj: str, stage: int, timeout_s: float = 30.0, retry_s: float = 1.0,
                stop: threading.Event | None = None) -> StageRequest:
        """Publish the request until the sequencer answers it (every ``retry_s``), or ``stop``
        is set (then KeyboardInterrupt, within 0.1 s).

        Returns the request (its stamp identifies the stage's statuses).
        Raises:
            StageRejected: the sequencer refused it (the reason is the message).
            TimeoutError: no answer within ``timeout_s``, naming what was waited for.
        """
        msg = StageRequest(object=obj, stage=stage)
        msg.header.stamp = self.node.get_clock().now().to_msg()
        deadline = time.monotonic() + timeout_s
        sends = 0
        with self._cond:
            while True:
                answer = self._answer_to(msg.header.stamp)
                if answer is not None:
                    if answer.state == StageStatus.STATE_REJECTED:
                        raise StageRejected(answer.message)
                    return msg
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    heard = self.pub.get_subscription_count()
                    raise TimeoutError(
                        f"no answer to the request for stage {stage} of {obj!r} on /{STATUS_TOPIC} within "
                        f"{timeout_s:.0f} s ({sends} sends, {heard} subscriber(s) on /{STAGE_TOPIC}): "
                        "is the cell sequencer running?")
                self.pub.publish(msg)
                sends += 1
                resend = time.monotonic() + min(retry_s, remaining)
                while time.monotonic() < resend and self._answer_to(msg.header.stamp) is None:
                    if stop is not None and stop.is_set():
                        raise KeyboardInterrupt
                    self._cond.wait(min(0.1, max(0.0, resend - time.monotonic())))

    def wait_finished(self, request: StageRequest, timeout_s: float, progress=None,
                      progress_s: float = 30.0) -> StageStatus:
        """Wait for the final status (done or failed) of the stage ``request`` started; calls
        ``progress(text)`` every ``progress_s`` with what it is waiting for."""
        start = time.monotonic()
        deadline = start + timeout_s
        next_note = start + progress_s
        final = (StageStatus.STATE_DONE, StageStatus.STATE_FAILED)
        with self._cond:
            while True:
                answer = self._answer_to(request.header.stamp)
                if answer is not None and answer.state in final:
                    return answer
                now = time.monotonic()
                if now >= deadline:
                    raise TimeoutError(f"stage {request.stage} did not finish within {timeout_s:.0f} s "
                                       f"(last status: {self._describe(answer)})")
                if progress is not None and now >= next_note:
                    progress(f"stage {request.stage}: waiting {now - start:.0f} s of {timeout_s:.0f} s for "
                             f"its end (last status: {self._describe(answer)})")
                    next_note = now + progress_s
                self._cond.wait(min(1.0, deadline - now))

    @staticmethod
    def _describe(status: StageStatus | None) -> str:
        if status is None:
            return "none"
        return f"{status.state} {status.trials_done}/{status.trials_total}: {status.message}"
