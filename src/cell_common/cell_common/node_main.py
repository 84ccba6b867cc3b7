"""The entry point every cell node's console script calls: stop handlers, init, spin, exit code.

A node package's console script points at a small entry function (``<pkg>/entry_points.py``)
that only calls :func:`run_node` with the node class named as ``"module:Class"``. ``run_node``
installs the stop layer (:mod:`cell_common.stop_signals`) first, prints ``NAME: starting``, and
only then imports the node's module (rclpy, the messages, numpy, MuJoCo, torch), so a stop
signal at any moment of the start-up ends the process cleanly. Nothing here imports rclpy at
module level.

Exit codes, the same for every node:

* 0: a requested stop (SIGINT or SIGTERM, at any moment, start-up included), after the node
  was destroyed in full;
* 2: a bad configuration: a :class:`~cell_common.params.ParameterError` (a parameter's type,
  range or choice, or a file or product it names; see :mod:`cell_common.params`) or one of the
  node's ``config_errors``; one line on stderr, ``NAME: invalid configuration: ...``;
* 1: an internal error: one of the node's ``runtime_errors`` (one line
  ``NAME: runtime failure: ...``) or any other exception (its traceback, then that line).

No traceback and no C++ ``terminate called`` message on a stop or a bad configuration.
"""
from __future__ import annotations

import importlib
import sys
import traceback
from typing import Any, Callable, Sequence, Union

from . import stop_signals as stop
from .params import ParameterError, one_line

__all__ = ["run_node", "resolve", "POLL_S"]

#: how often the spin loop looks at the stop flag [s] (rclpy's own signal handler, which would
#: wake the executor's wait at once, is not installed; see :mod:`cell_common.stop_signals`)
POLL_S = 0.1

Spec = Union[str, Callable[..., Any], type]


def resolve(spec: Spec):
    """``"package.module:attr"`` imported now; anything else returned as it is."""
    if not isinstance(spec, str):
        return spec
    module, _, attr = spec.partition(":")
    if not attr:
        raise ValueError(f"{spec!r}: expected 'module:attribute'")
    obj = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def run_node(factory: Spec, *, name: str, args: Sequence[str] | None = None,
             num_threads: int | None = None, single_threaded: bool = False,
             config_errors: Sequence[Spec] = (), runtime_errors: Sequence[Spec] = (),
             leave: bool = True) -> int:
    """Build the node ``factory()`` (a class or callable, or its ``"module:attr"`` name, imported
    only after the stop handlers are in), spin it until a stop, destroy it, end the process.

    Args:
        factory: what builds the node; a ``"module:attr"`` string keeps the module's imports
            under the stop handlers.
        name: the node's name as the stderr lines show it (``planner: invalid configuration: ...``).
        args: the command line (``--ros-args ...``); None = ``sys.argv``.
        num_threads: pool size of the :class:`~cell_common.executor.CellExecutor`.
        single_threaded: spin a ``SingleThreadedExecutor`` instead.
        config_errors: the node library's configuration errors (types or ``"module:attr"``):
            exit code 2 with one line, like a :class:`~cell_common.params.ParameterError`.
        runtime_errors: library errors that end the start-up with exit code 1 and one line.
        leave: end the process with the exit code (:func:`cell_common.stop_signals.leave`);
            False returns it instead (for a caller that must go on; threads may be left).

    Returns:
        the exit code (only with ``leave=False``).
    """
    code = 1
    try:
        stop.install()
        code = _run(factory, name, args, num_threads, single_threaded, config_errors, runtime_errors)
    except KeyboardInterrupt:            # the first stop signal, during the imports
        code = 0
    except Exception as exc:             # noqa: BLE001 - only the imports get here
        if stop.stop_requested():
            # the interrupt landed inside an extension module's import, which reported it as
            # an ImportError of its own (rclpy's C libraries do): it is the stop, not a fault
            code = 0
        else:
            stop.enter(stop.STOPPING)
            traceback.print_exc()
            print(f"{name}: internal error: {type(exc).__name__}: {one_line(exc)}", file=sys.stderr, flush=True)
            code = 1
    if leave:
        stop.leave(code)
    stop.enter(stop.STOPPING)
    return code


def _run(factory, name, args, num_threads, single_threaded, config_errors, runtime_errors) -> int:
    print(f"{name}: starting", file=sys.stderr, flush=True)
    # phase STARTING: only imports; a stop signal raises KeyboardInterrupt out of them
    config_types = tuple(resolve(e) for e in config_errors) + (ParameterError,)
    runtime_types = tuple(resolve(e) for e in runtime_errors)
    make_node = resolve(factory)                   # the node module's imports
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from .executor import CellExecutor

    stop.enter(stop.BUILDING)                      # from here a stop is a flag, never an exception
    if stop.stop_requested():
        return 0
    node = executor = None
    code = 0
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        executor = SingleThreadedExecutor() if single_threaded else CellExecutor(num_threads)
        if not stop.stop_requested():
            node = make_node()
            executor.add_node(node)
            stop.enter(stop.RUNNING)
            try:
                while not stop.stop_requested() and rclpy.ok():
                    executor.spin_once(timeout_sec=POLL_S)
            except ExternalShutdownException:
                pass
    except config_types as exc:
        code = 2
        print(f"{name}: invalid configuration: {one_line(exc)}", file=sys.stderr, flush=True)
    except runtime_types as exc:
        code = 1
        print(f"{name}: runtime failure: {one_line(exc)}", file=sys.stderr, flush=True)
    except Exception as exc:                       # a bug: its traceback, then the one line
        code = 1
        traceback.print_exc()
        print(f"{name}: internal error: {type(exc).__name__}: {one_line(exc)}", file=sys.stderr, flush=True)
    stop.enter(stop.STOPPING)
    if not _close(name, rclpy, executor, node) and code == 0:
        code = 1
    return code


def _close(name, rclpy, executor, node) -> bool:
    """Destroy the node (the rclpy context still valid), then shut rclpy down; False if the
    node's ``destroy_node`` raised."""
    ok = True
    try:
        if node is not None:
            node.destroy_node()
    except Exception:                              # noqa: BLE001 - reported; the shutdown goes on
        ok = False
        traceback.print_exc()
        print(f"{name}: internal error while destroying the node", file=sys.stderr, flush=True)
    if executor is not None:
        try:
            executor.shutdown(timeout_sec=0)
        except Exception:                          # noqa: BLE001
            pass
    rclpy.try_shutdown()
    return ok
