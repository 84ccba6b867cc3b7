"""DynPick at 1 kHz end to end: emulator -> ft_sensor node -> recorder, three processes.

Measures, over one session (default 60 s of sampling at 1000 Hz):
  emitted    frames the emulator wrote on the pty (its own counter)
  published  WrenchStamped the node published (its own counter)
  recorded   /ft_sensor/wrench messages in the bag, read back with mcap_ros2
  latency    sensor-to-bag: bag log_time (recorder receive time) - header.stamp (node read time)
  interval   spacing of consecutive header stamps (the node's sampling jitter)
  CPU        per process over the sampling window, % of one core (psutil)

The three processes run in a loopback-only network namespace (this script moves itself into
one first, as the test harness does), with Fast DDS on UDP only. Run:

    .venv/bin/python benchmarks/ft_sensor_throughput.py [--rate-hz 1000] [--duration-s 60]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import psutil

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
import cell_testing  # noqa: E402

PY = sys.executable


class Child:
    def __init__(self, name, cmd, env):
        self.name = name
        self.lines = []
        self.cond = threading.Condition()
        self.popen = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, text=True, bufsize=1, env=env,
                                      start_new_session=True)
        self.ps = psutil.Process(self.popen.pid)
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self):
        for line in self.popen.stdout:
            with self.cond:
                self.lines.append(line.rstrip("\n"))
                self.cond.notify_all()

    def wait_for(self, pattern, timeout_s=30.0):
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        with self.cond:
            while True:
                for line in self.lines:
                    m = rx.search(line)
                    if m:
                        return m
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"{self.name}: no {pattern!r}; output:\n" + "\n".join(self.lines[-30:]))
                self.cond.wait(min(left, 0.2))

    def cpu_s(self):
        t = self.ps.cpu_times()
        return t.user + t.system

    def stop(self, timeout_s=15.0):
        if self.popen.poll() is None:
            os.killpg(self.popen.pid, signal.SIGINT)
            try:
                self.popen.wait(timeout_s)
            except subprocess.TimeoutExpired:
                os.killpg(self.popen.pid, signal.SIGKILL)
                self.popen.wait()
        return self.popen.returncode


def pct(values, q):
    v = sorted(values)
    return v[min(len(v) - 1, max(0, int(math.ceil(q * len(v))) - 1))]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rate-hz", type=float, default=1000.0)
    ap.add_argument("--duration-s", type=float, default=60.0)
    ap.add_argument("--keep", help="write the bag under this directory (default: a temp dir, deleted)")
    args = ap.parse_args()

    iso = cell_testing.isolate_network()
    env = dict(os.environ, FASTDDS_BUILTIN_TRANSPORTS="UDPv4", PYTHONUNBUFFERED="1")
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="ft_bench_"))
    work.mkdir(parents=True, exist_ok=True)
    link = work / "dynpick"
    bag_name = f"ft_bench_{int(time.time())}"
    print(f"isolation: {iso}; work dir {work}", flush=True)

    children = []
    try:
        emu = Child("emulator", [PY, "-m", "ft_sensor_node.sim.emulator_cli", "--link", str(link),
                                 "--wrench", "0", "0", "-20", "0", "0.5", "0",
                                 "--noise-force", "0.05", "--noise-torque", "0.002", "--seed", "1"], env)
        children.append(emu)
        emu.wait_for(r"DYNPICK_EMULATOR port=")
        rec = Child("recorder", [PY, "-m", "cell_recorder.recorder_node", "--ros-args",
                                 "-p", f"output_dir:={work}", "-p", f"bag_name:={bag_name}",
                                 "-p", "topics:=[ft_sensor/wrench]"], env)
        children.append(rec)
        rec.wait_for(r"recording \[")
        node = Child("ft_sensor", [PY, "-m", "ft_sensor_node.ft_sensor_node", "--ros-args",
                                   "-p", f"port:={link}", "-p", f"rate_hz:={args.rate_hz}",
                                   "-p", "qos_depth:=5000"], env)
        children.append(node)
        node.wait_for(r"DynPick connected on")
        rec.wait_for(r"recording /ft_sensor/wrench")
        time.sleep(1.0)   # let the transient-local history reach the recorder
        cpu0 = {c.name: c.cpu_s() for c in children}
        t0 = time.monotonic()
        t0_ns = time.time_ns()
        time.sleep(args.duration_s)
        window = time.monotonic() - t0
        cpu = {c.name: 100.0 * (c.cpu_s() - cpu0[c.name]) / window for c in children}

        node.stop()
        published = json.loads(node.wait_for(r"FT_SENSOR_SUMMARY (.*)$").group(1))
        emu.stop()
        emitted = json.loads(emu.wait_for(r"DYNPICK_EMULATOR_STATS (.*)$").group(1))
        time.sleep(1.0)
        rec.stop()
        summary = json.loads(rec.wait_for(r"RECORDER_SUMMARY (.*)$").group(1))
    finally:
        for c in reversed(children):
            c.stop()

    from cell_bag.reader import bag_info, iter_decoded
    bag = Path(summary["bag"])
    info = bag_info(bag)
    latency_ms, all_latency_ms, stamps = [], [], []
    for raw, msg in iter_decoded(bag, ["/ft_sensor/wrench"]):
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        stamps.append(stamp)
        all_latency_ms.append((raw.log_time_ns - stamp) / 1e6)
        if stamp >= t0_ns:          # steady state: not the history delivered on matching
            latency_ms.append(all_latency_ms[-1])
    recorded = len(stamps)
    intervals_ms = [(b - a) / 1e6 for a, b in zip(stamps, stamps[1:])]
    in_order = all(b > a for a, b in zip(stamps, stamps[1:]))
    session_s = (stamps[-1] - stamps[0]) / 1e9 if len(stamps) > 1 else 0.0

    result = {
        "rate_hz": args.rate_hz, "duration_s": args.duration_s,
        "emitted": emitted["frames_emitted"], "requests": emitted["requests"],
        "published": published["published"], "recorded": recorded,
        "dropped_at_shutdown": published["dropped_at_shutdown"],
        "lost_emitted_to_published": (emitted["frames_emitted"] - published["published"]
                                      - published["dropped_at_shutdown"]),
        "lost_published_to_recorded": published["published"] - recorded,
        "garbled": published["frames_garbled"], "timeouts": published["timeouts"],
        "overruns": published["overruns"], "stamps_in_order": in_order,
        "dropped_stale": published.get("samples_dropped_stale", 0),
        "dropped_implausible": (published.get("samples_dropped_out_of_range", 0)
                                + published.get("samples_dropped_jump", 0)),
        "backlog_frames_discarded": published.get("backlog_frames_discarded", 0),
        "achieved_rate_hz": (recorded - 1) / session_s if session_s else 0.0,
        "latency_ms": {"median": statistics.median(latency_ms), "p99": pct(latency_ms, 0.99),
                       "max": max(latency_ms)},
        "latency_all_ms": {"median": statistics.median(all_latency_ms),
                           "p99": pct(all_latency_ms, 0.99), "max": max(all_latency_ms)},
        "interval_ms": {"median": statistics.median(intervals_ms), "p99": pct(intervals_ms, 0.99),
                        "max": max(intervals_ms)},
        "cpu_percent_of_one_core": cpu, "bag_complete": info.complete,
        "bag_bytes": info.size_bytes,
    }
    print()
    print(f"DynPick {args.rate_hz:g} Hz for {args.duration_s:g} s (cpus: {psutil.cpu_count()}, "
          f"load avg {os.getloadavg()[0]:.2f})")
    print(f"  emitted   {result['emitted']:>8}   (requests {result['requests']})")
    print(f"  published {result['published']:>8}   (garbled {result['garbled']}, timeouts "
          f"{result['timeouts']}, read after shutdown began {result['dropped_at_shutdown']}, "
          f"overruns {result['overruns']})")
    print(f"  dropped   stale {result['dropped_stale']}, implausible {result['dropped_implausible']}, "
          f"backlog frames discarded {result['backlog_frames_discarded']}")
    print(f"  recorded  {recorded:>8}   (bag complete: {info.complete}, {info.size_bytes / 1e6:.1f} MB)")
    print(f"  lost: emitted->published {result['lost_emitted_to_published']}, "
          f"published->recorded {result['lost_published_to_recorded']}")
    print(f"  achieved rate {result['achieved_rate_hz']:.1f} Hz; stamps in order: {in_order}")
    lat, itv = result["latency_ms"], result["interval_ms"]
    print(f"  sensor-to-bag latency  median {lat['median']:.3f} ms  p99 {lat['p99']:.3f} ms  "
          f"max {lat['max']:.3f} ms  (sampling window, n={len(latency_ms)})")
    la = result["latency_all_ms"]
    print(f"  ... whole session      median {la['median']:.3f} ms  p99 {la['p99']:.3f} ms  "
          f"max {la['max']:.3f} ms  (includes the history sent when the recorder matched)")
    print(f"  sample interval        median {itv['median']:.3f} ms  p99 {itv['p99']:.3f} ms  "
          f"max {itv['max']:.3f} ms")
    print("  CPU (% of one core):   " + ", ".join(f"{k} {v:.1f}" for k, v in cpu.items()))
    print("FT_BENCH " + json.dumps(result), flush=True)
    if not args.keep:
        import shutil
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
