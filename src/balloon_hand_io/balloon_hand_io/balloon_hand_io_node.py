"""ROS 2 node ``balloon_hand_io``: wires parameters, topics, services and actions to
:class:`~balloon_hand_io.fixture.Fixture`. All logic lives in the library.

Run alone (in-process simulated devices on a ``virtual`` bus)::

    ros2 run balloon_hand_io balloon_hand_io            # or the console script: balloon_hand_io

Against the simulator in another process, or real hardware::

    balloon-hand-sim &                                  # udp_multicast (loopback-only netns!)
    balloon_hand_io --ros-args -p simulate:=false -p can_interface:=udp_multicast
    balloon_hand_io --ros-args -p simulate:=false -p can_interface:=socketcan -p can_channel:=can0
"""
from __future__ import annotations

import logging
import threading
import traceback
from dataclasses import dataclass
from typing import Optional

from cell_common.params import ParameterError, check_value, declare_parameters, param, parameter_errors
from cell_description import topics
from cell_description.qos import LATCHED, reliable
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from std_msgs.msg import Bool
from std_srvs.srv import SetBool, Trigger

from fixture_msgs.action import ApplyLayout, Grip
from fixture_msgs.msg import FixtureFault, FixtureLayout, FixtureState, HandCommand, HandState

from .canopen_devices import Valve
from .config import INTERFACES, BusConfig, FixtureConfig, default_config_path, load_config
from .errors import BalloonHandIoError, ConfigError, GoalValidationError
from .fixture import Fixture
from .sim.virtual_fixture import VirtualFixture
from .validation import LayoutHand, check_timeout, validate_apply_goal, validate_grip_goal, validate_hand_command
from .watchdog import Fault

STATE_QOS = reliable(10)
ARM_STATUS_QOS = reliable(10)
_LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN, "error": DiagnosticStatus.ERROR}


@dataclass(frozen=True)
class BalloonHandIoParams:
    """The node's parameters; the rates, holding_threshold_pa, grip_timeout_s and
    arm_status_timeout_s may change while it runs."""

    config_file: str = param("", "fixture YAML (hands, CANopen ids, limits); empty: the "
                             "package's config/fixture.yaml")
    can_interface: str = param("virtual", "python-can interface", choices=INTERFACES)
    can_channel: str = param("", "CAN channel (udp_multicast: GROUP[:PORT]); empty: the "
                             "interface's default")
    can_bitrate: int = param(500000, "CAN bitrate (real hardware only)", unit="bit/s", ge=1)
    simulate: bool = param(True, "run the simulated devices in this process")
    state_rate_hz: float = param(20.0, "fixture/state publishing rate", unit="Hz", ge=10.0,
                                 le=1000.0, read_only=False)
    diagnostics_rate_hz: float = param(1.0, "/diagnostics publishing rate", unit="Hz", ge=0.1,
                                       le=100.0, read_only=False)
    holding_threshold_pa: float = param(0.0, "vacuum below which a hand holds; 0: the YAML "
                                        "file's", unit="Pa", ge=0.0, read_only=False)
    grip_timeout_s: float = param(0.0, "longest wait for a grip; 0: the YAML file's", unit="s",
                                  ge=0.0, read_only=False)
    require_arming: bool = param(True, "motion and valve commands need fixture/arm first")
    arm_status_topic: str = param(topics.IIWA_OPERATION_ACTIVE, "the arm's operation status "
                                  "(std_msgs/Bool)", non_empty=True)
    arm_status_timeout_s: float = param(0.5, "arm status older than this counts as unknown",
                                        unit="s", gt=0.0, read_only=False)


class _RosLogHandler(logging.Handler):
    """Forwards the library's Python log records to the node's ROS logger."""

    def __init__(self, node: Node):
        super().__init__(logging.INFO)
        self._logger = node.get_logger()

    def emit(self, record: logging.LogRecord) -> None:
        text = f"[{record.name}] {record.getMessage()}"
        if record.levelno >= logging.ERROR:
            self._logger.error(text)
        elif record.levelno >= logging.WARNING:
            self._logger.warning(text)
        else:
            self._logger.info(text)


class BalloonHandIoNode(Node):
    """Balloon hands and height modules over CANopen: state, faults, ApplyLayout and Grip."""

    def __init__(self):
        super().__init__("balloon_hand_io")
        p = declare_parameters(self, BalloonHandIoParams)
        config_path = p.config_file or str(default_config_path())
        with parameter_errors("config_file", config_path, (ConfigError, OSError)):
            self.config: FixtureConfig = load_config(config_path)
        try:
            self.bus = BusConfig(p.can_interface, p.can_channel, p.can_bitrate)
        except ConfigError as exc:
            raise ParameterError(exc.field, exc.value, exc.reason) from None
        if p.simulate and self.bus.interface == "socketcan":
            raise ParameterError("simulate", True, "the simulator cannot run on socketcan; use "
                                 "virtual or udp_multicast")
        self._log_handler = _RosLogHandler(self)
        lib_log = logging.getLogger("balloon_hand_io")
        lib_log.addHandler(self._log_handler)
        lib_log.setLevel(logging.INFO)
        lib_log.propagate = False

        self.sim: Optional[VirtualFixture] = None
        if p.simulate:
            self.sim = VirtualFixture(self.config).start(self.bus)
        self.fixture = Fixture(self.config, self.bus, holding_threshold_pa=p.holding_threshold_pa or None,
                               grip_timeout_s=p.grip_timeout_s or None,
                               require_arming=p.require_arming,
                               arm_status_timeout_s=p.arm_status_timeout_s,
                               arm_status_source=p.arm_status_topic)
        self.fixture.on_fault.append(self._publish_fault)
        self.fixture.on_cleared.append(self._publish_clear)
        self._models: dict[int, str] = {}
        self._latest_layout: Optional[FixtureLayout] = None
        self._goal_lock = threading.Lock()
        self._announced_ready = False

        group = ReentrantCallbackGroup()
        self.state_pub = self.create_publisher(FixtureState, topics.FIXTURE_STATE, STATE_QOS)
        self.fault_pub = self.create_publisher(FixtureFault, topics.FIXTURE_FAULT, LATCHED)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.create_subscription(FixtureLayout, topics.FIXTURE_LAYOUT, self._on_layout, LATCHED)
        self.create_subscription(HandCommand, topics.FIXTURE_COMMAND, self._on_command, 10, callback_group=group)
        self.create_service(Trigger, topics.FIXTURE_RESET_FAULTS, self._on_reset, callback_group=group)
        self.create_service(SetBool, topics.FIXTURE_ARM, self._on_arm, callback_group=group)
        self.create_subscription(Bool, p.arm_status_topic, lambda msg: self.fixture.set_arm_status(msg.data),
                                 ARM_STATUS_QOS, callback_group=group)
        self.apply_server = ActionServer(
            self, ApplyLayout, topics.FIXTURE_APPLY_LAYOUT, execute_callback=self._execute_apply,
            goal_callback=lambda _goal: GoalResponse.ACCEPT,
            cancel_callback=lambda _goal: CancelResponse.ACCEPT, callback_group=group)
        self.grip_server = ActionServer(
            self, Grip, topics.FIXTURE_GRIP, execute_callback=self._execute_grip,
            goal_callback=lambda _goal: GoalResponse.ACCEPT,
            cancel_callback=lambda _goal: CancelResponse.ACCEPT, callback_group=group)
        timers = MutuallyExclusiveCallbackGroup()
        self.state_timer = self.create_timer(1.0 / p.state_rate_hz, self._publish_state, callback_group=timers)
        self.diag_timer = self.create_timer(1.0 / p.diagnostics_rate_hz, self._publish_diagnostics,
                                            callback_group=timers)
        self.add_post_set_parameters_callback(self._after_set_parameters)

        self.get_logger().info(
            f"balloon_hand_io parameters: config_file={config_path} can_interface={self.bus.interface} "
            f"can_channel={self.bus.channel} can_bitrate={self.bus.bitrate} simulate={p.simulate} "
            f"state_rate_hz={p.state_rate_hz} holding_threshold_pa={self.fixture.holding_threshold_pa} "
            f"grip_timeout_s={self.fixture.grip_timeout_s} require_arming={self.fixture.interlock.require_arming} "
            f"arm_status_topic={p.arm_status_topic} arm_status_timeout_s={p.arm_status_timeout_s} "
            f"hands={self.config.hand_ids}")
        self.fixture.start_background(on_error=lambda exc: self.get_logger().error(
            f"fixture not connected: {exc}; retrying"))

    # ------------------------------------------------------------------ parameters
    def _after_set_parameters(self, params) -> None:
        for param in params:
            value = check_value(BalloonHandIoParams, param.name, param.value)   # checked on set
            if param.name == "holding_threshold_pa":
                self.fixture.holding_threshold_pa = value or self.config.vacuum.holding_threshold_pa
            elif param.name == "grip_timeout_s":
                self.fixture.grip_timeout_s = value or self.config.vacuum.grip_timeout_s
            elif param.name == "arm_status_timeout_s":
                self.fixture.interlock.arm_status_timeout_s = value
            elif param.name == "state_rate_hz":
                self.state_timer.timer_period_ns = int(1e9 / value)
                self.state_timer.reset()
            elif param.name == "diagnostics_rate_hz":
                self.diag_timer.timer_period_ns = int(1e9 / value)
                self.diag_timer.reset()
            self.get_logger().info(f"parameter {param.name} = {param.value}")

    # ------------------------------------------------------------------ faults
    def _publish_fault(self, fault: Fault) -> None:
        msg = FixtureFault(active=True, hand_id=fault.hand_id, code=fault.code, description=fault.description)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.fault_pub.publish(msg)

    def _publish_clear(self) -> None:
        msg = FixtureFault(active=False, hand_id=0, code=FixtureFault.CODE_NONE, description="no fault")
        msg.header.stamp = self.get_clock().now().to_msg()
        self.fault_pub.publish(msg)

    def _on_reset(self, _request, response):
        try:
            ok, message = self.fixture.reset_faults()
        except BalloonHandIoError as exc:
            ok, message = False, f"reset failed: {exc}"
        except Exception as exc:  # noqa: BLE001 - a bug answers the request; it must not end the node
            self.get_logger().error(f"reset_faults: unexpected error\n{traceback.format_exc()}")
            ok, message = False, f"reset failed: internal error: {type(exc).__name__}: {exc}"
        response.success, response.message = ok, message
        if ok:
            self.get_logger().info(f"reset_faults: {message}")
        else:
            self.get_logger().warning(f"reset_faults: {message}")
        return response

    def _on_arm(self, request, response):
        response.success, response.message = self.fixture.arm(request.data)
        self.get_logger().info(f"fixture/arm: {response.message}")
        return response

    # ------------------------------------------------------------------ state and diagnostics
    def _publish_state(self) -> None:
        if self.fixture.ready.is_set() and not self._announced_ready:
            self._announced_ready = True
            if not self.fixture.faults:
                self._publish_clear()
            self.get_logger().info("balloon_hand_io ready: fixture connected")
        msg = FixtureState()
        stamp = self.get_clock().now().to_msg()
        msg.header.stamp = stamp
        msg.armed, msg.layout_applied = self.fixture.armed, self.fixture.layout_applied
        for r in self.fixture.read_state():
            hand = HandState(hand_id=r.hand_id, model=self._models.get(r.hand_id, ""), height=r.height_m,
                             target_height=r.target_height_m, in_position=r.in_position, valve=int(r.valve),
                             pressure=r.pressure_pa, holding=r.holding, fault=r.fault,
                             fault_reason=r.fault_reason)
            hand.header.stamp = stamp
            msg.hands.append(hand)
        self.state_pub.publish(msg)

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        for d in self.fixture.diagnostics():
            msg.status.append(DiagnosticStatus(
                level=_LEVELS[d.level], name=f"balloon_hand_io: {d.name}", message=d.message,
                hardware_id=d.hardware_id, values=[KeyValue(key=k, value=v) for k, v in d.values.items()]))
        self.diag_pub.publish(msg)

    # ------------------------------------------------------------------ inputs
    def _on_layout(self, msg: FixtureLayout) -> None:
        self._latest_layout = msg
        if not self._models:
            self._models = {h.id: h.model for h in msg.hands}
        self.get_logger().info(f"layout received for '{msg.product}': "
                               + ", ".join(f"hand {h.id} {h.model} z={h.position.z:.4f}" for h in msg.hands))

    def _on_command(self, msg: HandCommand) -> None:
        """A topic has no answer: a refusal is a warning here and counted in /diagnostics.
        Every field is validated first (:mod:`.validation`), then the interlocks decide."""
        try:
            hand, height, valve = validate_hand_command(msg.hand_id, msg.move, msg.height, msg.valve, self.config)
        except GoalValidationError as exc:
            self._refused(exc)
            self.get_logger().warning(f"hand command refused: {exc}")
            return
        try:
            self.fixture.hand_command(hand, height_m=height, valve=None if valve is None else Valve(valve))
        except (BalloonHandIoError, ValueError, KeyError) as exc:
            reason = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
            self.get_logger().warning(f"hand command refused: {reason}")

    # ------------------------------------------------------------------ actions
    def _refused(self, exc: GoalValidationError) -> None:
        """Count an invalid goal or command like an interlock refusal (/diagnostics)."""
        self.fixture.interlock.record_refusal(str(exc))

    def _invalid(self, goal_handle, result, exc: GoalValidationError):
        """A ROS 2 goal response carries no reason: the goal was accepted and ends here, aborted
        with the reason in ``result.message``; nothing was sent to a device."""
        self._refused(exc)
        return self._finish(goal_handle, result, False, str(exc))

    def _execute_apply(self, goal_handle):
        goal = goal_handle.request
        result = ApplyLayout.Result()
        layout, source = (goal.layout, "layout") if goal.layout.hands else (self._latest_layout, topics.FIXTURE_LAYOUT)
        if layout is None or not layout.hands:
            try:
                check_timeout(goal.timeout_s)
            except GoalValidationError as exc:
                return self._invalid(goal_handle, result, exc)
            return self._finish(goal_handle, result, False, "no layout in the goal and none received on "
                                                            + topics.FIXTURE_LAYOUT)
        try:
            heights, timeout_s = validate_apply_goal(
                [LayoutHand(h.id, h.position.x, h.position.y, h.position.z) for h in layout.hands],
                goal.timeout_s, self.config, source)
        except GoalValidationError as exc:
            return self._invalid(goal_handle, result, exc)
        try:
            if not self._goal_lock.acquire(blocking=False):
                return self._finish(goal_handle, result, False, "busy: another apply_layout goal is running")
            try:
                def feedback(current):
                    goal_handle.publish_feedback(ApplyLayout.Feedback(
                        heights=[current[h] for h in sorted(current)]))

                outcome = self.fixture.apply_heights(heights, timeout_s=timeout_s, feedback=feedback,
                                                     cancel=lambda: goal_handle.is_cancel_requested)
            finally:
                self._goal_lock.release()
        except BalloonHandIoError as exc:
            return self._finish(goal_handle, result, False, str(exc))
        if outcome.success:
            self._models = {h.id: h.model for h in layout.hands}
        result.heights = [outcome.heights[h] for h in sorted(outcome.heights)]
        return self._finish(goal_handle, result, outcome.success, outcome.message, outcome.canceled)

    def _execute_grip(self, goal_handle):
        goal = goal_handle.request
        result = Grip.Result()
        try:
            hands, threshold_pa, timeout_s = validate_grip_goal(
                goal.grip, goal.hand_ids, goal.threshold_pa, goal.timeout_s, goal.release_holding, self.config)
        except GoalValidationError as exc:
            return self._invalid(goal_handle, result, exc)

        def feedback(pressures):
            goal_handle.publish_feedback(Grip.Feedback(pressure=[pressures[h] for h in hands]))

        try:
            if goal.grip:
                outcome = self.fixture.grip(hands, threshold_pa=threshold_pa, timeout_s=timeout_s,
                                            feedback=feedback, cancel=lambda: goal_handle.is_cancel_requested)
            else:
                outcome = self.fixture.release(hands, timeout_s=timeout_s, feedback=feedback,
                                               cancel=lambda: goal_handle.is_cancel_requested,
                                               release_holding=goal.release_holding)
        except (BalloonHandIoError, KeyError) as exc:
            return self._finish(goal_handle, result, False, str(exc).strip('"'))
        result.holding = [bool(outcome.holding[h]) for h in hands]
        return self._finish(goal_handle, result, outcome.success, outcome.message, outcome.canceled)

    def _finish(self, goal_handle, result, success: bool, message: str, canceled: bool = False):
        result.success, result.message = success, message
        if canceled:
            goal_handle.canceled()
        elif success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
            self.get_logger().warning(f"goal failed: {message}")
        return result

    # ------------------------------------------------------------------ shutdown
    def destroy_node(self):
        self.fixture.stop()
        if self.sim is not None:
            self.sim.stop()
        logging.getLogger("balloon_hand_io").removeHandler(self._log_handler)
        return super().destroy_node()


def main(args=None) -> int:
    """``python -m balloon_hand_io.balloon_hand_io_node``; the console script is
    :func:`balloon_hand_io.entry_points.balloon_hand_io` (stop handlers before this module's imports)."""
    from .entry_points import balloon_hand_io

    return balloon_hand_io(args)


if __name__ == "__main__":
    raise SystemExit(main())
