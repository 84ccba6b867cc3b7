"""SIGINT and SIGTERM as a stop request, never as an exception in the middle of the shutdown.

Why: rclpy's own handler (installed by ``rclpy.init``) shuts the context down and then calls the
handler that was there before it. Python's default for SIGINT raises ``KeyboardInterrupt`` in
the main thread wherever it happens to be, so a second signal during the shutdown (SIGTERM, then
Ctrl-C, or a supervisor's SIGINT-then-SIGTERM) interrupted ``destroy_node`` half-way: a
traceback, exit code -2, a reader thread still running, a bag without its summary. A thread
still inside rclpy when the interpreter finalises is ended by ``pthread_exit`` inside a C++
frame, and that is the ``terminate called without an active exception`` abort.

:func:`cell_common.node_main.run_node` installs :class:`StopSignals` before ``rclpy.init`` so
rclpy chains to it: until the node is being built (``arm()``) a signal raises
``KeyboardInterrupt`` (start-up, nothing to protect);
after that it only counts, since rclpy has already turned it into a context shutdown and the
executor's spin returns by itself. :meth:`ignore_further` at the end of ``main``: the
interpreter's finalisation resets Python-level handlers to the default action, and the DDS
teardown after it takes long enough for a late second signal to kill the process (-2 / -15)
instead of letting it exit 0. Plain Python, no rclpy.
"""
from __future__ import annotations

import signal
import threading
from typing import Dict, Optional

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopSignals:
    """Handlers for SIGINT/SIGTERM that never raise once :meth:`arm` was called."""

    def __init__(self) -> None:
        self.armed = False
        self.received: list[int] = []
        self._previous: Dict[int, object] = {}

    def install(self) -> "StopSignals":
        if threading.current_thread() is not threading.main_thread():
            return self        # signal handlers can only be set from the main thread
        for sig in STOP_SIGNALS:
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def arm(self) -> None:
        """From here on rclpy's handler (installed by rclpy.init) does the stopping."""
        self.armed = True

    def _handle(self, signum: int, frame) -> None:
        self.received.append(signum)
        if not self.armed:
            raise KeyboardInterrupt

    def ignore_further(self) -> None:
        """The stop is done and the process exits: ignore SIGINT/SIGTERM from here on (a
        signal ignored stays ignored through the interpreter's finalisation)."""
        if threading.current_thread() is threading.main_thread():
            for sig in STOP_SIGNALS:
                signal.signal(sig, signal.SIG_IGN)

    def restore(self) -> None:
        for sig, old in self._previous.items():
            try:
                signal.signal(sig, old)
            except (TypeError, ValueError):
                pass
        self._previous.clear()

    @property
    def last(self) -> Optional[str]:
        return signal.Signals(self.received[-1]).name if self.received else None
