"""iiwa_bridge node: wires the arm backend, the tool, the safety guard and the operations
(:class:`~iiwa_bridge.runner.BridgeCore`) to ROS. All logic lives in the library.

Interfaces (relative names; with the default namespace):
- action ``/iiwa/run_operation`` (``fixture_msgs/action/RunOperation``): one goal at a time,
  cancelable; feedback every ``feedback_period_s``.
- service ``/iiwa/arm`` (``std_srvs/srv/SetBool``): arm/disarm; motion on the real backend needs it.
- publishes ``/joint_states`` (sim backend, every control period), ``/iiwa/tcp_pose``
  (``geometry_msgs/PoseStamped``, robot base frame "iiwa_base") and ``/iiwa/operation_active``
  (``std_msgs/Bool``, reliable, volatile, depth 1; at 10 Hz and on every change).
- subscribes ``/ft_sensor/wrench`` (reliable, depth 100; each sample's stamp gives its age),
  ``/fixture/fault`` (reliable, transient-local), ``/fixture/state`` (reliable, depth 10: the
  fixture supervisor's liveness), ``/iiwa/operation_lease`` (``std_msgs/String``, best effort so
  that any publisher matches, depth 10: the client's lease); on the real backend the driver's
  joint states, optionally its external-wrench estimate.
- watches the subscriber count of the action's feedback topic while a goal runs: a client that
  exits without a lease is noticed when its feedback subscription disappears.

A goal response carries no reason, so a goal with a bad field is *accepted* and at once aborted
with ``failure_reason`` = ``invalid goal: <field> = <value>: <rule>`` (nothing moves, no tool is
called; :mod:`iiwa_bridge.goal_validation`); only a goal that arrives while another runs is
rejected (logged with the reason). No callback lets an exception out: the executor would end the
spin with it, and a NaN target once did so from the control tick, leaving the execute callback
looping on an operation nobody ticked (the process could not exit, every later goal waited
forever). An unexpected exception ends the one operation with ``internal_error: ...``, holding
the arm, and the node stays ready for the next goal.
"""
from __future__ import annotations

import threading
import time
import traceback
from dataclasses import dataclass
from typing import List

import numpy as np
from cell_common.params import check_value, declare_parameters, declare_value, param, parameter_errors
from cell_description import topics
from cell_description.qos import best_effort, latched, reliable
from fixture_msgs.action import RunOperation
from fixture_msgs.msg import FixtureFault, FixtureState
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import SetBool

from .backend.sim import SimulatedArm
from .config import BridgeConfig, load_bridge_config, load_cell_geometry
from .conversions import array_to_wrench, goal_from_msg, se3_to_pose, stamp_age_s, wrench_to_array
from .errors import ConfigError, IiwaBridgeError
from .kinematics import JOINT_NAMES, IiwaKinematics
from .runner import BridgeCore
from .tools.adapters import GripperTool, ScrewdriverTool
from .tools.onrobot_screwdriver import DEFAULT_URL, OnRobotScrewdriver
from .tools.robotiq_hande import RobotiqHandE

WRENCH_QOS = reliable(100)
LATCHED_QOS = latched(1)
FIXTURE_STATE_QOS = reliable(10)
# best effort: matches a reliable and a best-effort publisher alike; a lost renewal is covered
# by the next one (10 Hz against a 0.5 s timeout)
LEASE_QOS = best_effort(10)
ACTIVE_QOS = reliable(1)
ACTIVE_PERIOD_S = 0.1
# the execute callback ends a running operation (internal_error, arm held) when the control loop
# did not complete a cycle for this long: nothing would stop the arm or finish the goal otherwise.
# Well above the stalls a loaded host produces (StallGuard handles those, 0.1 s and up).
CONTROL_LOOP_TIMEOUT_S = 3.0



@dataclass(frozen=True)
class IiwaBridgeParams:
    """The node's own parameters (fixed at start-up except feedback_period_s). The keys of the
    bridge configuration (``limits.max_force_n``, ...) are declared from ``config_file`` on top
    of these and checked by :class:`~iiwa_bridge.config.BridgeConfig`."""

    backend: str = param("sim", "arm backend", choices=("sim", "joint_trajectory"))
    tool: str = param("screwdriver", "tool on the flange; both: a tool changer",
                      choices=("screwdriver", "gripper", "both"))
    config_file: str = param("", "bridge configuration YAML; empty: the package's config/iiwa_bridge.yaml")
    cell_geometry_file: str = param("", "cell geometry YAML; empty: cell_description's config/cell_geometry.yaml")
    urdf_file: str = param("", "arm URDF; empty: cell_description's urdf/iiwa14.urdf")
    wrench_topic: str = param(topics.FT_WRENCH, "F/T samples (geometry_msgs/WrenchStamped)", non_empty=True)
    fault_topic: str = param(topics.FIXTURE_FAULT, "fixture faults (fixture_msgs/FixtureFault)", non_empty=True)
    fixture_state_topic: str = param(topics.FIXTURE_STATE, "fixture supervisor's state (liveness)", non_empty=True)
    lease_topic: str = param(topics.IIWA_OPERATION_LEASE, "clients' operation leases (std_msgs/String)",
                             non_empty=True)
    operation_active_topic: str = param(topics.IIWA_OPERATION_ACTIVE, "published operation status "
                                        "(std_msgs/Bool)", non_empty=True)
    joint_states_topic: str = param(topics.JOINT_STATES, "joint states (published by the sim backend, "
                                    "read from the driver otherwise)", non_empty=True)
    tcp_pose_topic: str = param(topics.IIWA_TCP_POSE, "published TCP pose", non_empty=True)
    command_topic: str = param("joint_trajectory_controller/joint_trajectory", "trajectory "
                               "commands (joint_trajectory backend)", non_empty=True)
    external_wrench_topic: str = param("", "the driver's external-wrench estimate; empty: none "
                                       "(lbr: force_torque_broadcaster/wrench)")
    action_name: str = param(topics.IIWA_RUN_OPERATION, "RunOperation action", non_empty=True)
    arm_service: str = param(topics.IIWA_ARM, "arm/disarm service (std_srvs/SetBool)", non_empty=True)
    base_frame_id: str = param("iiwa_base", "frame of the published TCP pose", non_empty=True)
    joint_names: List[str] = param(list(JOINT_NAMES), "the driver's joint names, in A1..A7 order", length=7)
    initial_joint_positions_rad: List[float] = param([0.0] * 7, "sim backend's start; all zero: "
                                                     "the configuration's home", unit="rad", length=7)
    screwdriver_url: str = param(DEFAULT_URL, "OnRobot screwdriver XML-RPC URL", non_empty=True)
    screwdriver_t_index: int = param(0, "OnRobot tool index", ge=0)
    gripper_port: str = param("/dev/ttyUSB0", "Robotiq Hand-E serial port", non_empty=True)
    gripper_device_id: int = param(9, "Robotiq Hand-E Modbus id", ge=1, le=247)
    simulate_tools: bool = param(True, "run simulated tools in this process")
    simulated_object_width_m: float = param(0.02, "width of the part the simulated Hand-E closes "
                                            "on", unit="m", ge=0.0, le=0.05)
    require_ft: bool = param(True, "refuse operations without fresh F/T samples")
    require_fixture_state: bool = param(True, "refuse operations without a live fixture supervisor")
    client_lease_timeout_s: float = param(0.5, "a client lease older than this ends its "
                                          "operation; 0: leases ignored", unit="s", ge=0.0)
    joint_state_timeout_s: float = param(0.2, "joint states older than this stop the arm", unit="s", gt=0.0)
    feedback_period_s: float = param(0.1, "RunOperation feedback period", unit="s", gt=0.0,
                                     read_only=False)


class IiwaBridgeNode(Node):
    def __init__(self):
        super().__init__("iiwa_bridge")
        # ---------------------------------------------------------------- parameters
        params = declare_parameters(self, IiwaBridgeParams)
        g = lambda name: getattr(params, name)  # noqa: E731

        config_file = params.config_file or None
        with parameter_errors("config_file", params.config_file, (ConfigError, OSError)):
            base_config = load_bridge_config(config_file)
        self._config_keys = list(base_config.flat())
        values = {key: declare_value(self, key, value, f"bridge configuration {key} (config_file)",
                                     read_only=False) for key, value in base_config.flat().items()}
        self.config = BridgeConfig.from_flat(values, "<parameters>")   # ConfigError: exit 2

        self.backend_kind = params.backend
        self.tool_name = params.tool
        with parameter_errors("cell_geometry_file", params.cell_geometry_file, (ConfigError, OSError)):
            self.geometry = load_cell_geometry(params.cell_geometry_file or None)
        with parameter_errors("urdf_file", params.urdf_file, (IiwaBridgeError, OSError, ValueError)):
            self.kin = IiwaKinematics(params.urdf_file or None, self.geometry.tool_offsets())
        self.base_frame_id = params.base_frame_id
        lease_timeout = params.client_lease_timeout_s
        self.feedback_period_s = params.feedback_period_s

        # ---------------------------------------------------------------- backend
        self.control_group = MutuallyExclusiveCallbackGroup()
        self.input_group = MutuallyExclusiveCallbackGroup()
        self.action_group = ReentrantCallbackGroup()
        period = self.config.control.period_s
        if self.backend_kind == "sim":
            q0 = np.asarray(g("initial_joint_positions_rad"), dtype=float)
            if not np.any(q0):
                q0 = np.asarray(self.config.motion.home_joint_positions_rad)
            self.backend = SimulatedArm(q0, self.kin.velocity_limits)
            self.joint_state_pub = self.create_publisher(JointState, g("joint_states_topic"), 10)
            self.joint_names = list(self.kin.joint_names)
        else:
            from .backend.joint_trajectory import JointTrajectoryArm
            self.joint_names = list(g("joint_names"))
            self.backend = JointTrajectoryArm(
                self, self.joint_names, g("command_topic"), g("joint_states_topic"),
                g("external_wrench_topic"), lookahead_s=self.config.control.command_lookahead_s,
                hold_time_s=period, state_timeout_s=g("joint_state_timeout_s"),
                callback_group=self.input_group)
            self.joint_state_pub = None

        # ---------------------------------------------------------------- tool
        self._simulators = []
        tool = self._make_tool(g)
        self.core = BridgeCore(self.kin, self.geometry, self.config, self.backend, self.tool_name,
                               tool, require_ft=g("require_ft"),
                               joint_state_timeout_s=g("joint_state_timeout_s"),
                               require_fixture_state=g("require_fixture_state"),
                               client_lease_timeout_s=lease_timeout)

        # ---------------------------------------------------------------- ROS wiring
        self.create_subscription(WrenchStamped, g("wrench_topic"), self._on_wrench, WRENCH_QOS,
                                 callback_group=self.input_group)
        self.create_subscription(FixtureFault, g("fault_topic"), self._on_fault, LATCHED_QOS,
                                 callback_group=self.input_group)
        self.create_subscription(FixtureState, g("fixture_state_topic"), self._on_fixture_state,
                                 FIXTURE_STATE_QOS, callback_group=self.input_group)
        self.create_subscription(String, g("lease_topic"), self._on_lease, LEASE_QOS,
                                 callback_group=self.input_group)
        self.active_pub = self.create_publisher(Bool, g("operation_active_topic"), ACTIVE_QOS)
        self._active_lock = threading.Lock()
        self._active_last: bool | None = None
        self.create_timer(ACTIVE_PERIOD_S, lambda: self._publish_active(periodic=True),
                          callback_group=self.control_group)
        # rclpy's action server publishes feedback on <action>/_action/feedback; every action
        # client subscribes to it, so its subscriber count tells whether a client is still there
        self._feedback_topic = f"{g('action_name')}/_action/feedback"
        self.tcp_pub = self.create_publisher(PoseStamped, g("tcp_pose_topic"), 10)
        self.arm_srv = self.create_service(SetBool, g("arm_service"), self._on_arm,
                                           callback_group=self.input_group)
        self._goal_lock = threading.Lock()
        self._goal_active = False
        self.action = ActionServer(
            self, RunOperation, g("action_name"), execute_callback=self._execute,
            goal_callback=self._on_goal, cancel_callback=lambda _req: CancelResponse.ACCEPT,
            callback_group=self.action_group)
        #: set when destroy_node begins: a control tick already running then may find its
        #: publishers destroyed (InvalidHandle), which is the shutdown, not an error
        self._closing = False
        self.timer = self.create_timer(period, self._control_tick, callback_group=self.control_group)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self._last_error_logged = ""

        self.get_logger().info(
            f"iiwa_bridge ready: backend={self.backend_kind} tool={self.tool_name} "
            f"simulate_tools={g('simulate_tools')} require_ft={g('require_ft')} "
            f"period={period}s max_force_n={self.config.limits.max_force_n} "
            f"max_torque_nm={self.config.limits.max_torque_nm} "
            f"workspace={list(self.config.limits.workspace_min_m)}..{list(self.config.limits.workspace_max_m)} "
            f"ft_timeout_s={self.config.limits.ft_timeout_s} "
            f"require_fixture_state={g('require_fixture_state')} "
            f"fixture_state_timeout_s={self.config.limits.fixture_state_timeout_s} "
            f"client_lease_timeout_s={lease_timeout} "
            f"requires_arming={self.backend.requires_arming} "
            f"geometry={self.geometry.source}")

    # -------------------------------------------------------------------- setup helpers
    def _make_tool(self, g):
        if self.tool_name == "both":
            return {name: self._make_one_tool(g, name) for name in ("screwdriver", "gripper")}
        return self._make_one_tool(g, self.tool_name)

    def _make_one_tool(self, g, name: str):
        simulate = g("simulate_tools")
        try:
            if name == "screwdriver":
                url = g("screwdriver_url")
                if simulate:
                    from .sim.virtual_screwdriver import VirtualScrewdriver
                    sim = VirtualScrewdriver().start()
                    self._simulators.append(sim)
                    url = sim.url
                self.get_logger().info(f"screwdriver at {url}")
                return ScrewdriverTool(OnRobotScrewdriver(url, g("screwdriver_t_index")),
                                       self.config.screw.tool_timeout_s)
            port = g("gripper_port")
            if simulate:
                from .sim.virtual_hande import VirtualHandE
                sim = VirtualHandE(object_width_m=g("simulated_object_width_m")).start()
                self._simulators.append(sim)
                port = sim.port
            self.get_logger().info(f"Hand-E gripper on {port}")
            driver = RobotiqHandE(port, g("gripper_device_id"))
            try:
                driver.connect()
            except IiwaBridgeError as exc:
                # the driver reopens the port by its path on every request: a gripper (or the
                # simulated cell) that comes up later is found then
                self.get_logger().warn(f"Hand-E not reachable yet ({exc}); retried on the next request")
            return GripperTool(driver, self.config.component.tool_timeout_s)
        except IiwaBridgeError as exc:
            self.get_logger().error(f"tool {name} unavailable: {exc}")
            return None

    def _candidate_config(self, params) -> BridgeConfig | None:
        changed = {prm.name: prm.value for prm in params if prm.name in self._config_keys}
        if not changed:
            return None
        values = {k: self.get_parameter(k).value for k in self._config_keys}
        values.update(changed)
        return BridgeConfig.from_flat(values, "<parameters>")

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Validate only (state changes in :meth:`_after_set_parameters`)."""
        for prm in params:
            if prm.name.startswith("control."):
                return SetParametersResult(successful=False,
                                           reason=f"{prm.name} is fixed at start-up (restart the node)")
        if not any(prm.name in self._config_keys for prm in params):
            return SetParametersResult(successful=True)
        if self.core.running:
            return SetParametersResult(successful=False, reason="cannot change limits during an operation")
        try:
            self._candidate_config(params)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, params) -> None:
        for prm in params:
            if prm.name == "feedback_period_s":         # checked by declare_parameters' callback
                self.feedback_period_s = check_value(IiwaBridgeParams, prm.name, prm.value)
        config = self._candidate_config(params)
        if config is not None:
            self.config = config
            self.core.update_config(config)
            self.get_logger().info(f"settings updated: {sorted(p.name for p in params)}")

    # -------------------------------------------------------------------- inputs
    def _on_wrench(self, msg: WrenchStamped) -> None:
        # the sample's age by its stamp (both on the ROS clock), applied to the arrival time on
        # the core's monotonic clock: a sample that queued or lagged counts as old as it is
        age = stamp_age_s(msg.header.stamp, self.get_clock().now().nanoseconds)
        self.core.on_wrench(wrench_to_array(msg.wrench), age_s=age)

    def _on_fixture_state(self, _msg: FixtureState) -> None:
        self.core.on_fixture_state()

    def _on_lease(self, msg: String) -> None:
        self.core.on_lease(msg.data)

    def _on_fault(self, msg: FixtureFault) -> None:
        text = f"{msg.code} (hand {msg.hand_id}): {msg.description}" if msg.active else ""
        self.core.on_fault(msg.active, text)
        if msg.active:
            self.get_logger().error(f"fixture fault ACTIVE {text}")
        else:
            self.get_logger().info("fixture fault cleared")

    def _on_arm(self, request, response):
        ok, message = self.backend.arm(bool(request.data))
        response.success, response.message = ok, message
        self.get_logger().info(f"arm request {request.data}: {message}")
        return response

    # -------------------------------------------------------------------- control loop
    def _operation_active(self) -> bool:
        with self._goal_lock:
            return self._goal_active or self.core.running

    def _publish_active(self, periodic: bool = False) -> None:
        """``operation_active`` at 10 Hz (``periodic``) and at once on every change."""
        if not self.context.ok():
            return
        active = self._operation_active()
        with self._active_lock:
            if not periodic and active == self._active_last:
                return
            self._active_last = active
            try:
                self.active_pub.publish(Bool(data=active))
            except Exception:  # noqa: BLE001 - publisher gone at shutdown
                pass

    def _control_tick(self) -> None:
        if self._closing or not self.context.ok():          # shutting down: publishers are gone
            return
        try:
            self._control_cycle()
        except Exception as exc:  # noqa: BLE001 - an exception out of a callback ends the spin
            if self._closing:      # the node was destroyed under this tick (CI: InvalidHandle at exit)
                return
            self._log_error_once(f"control tick: {type(exc).__name__}: {exc}",
                                 traceback.format_exc())

    def _log_error_once(self, message: str, details: str = "") -> None:
        """Log an unexpected error once (a cycle that fails the same way 100 times a second
        logs it once, until another error comes)."""
        if message != self._last_error_logged:
            self._last_error_logged = message
            self.get_logger().error(f"{message}\n{details}" if details else message)

    def _control_cycle(self) -> None:
        stop = self.core.step()         # never raises: a failure ends the operation (internal_error)
        if stop is not None:
            self.get_logger().warn(f"motion stopped: {stop}")
        if self.core.last_error:
            self._log_error_once(f"unexpected error in the control cycle: {self.core.last_error}")
        self._publish_active()
        if self.core.just_held is not None:
            self.get_logger().warn(f"motion holds: {self.core.just_held} (hold {self.core.config.limits.input_hold_s} s, "
                                   f"timeouts F/T {self.core.config.limits.ft_timeout_s} s, fixture state "
                                   f"{self.core.config.limits.fixture_state_timeout_s} s)")
        if self.core.stall_guard.just_stalled:
            self.get_logger().warn(
                f"control loop was not scheduled for {self.core.stall_guard.last_stall_s:.2f} s; "
                f"commanding nothing for {self.core.stall_guard.settle_s:.2f} s while inputs catch up")
        stamp = self.get_clock().now().to_msg()
        state = self.backend.state()
        if self.joint_state_pub is not None and state is not None:
            js = JointState()
            js.header.stamp = stamp
            js.name = self.joint_names
            js.position = [float(v) for v in state.q]
            js.velocity = [float(v) for v in state.dq]
            self.joint_state_pub.publish(js)
        if self.core.tcp_pose_base is not None:
            pose = PoseStamped()
            pose.header.stamp = stamp
            pose.header.frame_id = self.base_frame_id
            pose.pose = se3_to_pose(self.core.tcp_pose_base)
            self.tcp_pub.publish(pose)

    # -------------------------------------------------------------------- action
    def _on_goal(self, goal_request) -> GoalResponse:
        """Accept every goal while idle, a bad one included: its fields are checked in
        :meth:`_execute`, whose result can carry the reason (a goal response cannot)."""
        with self._goal_lock:
            if self._goal_active or self.core.running:
                goal = self.core.goal
                running = f" ({goal.kind} {goal.name!r}, phase {self.core.phase})" if goal else ""
                self.get_logger().warn(
                    f"goal rejected ({goal_request.kind} {goal_request.name!r}): an operation is "
                    f"running{running}; one goal at a time")
                return GoalResponse.REJECT
            self._goal_active = True
        self._publish_active()       # before the goal moves anything: no release from now on
        return GoalResponse.ACCEPT

    def _execute(self, goal_handle):
        """Run one goal to its result. Never raises: an unexpected exception ends the operation
        with ``internal_error: execute: ...`` (arm held) and the goal is aborted with it; the
        operation never outlives this callback."""
        try:
            return self._run_goal(goal_handle)
        except Exception as exc:  # noqa: BLE001 - one goal fails, never the action server
            reason = f"internal_error: execute: {type(exc).__name__}: {exc}"
            self.get_logger().error(f"operation failed: {reason}\n{traceback.format_exc()}")
            self.core.abort(f"execute: {type(exc).__name__}: {exc}")
            result = RunOperation.Result(success=False, failure_reason=reason)
            try:
                goal_handle.abort()
            except Exception:  # noqa: BLE001 - the handle may be terminal already
                pass
            return result
        finally:
            if self.core.running:       # never leave an operation that nobody waits for
                self.core.abort("execute: the goal ended while its operation was running")
            with self._goal_lock:
                self._goal_active = False
            self._publish_active()

    def _run_goal(self, goal_handle):
        result = RunOperation.Result()
        goal = goal_from_msg(goal_handle.request)
        self.get_logger().info(f"operation {goal.kind} {goal.name!r} target {goal.target}")
        try:
            self.core.start(goal)
        except IiwaBridgeError as exc:
            result.success, result.failure_reason = False, str(exc)
            self.get_logger().error(f"operation refused: {exc}")
            goal_handle.abort()
            return result
        holders = self.core.lease_holders
        self.get_logger().info(f"operation leased by {', '.join(holders)}" if holders else
                               "operation not leased (no client lease within "
                               f"{self.core.client_lease_timeout_s} s); client watched by its "
                               "feedback subscription only")
        done = threading.Event()
        canceled = False
        feedback_subscribers = 0
        cycles, cycle_seen = self.core.cycles, time.monotonic()
        while self.core.running:
            # the control loop must keep cycling: it is what stops the arm and ends the goal
            if self.core.cycles != cycles:
                cycles, cycle_seen = self.core.cycles, time.monotonic()
            elif time.monotonic() - cycle_seen > CONTROL_LOOP_TIMEOUT_S:
                self.core.abort(f"{goal.name or goal.kind}: waited {CONTROL_LOOP_TIMEOUT_S:g} s "
                                f"for the control loop to run a cycle (phase {self.core.phase})")
                break
            if (waiting := self.core.long_wait()) is not None:
                self.get_logger().warn(waiting)
            if goal_handle.is_cancel_requested and not canceled:
                canceled = True
                self.core.cancel()
            count = self.count_subscribers(self._feedback_topic)
            if count > 0:
                feedback_subscribers = max(feedback_subscribers, count)
            elif feedback_subscribers > 0:
                self.core.client_gone(f"action feedback topic {self._feedback_topic} lost its "
                                      f"last subscriber (the client exited)")
            fb = RunOperation.Feedback()
            fb.phase = self.core.phase
            if self.core.tcp_pose_base is not None:
                fb.tcp_pose = se3_to_pose(self.core.tcp_pose_base)
            if self.core.wrench_delta is not None:
                fb.wrench = array_to_wrench(self.core.wrench_delta)
            goal_handle.publish_feedback(fb)
            done.wait(self.feedback_period_s)
        outcome = self.core.result
        if outcome is None:
            raise RuntimeError("the operation ended without a result")
        result.success = bool(outcome.success)
        result.failure_reason = outcome.failure_reason
        result.peak_wrench = array_to_wrench(outcome.peak_abs)
        result.duration = float(outcome.duration_s)
        self.get_logger().info(f"operation {goal.kind} {'succeeded' if outcome.success else 'failed'}"
                               f"{': ' + outcome.failure_reason if outcome.failure_reason else ''}; "
                               f"peak {np.round(outcome.peak_abs, 3).tolist()}; phases "
                               + ", ".join(f"{name} {dt:.2f} s" for name, dt in outcome.phases))
        if canceled and not outcome.success:
            goal_handle.canceled()
        elif outcome.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def destroy_node(self):
        self._closing = True
        self.core.close()
        for sim in self._simulators:
            sim.stop()
        for worker in self.core.tool_workers.values():
            if worker.tool is not None:
                worker.tool.close()
        return super().destroy_node()


def main(args=None) -> int:
    """``python -m iiwa_bridge.iiwa_bridge_node``; the console script is
    :func:`iiwa_bridge.entry_points.iiwa_bridge` (stop handlers before this module's imports)."""
    from .entry_points import iiwa_bridge

    return iiwa_bridge(args)


if __name__ == "__main__":
    raise SystemExit(main())
