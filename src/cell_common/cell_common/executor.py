"""A MultiThreadedExecutor that does not spin hot while a callback waits for a pool thread.

rclpy's executor (7.1.6 is the Jazzy wheel pinned here) yields every handler task that has not
started yet again on each pass of its wait loop. The single-threaded executor runs a yielded task
before the next pass, so this is harmless there; the multi-threaded one only *queues* it, so the
same queued task comes back at once, is queued again, and the spin thread loops holding the GIL
while the pool threads that would run the callbacks wait for it (ros2/rclpy#1452, fixed upstream
in rclpy 10.0.4 by ros2/rclpy#1547 and not released for Jazzy on PyPI). Measured on the
iiwa_bridge node during an operation: about 3000 re-yields per second, one core at 100 % and a
50 Hz wrench subscription starved for more than a second.

:class:`CellExecutor` submits each handler once: a handler yielded again while it is still queued
is not resubmitted, and the spin thread waits (without the GIL) until a pool thread has picked it
up. A handler that ran and suspended on an awaited future is resubmitted as before, so coroutine
callbacks still resume.
"""
from __future__ import annotations

import threading

from rclpy.executors import (ConditionReachedException, ExternalShutdownException,
                             MultiThreadedExecutor, ShutdownException, TimeoutException)
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

# How long the spin thread waits for a pool thread to pick up a handler it has already queued
# before it looks at the wait set again; the wait ends as soon as a worker starts the handler.
QUEUED_WAIT_S = 0.005


class CellExecutor(MultiThreadedExecutor):
    """rclpy's MultiThreadedExecutor with one submission per queued handler."""

    def __init__(self, num_threads: int | None = None, *, context=None):
        super().__init__(num_threads=num_threads, context=context)
        self._queued_lock = threading.Lock()
        self._queued: dict = {}          # handler task -> Event set when a pool thread starts it
        self.resubmissions_skipped = 0   # re-yields of a queued handler (what upstream resubmits)

    def _spin_once_impl(self, timeout_sec=None, wait_condition=lambda: False) -> None:
        try:
            handler, _entity, _node = self.wait_for_ready_callbacks(timeout_sec, None, wait_condition)
        except (ExternalShutdownException, ShutdownException, TimeoutException,
                ConditionReachedException):
            return
        with self._queued_lock:
            started = self._queued.get(handler)
            if started is None:
                started = self._queued[handler] = threading.Event()
                queue_it = True
            else:
                self.resubmissions_skipped += 1
                queue_it = False
        if queue_it:
            self._executor.submit(self._run, handler, started)
            self._futures.append(handler)
        else:
            started.wait(QUEUED_WAIT_S)
        for future in self._futures[:]:
            if future.done():
                self._futures.remove(future)
                try:
                    future.result()  # raise any exceptions, as the base class does
                except _rclpy.InvalidHandle:
                    # rclpy's shutdown() destroys the guard condition without waiting for the
                    # handlers still running (its wait is skipped once _is_shutdown is set): one
                    # that triggers it then meets the shutdown, not an error (CI: the demo's
                    # client thread died on it with a traceback at exit)
                    if not self._is_shutdown:
                        raise

    def _run(self, handler, started: threading.Event) -> None:
        started.set()
        try:
            handler()
        finally:
            # forget it only after the run: a handler that suspended on a future is yielded
            # again later and must then be submitted again to resume
            with self._queued_lock:
                self._queued.pop(handler, None)
