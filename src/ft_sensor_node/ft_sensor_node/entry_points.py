"""Console-script entry points of ft_sensor_node's nodes.

Nothing heavy is imported here: :func:`cell_common.node_main.run_node` installs the stop handlers
first and only then imports the node's module (rclpy, the messages, numpy, pyserial), so SIGINT
or SIGTERM at any moment of the start-up ends the process cleanly (see ``cell_common/README.md``).
"""
from __future__ import annotations

from typing import List, Optional

from cell_common.node_main import run_node


def ft_sensor(args: Optional[List[str]] = None) -> int:
    """``ft_sensor``: exit 0 after a stop, 2 on a bad parameter (or sensitivities the driver
    refuses), 1 on a failure."""
    return run_node("ft_sensor_node.ft_sensor_node:FtSensorNode", name="ft_sensor", args=args,
                    num_threads=2, config_errors=("ft_sensor_node.errors:ConfigError",))
