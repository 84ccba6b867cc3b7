"""Console-script entry points of cell_recorder's nodes.

Nothing heavy is imported here: :func:`cell_common.node_main.run_node` installs the stop handlers
first and only then imports the node's module (rclpy, the messages), so SIGINT or SIGTERM at
any moment of the start-up ends the process cleanly (see ``cell_common/README.md``).
"""
from __future__ import annotations

from typing import List, Optional

from cell_common.node_main import run_node


def recorder(args: Optional[List[str]] = None) -> int:
    """``recorder``: exit 0 after a stop (the bag closed), 2 on a bad parameter, 1 on a failure.

    Single-threaded: the writes and the flushes never run at the same time."""
    return run_node("cell_recorder.recorder_node:RecorderNode", name="recorder", args=args,
                    single_threaded=True)
