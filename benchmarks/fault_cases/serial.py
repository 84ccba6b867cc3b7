"""Serial-line faults of the DynPick F/T sensor, through the ``ft_sensor`` node.

``dynpick_faults``: the pty emulator (this process) serves a Fz ramp whose value says when it was
sampled (Fz = F0 + SLOPE * t, the other axes 0); the node runs as its own process at 100 Hz and
this process subscribes ``/ft_sensor/wrench``. Injected one after the other, each followed by a
quiet window: serial garbage, a hold-then-burst (``hold(0.76)``: answers withheld, then sent at
once), corrupt counts (``replace_counts``: a count outside 14 bits, then a +163 N jump in one
frame), an unplug and a replug. Per window: samples received, the oldest sample at receipt
(now - header.stamp) and against the emulator's true sample time, wrong samples (a value that
is not the ramp at a time no later than its stamp, or a non-zero constant axis), stale samples
(true sample time older than ``max_sample_age_s`` + 50 ms DDS delivery allowance at receipt),
and the reconnect time after the replug (first sample received). ok: no wrong and no stale
sample, nothing published while unplugged, and the node reconnects within 5 s.
"""
from __future__ import annotations

import re
import sys
import threading
import time
from pathlib import Path

from fault_cases.common import Row, end, start, wait

SENS = (24.9, 24.6, 24.5, 1664.7, 1639.7, 1638.0)
F0, SLOPE = -150.0, 20.0          # N, N/s: 15 s of ramp within the 14-bit count range
RATE_HZ = 100.0
MAX_AGE_S = 0.1
DELIVERY_ALLOWANCE_S = 0.05
HONEST_TOL_S = 0.005              # stamp may be at most this much later than the sampling
CONST_TOL = 0.1                   # N / N·m on the axes that are 0




def _count(lines: list, pattern: str) -> int:
    return sum(1 for line in list(lines) if re.search(pattern, line))



def dynpick_faults(out: Path) -> Row:
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from ft_sensor_node.dynpick_protocol import wrench_to_counts
    from ft_sensor_node.sim.dynpick_emulator import DynPickEmulator

    row = Row("dynpick_faults", "DynPick: serial garbage, hold 0.76 s then burst, corrupt counts "
                                "(out of range, +163 N jump), unplug 1 s, replug")
    out.mkdir(parents=True, exist_ok=True)
    emu = DynPickEmulator(SENS, link_path=out / "dynpick").start()
    emu.set_source(lambda t: (0.0, 0.0, F0 + SLOPE * t, 0.0, 0.0, 0.0))
    wall_minus_mono = time.time_ns() - time.monotonic_ns()
    got: list = []                     # (receipt ns, stamp ns, values)
    lock = threading.Lock()
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("fault_dynpick_probe", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)

    def on_wrench(m) -> None:
        f, t = m.wrench.force, m.wrench.torque
        with lock:
            got.append((time.time_ns(), m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec,
                        (f.x, f.y, f.z, t.x, t.y, t.z)))

    node.create_subscription(WrenchStamped, "ft_sensor/wrench", on_wrench,
                             QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE,
                                        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()
    lines: list = []
    proc = start([sys.executable, "-m", "ft_sensor_node.ft_sensor_node", "--ros-args",
                   "-p", f"port:={emu.port_path}", "-p", f"rate_hz:={RATE_HZ}",
                   "-p", "reconnect_period_s:=0.2", "-p", f"max_sample_age_s:={MAX_AGE_S}"], lines)
    windows: list[tuple[str, int, int]] = []      # (name, start ns, end ns) by receipt time
    reconnect_s = None
    published_unplugged = 0
    rc = None
    try:
        n = lambda: len(got)  # noqa: E731
        if not wait(lambda: _count(lines, "DynPick connected on") >= 1, 30) or not wait(lambda: n() >= 50, 10):
            row.outcome = "the node never streamed: " + " | ".join(lines[-3:])
            return row

        def window(name: str, action, quiet_s: float) -> None:
            t0 = time.time_ns()
            action()
            time.sleep(quiet_s)
            windows.append((name, t0, time.time_ns()))

        window("baseline", lambda: None, 1.0)

        def garbage():
            for _ in range(5):
                emu.garbage(48)
                time.sleep(0.02)
        window("garbage", garbage, 0.8)
        window("hold+burst", lambda: emu.hold(0.76), 1.5)

        def corrupt():
            counts = list(wrench_to_counts(emu.true_wrench(), SENS))
            emu.replace_counts([0x4000] + counts[1:], 1)                        # not 14-bit
            time.sleep(0.1)
            counts = list(wrench_to_counts(emu.true_wrench(), SENS))
            emu.replace_counts(counts[:2] + [counts[2] + 4000] + counts[3:], 1)  # +163 N
        window("corrupt counts", corrupt, 0.8)

        def unplug():
            emu.disconnect()
            wait(lambda: _count(lines, "disconnected") >= 1, 3)
        t_unplug = time.time_ns()
        window("unplug", unplug, 1.0)
        with lock:
            # a sample received > 0.2 s after the unplug was sampled after it: impossible
            published_unplugged = sum(1 for r, _, _ in got if r > t_unplug + 200_000_000)
        t_re = time.monotonic()
        t_re_ns = time.time_ns()
        emu.reconnect()
        if wait(lambda: any(r > t_re_ns for r, _, _ in list(got)), 5.0):
            first = min(r for r, _, _ in list(got) if r > t_re_ns)
            reconnect_s = (first - t_re_ns) / 1e9
        time.sleep(max(0.0, 1.0 - (time.monotonic() - t_re)))
        windows.append(("replug", t_re_ns, time.time_ns()))
    finally:
        rc = end(proc)
        emu.stop()
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        spin.join(2.0)

    with lock:
        samples = list(got)
    parts = []
    all_wrong = all_stale = 0
    for name, a, b in windows:
        sel = [s for s in samples if a <= s[0] < b]
        wrong = stale = 0
        max_age = max_true_age = max_stamp_err = 0.0
        for received, stamp, v in sel:
            true_ns = wall_minus_mono + int((emu._t0 + (v[2] - F0) / SLOPE) * 1e9)
            stamp_err = (stamp - true_ns) / 1e9          # > 0: stamped later than sampled
            age = (received - stamp) / 1e9
            true_age = (received - true_ns) / 1e9
            max_age, max_true_age = max(max_age, age), max(max_true_age, true_age)
            max_stamp_err = max(max_stamp_err, stamp_err)
            bad = stamp_err > HONEST_TOL_S or any(abs(v[i]) > CONST_TOL for i in (0, 1, 3, 4, 5))
            wrong += bad
            stale += true_age > MAX_AGE_S + DELIVERY_ALLOWANCE_S
            if bad and len(row.failures) < 10:
                row.failures.append(f"{name}: wrong sample {v[2]:.2f} N stamped {stamp_err * 1e3:+.1f} ms "
                                    "from its sampling")
        all_wrong += wrong
        all_stale += stale
        parts.append(f"{name}: {len(sel)} samples, max age at receipt {max_age * 1e3:.0f} ms "
                     f"(vs true sampling {max_true_age * 1e3:.0f} ms), stamp-true max "
                     f"{max_stamp_err * 1e3:+.1f} ms, {wrong} wrong, {stale} stale")
    if all_stale:
        row.failures.append(f"{all_stale} stale sample(s) (true age at receipt > "
                            f"{(MAX_AGE_S + DELIVERY_ALLOWANCE_S) * 1e3:.0f} ms)")
    if published_unplugged:
        row.failures.append(f"{published_unplugged} sample(s) received while unplugged")
    connects = _count(lines, "DynPick connected on")
    summary = next((line.split(" ", 1)[1] for line in lines if line.startswith("FT_SENSOR_SUMMARY")), "{}")
    row.ok = (all_wrong == 0 and all_stale == 0 and published_unplugged == 0
              and reconnect_s is not None and reconnect_s <= 5.0 and connects == 2 and rc == 0)
    row.outcome = ("; ".join(parts) + f"; reconnect: first sample {reconnect_s:.3f} s after the replug"
                   if reconnect_s is not None else "; ".join(parts) + "; never reconnected")
    row.outcome += (f"; connects {connects}; node exit {rc}; emulator bursts {emu.stats.bursts}, "
                    f"frames replaced {emu.stats.frames_replaced}; node summary {summary}")
    return row


CASES = {"dynpick_faults": dynpick_faults}
