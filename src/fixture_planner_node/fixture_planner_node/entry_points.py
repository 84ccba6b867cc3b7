"""Console-script entry points of fixture_planner_node's nodes (the CLI ``fixture-planner`` has
its own ``main`` in :mod:`.cli`).

Nothing heavy is imported here: :func:`cell_common.node_main.run_node` installs the stop handlers
first and only then imports the node's module (rclpy, the messages, numpy, torch, the planner),
so SIGINT or SIGTERM at any moment of the start-up ends the process cleanly (see
``cell_common/README.md``).
"""
from __future__ import annotations

from typing import List, Optional

from cell_common.node_main import run_node


def planner(args: Optional[List[str]] = None) -> int:
    """``planner``: exit 0 after a stop (a running plan ends at its next step), 2 on a bad
    parameter, configuration, product or layout file (one line
    ``planner: invalid configuration: ...``), 1 on a failure."""
    return run_node("fixture_planner_node.planner_ros:PlannerNode", name="planner", args=args,
                    num_threads=4, config_errors=("fixture_planner_node.errors:FixturePlannerError",))
