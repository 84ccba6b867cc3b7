"""Console-script entry points of cell_twin's nodes.

Nothing heavy is imported here (``cell_twin/__init__`` imports its names on first use):
:func:`cell_common.node_main.run_node` installs the stop handlers first and only then imports
the node's module (rclpy, the messages; MuJoCo and the device simulators in the node's
construction), so SIGINT or SIGTERM at any moment of the start-up ends the process cleanly (see
``cell_common/README.md``).
"""
from __future__ import annotations

import logging
from typing import List, Optional

from cell_common.node_main import run_node


def cell_twin(args: Optional[List[str]] = None) -> int:
    """``cell_twin``: exit 0 after a stop, 2 on a bad parameter, product, geometry, fixture
    configuration or layout file (one line), 1 on a failure."""
    logging.basicConfig(level=logging.INFO)
    logging.getLogger("canopen").setLevel(logging.WARNING)
    logging.getLogger("pymodbus").setLevel(logging.WARNING)
    return run_node("cell_twin.cell_twin_node:CellTwinNode", name="cell_twin", args=args)
