"""Console-script entry points of cell_bringup's nodes (the CLIs ``cell-ctl``, ``cell-bringup``
and ``cell-demo`` have their own ``main``).

Nothing heavy is imported here: :func:`cell_common.node_main.run_node` installs the stop handlers
first and only then imports the node's module (rclpy, the messages, the product loader), so
SIGINT or SIGTERM at any moment of the start-up ends the process cleanly (see
``cell_common/README.md``).
"""
from __future__ import annotations

from typing import List, Optional

from cell_common.node_main import run_node


def cell_sequencer(args: Optional[List[str]] = None) -> int:
    """``cell_sequencer``: exit 0 after a stop, 2 on a bad parameter or product, 1 on a failure."""
    return run_node("cell_bringup.cell_sequencer_node:CellSequencerNode", name="cell_sequencer",
                    args=args)
