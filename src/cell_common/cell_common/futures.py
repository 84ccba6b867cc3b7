"""Waiting on an rclpy future from a thread that is not spinning the executor."""
from __future__ import annotations

import threading
import time
from typing import Callable, Optional

#: a wait longer than this says what it is waiting for (and again every as long)
PROGRESS_S = 10.0


def wait_for_future(future, timeout_s: float, what: str, log: Optional[Callable[[str], None]] = None,
                    progress_s: float = PROGRESS_S):
    """Block until ``future`` (completed by an executor spinning in another thread) is done and
    return its result; raise :class:`TimeoutError` naming ``what`` after ``timeout_s``.

    With ``log``, a wait that lasts longer than ``progress_s`` reports what it is waiting for,
    e.g. "waiting 10 s of 120 s for the iiwa/run_operation result of removal #0", every
    ``progress_s``: a long wait is never silent."""
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    start = time.monotonic()
    deadline = start + timeout_s
    while not done.is_set():
        now = time.monotonic()
        if now >= deadline:
            raise TimeoutError(f"timed out after {timeout_s:.0f} s waiting for {what}")
        slice_s = deadline - now if log is None else min(progress_s, deadline - now)
        if not done.wait(slice_s) and log is not None and time.monotonic() < deadline:
            log(f"waiting {time.monotonic() - start:.0f} s of {timeout_s:.0f} s for {what}")
    return future.result()
