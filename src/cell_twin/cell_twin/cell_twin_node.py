"""Node `cell_twin`: the simulated cell's physical world (MuJoCo twin + device simulators).

It hosts, in this process, the DynPick emulator (pty at `dynpick_link`), the CANopen fixture
devices (`can_interface`/`can_channel`), the OnRobot screwdriver (XML-RPC on 127.0.0.1:
`screwdriver_port`) and the Robotiq Hand-E (pty at `hande_link`): the ft_sensor, balloon_hand_io
and iiwa_bridge nodes connect to them exactly as to real hardware. It reads the simulated arm's
`joint_states`, places the product on the hands of the layout received on `fixture/layout`, serves
`cell/reposition` (fixture_msgs/srv/Reposition) and publishes what the physics shows on
`cell_twin/support` (std_msgs/String, JSON: stage, lost, reason, sealed hands).

Start-up: a product that does not exist or is broken, a bad cell geometry, fixture configuration
or `layout_file`, or a bad rate ends the node with exit code 2 and one line
`cell_twin: invalid configuration: parameter NAME = VALUE: REASON`; SIGINT / SIGTERM exit 0
without a traceback (the heavy imports, MuJoCo and the device simulators, happen in the node's
construction, under the stop handlers of :func:`cell_common.startup.guarded_main`, from
the line `cell_twin: starting` on; rclpy and the messages are still imported at module level,
before that line, because the node class derives from rclpy's Node).
A `cell/reposition` request is checked first (:func:`validate_reposition`); a bad one is answered
`success=false` with `invalid request: FIELD = VALUE: REASON` and changes nothing.
"""
from __future__ import annotations

import json
import logging
import math
import os
import sys

from cell_common.node_main import run_node
from cell_common.startup import guarded_main, one_line
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from fixture_msgs.msg import FixtureLayout
from fixture_msgs.srv import Reposition

from .errors import CellTwinError

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
JOINT_NAMES = [f"iiwa_A{i}" for i in range(1, 8)]
#: largest placement-error standard deviations a Reposition request may ask for: beyond these the
#: object would not be on the hands at all (suction radii are 5..20 mm)
MAX_NOISE_M = 0.05
MAX_NOISE_RAD = 0.5


class TwinConfigError(CellTwinError, ValueError):
    """A start-up parameter (or the file it names) is invalid: ``parameter NAME = VALUE: REASON``."""

    def __init__(self, name: str, value, reason: str):
        self.name, self.value, self.reason = name, value, reason
        super().__init__(f"parameter {name} = {value!r}: {one_line(reason)}")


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


def layout_to_dict(msg: FixtureLayout) -> dict:
    return {"product": msg.product,
            "hands": [{"id": int(h.id), "model": h.model,
                       "position": [h.position.x, h.position.y, h.position.z]} for h in msg.hands]}


class CellTwinNode(Node):
    def __init__(self):
        super().__init__("cell_twin")
        self.declare_parameter("product", "screwdriver")
        self.declare_parameter("stage", 0)
        self.declare_parameter("layout_file", "")
        self.declare_parameter("cell_geometry_file", "")
        self.declare_parameter("dynpick_link", "/tmp/cell_twin/dynpick")
        self.declare_parameter("hande_link", "/tmp/cell_twin/hande")
        self.declare_parameter("screwdriver_port", 41414)
        self.declare_parameter("can_interface", "udp_multicast")
        self.declare_parameter("can_channel", "")
        self.declare_parameter("fixture_config_file", "")
        self.declare_parameter("joint_names", JOINT_NAMES)
        self.declare_parameter("support_rate_hz", 10.0)
        p = self.get_parameters_by_prefix("")
        rate = p["support_rate_hz"].value
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not math.isfinite(rate) \
                or not 0.1 <= rate <= 1000.0:
            raise TwinConfigError("support_rate_hz", rate, "must be a finite number in [0.1, 1000] Hz")

        from balloon_hand_io.config import load_config
        from balloon_hand_io.errors import BalloonHandIoError
        from fixture_planner_node.errors import FixturePlannerError
        from fixture_planner_node.products.loader import load_product
        from iiwa_bridge.config import load_cell_geometry
        from iiwa_bridge.errors import IiwaBridgeError
        from iiwa_bridge.kinematics import IiwaKinematics

        from .simulated_cell import SimulatedCell, SimulatedCellConfig

        def loaded(name, load):
            """``load()``, its library's error turned into one line naming the parameter."""
            try:
                return load()
            except (FixturePlannerError, BalloonHandIoError, IiwaBridgeError, CellTwinError, OSError,
                    ValueError) as exc:
                raise TwinConfigError(name, p[name].value, str(exc)) from None

        product = loaded("product", lambda: load_product(p["product"].value))
        stage = p["stage"].value
        if isinstance(stage, bool) or not isinstance(stage, int) or not 0 <= stage < len(product.stages):
            raise TwinConfigError("stage", stage, f"must be a stage index of {product.name!r} "
                                                  f"in [0, {len(product.stages) - 1}]")
        geometry = loaded("cell_geometry_file", lambda: load_cell_geometry(p["cell_geometry_file"].value or None))
        fixture_config = loaded("fixture_config_file", lambda: load_config(p["fixture_config_file"].value or None))
        layout = None
        if p["layout_file"].value:
            def read_layout():
                with open(p["layout_file"].value) as f:
                    return json.load(f)
            layout = loaded("layout_file", read_layout)
        for link in ("dynpick_link", "hande_link"):
            os.makedirs(os.path.dirname(p[link].value) or ".", exist_ok=True)
        config = SimulatedCellConfig(dynpick_link=p["dynpick_link"].value,
                                     hande_link=p["hande_link"].value,
                                     screwdriver_port=p["screwdriver_port"].value,
                                     can_interface=p["can_interface"].value,
                                     can_channel=p["can_channel"].value)
        self.joint_names = list(p["joint_names"].value)
        self.n_stages = len(product.stages)
        self.cell = SimulatedCell(
            product, geometry, config,
            fixture_config=fixture_config,
            stage=stage,
            kinematics_factory=lambda: IiwaKinematics(tool_offsets=geometry.tool_offsets())).start()

        group = ReentrantCallbackGroup()
        self.create_subscription(JointState, "joint_states", self.on_joint_states, 10)
        self.create_subscription(FixtureLayout, "fixture/layout", self.on_layout, LATCHED,
                                 callback_group=group)
        self.create_service(Reposition, "cell/reposition", self.on_reposition, callback_group=group)
        self.support_pub = self.create_publisher(String, "cell_twin/support", LATCHED)
        self.create_timer(1.0 / rate, self.publish_support)
        self._lost = None
        if layout is not None:
            try:
                self.get_logger().info(self.cell.set_layout(layout))
            except (CellTwinError, ValueError, KeyError, TypeError) as exc:
                self.cell.stop()
                raise TwinConfigError("layout_file", p["layout_file"].value, str(exc)) from None
        self.get_logger().info(
            f"cell_twin: product={product.name}, DynPick at {config.dynpick_link}, Hand-E at "
            f"{config.hande_link}, screwdriver at {self.cell.screwdriver.url}, CAN "
            f"{config.can_interface} {config.can_channel or '(default group)'}")
        if not self.context.ok():
            # a stop signal arrived while this was being built (rclpy shut the context down):
            # stop here, before an executor is created on the dead context (its constructor
            # fails there and its __del__ prints a traceback)
            raise KeyboardInterrupt("stop requested during start-up")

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


def _run(args=None) -> int:
    print("cell_twin: starting", file=sys.stderr, flush=True)
    logging.basicConfig(level=logging.INFO)
    logging.getLogger("canopen").setLevel(logging.WARNING)
    logging.getLogger("pymodbus").setLevel(logging.WARNING)
    return run_node(CellTwinNode, args=args, errors={TwinConfigError: (2, "cell_twin: invalid configuration")})


def main(args=None) -> int:
    """Exit codes: 0 requested stop (SIGINT/SIGTERM), 2 bad configuration (one line), 1 failure."""
    return guarded_main(_run, args, name="cell_twin")


if __name__ == "__main__":
    raise SystemExit(main())
