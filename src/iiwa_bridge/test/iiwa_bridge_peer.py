"""Peer process for the iiwa_bridge cross-process tests (not collected by pytest).

Roles:
- ``scenario JSON``: plays the rest of the cell against a running iiwa_bridge node: publishes
  the F/T stream on /ft_sensor/wrench (quiet, or a scripted response, or stamped old), the
  fixture supervisor's /fixture/state at 20 Hz, the latched /fixture/fault, optionally a client
  lease on /iiwa/operation_lease at 10 Hz, calls /iiwa/arm, sends RunOperation goals and
  records /joint_states and /iiwa/tcp_pose; prints one ``REPORT {json}`` line per step. Spec
  keys besides ``steps``: ``sensors`` (default true: F/T, fixture state and fault from this
  process; false: a pure client, the sensors come from a ``sensors`` peer), ``lease`` (default
  false). A trigger ``announce`` prints ``TRIGGERED`` (the test then ``kill -9``s this
  process); ``exit`` ends the process cleanly in the middle of the goal.
- ``sensors``: only the F/T stream, the fixture state and a cleared fault, until stopped.
- ``fake_jtc``: a stand-in for ros2_control's joint_trajectory_controller + driver: subscribes to
  the JointTrajectory command topic, moves a SimulatedArm towards each streamed point and
  publishes sensor_msgs/JointState with the driver's joint names (lbr_A1..lbr_A7) at 100 Hz.
"""
import json
import sys
import threading
import time

import numpy as np
import rclpy
from cell_common.futures import wait_for_future
from fixture_msgs.action import RunOperation
from fixture_msgs.msg import FixtureFault, FixtureState, HandState
from geometry_msgs.msg import PoseStamped, WrenchStamped
from cell_common.action_client import ActionClient
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
WRENCH = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
FIXTURE_STATE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
STALE_AGE_S = 2.0                   # "stale" F/T samples are stamped this long before sending


class ClientExit(Exception):
    """A trigger ends the client in the middle of its goal (a clean exit: its node goes away)."""


class CellPeer(Node):
    """F/T publisher + fault publisher + action client + recorder."""

    def __init__(self, sensors: bool = True, lease: bool = False, name: str = "iiwa_test_peer",
                 client: bool = True):
        super().__init__(name)
        self.sensors = sensors
        self.wrench_pub = self.create_publisher(WrenchStamped, "ft_sensor/wrench", WRENCH)
        self.fault_pub = self.create_publisher(FixtureFault, "fixture/fault", LATCHED)
        self.fixture_pub = self.create_publisher(FixtureState, "fixture/state", FIXTURE_STATE)
        self.lease_pub = self.create_publisher(String, "iiwa/operation_lease", 10)
        self.fixture_mode = "on"        # on | off (the fixture supervisor died)
        self.lease = lease
        self.arm_client = self.create_client(SetBool, "iiwa/arm")
        # only a client subscribes to the action's feedback (the bridge watches that count)
        self.action = ActionClient(self, RunOperation, "iiwa/run_operation") if client else None
        self.lock = threading.Lock()
        self.joint_states = []          # (t_recv, q list)
        self.tcp = []                   # (t_recv, xyz)
        self.phase = ""
        self.feedback_phases = []
        self.wrench_mode = "quiet"      # quiet | off | script | big
        self.script = {}
        self.script_x0 = None
        self.create_subscription(JointState, "joint_states", self._on_js, 50)
        self.create_subscription(PoseStamped, "iiwa/tcp_pose", self._on_tcp, 50)
        self._last_pub = None
        self.max_pub_gap = 0.0
        # 50 Hz like the DynPick, from its own thread: independent of the executor's load
        self._running = True
        self._threads = []
        if sensors:
            self._start_loop(0.02, self._publish_wrench)
            self._start_loop(0.05, self._publish_fixture_state)    # 20 Hz like balloon_hand_io
        if lease:
            self._start_loop(0.1, self._publish_lease)            # 10 Hz, as a client must

    def _start_loop(self, period, publish):
        thread = threading.Thread(target=self._loop, args=(period, publish), daemon=True)
        thread.start()
        self._threads.append(thread)

    def _loop(self, period, publish):
        next_t = time.monotonic()
        while self._running:
            try:
                publish()
            except Exception:  # noqa: BLE001 - context gone at shutdown
                return
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))

    def _publish_fixture_state(self):
        if self.fixture_mode == "off":
            return
        msg = FixtureState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.hands = [HandState(hand_id=i, holding=True, valve=HandState.VALVE_VACUUM) for i in (1, 2, 3)]
        self.fixture_pub.publish(msg)

    def _publish_lease(self):
        self.lease_pub.publish(String(data=self.get_name()))

    def _on_js(self, msg):
        with self.lock:
            self.joint_states.append((time.monotonic(), list(msg.position)))

    def _on_tcp(self, msg):
        p = msg.pose.position
        with self.lock:
            self.tcp.append((time.monotonic(), [p.x, p.y, p.z]))

    def _publish_wrench(self):
        now = time.monotonic()
        if self._last_pub is not None:
            self.max_pub_gap = max(self.max_pub_gap, now - self._last_pub)
        self._last_pub = now
        mode = self.wrench_mode
        if mode == "off":
            return
        w = np.zeros(6)
        w[2] = -5.0                      # static preload + object weight (baseline)
        if mode == "big":
            w[0] = 500.0
        elif mode == "force40":
            w[0] = 40.0
        elif mode == "script" and self.phase == "load":
            with self.lock:
                xyz = np.array(self.tcp[-1][1]) if self.tcp else None
            if xyz is not None:
                if self.script_x0 is None:
                    self.script_x0 = xyz
                d = float(np.linalg.norm(xyz - self.script_x0))
                k, d_break = self.script.get("k", 3000.0), self.script.get("break_m", 0.003)
                f = k * d if d < d_break else 0.5
                w[0] += f
                w[4] += 0.13 * f
        msg = WrenchStamped()
        stamp = self.get_clock().now()
        if mode == "stale":
            from rclpy.duration import Duration
            stamp = stamp - Duration(seconds=STALE_AGE_S)
        msg.header.stamp = stamp.to_msg()
        msg.header.frame_id = "ft_sensor"
        (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z,
         msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z) = (float(v) for v in w)
        self.wrench_pub.publish(msg)

    def publish_fault(self, active: bool):
        msg = FixtureFault(active=active, hand_id=2, code="vacuum_lost" if active else "none",
                           description="hand 2 vacuum below threshold" if active else "")
        msg.header.stamp = self.get_clock().now().to_msg()
        self.fault_pub.publish(msg)


def wait_future(future, timeout_s):
    """The future's result, or None when the bridge did not answer in time (the scenario reports
    that instead of raising)."""
    try:
        return wait_for_future(future, timeout_s, "the bridge")
    except TimeoutError:
        return None


def run_goal(peer: CellPeer, goal_dict: dict, timeout_s: float, during=None) -> dict:
    goal = RunOperation.Goal(kind=goal_dict["kind"], name=goal_dict.get("name", ""))
    # float(): an int in a float64 field of these wheels is sent as its bit pattern (1 -> 5e-324)
    goal.target.x, goal.target.y, goal.target.z = (float(v) for v in goal_dict.get("target", [0.0] * 3))
    goal.direction.x, goal.direction.y, goal.direction.z = (float(v) for v in
                                                            goal_dict.get("direction", [0.0] * 3))
    goal.force = float(goal_dict.get("force", 0.0))
    goal.torque = float(goal_dict.get("torque", 0.0))
    goal.rate = float(goal_dict.get("rate", 0.0))
    goal.max_displacement = float(goal_dict.get("max_displacement", 0.0))
    peer.feedback_phases = []
    peer.script_x0 = None

    def on_feedback(fb):
        phase = fb.feedback.phase
        peer.phase = phase
        if not peer.feedback_phases or peer.feedback_phases[-1] != phase:
            peer.feedback_phases.append(phase)

    send = peer.action.send_goal_async(goal, feedback_callback=on_feedback)
    handle = wait_future(send, 10.0)
    if handle is None or not handle.accepted:
        return {"accepted": False}
    result_future = handle.get_result_async()
    t_action = None
    if during is not None:
        t_action = during(peer, handle)
    res = wait_future(result_future, timeout_s)
    if res is None:
        return {"accepted": True, "result": None}
    r = res.result
    peak = r.peak_wrench
    return {"accepted": True, "status": res.status, "success": r.success,
            "failure_reason": r.failure_reason, "duration": r.duration,
            "peak": [peak.force.x, peak.force.y, peak.force.z, peak.torque.x, peak.torque.y, peak.torque.z],
            "phases": list(peer.feedback_phases), "t_action": t_action}


def motion_after(peer: CellPeer, t0: float) -> dict:
    """Joint motion recorded after time t0: when the last change happened, and the spread."""
    with peer.lock:
        states = [(t, q) for t, q in peer.joint_states if t >= t0]
    if len(states) < 2:
        return {"samples": len(states)}
    last_change = t0
    for (t1, q1), (t2, q2) in zip(states, states[1:]):
        if max(abs(a - b) for a, b in zip(q1, q2)) > 1e-9:
            last_change = t2
    return {"samples": len(states), "last_change_after_s": last_change - t0,
            "spread": max(max(q[i] for _, q in states) - min(q[i] for _, q in states) for i in range(7))}


def scenario(spec: dict) -> int:
    rclpy.init()
    sensors = spec.get("sensors", True)
    peer = CellPeer(sensors=sensors, lease=spec.get("lease", False),
                    name=spec.get("name", "iiwa_test_peer"))
    executor = SingleThreadedExecutor()
    executor.add_node(peer)
    spin = threading.Thread(target=executor.spin)
    spin.start()
    code = 0
    try:
        if not peer.action.wait_for_server(timeout_sec=20.0):
            print("REPORT " + json.dumps({"step": "connect", "error": "no action server"}), flush=True)
            return 1
        deadline = time.monotonic() + 10.0
        pub = peer.wrench_pub if sensors else peer.lease_pub if peer.lease else None
        while pub is not None and pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        if sensors:
            peer.publish_fault(False)
        time.sleep(0.8)                    # F/T history for the baseline; lease renewals arrive
        for step in spec["steps"]:
            name = step["step"]
            report = {"step": name}
            peer.max_pub_gap = 0.0
            peer.wrench_mode = step.get("wrench", "quiet")
            peer.fixture_mode = step.get("fixture", "on")
            peer.script = step.get("script", {})
            if "arm" in step:
                # retry while the driver's joint states have not reached the bridge yet
                deadline = time.monotonic() + step.get("arm_wait_s", 15.0)
                while True:
                    fut = peer.arm_client.call_async(SetBool.Request(data=bool(step["arm"])))
                    resp = wait_future(fut, 5.0)
                    report["arm"] = [resp.success, resp.message] if resp else None
                    if (resp is not None and resp.success) or time.monotonic() > deadline:
                        break
                    time.sleep(0.2)
            if "fault" in step and "goal" not in step:
                peer.publish_fault(bool(step["fault"]))
                time.sleep(0.3)
            if "set_params" in step:
                from rclpy.parameter import Parameter
                from rclpy.parameter_client import AsyncParameterClient
                client = AsyncParameterClient(peer, "iiwa_bridge")
                client.wait_for_services(5.0)
                results = []
                for name, value in step["set_params"]:
                    fut = client.set_parameters([Parameter(name, value=value)])
                    resp = wait_future(fut, 5.0)
                    r = resp.results[0] if resp else None
                    results.append([r.successful, r.reason] if r else None)
                report["set_params"] = results
            if "sleep" in step:
                time.sleep(step["sleep"])
            if "goal" in step:
                trigger = step.get("trigger")

                def during(p, handle, trigger=trigger):
                    if not trigger:
                        return None
                    deadline = time.monotonic() + 20.0
                    while p.phase != trigger["phase"] and time.monotonic() < deadline:
                        time.sleep(0.005)
                    time.sleep(trigger.get("after_s", 0.0))
                    t = time.monotonic()
                    what = trigger["do"]
                    if what == "fault":
                        p.publish_fault(True)
                    elif what == "big_wrench":
                        p.wrench_mode = "big"
                    elif what == "force40":
                        p.wrench_mode = "force40"
                    elif what == "ft_off":
                        p.wrench_mode = "off"
                    elif what == "ft_stale":
                        p.wrench_mode = "stale"
                    elif what == "fixture_off":
                        p.fixture_mode = "off"
                    elif what == "announce":
                        print(f"TRIGGERED {time.time():.3f}", flush=True)
                    elif what == "exit":
                        print(f"EXITING {time.time():.3f}", flush=True)
                        raise ClientExit()
                    elif what == "cancel":
                        handle.cancel_goal_async()
                    elif what == "disarm":
                        p.arm_client.call_async(SetBool.Request(data=False))
                    p.t_trigger = t
                    return t

                t_start = time.monotonic()
                report.update(run_goal(peer, step["goal"], step.get("timeout_s", 40.0), during))
                time.sleep(step.get("after_s", 0.0))    # joint states after the result count too
                if report.get("t_action"):
                    time.sleep(0.3)
                    report["motion_after_trigger"] = motion_after(peer, report["t_action"])
                    peer.wrench_mode = "quiet"      # a fresh quiet baseline for the next step
                    peer.fixture_mode = "on"
                    time.sleep(0.6)
                with peer.lock:
                    report["tcp_end"] = peer.tcp[-1][1] if peer.tcp else None
                    during_goal = [q for t, q in peer.joint_states if t >= t_start]
                    report["joint_states"] = len(during_goal)
                    # how far any joint moved while the step ran (0: the arm never moved)
                    report["q_spread"] = (max(max(q[i] for q in during_goal) - min(q[i] for q in during_goal)
                                              for i in range(7)) if during_goal else None)
                    report["q_last"] = during_goal[-1] if during_goal else None
                if step.get("clear_fault"):
                    peer.publish_fault(False)
                    time.sleep(0.3)
            report["max_wrench_gap_s"] = round(peer.max_pub_gap, 3)
            print("REPORT " + json.dumps(report), flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 1
    except ClientExit:
        code = 0
    finally:
        peer._running = False
        executor.shutdown()
        spin.join(5.0)
        peer.destroy_node()
        rclpy.try_shutdown()
    return code


class FakeJtc(Node):
    """Stand-in for the joint_trajectory_controller + iiwa driver (lbr names)."""

    def __init__(self, names, q0):
        super().__init__("fake_jtc")
        from iiwa_bridge.backend.sim import SimulatedArm
        from iiwa_bridge.kinematics import IiwaKinematics
        self.names = names
        self.arm = SimulatedArm(q0, IiwaKinematics().velocity_limits)
        self.pub = self.create_publisher(JointState, "lbr/joint_states", 10)
        self.create_subscription(JointTrajectory, "lbr/joint_trajectory_controller/joint_trajectory",
                                 self._on_traj, 10)
        self.received = 0
        self.create_timer(0.01, self._tick)

    def _on_traj(self, msg):
        index = [list(msg.joint_names).index(n) for n in self.names]
        point = msg.points[-1]
        self.arm.command(np.array([point.positions[i] for i in index]))
        self.received += 1

    def _tick(self):
        self.arm.tick(0.01)
        st = self.arm.state()
        js = JointState(name=self.names, position=[float(v) for v in st.q],
                        velocity=[float(v) for v in st.dq])
        js.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(js)


def fake_jtc(q0) -> int:
    rclpy.init()
    node = FakeJtc([f"lbr_A{i}" for i in range(1, 8)], q0)
    print("fake jtc ready", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def sensors() -> int:
    rclpy.init()
    peer = CellPeer(sensors=True, name="iiwa_test_sensors", client=False)
    peer.publish_fault(False)
    print("sensors ready", flush=True)
    try:
        rclpy.spin(peer)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        peer._running = False
        peer.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    if sys.argv[1] == "scenario":
        sys.exit(scenario(json.loads(sys.argv[2])))
    if sys.argv[1] == "sensors":
        sys.exit(sensors())
    sys.exit(fake_jtc(json.loads(sys.argv[2])))
