"""A node process's start-up and stop, before and around ``rclpy``: no ROS import at module level.

Why this exists: a node's ``main()`` used to import rclpy, the message packages, numpy, trimesh
and friends at module level, before any code of ours ran, and rclpy installs its signal handlers
only in ``rclpy.init()``. A Ctrl-C during those imports ended the process with a
``KeyboardInterrupt`` traceback, a SIGTERM killed it outright (exit -15), and one that arrived
while the node was being constructed shut the rclpy context down under it
(``RCLError: publisher's context is invalid``). :func:`guarded_main` installs the stop handlers
first (this module imports nothing heavy), then runs the node's body, so that a requested stop
at any moment from then on ends the process with exit code 0 and no traceback.

Exit codes, the same for every node that uses it:

* 0: a requested stop (SIGINT or SIGTERM), at any time after :func:`guarded_main` started;
* 2: a bad configuration (the body returns 2 after printing one line);
* 1: a runtime failure (whatever else the body raises or returns).

The handler raises ``KeyboardInterrupt`` once (the first signal), so ``cell_common.run_node``'s
own Ctrl-C path does the clean-up; later signals only keep the stop flag set. Long work on other
threads (a plan on an executor thread) must poll :func:`stop_requested` and end: Python joins
those threads before the process can exit.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
import time
from typing import Callable, Optional, Sequence

__all__ = ["guarded_main", "install_stop_handlers", "stop_requested", "one_line"]

_STOP = threading.Event()
#: how long a context-invalid error waits for the signal that caused it to be seen [s]
_SIGNAL_GRACE_S = 0.5


def stop_requested() -> bool:
    """True once SIGINT or SIGTERM arrived (after :func:`install_stop_handlers`)."""
    return _STOP.is_set()


def _on_stop_signal(signum, _frame) -> None:
    first = not _STOP.is_set()
    _STOP.set()
    if first:
        raise KeyboardInterrupt(f"signal {signum}")


def install_stop_handlers() -> None:
    """SIGINT and SIGTERM set the stop flag and raise ``KeyboardInterrupt`` (the first one).

    rclpy's handlers, installed later by ``rclpy.init()``, chain to these: after init a signal
    both shuts the rclpy context down and raises here, whichever the main thread meets first.
    """
    signal.signal(signal.SIGINT, _on_stop_signal)
    signal.signal(signal.SIGTERM, _on_stop_signal)


def one_line(text: object) -> str:
    """A message as one line (multi-problem validation messages are joined with '; ')."""
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip())


def _is_context_shutdown(exc: BaseException) -> bool:
    """An rclpy error that only says the context was shut down (the stop signal got there first)."""
    text = str(exc)
    return type(exc).__name__ in ("RCLError", "ExternalShutdownException", "InvalidHandle") and (
        "context" in text or "shutdown" in text or not text)


def _guarded(body: Callable[[Optional[Sequence[str]]], int], args) -> int:
    try:
        return int(body(args) or 0)
    except KeyboardInterrupt:
        return 0
    except Exception as exc:
        if _is_context_shutdown(exc):
            # rclpy's signal thread shut the context down before our handler ran in this thread:
            # give the pending handler the moment it needs (it raises KeyboardInterrupt here)
            end = time.monotonic() + _SIGNAL_GRACE_S
            while not _STOP.is_set() and time.monotonic() < end:
                time.sleep(0.01)
            if _STOP.is_set():
                return 0
        raise


def _quiet(signum, _frame) -> None:
    _STOP.set()


def _leave(code: int) -> int:
    """Return the exit code; after a stop request leave at once (``os._exit``).

    Why: Python's own exit joins every non-daemon thread (the executor's pool threads, one of
    them maybe in the middle of a plan step) and runs the finalisers of rclpy, DDS and torch;
    a signal landing in there was reported as an unhandled KeyboardInterrupt, and the process
    ended killed by SIGINT (exit -2) in 2 of 16 tries. The node is destroyed and rclpy shut down
    by now, so nothing is lost by not waiting.
    """
    signal.signal(signal.SIGINT, _quiet)        # from here on a signal only sets the flag
    signal.signal(signal.SIGTERM, _quiet)
    if _STOP.is_set():
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        try:                                    # the C streams too (rcutils logs through them)
            import ctypes
            ctypes.CDLL(None).fflush(None)
        except (OSError, AttributeError):
            pass
        os._exit(0)
    return code


def guarded_main(body: Callable[[Optional[Sequence[str]]], int], args=None, *, name: str = "node") -> int:
    """Run ``body(args)`` (which imports rclpy and runs the node) with the stop handlers in place.

    Returns the exit code: 0 on a requested stop (then the process ends right here, see
    :func:`_leave`), otherwise what ``body`` returns. An unexpected exception is reported as one
    line ``NAME: runtime failure: ...`` with exit code 1.
    """
    install_stop_handlers()
    try:
        try:
            code = _guarded(body, args)
        except KeyboardInterrupt:       # the stop signal landed while another error was handled
            code = 0
    except Exception as exc:            # a runtime failure: one line, exit 1
        if _STOP.is_set():
            return _leave(0)
        print(f"{name}: runtime failure: {type(exc).__name__}: {one_line(exc)}", file=sys.stderr, flush=True)
        return _leave(1)
    return _leave(code)
