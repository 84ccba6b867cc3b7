"""Launch the whole cell on a real ROS 2 Jazzy install: `ros2 launch cell_bringup cell.launch.py`.

`sim:=true` (default) runs the simulated cell: the MuJoCo twin hosting the device simulators,
and every driver pointed at them with the simulated cell's parameters. `sim:=false` runs the
real devices (SocketCAN `can_channel`, the DynPick on `ft_port`, the OnRobot screwdriver at
`screwdriver_url`, the Hand-E on `gripper_port`, the iiwa through its joint trajectory
controller) with every node's real-cell defaults. The node list and parameters come from
`cell_bringup.node_specs`, the same lists `cell-bringup` starts as separate processes.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from cell_bringup.node_specs import real_cell, sim_cell

#: where the twin creates its device links and serves the screwdriver in simulation
SIM_DEV_DIR = "/tmp/cell_twin"
SIM_SCREWDRIVER_PORT = 41414

ARGUMENTS = {
    "sim": "true",
    "product": "screwdriver",
    "layout_file": "",
    "quick": "false",
    "bags_dir": "bags",
    "bag_name": "",
    "ft_port": "/dev/ttyUSB0",
    "can_channel": "can0",
    "screwdriver_url": "http://192.168.1.1:41414/",
    "gripper_port": "/dev/ttyUSB1",
}


def _nodes(context):
    arg = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    common = dict(product=arg["product"], bags_dir=arg["bags_dir"], bag_name=arg["bag_name"],
                  layout_file=arg["layout_file"] or None)
    if arg["sim"] == "true":
        specs = sim_cell(dev_dir=SIM_DEV_DIR, screwdriver_port=SIM_SCREWDRIVER_PORT,
                         quick=arg["quick"] == "true", **common)
    else:
        specs = real_cell(ft_port=arg["ft_port"], can_channel=arg["can_channel"],
                          screwdriver_url=arg["screwdriver_url"], gripper_port=arg["gripper_port"], **common)
    # the device processes' priority (NodeSpec.nice); `nice` runs the node at its default priority
    # where the user may not raise it
    return [Node(package=s.package, executable=s.executable, name=s.name, parameters=[s.params],
                 output="screen", **({"prefix": f"nice -n {s.nice}"} if s.nice else {})) for s in specs]


def generate_launch_description():
    declared = [DeclareLaunchArgument(name, default_value=default,
                                      **({"choices": ["true", "false"]} if default in ("true", "false") else {}))
                for name, default in ARGUMENTS.items()]
    return LaunchDescription([*declared, OpaqueFunction(function=_nodes)])
