"""Command-to-confirmed latency of apply-layout and grip on the simulated CAN bus.

Three set-ups, each with the shipped parameter file (real speeds) unless --config is given:
  virtual   master (Fixture) and simulated devices in this process, python-can ``virtual`` bus
  udp       master here, devices in a ``balloon-hand-sim`` process, ``udp_multicast`` bus
  ros       a ROS client here, the ``balloon_hand_io`` node process (in-process simulated devices),
            ApplyLayout / Grip goals end to end (goal sent -> result received)

Per set-up:
  apply 0 mm    apply-layout to the heights the modules already have: protocol cost only
                (3 x set-point by SDO, set-point acknowledge, target-reached TPDO)
  apply 10 mm   all three modules move 10 mm; shown with the ideal trapezoid time and the overhead
  grip          vacuum on at three sealed hands (line vented to 0 Pa) until all hold; shown with
                the ideal of the simulator's pressure model (tau * ln(p_supply / (p_supply + threshold)))

The fixture is armed first (Fixture.arm / the fixture/arm service) and the arm reported idle
(Fixture.set_arm_status / iiwa/operation_active false at 20 Hz): the releases between grips are
explicit releases of a held object (release_holding), as the interlock requires.

udp and ros need a loopback-only network namespace:
    tools/isolated .venv/bin/python benchmarks/balloon_hand_io_latency.py
"""
from __future__ import annotations

import argparse
import math
import os
import socket
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

from balloon_hand_io.config import BusConfig, default_config_path, load_config
from balloon_hand_io.fixture import Fixture
from balloon_hand_io.sim.virtual_fixture import VirtualFixture

BIN = Path(sys.executable).parent


def stats(samples: list[float]) -> str:
    ms = sorted(1000.0 * s for s in samples)
    p95 = ms[min(len(ms) - 1, int(math.ceil(0.95 * len(ms))) - 1)]
    return f"median {statistics.median(ms):8.2f} ms  p95 {p95:8.2f} ms  max {ms[-1]:8.2f} ms  (n={len(ms)})"


def ideal_move_s(config, distance_m: float) -> float:
    m = config.modules
    v, a = m.profile_velocity_m_s, m.profile_acceleration_m_s2
    return distance_m / v + v / a if distance_m > v * v / a else 2.0 * math.sqrt(distance_m / a)


def ideal_grip_s(config, threshold_pa: float) -> float:
    s = config.simulation
    return s.evacuation_time_constant_s * math.log(s.supply_pressure_pa / (s.supply_pressure_pa + threshold_pa))


def bench_fixture(fixture: Fixture, config, n_zero: int, n_move: int, n_grip: int) -> dict[str, list[float]]:
    out = {"apply 0 mm": [], "apply 10 mm": [], "grip": []}
    base = {1: 0.03, 2: 0.03, 3: 0.03}
    assert fixture.arm(True)[0]
    assert fixture.apply_heights(base).success
    for _ in range(n_zero):
        t0 = time.perf_counter()
        assert fixture.apply_heights(base).success
        out["apply 0 mm"].append(time.perf_counter() - t0)
    for i in range(n_move):
        target = {h: 0.04 if i % 2 == 0 else 0.03 for h in base}
        t0 = time.perf_counter()
        assert fixture.apply_heights(target).success
        out["apply 10 mm"].append(time.perf_counter() - t0)
    for _ in range(n_grip):
        fixture.set_arm_status(False)                # no arm here: it is idle
        assert fixture.release(release_holding=True).success
        end = time.monotonic() + 2.0                 # let the line vent to 0 Pa: grip starts from rest
        while time.monotonic() < end and any(abs(r.pressure_pa) > 100 for r in fixture.read_state()):
            time.sleep(0.01)
        t0 = time.perf_counter()
        assert fixture.grip().success
        out["grip"].append(time.perf_counter() - t0)
    fixture.set_arm_status(False)
    fixture.release(release_holding=True)
    return out


def run_virtual(config, args) -> dict[str, list[float]]:
    bus = BusConfig("virtual", "balloon-bench")
    with VirtualFixture(config).start(bus), Fixture(config, bus) as fixture:
        fixture.start()
        return bench_fixture(fixture, config, args.n_zero, args.n_move, args.n_grip)


def run_udp(config, args) -> dict[str, list[float]]:
    channel = "239.74.163.2:43291"
    sim = subprocess.Popen([str(BIN / "balloon-hand-sim"), "--config", str(args.config), "--channel", channel],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = sim.stdout.readline()
        if "ready" not in line:
            raise RuntimeError(f"balloon-hand-sim did not start: {line}")
        with Fixture(config, BusConfig("udp_multicast", channel)) as fixture:
            fixture.start()
            return bench_fixture(fixture, config, args.n_zero, args.n_move, args.n_grip)
    finally:
        sim.terminate()
        sim.wait(10)


def run_ros(config, args) -> dict[str, list[float]]:
    import rclpy
    from cell_common.action_client import ActionClient
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Bool
    from std_srvs.srv import SetBool

    from fixture_msgs.action import ApplyLayout, Grip
    from fixture_msgs.msg import BalloonHand, FixtureLayout

    node_proc = subprocess.Popen([str(BIN / "balloon_hand_io"), "--ros-args", "-p", f"config_file:={args.config}",
                                  "-p", "can_channel:=balloon-bench-ros"],
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ready = threading.Event()

    def pump():
        for line in node_proc.stdout:
            if "balloon_hand_io ready" in line:
                ready.set()

    threading.Thread(target=pump, daemon=True).start()
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node("balloon_bench", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    apply = ActionClient(node, ApplyLayout, "fixture/apply_layout")
    grip = ActionClient(node, Grip, "fixture/grip")
    arm = node.create_client(SetBool, "fixture/arm")
    arm_status = node.create_publisher(Bool, "iiwa/operation_active", QoSProfile(
        depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE))
    node.create_timer(0.05, lambda: arm_status.publish(Bool(data=False)))    # the arm is idle

    def call(client, goal):
        done = threading.Event()
        box = {}

        def on_result(future):
            box["result"] = future.result().result
            done.set()

        def on_goal(future):
            future.result().get_result_async().add_done_callback(on_result)

        t0 = time.perf_counter()
        client.send_goal_async(goal).add_done_callback(on_goal)
        if not done.wait(30):
            raise RuntimeError("no result")
        dt = time.perf_counter() - t0
        if not box["result"].success:
            raise RuntimeError(box["result"].message)
        return dt

    def layout(z):
        msg = FixtureLayout(product="bench")
        for i in (1, 2, 3):
            hand = BalloonHand(id=i, model="SGB30")
            hand.position.z = z - config.modules.height_offset_m
            msg.hands.append(hand)
        return ApplyLayout.Goal(layout=msg)

    out = {"apply 0 mm": [], "apply 10 mm": [], "grip": []}
    try:
        if not ready.wait(60):
            raise RuntimeError("node did not become ready")
        assert apply.wait_for_server(timeout_sec=20) and grip.wait_for_server(timeout_sec=20)
        assert arm.wait_for_service(timeout_sec=20)
        armed = threading.Event()
        arm.call_async(SetBool.Request(data=True)).add_done_callback(
            lambda f: f.result().success and armed.set())
        if not armed.wait(10):
            raise RuntimeError("fixture/arm did not answer")
        call(apply, layout(0.03))
        for _ in range(args.n_zero):
            out["apply 0 mm"].append(call(apply, layout(0.03)))
        for i in range(args.n_move):
            out["apply 10 mm"].append(call(apply, layout(0.04 if i % 2 == 0 else 0.03)))
        for _ in range(args.n_grip):
            call(grip, Grip.Goal(grip=False, release_holding=True))
            time.sleep(0.8)                          # vent to 0 Pa (10 vent time constants)
            out["grip"].append(call(grip, Grip.Goal(grip=True)))
        call(grip, Grip.Goal(grip=False, release_holding=True))
    finally:
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
        node_proc.send_signal(2)
        try:
            node_proc.wait(10)
        except subprocess.TimeoutExpired:
            node_proc.kill()
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", type=Path, default=default_config_path())
    parser.add_argument("--setups", default="virtual,udp,ros")
    parser.add_argument("--n-zero", type=int, default=30)
    parser.add_argument("--n-move", type=int, default=6)
    parser.add_argument("--n-grip", type=int, default=15)
    args = parser.parse_args()
    config = load_config(args.config)
    setups = [s.strip() for s in args.setups.split(",") if s.strip()]
    isolated = [name for _, name in socket.if_nameindex()] == ["lo"]
    if not isolated and any(s in ("udp", "ros") for s in setups):
        print("udp and ros set-ups need a loopback-only network namespace: run under tools/isolated "
              "(or pass --setups virtual)", file=sys.stderr)
        return 2
    threshold = config.vacuum.holding_threshold_pa
    print(f"config {args.config}")
    print(f"profile {config.modules.profile_velocity_m_s} m/s, {config.modules.profile_acceleration_m_s2} m/s^2; "
          f"TPDO event timer {config.modules.tpdo_event_timer_s * 1000:.0f} ms; "
          f"holding threshold -{threshold / 1000:.0f} kPa; cpu {os.cpu_count()}")
    print(f"ideal: 10 mm move {ideal_move_s(config, 0.01) * 1000:.1f} ms, "
          f"grip {ideal_grip_s(config, threshold) * 1000:.1f} ms")
    runners = {"virtual": run_virtual, "udp": run_udp, "ros": run_ros}
    for name in setups:
        results = runners[name](config, args)
        print(f"\n[{name}]")
        for kind, samples in results.items():
            line = f"  {kind:12s} {stats(samples)}"
            if kind == "apply 10 mm":
                line += f"   overhead over ideal {1000 * (statistics.median(samples) - ideal_move_s(config, 0.01)):6.1f} ms"
            if kind == "grip":
                line += f"   overhead over ideal {1000 * (statistics.median(samples) - ideal_grip_s(config, threshold)):6.1f} ms"
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
