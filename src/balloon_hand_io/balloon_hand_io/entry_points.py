"""Console-script entry points of balloon_hand_io's nodes.

Nothing heavy is imported here: :func:`cell_common.node_main.run_node` installs the stop handlers
first and only then imports the node's module (rclpy, the messages, python-can, canopen), so
SIGINT or SIGTERM at any moment of the start-up ends the process cleanly (see
``cell_common/README.md``).
"""
from __future__ import annotations

from typing import List, Optional

from cell_common.node_main import run_node


def balloon_hand_io(args: Optional[List[str]] = None) -> int:
    """``balloon_hand_io``: exit 0 after a stop (vacuum kept), 2 on a bad parameter or fixture
    file, 1 when the bus or the simulator cannot start."""
    return run_node("balloon_hand_io.balloon_hand_io_node:BalloonHandIoNode", name="balloon_hand_io",
                    args=args, num_threads=4, config_errors=("balloon_hand_io.errors:ConfigError",),
                    runtime_errors=("balloon_hand_io.errors:BalloonHandIoError",))
