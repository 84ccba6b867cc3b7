"""``planner``: the ROS 2 node that plans the shared layout and publishes it.

``ros2 run fixture_planner_node planner`` / the ``planner`` console script
(:func:`fixture_planner_node.entry_points.planner`) / ``python -m fixture_planner_node.planner_node``
run the node :class:`fixture_planner_node.planner_ros.PlannerNode` (action ``planner/plan``, topic
``fixture/layout``, service ``planner/get_layout``; see that module).

This module imports nothing heavy at module level: the stop handlers
(:mod:`cell_common.stop_signals`) are installed and ``planner: starting`` printed before rclpy,
the messages, numpy and the planner are imported, so a Ctrl-C or SIGTERM at any moment of the
start-up ends the process with exit code 0 and no traceback. Exit codes: 0 requested stop,
2 bad configuration (one line ``planner: invalid configuration: ...``), 1 runtime failure.
"""
from __future__ import annotations

from .entry_points import planner as main

__all__ = ["main"]


def __getattr__(name):
    """``planner_node.PlannerNode`` still works (imported on first use)."""
    if name == "PlannerNode":
        from .planner_ros import PlannerNode

        return PlannerNode
    raise AttributeError(name)


if __name__ == "__main__":
    raise SystemExit(main())
