"""``planner``: the ROS 2 node that plans the shared layout and publishes it (entry point).

``ros2 run fixture_planner_node planner`` / the ``planner`` console script /
``python -m fixture_planner_node.planner_node`` run :func:`main`. The node itself is
:class:`fixture_planner_node.planner_ros.PlannerNode` (action ``planner/plan``, topic
``fixture/layout``, service ``planner/get_layout``; see that module).

Why this module is this small: it imports nothing heavy at module level. :func:`main` first
installs the stop handlers (:mod:`cell_common.startup`) and only then imports rclpy, the messages, numpy and
the planner, so a Ctrl-C or SIGTERM at any moment of the start-up ends the process with exit code 0
and no traceback. Exit codes: 0 requested stop, 2 bad configuration (one line
``planner: invalid configuration: ...``), 1 runtime failure.
"""
from __future__ import annotations

import sys

from cell_common.startup import guarded_main


def _run(args=None) -> int:
    print("planner: starting", file=sys.stderr, flush=True)
    from cell_common.node_main import run_node

    from .errors import FixturePlannerError
    from .planner_ros import PlannerNode

    return run_node(PlannerNode, args=args, num_threads=4,
                    errors={FixturePlannerError: (2, "planner: invalid configuration")})


def main(args=None) -> int:
    return guarded_main(_run, args, name="planner")


def __getattr__(name):
    """``planner_node.PlannerNode`` still works (imported on first use)."""
    if name == "PlannerNode":
        from .planner_ros import PlannerNode

        return PlannerNode
    raise AttributeError(name)


if __name__ == "__main__":
    raise SystemExit(main())
