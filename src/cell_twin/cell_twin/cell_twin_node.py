"""Node `cell_twin`: the simulated cell's physical world (MuJoCo twin + device simulators).

It hosts, in this process, the DynPick emulator (pty at `dynpick_link`), the CANopen fixture
devices (`can_interface`/`can_channel`), the OnRobot screwdriver (XML-RPC on 127.0.0.1:
`screwdriver_port`) and the Robotiq Hand-E (pty at `hande_link`): the ft_sensor, balloon_hand_io
and iiwa_bridge nodes connect to them exactly as to real hardware. It reads the simulated arm's
`joint_states`, places the product on the hands of the layout received on `fixture/layout`, serves
`cell/reposition` (fixture_msgs/srv/Reposition) and publishes what the physics shows on
`cell_twin/support` (std_msgs/String, JSON: stage, lost, reason, sealed hands).

Start-up: a product that does not exist or is broken, a bad cell geometry, fixture configuration
or `layout_file`, or a bad parameter ends the node with exit code 2 and one line
`cell_twin: invalid configuration: parameter NAME = VALUE: REASON`; SIGINT / SIGTERM exit 0
without a traceback at any moment from the line `cell_twin: starting` on (the console script is
:func:`cell_twin.entry_points.cell_twin`; :func:`cell_common.node_main.run_node` installs the
stop handlers before this module and MuJoCo are imported).
A `cell/reposition` request is checked first (:func:`validate_reposition`); a bad one is answered
`success=false` with `invalid request: FIELD = VALUE: REASON` and changes nothing.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from typing import List

from cell_common.params import ParameterError, declare_parameters, param, parameter_errors
from cell_description import topics
from cell_description.qos import LATCHED
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from fixture_msgs.msg import FixtureLayout
from fixture_msgs.srv import Reposition

from .errors import CellTwinError

JOINT_NAMES = [f"iiwa_A{i}" for i in range(1, 8)]
#: largest placement-error standard deviations a Reposition request may ask for: beyond these the
#: object would not be on the hands at all (suction radii are 5..20 mm)
MAX_NOISE_M = 0.05
MAX_NOISE_RAD = 0.5


class TwinConfigError(CellTwinError, ParameterError):
    """A start-up parameter (or the file it names) is invalid: ``parameter NAME = VALUE: REASON``."""


@dataclass(frozen=True)
class CellTwinParams:
    """The twin node's parameters (fixed at start-up)."""

    product: str = param("screwdriver", "the product: a built-in name or a product folder", non_empty=True)
    stage: int = param(0, "the stage the object starts in", ge=0)
    layout_file: str = param("", "layout JSON placed at start; empty: wait for fixture/layout")
    cell_geometry_file: str = param("", "cell geometry YAML; empty: cell_description's config/cell_geometry.yaml")
    dynpick_link: str = param("/tmp/cell_twin/dynpick", "path of the DynPick emulator's pty link", non_empty=True)
    hande_link: str = param("/tmp/cell_twin/hande", "path of the Hand-E emulator's pty link", non_empty=True)
    screwdriver_port: int = param(41414, "XML-RPC port of the screwdriver (127.0.0.1)", ge=1, le=65535)
    can_interface: str = param("udp_multicast", "python-can interface of the CANopen devices",
                               choices=("virtual", "udp_multicast", "socketcan"))
    can_channel: str = param("", "CAN channel; empty: the interface's default")
    fixture_config_file: str = param("", "fixture YAML; empty: balloon_hand_io's config/fixture.yaml")
    joint_names: List[str] = param(JOINT_NAMES, "the arm's joint names in joint_states, A1..A7", length=7)
    support_rate_hz: float = param(10.0, "cell_twin/support publishing rate", unit="Hz", ge=0.1, le=1000.0)
    scenario_file: str = param("", "discrepancy scenario YAML (cell_twin.scenario): the twin's truth "
                               "when the product is not what its file says; empty: the file is the truth")


class RepositionRequestError(CellTwinError, ValueError):
    """A Reposition request field is invalid: ``invalid request: FIELD = VALUE: REASON``."""

    def __init__(self, field: str, value, reason: str):
        self.field, self.value, self.reason = field, value, reason
        super().__init__(f"invalid request: {field} = {value!r}: {reason}")


def validate_reposition(stage, noise_m, noise_rad, n_stages: int) -> None:
    """A Reposition request: ``stage`` one of the product's stages, ``noise_m`` [m] and
    ``noise_rad`` [rad] finite, >= 0 and at most :data:`MAX_NOISE_M` / :data:`MAX_NOISE_RAD`
    (plain Python; the node answers the error's message)."""
    if isinstance(stage, bool) or not isinstance(stage, int) or not 0 <= stage < n_stages:
        raise RepositionRequestError("stage", stage, f"must be a stage index in [0, {n_stages - 1}]")
    for field, value, bound, unit in (("noise_m", noise_m, MAX_NOISE_M, "m"),
                                      ("noise_rad", noise_rad, MAX_NOISE_RAD, "rad")):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
            raise RepositionRequestError(field, value, f"must be a finite number >= 0 {unit}")
        if value > bound:
            raise RepositionRequestError(field, value, f"must be at most {bound:g} {unit} (a standard deviation)")


def describe_truth(scenario, product) -> str:
    """One line: each stage's true mass and CoG beside the file's, and the weakened hands."""
    from .scenario import truth_table

    table = truth_table(scenario, product)
    parts = []
    for r in table["stages"]:
        off = [round(1000 * v, 1) for v in r["cog_offset_m"]]
        parts.append(f"stage {r['stage']} mass {r['mass_kg']:.4f} kg (file {r['file_mass_kg']:.4f} kg, "
                     f"{100 * r['mass_change']:+.1f} %), CoG offset {off} mm")
    for hid, f in sorted(table["weak_hands"].items()):
        parts.append(f"hand {hid} seal F_suc x{f['force_factor']:g}, T_suc x{f['torque_factor']:g}")
    return "; ".join(parts)


def layout_to_dict(msg: FixtureLayout) -> dict:
    return {"product": msg.product,
            "hands": [{"id": int(h.id), "model": h.model,
                       "position": [h.position.x, h.position.y, h.position.z]} for h in msg.hands]}


class CellTwinNode(Node):
    def __init__(self):
        super().__init__("cell_twin")
        p = declare_parameters(self, CellTwinParams)
        rate = p.support_rate_hz

        from balloon_hand_io.config import load_config
        from balloon_hand_io.errors import BalloonHandIoError
        from cell_description.errors import CellDescriptionError
        from cell_description.geometry import load_cell_geometry
        from cell_description.products import load_product
        from iiwa_bridge.kinematics import IiwaKinematics     # the arm's kinematics library (not data)

        from .simulated_cell import SimulatedCell, SimulatedCellConfig

        def loaded(name, load):
            """``load()``, its library's error turned into one line naming the parameter."""
            try:
                return load()
            except (CellDescriptionError, BalloonHandIoError, CellTwinError, OSError, ValueError) as exc:
                raise TwinConfigError(name, getattr(p, name), str(exc)) from None

        product = loaded("product", lambda: load_product(p.product))
        stage = p.stage
        if not stage < len(product.stages):
            raise TwinConfigError("stage", stage, f"must be a stage index of {product.name!r} "
                                                  f"in [0, {len(product.stages) - 1}]")
        geometry = loaded("cell_geometry_file", lambda: load_cell_geometry(p.cell_geometry_file or None))
        fixture_config = loaded("fixture_config_file", lambda: load_config(p.fixture_config_file or None))
        scenario = None
        if p.scenario_file:
            from .scenario import check_for_product, check_hand_ids, load_scenario

            def read_scenario():
                sc = load_scenario(p.scenario_file)
                check_for_product(sc, product)
                check_hand_ids(sc, fixture_config.hand_ids, "the fixture")
                return sc
            scenario = loaded("scenario_file", read_scenario)
        layout = None
        if p.layout_file:
            def read_layout():
                with open(p.layout_file) as f:
                    return json.load(f)
            layout = loaded("layout_file", read_layout)
        for link in ("dynpick_link", "hande_link"):
            with parameter_errors(link, getattr(p, link), (OSError,)):
                os.makedirs(os.path.dirname(getattr(p, link)) or ".", exist_ok=True)
        config = SimulatedCellConfig(dynpick_link=p.dynpick_link,
                                     hande_link=p.hande_link,
                                     screwdriver_port=p.screwdriver_port,
                                     can_interface=p.can_interface,
                                     can_channel=p.can_channel)
        self.joint_names = list(p.joint_names)
        self.n_stages = len(product.stages)
        self.cell = SimulatedCell(
            product, geometry, config,
            fixture_config=fixture_config,
            stage=stage,
            scenario=scenario,
            kinematics_factory=lambda: IiwaKinematics(tool_offsets=geometry.tool_offsets())).start()

        group = ReentrantCallbackGroup()
        self.create_subscription(JointState, topics.JOINT_STATES, self.on_joint_states, 10)
        self.create_subscription(FixtureLayout, topics.FIXTURE_LAYOUT, self.on_layout, LATCHED,
                                 callback_group=group)
        self.create_service(Reposition, topics.CELL_REPOSITION, self.on_reposition, callback_group=group)
        self.support_pub = self.create_publisher(String, topics.TWIN_SUPPORT, LATCHED)
        self.create_timer(1.0 / rate, self.publish_support)
        self._lost = None
        if layout is not None:
            try:
                self.get_logger().info(self.cell.set_layout(layout))
            except (CellTwinError, ValueError, KeyError, TypeError) as exc:
                self.cell.stop()
                raise TwinConfigError("layout_file", p.layout_file, str(exc)) from None
        if scenario is not None:
            self.get_logger().info(f"cell_twin: scenario {scenario.name!r} ({p.scenario_file}): "
                                   + describe_truth(scenario, product))
        self.get_logger().info(
            f"cell_twin: product={product.name}, DynPick at {config.dynpick_link}, Hand-E at "
            f"{config.hande_link}, screwdriver at {self.cell.screwdriver.url}, CAN "
            f"{config.can_interface} {config.can_channel or '(default group)'}")

    def on_joint_states(self, msg: JointState) -> None:
        index = {n: i for i, n in enumerate(msg.name)}
        try:
            self.cell.set_joint_positions([msg.position[index[n]] for n in self.joint_names])
        except KeyError:
            pass  # another robot's joint states

    def on_layout(self, msg: FixtureLayout) -> None:
        try:
            self.get_logger().info(f"layout for {msg.product!r}: {self.cell.set_layout(layout_to_dict(msg))}")
        except Exception as exc:
            self.get_logger().error(f"layout rejected: {exc}")

    def on_reposition(self, request, response):
        try:
            validate_reposition(request.stage, request.noise_m, request.noise_rad, self.n_stages)
        except RepositionRequestError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().warning(f"cell/reposition refused: {exc}")
            return response
        try:
            response.message = self.cell.reposition(request.stage, request.noise_m, request.noise_rad,
                                                    request.seed)
            response.success = True
        except Exception as exc:
            response.success, response.message = False, str(exc)
        return response

    def publish_support(self) -> None:
        state = self.cell.support()
        self.support_pub.publish(String(data=json.dumps(state)))
        lost = state.get("lost")
        if state.get("ready") and lost != self._lost:
            if lost:
                self.get_logger().warning(f"support lost at stage {state['stage']}: {state['reason']}")
            elif self._lost:
                self.get_logger().info(f"object supported again (stage {state['stage']})")
            self._lost = lost

    def destroy_node(self):
        cell = getattr(self, "cell", None)
        if cell is not None:
            cell.stop()
        return super().destroy_node()


def main(args=None) -> int:
    """``python -m cell_twin.cell_twin_node``; the console script is
    :func:`cell_twin.entry_points.cell_twin` (stop handlers before this module's imports)."""
    from .entry_points import cell_twin

    return cell_twin(args)


if __name__ == "__main__":
    raise SystemExit(main())
