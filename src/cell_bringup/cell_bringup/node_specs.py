"""Which node processes make up the cell, with which parameters: one list for the simulated cell
and one for the real one, shared by `cell-bringup` (here, one process per node) and
`launch/cell.launch.py` (on a Jazzy install with `launch`). Plain Python: no rclpy, no launch.

Parameter values are str, int, float, bool or lists of them, as both `--ros-args -p` and
launch_ros take them.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

__all__ = ["NodeSpec", "DEVICE_NICE", "SIM_BRIDGE_PARAMS", "SIM_SEQUENCER_PARAMS", "sim_cell", "real_cell"]


@dataclass(frozen=True)
class NodeSpec:
    name: str           # node (and process) name
    package: str
    executable: str     # what `ros2 run PACKAGE EXECUTABLE` starts
    params: dict
    #: nice value for the process (negative = scheduled ahead of ordinary work; needs root or
    #: CAP_SYS_NICE, else the process runs at the default priority). Device drivers and the
    #: devices' simulator get one so that a busy machine does not silence a heartbeat or a
    #: sensor stream that real hardware would keep sending.
    nice: int = 0


#: the nice value of the processes that stand for hardware or drive it (see NodeSpec.nice)
DEVICE_NICE = -10


#: The simulated arm moves faster than the bridge's real-cell defaults so that the paper's whole
#: protocol (99 trials) fits the demo's time; loads are still applied at fixed rates.
SIM_BRIDGE_PARAMS = {
    "motion.max_linear_speed_m_s": 0.5,
    "motion.max_linear_acc_m_s2": 3.0,
    "motion.max_angular_speed_rad_s": 1.0,
    "motion.joint_velocity_scale": 1.0,
    "screw.approach_height_m": 0.015,
    "component.pull_speed_m_s": 0.01,
    "component.max_pull_distance_m": 0.05,
    "component.approach_height_m": 0.015,
    "component.descend_speed_m_s": 0.1,
    # the twin's fingers close on a 20 mm part: open to 30 mm and close at the Hand-E's top speed
    # instead of the full 50 mm stroke at 50 mm/s (about 0.9 s less per gripper trial)
    "component.open_width_m": 0.03,
    "component.grasp_speed_m_s": 0.15,
    "directional.approach_height_m": 0.015,
    "directional.default_translation_rate_m_s": 0.004,
    "directional.default_rotation_rate_rad_s": 0.04,
    # eight processes share two cores here: a 50 Hz stream can pause for half a second without
    # the sensor having stopped (0.503-0.508 s seen at load 3-7). The arm rests from
    # limits.input_hold_s (0.15 s) on, so a longer watchdog adds no load: it fails the trial
    # only after 1 s of silence (the real cell: 0.25 s)
    "limits.ft_timeout_s": 1.0,
    # ... and so can the fixture's 20 Hz state (the real cell: 0.3 s)
    "limits.fixture_state_timeout_s": 1.0,
    # ... and the sequencer's 10 Hz lease, which runs at the default priority (0.503-0.508 s
    # seen at load 8-20): the arm still stops 1 s after its client fell silent (the real cell: 0.5 s)
    "client_lease_timeout_s": 1.0,
}
#: The twin's object is at rest a few control cycles after a trial; the real cell keeps the
#: sequencer's 0.5 s default.
SIM_SEQUENCER_PARAMS = {"stationary_s": 0.25}


def _common(product: str, bags_dir: Path | str, bag_name: str, layout_file, sequencer: dict) -> list[NodeSpec]:
    planner = {"product": product}
    if layout_file:
        planner["layout_file"] = str(layout_file)
    return [
        NodeSpec("recorder", "cell_recorder", "recorder", {"output_dir": str(bags_dir), "bag_name": bag_name}),
        NodeSpec("planner", "fixture_planner_node", "planner", planner),
        NodeSpec("cell_sequencer", "cell_bringup", "cell_sequencer", {"product": product, **sequencer}),
    ]


def sim_cell(product: str, dev_dir: Path | str, screwdriver_port: int, bags_dir: Path | str = "bags",
             bag_name: str = "", layout_file: Optional[Path | str] = None, quick: bool = False,
             bridge_params: Optional[dict] = None, sequencer_params: Optional[dict] = None,
             twin_params: Optional[dict] = None) -> list[NodeSpec]:
    """The simulated cell: the `cell_twin` node (MuJoCo twin hosting the DynPick emulator at
    DEV_DIR/dynpick, the Hand-E at DEV_DIR/hande, the screwdriver's XML-RPC server on
    ``screwdriver_port`` and the CANopen devices on udp_multicast) first, then the drivers
    pointed at those devices, then recorder, planner and sequencer.

    ``twin_params`` go to the `cell_twin` node only, e.g. ``{"scenario_file": PATH}``: a
    discrepancy scenario is the simulated world's truth, which no other node may see."""
    dev = Path(dev_dir)
    dynpick, hande = str(dev / "dynpick"), str(dev / "hande")
    bridge = dict(SIM_BRIDGE_PARAMS if bridge_params is None else bridge_params)
    sequencer = {"quick": quick, **(SIM_SEQUENCER_PARAMS if sequencer_params is None else sequencer_params)}
    return [
        NodeSpec("cell_twin", "cell_twin", "cell_twin",
                 {"product": product, "dynpick_link": dynpick, "hande_link": hande,
                  "screwdriver_port": int(screwdriver_port), "can_interface": "udp_multicast",
                  **(twin_params or {})},
                 nice=DEVICE_NICE),
        NodeSpec("ft_sensor", "ft_sensor_node", "ft_sensor", {"port": dynpick, "simulate": False, "rate_hz": 50.0},
                 nice=DEVICE_NICE),
        NodeSpec("balloon_hand_io", "balloon_hand_io", "balloon_hand_io",
                 {"simulate": False, "can_interface": "udp_multicast"}, nice=DEVICE_NICE),
        NodeSpec("iiwa_bridge", "iiwa_bridge", "iiwa_bridge",
                 {"backend": "sim", "tool": "both", "simulate_tools": False,
                  "screwdriver_url": f"http://127.0.0.1:{int(screwdriver_port)}/", "gripper_port": hande,
                  **bridge}, nice=DEVICE_NICE),
        *_common(product, bags_dir, bag_name, layout_file, sequencer),
    ]


def real_cell(product: str, ft_port: str = "/dev/ttyUSB0", can_channel: str = "can0",
              screwdriver_url: str = "http://192.168.1.1:41414/", gripper_port: str = "/dev/ttyUSB1",
              bags_dir: Path | str = "bags", bag_name: str = "",
              layout_file: Optional[Path | str] = None) -> list[NodeSpec]:
    """The real cell: SocketCAN, the DynPick's serial port, the OnRobot screwdriver's XML-RPC URL,
    the Hand-E's RS-485 port and the iiwa through its joint trajectory controller; every node
    with its real-cell defaults."""
    return [
        NodeSpec("ft_sensor", "ft_sensor_node", "ft_sensor", {"port": ft_port, "simulate": False, "rate_hz": 50.0},
                 nice=DEVICE_NICE),
        NodeSpec("balloon_hand_io", "balloon_hand_io", "balloon_hand_io",
                 {"simulate": False, "can_interface": "socketcan", "can_channel": can_channel}, nice=DEVICE_NICE),
        NodeSpec("iiwa_bridge", "iiwa_bridge", "iiwa_bridge",
                 {"backend": "joint_trajectory", "tool": "both", "simulate_tools": False,
                  "screwdriver_url": screwdriver_url, "gripper_port": gripper_port}, nice=DEVICE_NICE),
        *_common(product, bags_dir, bag_name, layout_file, {}),
    ]
