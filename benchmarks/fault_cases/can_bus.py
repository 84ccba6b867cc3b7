"""CAN bus faults of the fixture: one CANopen node falls silent.

``can_node_silent``: ``balloon-hand-sim`` (own process, udp_multicast) and the ``balloon_hand_io``
node (own process, simulate:=false can_interface:=udp_multicast). This process arms the fixture
(``fixture/arm``), applies a layout, grips all three hands, then silences the heartbeat of hand
2's height module (node 12, ``balloon-hand-sim inject heartbeat 12 off``). Reported: the time
from the injection to ``heartbeat_lost`` latched on ``/fixture/fault`` (heartbeat.timeout_s
0.5 s), whether every hand still holds with the vacuum on (``/fixture/state``) 1 s later, any
fault raised for another node, and whether ``reset_faults`` clears it after ``heartbeat 12 on``.
"""
from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

from fault_cases.common import Row, end, start, wait

SILENT_NODE, SILENT_HAND = 12, 2
BIN = Path(sys.executable).parent





def _done(future, timeout_s: float):
    if not wait(future.done, timeout_s):
        raise TimeoutError("no answer")
    return future.result()


def _inject(*args: str) -> str:
    p = subprocess.run([str(BIN / "balloon-hand-sim"), "inject", *args], capture_output=True,
                       text=True, timeout=20)
    if p.returncode != 0:
        raise RuntimeError(f"inject {' '.join(args)}: exit {p.returncode}: {p.stderr.strip()[-200:]}")
    return p.stdout.strip()


def can_node_silent(out: Path) -> Row:
    import rclpy
    from cell_common.action_client import ActionClient
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Bool
    from std_srvs.srv import SetBool, Trigger

    from fixture_msgs.action import ApplyLayout, Grip
    from fixture_msgs.msg import BalloonHand, FixtureFault, FixtureLayout, FixtureState, HandCommand

    row = Row("can_node_silent", f"heartbeat of CAN node {SILENT_NODE} (hand {SILENT_HAND}'s height "
                                 "module) off while all three hands hold; then on, reset_faults")
    out.mkdir(parents=True, exist_ok=True)
    sim_lines: list = []
    node_lines: list = []
    sim = start([BIN / "balloon-hand-sim"], sim_lines)
    node_proc = None
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("fault_can_probe", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    faults: list = []          # (receipt ns, FixtureFault)
    state: list = [None]
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(FixtureFault, "fixture/fault", lambda m: faults.append((time.time_ns(), m)), latched)
    node.create_subscription(FixtureState, "fixture/state", lambda m: state.__setitem__(0, m), 10)
    arm_pub = node.create_publisher(Bool, "iiwa/operation_active",
                                    QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    node.create_timer(0.05, lambda: arm_pub.publish(Bool(data=False)))     # the arm is idle
    apply = ActionClient(node, ApplyLayout, "fixture/apply_layout")
    grip = ActionClient(node, Grip, "fixture/grip")
    reset = node.create_client(Trigger, "fixture/reset_faults")
    arm = node.create_client(SetBool, "fixture/arm")
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()

    def goal(client, g, timeout_s=20.0):
        assert client.wait_for_server(timeout_sec=10.0), "action server not there"
        handle = _done(client.send_goal_async(g), timeout_s)
        assert handle.accepted, "goal rejected"
        return _done(handle.get_result_async(), timeout_s).result

    try:
        if not wait(lambda: any("balloon-hand-sim ready" in l for l in list(sim_lines)), 30):
            row.outcome = "simulator not ready: " + " | ".join(sim_lines[-3:])
            return row
        node_proc = start([sys.executable, "-m", "balloon_hand_io.balloon_hand_io_node", "--ros-args",
                            "-p", "simulate:=false", "-p", "can_interface:=udp_multicast"], node_lines)
        if not wait(lambda: any("balloon_hand_io ready" in l for l in list(node_lines)), 40):
            row.outcome = "node not ready: " + " | ".join(node_lines[-3:])
            return row
        assert arm.wait_for_service(timeout_sec=10.0)
        _done(arm.call_async(SetBool.Request(data=True)), 10)
        layout = FixtureLayout(product="campaign")
        for i, z in enumerate((0.0, 0.01, -0.005), start=1):
            h = BalloonHand(id=i, model="SGB30")
            h.position.x, h.position.z = 0.01 * i, z
            layout.hands.append(h)
        r = goal(apply, ApplyLayout.Goal(layout=layout))
        if not r.success:
            row.outcome = f"apply layout failed: {r.message}"
            return row
        r = goal(grip, Grip.Goal(grip=True))
        if not all(r.holding):
            row.outcome = f"grip failed: {r.message}"
            return row
        wait(lambda: state[0] is not None and all(h.holding for h in state[0].hands), 3)
        n0 = len(faults)
        t_inject = time.time_ns()
        _inject("heartbeat", str(SILENT_NODE), "off")
        t_injected = time.time_ns()
        hit = wait(lambda: any(m.active and m.code == FixtureFault.CODE_HEARTBEAT_LOST
                                for _, m in faults[n0:]), 5.0)
        latch = next(((t, m) for t, m in faults[n0:] if m.active and m.code == FixtureFault.CODE_HEARTBEAT_LOST), None)
        time.sleep(1.0)
        st = state[0]
        holding = [h.holding for h in st.hands] if st else []
        valves = [h.valve for h in st.hands] if st else []
        vacuum_on = bool(st) and all(v == HandCommand.VALVE_VACUUM for v in valves)
        false = [f"{m.code} hand {m.hand_id}: {m.description[:60]}" for _, m in faults[n0:]
                 if m.active and not (m.code == FixtureFault.CODE_HEARTBEAT_LOST and m.hand_id == SILENT_HAND)]
        _inject("heartbeat", str(SILENT_NODE), "on")
        time.sleep(0.6)
        n1 = len(faults)
        res = _done(reset.call_async(Trigger.Request()), 10)
        cleared = wait(lambda: any(not m.active and m.code == FixtureFault.CODE_NONE for _, m in faults[n1:]), 3.0)
        st2 = state[0]
        still_holding = [h.holding for h in st2.hands] if st2 else []
    finally:
        if node_proc is not None:
            end(node_proc)
        end(sim)
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        spin.join(2.0)
    row.failures = [f"false fault: {f}" for f in false]
    if not hit:
        row.failures.append("heartbeat_lost never latched")
    if holding != [True] * 3 or not vacuum_on:
        row.failures.append(f"holding {holding}, valves {valves}")
    if not (res.success and cleared):
        row.failures.append(f"reset_faults: {res.success} {res.message!r}, cleared {cleared}")
    latency = ((latch[0] - t_inject) / 1e9, (latch[0] - t_injected) / 1e9) if latch else None
    row.ok = bool(hit and latch and latch[1].hand_id == SILENT_HAND and not false
                  and holding == [True] * 3 and vacuum_on and res.success and cleared)
    row.outcome = ((f"heartbeat_lost latched {latency[0]:.3f} s after the inject command started "
                    f"({latency[1]:.3f} s after it returned; timeout 0.5 s) for hand {latch[1].hand_id}: "
                    f"{latch[1].description[:70]!r}" if latch else "heartbeat_lost not latched in 5 s")
                   + f"; 1 s later holding {holding}, valves {valves} (vacuum={HandCommand.VALVE_VACUUM}); "
                   f"false faults {len(false)}; after heartbeat on, reset_faults success={res.success} "
                   f"({res.message[:60]!r}), fault cleared={cleared}; holding after reset {still_holding}")
    return row


CASES = {"can_node_silent": can_node_silent}
