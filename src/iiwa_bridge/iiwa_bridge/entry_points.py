"""Console-script entry points of iiwa_bridge's nodes.

Nothing heavy is imported here: :func:`cell_common.node_main.run_node` installs the stop handlers
first and only then imports the node's module (rclpy, the messages, numpy, pinocchio), so SIGINT
or SIGTERM at any moment of the start-up ends the process cleanly (see ``cell_common/README.md``).
"""
from __future__ import annotations

from typing import List, Optional

from cell_common.node_main import run_node


def iiwa_bridge(args: Optional[List[str]] = None) -> int:
    """``iiwa_bridge``: exit 0 after a stop (the arm held), 2 on a bad parameter or
    configuration file (``ConfigError``), 1 on any other start-up failure."""
    return run_node("iiwa_bridge.iiwa_bridge_node:IiwaBridgeNode", name="iiwa_bridge", args=args,
                    num_threads=4, config_errors=("iiwa_bridge.errors:ConfigError",),
                    runtime_errors=("iiwa_bridge.errors:IiwaBridgeError",))
