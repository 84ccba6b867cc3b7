"""The entry point every cell node's ``main()`` shares: init, spin, clean shutdown, exit code.

A node class raises its library's errors from ``__init__`` (bad parameters, a device that is not
there); ``run_node`` turns the ones it is told about into one line on stderr and an exit code,
so ``ros2 run`` shows the reason instead of a traceback.

Exit codes, the same for every node: 0 after a requested stop (SIGINT or SIGTERM, at any moment,
start-up included), 2 for a bad configuration (the node's ``errors`` map), 1 for a runtime
failure. SIGINT and SIGTERM are handled alike (:class:`~cell_common.stop_signals.StopSignals`):
before the node is built a signal ends the start-up; after that rclpy turns it into a context
shutdown, the spin returns, the node is destroyed in full, and a further signal is ignored.
"""
from __future__ import annotations

import sys
from typing import Callable, Mapping, Tuple, Type

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from .executor import CellExecutor
from .stop_signals import StopSignals

# exception type -> (exit code, prefix of the stderr line)
ErrorExits = Mapping[Type[BaseException], Tuple[int, str]]


def run_node(make_node: Callable[[], Node], *, args=None, num_threads: int | None = None,
             single_threaded: bool = False, errors: ErrorExits | None = None) -> int:
    """Create the node, spin it until SIGINT/SIGTERM or shutdown, destroy it, return the exit code."""
    signals = StopSignals().install()       # before rclpy.init, whose handlers chain to it
    node = None
    code = 0
    try:
        rclpy.init(args=args)
        signals.arm()
        # the executor before the node: built on a context that a stop signal already shut down,
        # its __init__ fails half-way and rclpy's Executor.__del__ prints a traceback
        executor = SingleThreadedExecutor() if single_threaded else CellExecutor(num_threads)
        node = make_node()
        executor.add_node(node)
        try:
            executor.spin()
        except RCLError:
            if rclpy.ok():          # a real error; otherwise the stop raced the wait set
                raise
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except tuple((errors or {}).keys()) as exc:
        code, prefix = next(v for k, v in errors.items() if isinstance(exc, k))
        print(f"{prefix}: {exc}", file=sys.stderr, flush=True)
    except Exception:
        if signals.received and not rclpy.ok():
            pass                    # stopped while the node was being built: its entities failed
        else:
            raise
    finally:
        try:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        finally:
            signals.ignore_further()
    return code
