"""Recorder faults: ``kill -9`` of the recorder mid-run, then ``cell-bag recover``.

``recorder_kill``: the recorder node (own process) records a 50 Hz WrenchStamped stream that this
process publishes with a known sequence (``force.x`` = k, ``header.stamp`` = publish time). After
3 s the recorder is killed with SIGKILL, the bag is recovered with ``cell-bag recover`` and read
back. Reported: messages sent before the kill, recovered, lost at the end (count and seconds of
stamps between the last recovered and the last sent message), holes. ok: no hole, nothing
recovered that was not sent, and the loss at the end <= ``flush_period_s`` (0.5 s).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from fault_cases.common import Row, end, start, wait_line

FLUSH_PERIOD_S = 0.5
RATE_HZ = 50.0
RUN_S = 3.0



def recorder_kill(out: Path) -> Row:
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from cell_bag.reader import bag_info, iter_decoded

    row = Row("recorder_kill", f"kill -9 of the recorder after {RUN_S:g} s of a {RATE_HZ:g} Hz "
                               "wrench stream with known sequence; cell-bag recover")
    out.mkdir(parents=True, exist_ok=True)
    bag = out / "killed"
    lines: list = []
    rec = start([sys.executable, "-m", "cell_recorder.recorder_node", "--ros-args",
                  "-p", f"output_dir:={out}", "-p", "bag_name:=killed",
                  "-p", "topics:=[ft_sensor/wrench]", "-p", f"flush_period_s:={FLUSH_PERIOD_S}",
                  "-p", "discovery_period_s:=0.1"], lines)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("fault_recorder_probe", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()
    sent: list[tuple[int, int]] = []          # (k, stamp ns)
    try:
        pub = node.create_publisher(WrenchStamped, "ft_sensor/wrench",
                                    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        if not wait_line(lines, r"recording /ft_sensor/wrench", 30):
            row.outcome = "the recorder never subscribed the wrench: " + " | ".join(lines[-3:])
            return row
        period = 1.0 / RATE_HZ
        t0 = time.monotonic()
        k = 0
        while time.monotonic() - t0 < RUN_S:
            m = WrenchStamped()
            stamp = time.time_ns()
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
            m.wrench.force.x = float(k)
            pub.publish(m)
            sent.append((k, stamp))
            k += 1
            time.sleep(max(0.0, t0 + k * period - time.monotonic()))
        os.killpg(rec.pid, signal.SIGKILL)
        t_kill = time.time_ns()
        rec.wait(5)
    finally:
        end(rec)
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        spin.join(2.0)
    had_metadata = (bag / "metadata.yaml").exists()
    rc = subprocess.run([sys.executable, "-m", "cell_recorder.cli", "recover", str(bag)],
                        capture_output=True, text=True, timeout=60)
    info = bag_info(bag)
    got = [(int(m.wrench.force.x), m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
           for raw, m in iter_decoded(bag) if raw.topic == "/ft_sensor/wrench"]
    sent_map = dict(sent)
    foreign = [k for k, s in got if sent_map.get(k) != s]
    ks = [k for k, _ in got]
    holes = [k for a, b in zip(ks, ks[1:]) for k in range(a + 1, b)]
    last_sent_k, last_sent_stamp = sent[-1]
    if got:
        last_k, last_stamp = got[-1]
        lost_n = last_sent_k - last_k
        lost_s = (last_sent_stamp - last_stamp) / 1e9
    else:
        lost_n, lost_s = len(sent), float("inf")
    lost_head = ks[0] if ks else len(sent)
    row.failures = ([f"recover exit {rc.returncode}: {rc.stdout.strip()[-120:]} {rc.stderr.strip()[-120:]}"]
                    if rc.returncode != 0 else [])
    row.failures += [f"hole at k={k}" for k in holes[:10]] + [f"k={k} not as sent" for k in foreign[:10]]
    if not info.complete:
        row.failures.append(f"recovered bag incomplete: {info.problems}")
    row.ok = (rc.returncode == 0 and info.complete and not holes and not foreign
              and lost_s <= FLUSH_PERIOD_S)
    row.outcome = (f"sent {len(sent)} (k 0..{last_sent_k}), metadata.yaml before recover: "
                   f"{had_metadata}; recovered {len(got)} (k {ks[0] if ks else '-'}..{ks[-1] if ks else '-'}), "
                   f"{len(holes)} holes, {lost_head} missing at the start (before subscription), "
                   f"lost at the end {lost_n} msgs = {lost_s:.3f} s of stamps "
                   f"(kill {(t_kill - last_sent_stamp) / 1e9:.3f} s after the last send; "
                   f"bound flush_period_s {FLUSH_PERIOD_S:g} s)")
    return row


CASES = {"recorder_kill": recorder_kill}
