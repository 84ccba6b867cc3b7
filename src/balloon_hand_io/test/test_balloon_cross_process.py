"""Across processes: the ``balloon_hand_io`` node process drives the simulated devices over
``udp_multicast``; the devices run embedded in the test process (as the cell twin hosts them) and a
ROS client in its own rclpy context sends goals, reads state and the latched fault topic.
A second group runs ``balloon-hand-sim`` as its own process and injects faults over the bus."""
import os
import re
import signal
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

import cell_testing
from cell_common.futures import wait_for_future

BIN = Path(sys.executable).parent
GROUP = "239.74.163.2"


def _ros_ok() -> bool:
    try:
        import rclpy  # noqa: F401
        from fixture_msgs.action import ApplyLayout  # noqa: F401
        return True
    except ImportError:
        return False


pytestmark = pytest.mark.skipif(not _ros_ok(), reason="rclpy / fixture_msgs not importable")


class RosClient:
    """Test-side ROS peer: latched fault and state subscriptions, goals, the reset and arm
    services, and the arm's status (``iiwa/operation_active`` at 20 Hz, as the iiwa bridge
    publishes it: ``arm_active`` is what it says, ``arm_status_on=False`` silences it)."""

    def __init__(self):
        import rclpy
        from cell_common.action_client import ActionClient
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Bool
        from std_srvs.srv import SetBool, Trigger

        from fixture_msgs.action import ApplyLayout, Grip
        from diagnostic_msgs.msg import DiagnosticArray

        from fixture_msgs.msg import FixtureFault, FixtureLayout, FixtureState, HandCommand

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("balloon_test_client", context=self.context)
        self.faults, self.states, self.diagnostics = [], [], []
        self._total = {}
        self._cond = threading.Condition()
        self.node.create_subscription(FixtureFault, "fixture/fault", self._on(self.faults), latched)
        self.node.create_subscription(FixtureState, "fixture/state", self._on(self.states), 10)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on(self.diagnostics), 10)
        self.layout_pub = self.node.create_publisher(FixtureLayout, "fixture/layout", latched)
        self.command_pub = self.node.create_publisher(HandCommand, "fixture/command", 10)
        self.apply = ActionClient(self.node, ApplyLayout, "fixture/apply_layout")
        self.grip = ActionClient(self.node, Grip, "fixture/grip")
        self.reset = self.node.create_client(Trigger, "fixture/reset_faults")
        self.arm_client = self.node.create_client(SetBool, "fixture/arm")
        self.arm_active, self.arm_status_on = False, True
        arm_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
        self.arm_status_pub = self.node.create_publisher(Bool, "iiwa/operation_active", arm_qos)
        self.node.create_timer(0.05, lambda: self.arm_status_on and self.arm_status_pub.publish(
            Bool(data=self.arm_active)))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def _on(self, store):
        self._total[id(store)] = 0

        def callback(msg):
            with self._cond:
                store.append(msg)
                self._total[id(store)] += 1
                del store[:-200]
                self._cond.notify_all()
        return callback

    def mark(self, store) -> int:
        """A position in ``store``'s stream: ``wait(..., since=mark)`` looks only at later messages."""
        with self._cond:
            return self._total[id(store)]

    def wait(self, store, pred, timeout_s=5.0, since=None):
        """The latest message after ``since`` (default: now) that satisfies ``pred``."""
        end = time.monotonic() + timeout_s
        with self._cond:
            since = self._total[id(store)] if since is None else since
            while True:
                first = max(0, since - (self._total[id(store)] - len(store)))
                hits = [m for m in store[first:] if pred(m)]
                if hits:
                    return hits[-1]
                if time.monotonic() > end:
                    raise TimeoutError(f"no matching message; last: {store[-1:]}")
                self._cond.wait(0.1)

    # Bounds for answers, not for the behaviour under test: on a 2-core machine running the whole
    # suite (load 5 and more) a goal response took over 10 s, so they are generous and named.
    ANSWER_TIMEOUT_S = 30.0

    @staticmethod
    def _done(future, timeout_s, what):
        return wait_for_future(future, timeout_s, what)

    def goal(self, client, goal, timeout_s=ANSWER_TIMEOUT_S):
        name = type(goal).__name__.removesuffix("_Goal")
        assert client.wait_for_server(timeout_sec=self.ANSWER_TIMEOUT_S)
        feedback = []
        handle = self._done(client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(f.feedback)),
                            timeout_s, f"the {name} goal response")
        assert handle.accepted
        result = self._done(handle.get_result_async(), timeout_s, f"the {name} result")
        return result.result, feedback

    def reset_faults(self):
        from std_srvs.srv import Trigger
        assert self.reset.wait_for_service(timeout_sec=self.ANSWER_TIMEOUT_S)
        return self._done(self.reset.call_async(Trigger.Request()), self.ANSWER_TIMEOUT_S, "the reset_faults answer")

    def arm(self, on=True):
        from std_srvs.srv import SetBool
        assert self.arm_client.wait_for_service(timeout_sec=self.ANSWER_TIMEOUT_S)
        response = self._done(self.arm_client.call_async(SetBool.Request(data=on)), self.ANSWER_TIMEOUT_S, "the arm answer")
        assert response.success, response.message
        return response

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def _layout(zs, models=("SGB30", "SGB20", "SGB40")):
    from fixture_msgs.msg import BalloonHand, FixtureLayout
    layout = FixtureLayout(product="test-product")
    for i, (z, model) in enumerate(zip(zs, models), start=1):
        hand = BalloonHand(id=i, model=model)
        hand.position.x, hand.position.y, hand.position.z = 0.01 * i, 0.0, z
        layout.hands.append(hand)
    return layout


@pytest.fixture(scope="module")
def cell(tmp_path_factory, config_dict):
    """Devices embedded here on udp_multicast, the node in its own process, a ROS client here."""
    from balloon_hand_io.config import BusConfig, FixtureConfig
    from balloon_hand_io.sim.virtual_fixture import VirtualFixture

    if os.geteuid() == 0:
        assert cell_testing.network_is_isolated()          # udp_multicast stays on this machine
    # devices tolerate a silent master for 1.5 s: a test pauses the node process for 0.6 s
    data = config_dict(heartbeat={"device_master_timeout_s": 1.5})
    path = tmp_path_factory.mktemp("balloon") / "balloon_hands_fast.yaml"
    path.write_text(yaml.safe_dump(data))
    channel = f"{GROUP}:43271"
    config = FixtureConfig.model_validate(data)
    sim = VirtualFixture(config).start(BusConfig("udp_multicast", channel))
    group = cell_testing.ProcessGroup()
    client = None
    try:
        node = group.start([BIN / "balloon_hand_io", "--ros-args", "-p", f"config_file:={path}",
                            "-p", "simulate:=false", "-p", "can_interface:=udp_multicast",
                            "-p", f"can_channel:={channel}", "-p", "state_rate_hz:=20.0"], name="balloon_hand_io")
        node.wait_for_line(r"balloon_hand_io ready", timeout_s=30)
        client = RosClient()
        client.wait(client.faults, lambda m: not m.active, 10.0, since=0)
        yield type("Cell", (), dict(sim=sim, node=node, client=client, config=config))
    finally:
        if client is not None:
            client.close()
        group.close()
        sim.stop()


def _clean(cell):
    """Remove every injected cause, clear latched faults, arm, the arm idle, and release the
    object explicitly, so each test starts healthy with nothing held."""
    from fixture_msgs.action import Grip
    sim, client = cell.sim, cell.client
    sim.bus_restore()
    for h in (1, 2, 3):
        sim.vacuum_leak(h, 0)
        sim.valve_fails_open(h, False)
        sim.clear_drive_fault(h)
        sim.set_sealed(h, None)
    for node in sim.node_ids.values():
        sim.resume_heartbeat(node)
    client.arm_active, client.arm_status_on = False, True
    time.sleep(0.15)
    response = client.reset_faults()
    assert response.success, response.message
    client.arm(True)
    result, _ = client.goal(client.grip, Grip.Goal(grip=False, release_holding=True))
    assert result.success, result.message


def _apply_and_grip(cell, zs=(0.0, 0.01, -0.005)):
    from fixture_msgs.action import ApplyLayout, Grip
    result, _ = cell.client.goal(cell.client.grip, Grip.Goal(grip=False, release_holding=True))
    assert result.success, result.message
    result, _ = cell.client.goal(cell.client.apply, ApplyLayout.Goal(layout=_layout(zs)))
    assert result.success, result.message
    result, feedback = cell.client.goal(cell.client.grip, Grip.Goal(grip=True))
    assert result.success, result.message
    return result, feedback


def test_apply_layout_confirms_each_module_height(cell):
    from fixture_msgs.action import ApplyLayout, Grip
    _clean(cell)
    cell.client.goal(cell.client.grip, Grip.Goal(grip=False))
    zs = (0.01, 0.02, 0.005)
    result, feedback = cell.client.goal(cell.client.apply, ApplyLayout.Goal(layout=_layout(zs)))
    offset = cell.config.modules.height_offset_m
    assert result.success, result.message
    assert result.heights == pytest.approx([z + offset for z in zs], abs=2e-4)
    assert feedback and len(feedback[0].heights) == 3
    snap = cell.sim.snapshot().hands
    assert [snap[h].height_m for h in (1, 2, 3)] == pytest.approx([z + offset for z in zs], abs=2e-4)
    state = cell.client.wait(cell.client.states, lambda m: all(h.in_position for h in m.hands)
                             and abs(m.hands[1].target_height - (zs[1] + offset)) < 1e-6)
    assert [h.model for h in state.hands] == ["SGB30", "SGB20", "SGB40"]
    # the latest /fixture/layout is what an empty goal applies
    cell.client.layout_pub.publish(_layout((0.0, 0.0, 0.0)))
    time.sleep(0.3)
    result, _ = cell.client.goal(cell.client.apply, ApplyLayout.Goal())
    assert result.success and result.heights == pytest.approx([offset] * 3, abs=2e-4)


def test_apply_layout_outside_the_limits_is_refused(cell):
    from fixture_msgs.action import ApplyLayout, Grip
    _clean(cell)
    cell.client.goal(cell.client.grip, Grip.Goal(grip=False))
    before = cell.sim.hand(2).target_height_m
    result, _ = cell.client.goal(cell.client.apply, ApplyLayout.Goal(layout=_layout((0.0, 0.5, 0.0))))
    assert not result.success and "hand 2" in result.message and "limits" in result.message
    assert cell.sim.hand(2).target_height_m == before


def test_grip_holds_with_pressure_feedback_and_release(cell):
    from fixture_msgs.action import Grip
    _clean(cell)
    result, feedback = _apply_and_grip(cell)
    assert list(result.holding) == [True, True, True]
    assert feedback and len(feedback[-1].pressure) == 3 and max(feedback[-1].pressure) <= -30e3
    assert feedback[0].pressure[0] > feedback[-1].pressure[0]
    state = cell.client.wait(cell.client.states, lambda m: all(h.holding for h in m.hands))
    assert all(h.valve == 1 and h.pressure <= -40e3 for h in state.hands)
    result, _ = cell.client.goal(cell.client.grip, Grip.Goal(grip=False, hand_ids=[2], release_holding=True))
    assert result.success and list(result.holding) == [False]
    snap = cell.sim.snapshot().hands
    assert (snap[1].valve.name, snap[2].valve.name, snap[3].valve.name) == ("VACUUM", "RELEASE", "VACUUM")


def test_grip_timeout_when_not_sealed(cell):
    from fixture_msgs.action import ApplyLayout, Grip
    _clean(cell)
    cell.client.goal(cell.client.grip, Grip.Goal(grip=False))
    cell.client.goal(cell.client.apply, ApplyLayout.Goal(layout=_layout((0.0, 0.0, 0.0))))
    cell.sim.set_sealed(3, False)
    result, _ = cell.client.goal(cell.client.grip, Grip.Goal(grip=True, timeout_s=0.5))
    assert not result.success and list(result.holding) == [True, True, False]
    assert "hand 3" in result.message
    assert cell.sim.hand(3).valve.name == "VACUUM"              # vacuum stays on


def test_vacuum_loss_on_one_hand(cell):
    from fixture_msgs.msg import FixtureFault
    _clean(cell)
    _apply_and_grip(cell)
    t0, mark, smark = time.monotonic(), cell.client.mark(cell.client.faults), cell.client.mark(cell.client.states)
    cell.sim.vacuum_leak(2, 2e6)
    fault = cell.client.wait(cell.client.faults, lambda m: m.active, 3.0, since=mark)
    assert (fault.code, fault.hand_id) == (FixtureFault.CODE_VACUUM_LOST, 2)
    assert time.monotonic() - t0 < 1.0
    snap = cell.sim.snapshot().hands
    assert [snap[h].valve.name for h in (1, 2, 3)] == ["VACUUM"] * 3
    assert snap[1].pressure_pa < -40e3 and snap[3].pressure_pa < -40e3
    state = cell.client.wait(cell.client.states, lambda m: m.hands[1].fault, since=smark)
    assert "vacuum" in state.hands[1].fault_reason and not state.hands[0].fault
    response = cell.client.reset_faults()
    assert not response.success and "vacuum_lost" in response.message
    cell.sim.vacuum_leak(2, 0)
    time.sleep(0.3)
    mark = cell.client.mark(cell.client.faults)
    assert cell.client.reset_faults().success
    cell.client.wait(cell.client.faults, lambda m: not m.active and m.code == FixtureFault.CODE_NONE, since=mark)


def test_lost_heartbeat_interlocks_motion(cell):
    from fixture_msgs.action import ApplyLayout
    from fixture_msgs.msg import FixtureFault
    _clean(cell)
    _apply_and_grip(cell)
    mark = cell.client.mark(cell.client.faults)
    cell.sim.stop_heartbeat(13)
    fault = cell.client.wait(cell.client.faults, lambda m: m.active, 3.0, since=mark)
    assert (fault.code, fault.hand_id) == (FixtureFault.CODE_HEARTBEAT_LOST, 3) and "node 13" in fault.description
    time.sleep(0.1)
    snap = cell.sim.snapshot().hands
    assert snap[1].drive_state == snap[2].drive_state == "QUICK STOP ACTIVE"
    assert all(h.valve.name == "VACUUM" and h.pressure_pa < -40e3 for h in snap.values())
    result, _ = cell.client.goal(cell.client.apply, ApplyLayout.Goal(layout=_layout((0.0, 0.0, 0.0))))
    assert not result.success and "heartbeat_lost" in result.message
    cell.sim.resume_heartbeat(13)
    time.sleep(0.15)
    assert cell.client.reset_faults().success
    assert all(h.drive_state == "OPERATION ENABLED" for h in cell.sim.snapshot().hands.values())


def _pause(proc, seconds):
    """The process (group) is not scheduled for ``seconds``, as on a machine that is overloaded."""
    os.killpg(proc.popen.pid, signal.SIGSTOP)
    try:
        time.sleep(seconds)
    finally:
        os.killpg(proc.popen.pid, signal.SIGCONT)


def test_a_node_process_paused_past_the_heartbeat_timeout_raises_no_false_fault(cell):
    """The node is not scheduled for 0.6 s (heartbeat.timeout_s 0.4 s) while the devices keep
    talking: on resuming it works off the queued frames by their arrival times and holds its
    judgement meanwhile, instead of latching heartbeat_lost or bus_error."""
    from fixture_msgs.msg import FixtureFault
    _clean(cell)
    _apply_and_grip(cell)
    mark = cell.client.mark(cell.client.faults)
    for _ in range(3):
        _pause(cell.node, 0.6)
        time.sleep(0.5)
    with pytest.raises(TimeoutError):
        cell.client.wait(cell.client.faults, lambda m: m.code != FixtureFault.CODE_NONE, 1.0, since=mark)
    state = cell.client.wait(cell.client.states, lambda m: True, 2.0)
    assert all(h.holding and not h.fault for h in state.hands)
    # a node that really goes silent is still reported
    cell.sim.stop_heartbeat(12)
    fault = cell.client.wait(cell.client.faults, lambda m: m.active, 3.0, since=mark)
    assert (fault.code, fault.hand_id) == (FixtureFault.CODE_HEARTBEAT_LOST, 2)
    _clean(cell)


def test_drive_fault_reports_the_emcy_code(cell):
    from fixture_msgs.msg import FixtureFault
    _clean(cell)
    mark = cell.client.mark(cell.client.faults)
    cell.sim.inject_drive_fault(1, 0x2310, persistent=True)
    fault = cell.client.wait(cell.client.faults, lambda m: m.active, 3.0, since=mark)
    assert (fault.code, fault.hand_id) == (FixtureFault.CODE_DRIVE_FAULT, 1) and "0x2310" in fault.description
    response = cell.client.reset_faults()
    assert not response.success and "drive_fault" in response.message
    cell.sim.clear_drive_fault(1)
    assert cell.client.reset_faults().success
    assert cell.sim.hand(1).drive_state == "OPERATION ENABLED"


def test_bus_gone_keeps_the_node_up_and_the_object_held(cell):
    from fixture_msgs.msg import FixtureFault
    _clean(cell)
    _apply_and_grip(cell)
    mark = cell.client.mark(cell.client.faults)
    cell.sim.bus_gone()
    fault = cell.client.wait(cell.client.faults, lambda m: m.active, 3.0, since=mark)
    assert (fault.code, fault.hand_id) == (FixtureFault.CODE_BUS_ERROR, 0)
    count = cell.client.mark(cell.client.states)
    time.sleep(0.5)
    assert cell.client.mark(cell.client.states) > count + 5     # state keeps coming at >= 10 Hz
    assert all(h.fault for h in cell.client.states[-1].hands)
    assert cell.node.popen.poll() is None
    assert all(h.valve.name == "VACUUM" and h.pressure_pa < -40e3 for h in cell.sim.snapshot().hands.values())
    assert not cell.client.reset_faults().success
    cell.sim.bus_restore()
    time.sleep(0.2)
    assert cell.client.reset_faults().success
    after = cell.client.wait(cell.client.faults, lambda m: not m.active, 3.0, since=mark)
    assert after.code == FixtureFault.CODE_NONE                     # the clear came after the single bus fault
    assert [f.code for f in cell.client.faults[-2:]] == [FixtureFault.CODE_BUS_ERROR, FixtureFault.CODE_NONE]


def test_direct_hand_commands_and_diagnostics(cell):
    from fixture_msgs.action import Grip
    from fixture_msgs.msg import HandCommand
    _clean(cell)
    cell.client.goal(cell.client.grip, Grip.Goal(grip=False))
    mark = cell.client.mark(cell.client.states)
    cell.client.command_pub.publish(HandCommand(hand_id=2, move=True, height=0.042, valve=HandCommand.VALVE_KEEP))
    state = cell.client.wait(cell.client.states, lambda m: m.hands[1].in_position
                             and abs(m.hands[1].height - 0.042) < 2e-4, 5.0, since=mark)
    assert cell.sim.hand(2).height_m == pytest.approx(0.042, abs=2e-4) and state.hands[1].target_height == 0.042
    cell.sim.set_sealed(2, False)                 # nothing on hand 2: vacuum on does not make it hold
    cell.client.command_pub.publish(HandCommand(hand_id=2, valve=HandCommand.VALVE_VACUUM))
    cell.client.wait(cell.client.states, lambda m: m.hands[1].valve == HandCommand.VALVE_VACUUM, 3.0)
    assert cell.sim.hand(2).valve.name == "VACUUM"
    cell.client.command_pub.publish(HandCommand(hand_id=2, valve=HandCommand.VALVE_RELEASE))
    cell.client.wait(cell.client.states, lambda m: m.hands[1].valve == HandCommand.VALVE_RELEASE, 3.0)
    cell.sim.stop_heartbeat(21)
    diag = cell.client.wait(cell.client.diagnostics, lambda m: any(
        st.name.endswith("vacuum I/O") and st.level == b"\x02" for st in m.status), 4.0)
    names = {st.name for st in diag.status}
    assert {"balloon_hand_io: hand1 height module", "balloon_hand_io: watchdog"} <= names
    _clean(cell)


# ---------------------------------------------------------------------- holding is an interlock
def _interlock_diag(cell, pred=lambda st: True, timeout_s=4.0):
    """The latest /diagnostics ``interlock`` status satisfying ``pred``, as a dict of its values."""
    def values(st):
        return {kv.key: kv.value for kv in st.values}

    msg = cell.client.wait(cell.client.diagnostics, lambda m: any(
        st.name == "balloon_hand_io: interlock" and pred(values(st)) for st in m.status), timeout_s)
    return next(values(st) for st in msg.status if st.name == "balloon_hand_io: interlock")


def test_a_stray_release_command_while_holding_is_refused(cell):
    """A HandCommand RELEASE to every hand during a load (the fault campaign's stray_vent): the
    node refuses it, the hands keep holding, no fault, and /diagnostics counts the refusals."""
    from fixture_msgs.msg import FixtureFault, HandCommand
    _clean(cell)
    _apply_and_grip(cell)
    before = int(_interlock_diag(cell)["refused_commands"])
    fmark, smark = cell.client.mark(cell.client.faults), cell.client.mark(cell.client.states)
    for hand in (1, 2, 3):
        cell.client.command_pub.publish(HandCommand(hand_id=hand, valve=HandCommand.VALVE_RELEASE))
    cell.client.command_pub.publish(HandCommand(hand_id=1, valve=HandCommand.VALVE_BLOW_OFF))
    cell.node.wait_for_line(r"hand command refused: valve RELEASE at hand 3 refused: the fixture holds", timeout_s=5)
    time.sleep(0.4)                                            # past the vacuum-loss debounce
    snap = cell.sim.snapshot().hands
    assert all(h.valve.name == "VACUUM" and h.pressure_pa < -40e3 for h in snap.values())
    state = cell.client.wait(cell.client.states, lambda m: True, 2.0, since=smark)
    assert all(h.holding and not h.fault for h in state.hands) and state.armed
    with pytest.raises(TimeoutError):
        cell.client.wait(cell.client.faults, lambda m: m.code != FixtureFault.CODE_NONE, 0.5, since=fmark)
    diag = _interlock_diag(cell, lambda v: int(v["refused_commands"]) >= before + 4)
    assert "holds the object" in diag["last_refusal"] and "release_holding" in diag["last_refusal"]


def test_release_while_holding_needs_release_holding_and_an_idle_arm(cell):
    from fixture_msgs.action import Grip
    _clean(cell)
    _apply_and_grip(cell)
    result, _ = cell.client.goal(cell.client.grip, Grip.Goal(grip=False))
    assert not result.success and "release_holding" in result.message
    cell.client.arm_active = True                               # an operation runs on the arm
    time.sleep(0.2)
    result, _ = cell.client.goal(cell.client.grip, Grip.Goal(grip=False, release_holding=True))
    assert not result.success and "arm busy" in result.message
    cell.client.arm_active, cell.client.arm_status_on = False, False   # the bridge falls silent
    time.sleep(0.7)                                             # > arm_status_timeout_s
    result, _ = cell.client.goal(cell.client.grip, Grip.Goal(grip=False, release_holding=True))
    assert not result.success and "arm status unknown/stale" in result.message
    snap = cell.sim.snapshot().hands
    assert all(h.valve.name == "VACUUM" and h.pressure_pa < -40e3 for h in snap.values())
    cell.client.arm_status_on = True                            # idle, and fresh again
    time.sleep(0.2)
    result, _ = cell.client.goal(cell.client.grip, Grip.Goal(grip=False, release_holding=True))
    assert result.success, result.message
    assert list(result.holding) == [False, False, False]
    assert all(h.valve.name == "RELEASE" for h in cell.sim.snapshot().hands.values())
    assert not any(f.active for f in cell.client.faults[-1:])


def test_apply_layout_unarmed_is_refused(cell):
    from fixture_msgs.action import ApplyLayout, Grip
    from fixture_msgs.msg import HandCommand
    _clean(cell)
    cell.client.arm(False)
    state = cell.client.wait(cell.client.states, lambda m: not m.armed, 2.0)
    assert not state.armed
    targets = {h: cell.sim.hand(h).target_height_m for h in (1, 2, 3)}
    result, _ = cell.client.goal(cell.client.apply, ApplyLayout.Goal(layout=_layout((0.03, 0.03, 0.03))))
    assert not result.success and "not armed" in result.message and "fixture/arm" in result.message
    cell.client.command_pub.publish(HandCommand(hand_id=1, move=True, height=0.07, valve=HandCommand.VALVE_KEEP))
    cell.node.wait_for_line(r"hand command refused: moving hand 1 refused: the fixture is not armed", timeout_s=5)
    result, _ = cell.client.goal(cell.client.grip, Grip.Goal(grip=False))
    assert not result.success and "not armed" in result.message
    time.sleep(0.2)
    assert {h: cell.sim.hand(h).target_height_m for h in (1, 2, 3)} == targets
    assert not any(cell.sim.hand(h).moving for h in (1, 2, 3))
    cell.client.arm(True)
    assert cell.client.wait(cell.client.states, lambda m: m.armed, 2.0).armed
    result, _ = cell.client.goal(cell.client.apply, ApplyLayout.Goal(layout=_layout((0.03, 0.03, 0.03))))
    assert result.success, result.message


def test_a_valve_that_fails_open_while_holding_raises_vacuum_lost(cell):
    from fixture_msgs.msg import FixtureFault
    _clean(cell)
    _apply_and_grip(cell)
    mark = cell.client.mark(cell.client.faults)
    t0 = time.monotonic()
    cell.sim.valve_fails_open(1)
    fault = cell.client.wait(cell.client.faults, lambda m: m.active, 3.0, since=mark)
    took = time.monotonic() - t0
    assert (fault.code, fault.hand_id) == (FixtureFault.CODE_VACUUM_LOST, 1)
    # venting past the loss threshold (~0.1 s) + the debounce (0.1 s) + a monitor pass and the topic
    assert took < cell.config.vacuum.loss_debounce_s + 0.8
    assert cell.sim.hand(1).valve.name == "VACUUM"              # commanded vacuum, yet it vents
    state = cell.client.wait(cell.client.states, lambda m: m.hands[0].fault, 2.0)
    assert "vacuum" in state.hands[0].fault_reason
    assert not cell.client.reset_faults().success               # latched while the cause is there
    cell.sim.valve_fails_open(1, False)
    time.sleep(0.4)
    assert cell.client.reset_faults().success


def test_a_module_reboot_refuses_grip_until_the_layout_is_applied_again(cell):
    from fixture_msgs.action import ApplyLayout, Grip
    from fixture_msgs.msg import FixtureFault
    _clean(cell)
    layout = _layout((0.0, 0.01, -0.005))
    result, _ = cell.client.goal(cell.client.apply, ApplyLayout.Goal(layout=layout))
    assert result.success, result.message
    assert cell.client.wait(cell.client.states, lambda m: m.layout_applied, 2.0).layout_applied
    mark = cell.client.mark(cell.client.faults)
    cell.sim.power_cycle(2)                                     # hand 2's module loses power and boots
    fault = cell.client.wait(cell.client.faults, lambda m: m.active, 3.0, since=mark)
    assert (fault.code, fault.hand_id) == (FixtureFault.CODE_HEARTBEAT_LOST, 2) and "rebooted" in fault.description
    assert not cell.client.wait(cell.client.states, lambda m: not m.layout_applied, 2.0).layout_applied
    response = cell.client.reset_faults()                       # re-commissions and re-homes hand 2
    assert response.success, response.message
    assert cell.sim.hand(2).homed and cell.sim.hand(2).drive_state == "OPERATION ENABLED"
    result, _ = cell.client.goal(cell.client.grip, Grip.Goal(grip=True))
    assert not result.success
    assert "layout not applied since hand 2 rebooted; apply the layout again" in result.message
    assert all(h.valve.name == "RELEASE" for h in cell.sim.snapshot().hands.values())
    result, _ = cell.client.goal(cell.client.apply, ApplyLayout.Goal(layout=layout))
    assert result.success, result.message
    assert cell.client.wait(cell.client.states, lambda m: m.layout_applied, 2.0).layout_applied
    result, _ = cell.client.goal(cell.client.grip, Grip.Goal(grip=True))
    assert result.success, result.message


# ---------------------------------------------------------------------- goals validated first
def _fixture_snapshot(cell):
    snap = cell.sim.snapshot().hands
    return {h: (round(snap[h].target_height_m, 6), snap[h].valve.name, snap[h].moving) for h in (1, 2, 3)}


def _layout_with(hands):
    """A FixtureLayout from (id, x, y, z) tuples."""
    from fixture_msgs.msg import BalloonHand, FixtureLayout
    layout = FixtureLayout(product="test-product")
    for hand_id, x, y, z in hands:
        hand = BalloonHand(id=hand_id, model="SGB30")
        hand.position.x, hand.position.y, hand.position.z = x, y, z
        layout.hands.append(hand)
    return layout


def test_every_bad_goal_field_is_refused_with_its_reason_and_nothing_moves(cell):
    """One bad field at a time, of every field of ApplyLayout, Grip and HandCommand: each goal is
    aborted at once with ``invalid goal: FIELD = VALUE: REASON``, each command refused with
    ``invalid command: ...`` in the log; no module moves, no valve switches, no fault, the node
    stays up; then good goals succeed."""
    from fixture_msgs.action import ApplyLayout, Grip
    from fixture_msgs.msg import FixtureFault, HandCommand
    nan, inf = float("nan"), float("inf")
    _clean(cell)
    result, _ = cell.client.goal(cell.client.apply, ApplyLayout.Goal(layout=_layout((0.01, 0.02, 0.0))))
    assert result.success, result.message
    time.sleep(0.2)
    before = _fixture_snapshot(cell)
    refused_before = int(_interlock_diag(cell)["refused_commands"])
    fmark = cell.client.mark(cell.client.faults)
    ok = (1, 0.01, 0.0, 0.0), (2, 0.02, 0.0, 0.0), (3, 0.03, 0.0, 0.0)
    apply_goals = [
        (ApplyLayout.Goal(layout=_layout((0.0, 0.0, 0.0)), timeout_s=nan), "timeout_s = nan: must be a finite number >= 0 s"),
        (ApplyLayout.Goal(layout=_layout((0.0, 0.0, 0.0)), timeout_s=inf), "timeout_s = inf: must be a finite number"),
        (ApplyLayout.Goal(layout=_layout((0.0, 0.0, 0.0)), timeout_s=-1.0), "timeout_s = -1.0: must be a finite number"),
        (ApplyLayout.Goal(layout=_layout((0.0, 0.0, 0.0)), timeout_s=1e6), "timeout_s = 1000000.0: must be at most 600 s"),
        (ApplyLayout.Goal(layout=_layout_with([ok[0], (9, 0.0, 0.0, 0.0)])), "layout.hands[1].id = 9: unknown hand"),
        (ApplyLayout.Goal(layout=_layout_with([ok[0], ok[1], (1, 0.0, 0.0, 0.0)])), "layout.hands[2].id = 1: hand appears twice"),
        (ApplyLayout.Goal(layout=_layout_with([ok[0], (2, nan, 0.0, 0.0)])), "layout.hands[1].position.x = nan: must be a finite"),
        (ApplyLayout.Goal(layout=_layout_with([(1, 0.0, inf, 0.0)])), "layout.hands[0].position.y = inf: must be a finite"),
        (ApplyLayout.Goal(layout=_layout_with([ok[0], ok[1], (3, 0.0, 0.0, nan)])), "layout.hands[2].position.z = nan"),
        (ApplyLayout.Goal(layout=_layout_with([(1, 0.0, 0.0, 0.5)])), "layout.hands[0].position.z = 0.5: hand 1: module height"),
        (ApplyLayout.Goal(layout=_layout_with([(1, 0.0, 0.0, -0.2)])), "is outside the limits [0.0000, 0.1200] m"),
    ]
    grip_goals = [
        (Grip.Goal(grip=True, hand_ids=[4]), "hand_ids[0] = 4: unknown hand: this fixture has hands [1, 2, 3]"),
        (Grip.Goal(grip=True, hand_ids=[2, 2]), "hand_ids[1] = 2: hand appears twice"),
        (Grip.Goal(grip=True, threshold_pa=nan), "threshold_pa = nan: must be a finite number >= 0 Pa"),
        (Grip.Goal(grip=True, threshold_pa=-40000.0), "threshold_pa = -40000.0: must be a finite number >= 0 Pa"),
        (Grip.Goal(grip=True, threshold_pa=10.0), "threshold_pa = 10.0: must be 0 (the default) or in [25000, 101325] Pa"),
        (Grip.Goal(grip=True, timeout_s=nan), "timeout_s = nan: must be a finite number >= 0 s"),
        (Grip.Goal(grip=False, timeout_s=-1.0), "timeout_s = -1.0: must be a finite number >= 0 s"),
        (Grip.Goal(grip=True, timeout_s=1e5), "timeout_s = 100000.0: must be at most 600 s"),
        (Grip.Goal(grip=True, release_holding=True), "release_holding = True: only with grip=false"),
    ]
    for client, goals in ((cell.client.apply, apply_goals), (cell.client.grip, grip_goals)):
        for goal, reason in goals:
            result, feedback = cell.client.goal(client, goal, timeout_s=5.0)
            assert not result.success and result.message.startswith("invalid goal: "), result.message
            assert reason in result.message, (reason, result.message)
            assert not feedback
    commands = [
        (HandCommand(hand_id=7, move=True, height=0.05), "invalid command: hand_id = 7: unknown hand"),
        (HandCommand(hand_id=1, move=True, height=nan), "invalid command: height = nan: must be a finite number [m]"),
        (HandCommand(hand_id=1, move=True, height=inf), "invalid command: height = inf: must be a finite number [m]"),
        (HandCommand(hand_id=2, move=True, height=0.3), "invalid command: height = 0.3: hand 2: module height 0.3000 m "
                                                        "is outside the limits"),
        (HandCommand(hand_id=3, valve=9), "invalid command: valve = 9: must be one of 0 (KEEP), 1 (VACUUM)"),
    ]
    for command, reason in commands:
        cell.client.command_pub.publish(command)
        cell.node.wait_for_line(re.escape(f"hand command refused: {reason}"), timeout_s=5)
    time.sleep(0.3)
    assert _fixture_snapshot(cell) == before                  # no module moved, no valve switched
    with pytest.raises(TimeoutError):
        cell.client.wait(cell.client.faults, lambda m: m.code != FixtureFault.CODE_NONE, 0.3, since=fmark)
    n_bad = len(apply_goals) + len(grip_goals) + len(commands)
    diag = _interlock_diag(cell, lambda v: int(v["refused_commands"]) >= refused_before + n_bad)
    assert diag["last_refusal"].startswith("invalid command: valve = 9")
    assert cell.node.popen.poll() is None
    # the server stays ready: good goals succeed
    result, _ = cell.client.goal(cell.client.apply, ApplyLayout.Goal(layout=_layout((0.0, 0.01, 0.005)), timeout_s=5.0))
    assert result.success, result.message
    result, _ = cell.client.goal(cell.client.grip, Grip.Goal(grip=True, hand_ids=[1, 2, 3], threshold_pa=40000.0,
                                                             timeout_s=2.0))
    assert result.success and list(result.holding) == [True, True, True], result.message
    _clean(cell)


BAD_FILES = {
    "syntax": ("bus: {master_node_id: 1\nhands: [", "<yaml>", "line"),
    "node_id": ("hands:\n  - {id: 1, drive_node_id: 300, io_channel: 0}\n", "hands.0.drive_node_id", "300"),
    "unknown_key": ("vacuum: {holding_threshold: 1}\nhands:\n  - {id: 1, drive_node_id: 11, io_channel: 0}\n",
                    "vacuum.holding_threshold", "1"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_malformed_parameter_file_ends_with_a_clear_message(procs, tmp_path, case):
    text, field, value = BAD_FILES[case]
    path = tmp_path / f"bad_{case}.yaml"
    path.write_text(text)
    proc = procs.start([BIN / "balloon_hand_io", "--ros-args", "-p", f"config_file:={path}"], name="bad")
    line = proc.wait_for_line(r"invalid configuration", timeout_s=20).string
    assert proc.popen.wait(10) == 2
    assert str(path) in line and f"'{field}'" in line and value in line
    assert "Traceback" not in proc.output


def test_bad_node_parameter_ends_with_a_clear_message(procs):
    proc = procs.start([BIN / "balloon_hand_io", "--ros-args", "-p", "can_interface:=pcan"], name="bad-param")
    line = proc.wait_for_line(r"invalid configuration", timeout_s=20).string
    assert proc.popen.wait(10) == 2 and "can_interface" in line and "pcan" in line
    assert "Traceback" not in proc.output


def test_simulator_process_with_fault_injection_over_the_bus(procs, fast_config_file):
    """balloon-hand-sim in its own process; a master here; faults injected by the CLI, over the bus."""
    from balloon_hand_io.config import BusConfig, load_config
    from balloon_hand_io.fixture import Fixture
    from balloon_hand_io.sim.control_client import SimControlClient
    from balloon_hand_io.watchdog import BUS_ERROR, DRIVE_FAULT, HEARTBEAT_LOST, VACUUM_LOST

    channel = f"{GROUP}:43272"
    sim = procs.start([BIN / "balloon-hand-sim", "--config", fast_config_file, "--channel", channel], name="sim")
    sim.wait_for_line(r"balloon-hand-sim ready", timeout_s=20)
    fixture = Fixture(load_config(fast_config_file), BusConfig("udp_multicast", channel), require_arming=False)

    def inject(*args):
        proc = procs.start([BIN / "balloon-hand-sim", "inject", "--channel", channel, *args], name="inject")
        assert proc.popen.wait(15) == 0, proc.output

    def wait_fault(code):
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            if any(f.code == code for f in fixture.faults):
                return [f for f in fixture.faults if f.code == code][0]
            time.sleep(0.02)
        raise AssertionError(f"no {code}: {fixture.faults}")

    try:
        fixture.start()
        assert fixture.apply_heights({1: 0.03, 2: 0.02, 3: 0.01}).success
        assert fixture.grip().success
        inject("drive-fault", "2", "--code", "0x4310")
        fault = wait_fault(DRIVE_FAULT)
        assert fault.hand_id == 2 and fault.device_code == 0x4310
        assert fixture.reset_faults()[0]                       # not persistent: a fault reset clears it
        with SimControlClient.connect(BusConfig("udp_multicast", channel)) as control:   # same objects, from here
            control.stop_heartbeat(21)
            assert wait_fault(HEARTBEAT_LOST).hand_id == 0
            control.resume_heartbeat(21)
        time.sleep(0.15)
        assert fixture.reset_faults()[0]
        inject("valve-open", "3", "on")                        # hand 3's valve vents on its own
        fault = wait_fault(VACUUM_LOST)
        assert fault.hand_id == 3 and fixture.holding_latches()[3]
        inject("valve-open", "3", "off")
        time.sleep(0.4)
        assert fixture.reset_faults()[0]
        inject("bus-gone", "--for-s", "0.8")
        assert wait_fault(BUS_ERROR).hand_id == 0
        assert all(r.fault for r in fixture.read_state())      # state stays readable, flagged
        time.sleep(0.9)
        ok, message = fixture.reset_faults()
        assert ok, message
        assert all(r.holding for r in fixture.read_state())    # the devices kept the vacuum on
    finally:
        fixture.stop()


def test_a_simulator_process_paused_past_the_master_timeout(procs, fast_config_file):
    """balloon-hand-sim is not scheduled for 0.8 s, longer than the devices' master-heartbeat
    timeout (0.6 s) and the master's (0.4 s). The master, which kept running, sees the bus silent:
    a bus_error, right from where it stands. The devices did not run either: on resuming they do
    not take the master's queued heartbeats for a lost master (no EMCY 0x8130, no quick stop),
    and a reset clears everything with the object still held."""
    from balloon_hand_io.config import BusConfig, load_config
    from balloon_hand_io.fixture import Fixture
    from balloon_hand_io.watchdog import BUS_ERROR

    channel = f"{GROUP}:43273"
    sim = procs.start([BIN / "balloon-hand-sim", "--config", fast_config_file, "--channel", channel], name="sim")
    sim.wait_for_line(r"balloon-hand-sim ready", timeout_s=20)
    fixture = Fixture(load_config(fast_config_file), BusConfig("udp_multicast", channel), require_arming=False)
    try:
        fixture.start()
        assert fixture.apply_heights({1: 0.03, 2: 0.02, 3: 0.01}).success
        assert fixture.grip().success
        _pause(sim, 0.8)
        time.sleep(0.5)
        assert [f.code for f in fixture.faults] == [BUS_ERROR]
        emcy = {m.node_id: m.last_emcy.code for m in fixture.modules.values() if m.last_emcy is not None}
        assert 0x8130 not in emcy.values(), emcy
        ok, message = fixture.reset_faults()
        assert ok, message
        readings = fixture.read_state()
        assert all(r.holding and not r.fault for r in readings), readings
        assert all(m.status().enabled for m in fixture.modules.values())
    finally:
        fixture.stop()
