"""The one stop layer of every cell node: SIGINT and SIGTERM are a stop request, at any moment.

Plain Python, no rclpy (this module is imported before anything heavy). Used through
:func:`cell_common.node_main.run_node`, which every node's console script calls first.

Why one layer of our own, and not rclpy's handlers: rclpy installs its handlers only in
``rclpy.init()``, after a node module's imports (rclpy, the messages, numpy, torch, MuJoCo: up to
seconds on a loaded host), so a Ctrl-C in that time was a ``KeyboardInterrupt`` traceback and a
SIGTERM killed the process (exit -15). Once installed, rclpy's handler shuts the context down
from its own thread at once: a node still being built failed in its next ``create_*`` call
(``RCLError: publisher's context is invalid``), and ``destroy_node`` ran on a dead context. And
Python's default SIGINT action raises ``KeyboardInterrupt`` wherever the main thread is, so a
second signal cut ``destroy_node`` (a bag's close, a reader thread's join) short.

Here the handlers are installed before any heavy import and rclpy's are not installed at all
(``run_node`` calls ``rclpy.init(signal_handler_options=NO)``). What a signal does depends on
the phase the process is in:

* :data:`STARTING` (imports, ``rclpy.init``; nothing to clean up yet): the first signal raises
  ``KeyboardInterrupt`` in the main thread, which ``run_node`` turns into exit code 0. Where it
  lands in code whose exceptions Python cannot propagate (a weakref callback of importlib's
  module locks, a ``__del__``), Python would print it as "Exception ignored in ..." with a
  traceback and go on; our :func:`sys.unraisablehook` keeps that one quiet, and the stop, already
  recorded, ends the process as soon as the imports are done (seen in CI: SIGTERM 0.05 s after
  start);
* :data:`BUILDING` (the node's constructor: devices opened, threads started, a bag created): the
  stop is only recorded; the construction completes, then the node is destroyed in full. Long
  construction steps may poll :func:`stop_requested` and return early;
* :data:`RUNNING` (spinning): recorded; the spin loop polls :func:`stop_requested` and ends; the
  node is destroyed while the rclpy context is still valid;
* :data:`STOPPING` (destroying): recorded, nothing else, so a second signal cannot interrupt it.

Long work on other threads (a plan on an executor thread) polls :func:`stop_requested`.
:func:`leave` ends the process without Python's finalisation (after flushing): that would join
every non-daemon thread (an executor pool thread in the middle of a long callback), and a thread
still inside rclpy while the interpreter finalises aborts the process with ``terminate called
without an active exception``.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
from typing import List, NoReturn, Optional

__all__ = ["STARTING", "BUILDING", "RUNNING", "STOPPING", "STOP_SIGNALS", "install", "enter",
           "phase", "stop_requested", "wait", "received", "leave"]

STARTING, BUILDING, RUNNING, STOPPING = "starting", "building", "running", "stopping"
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)

_stop = threading.Event()
_received: List[int] = []
_phase = STARTING
_installed = False


def _handle(signum: int, _frame) -> None:
    first = not _stop.is_set()
    _received.append(signum)
    _stop.set()
    if first and _phase == STARTING:
        raise KeyboardInterrupt(signal.Signals(signum).name)


def _quiet_unraisable(previous):
    def hook(unraisable) -> None:
        if unraisable.exc_type is KeyboardInterrupt and _stop.is_set():
            return                  # our own stop, swallowed where it landed: the flag carries it
        previous(unraisable)
    return hook


def install() -> None:
    """SIGINT and SIGTERM become a stop request (main thread only; a no-op elsewhere and when
    already installed). The process is then in phase :data:`STARTING`."""
    global _installed
    if _installed or threading.current_thread() is not threading.main_thread():
        return
    for sig in STOP_SIGNALS:
        signal.signal(sig, _handle)
    sys.unraisablehook = _quiet_unraisable(sys.unraisablehook)
    _installed = True


def enter(new_phase: str) -> None:
    """Move to ``new_phase`` (:data:`BUILDING`, :data:`RUNNING` or :data:`STOPPING`); from any of
    them on a signal never raises."""
    global _phase
    if new_phase not in (STARTING, BUILDING, RUNNING, STOPPING):
        raise ValueError(f"unknown phase {new_phase!r}")
    _phase = new_phase


def phase() -> str:
    return _phase


def stop_requested() -> bool:
    """True once SIGINT or SIGTERM arrived (after :func:`install`)."""
    return _stop.is_set()


def wait(timeout_s: Optional[float] = None) -> bool:
    """Block until a stop is requested or ``timeout_s`` passed; True if it was requested."""
    return _stop.wait(timeout_s)


def received() -> Optional[str]:
    """The name of the first stop signal (``"SIGTERM"``), or None."""
    return signal.Signals(_received[0]).name if _received else None


def _flush() -> None:
    import logging

    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):
            pass
    try:                                    # the C streams too (rcutils logs through them)
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


def leave(code: int) -> NoReturn:
    """End the process with ``code``: signals ignored from here on, streams flushed, then
    ``os._exit`` (no thread joins, no interpreter finalisation; see the module docstring).
    Call it only after the node was destroyed and rclpy shut down."""
    enter(STOPPING)
    if threading.current_thread() is threading.main_thread():
        for sig in STOP_SIGNALS:
            signal.signal(sig, signal.SIG_IGN)
    _flush()
    os._exit(code)
