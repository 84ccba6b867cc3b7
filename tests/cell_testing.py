"""Test harness shared by every package's tests: network isolation and child-process groups.

Why here and not per test: DDS discovery and python-can's ``udp_multicast`` send multicast, which
must never leave this machine (DESIGN.md, network rule). The pytest process moves *itself* into a
fresh loopback-only network namespace before any test module imports rclpy, so every thread and
every child process it starts inherits that namespace and can talk to the others on ``lo``.
Without root it falls back to ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.
"""
from __future__ import annotations

import ctypes
import os
import random
import re
import secrets
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
ROS_LOG_DIR = REPO_ROOT / "ros2_ws" / "log" / "test_ros_logs"
_CLONE_NEWNET = 0x40000000


def _run_ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True)


def isolate_network() -> str:
    """Put this process in a loopback-only netns (root) or restrict DDS discovery to localhost.

    Also picks a ROS_DOMAIN_ID of its own for this test run and keeps ROS logs in the build tree.
    Returns a one-line description of what was done.
    """
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 100)))
    ROS_LOG_DIR.mkdir(parents=True, exist_ok=True)
    os.environ["ROS_LOG_DIR"] = str(ROS_LOG_DIR)
    os.environ["PYTHONUNBUFFERED"] = "1"
    # Fast DDS's shared-memory transport lives in /dev/shm, which a network namespace does not
    # separate: keep every test run's DDS traffic on its own namespace's loopback UDP.
    os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
    if os.environ.get("CELL_NETNS_ISOLATED") == "1":
        return "already inside an isolated network namespace"
    if os.geteuid() == 0:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.unshare(_CLONE_NEWNET) == 0:
            _run_ip("link", "set", "lo", "up")
            _run_ip("link", "set", "lo", "multicast", "on")
            _run_ip("route", "add", "224.0.0.0/4", "dev", "lo")
            os.environ["CELL_NETNS_ISOLATED"] = "1"
            return f"loopback-only network namespace, ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}"
    return f"ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}"


def network_is_isolated() -> bool:
    """True when the only network interface this process sees is loopback."""
    import socket
    return [name for _, name in socket.if_nameindex()] == ["lo"]


@dataclass
class ManagedProcess:
    """A child process whose merged stdout/stderr is collected line by line."""

    name: str
    popen: subprocess.Popen
    lines: list[str] = field(default_factory=list)
    _cond: threading.Condition = field(default_factory=threading.Condition)

    def _pump(self) -> None:
        assert self.popen.stdout is not None
        for raw in self.popen.stdout:
            with self._cond:
                self.lines.append(raw.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    @property
    def output(self) -> str:
        with self._cond:
            return "\n".join(self.lines)

    def wait_for_line(self, pattern: str, timeout_s: float = 20.0) -> re.Match:
        """Block until a line matches ``pattern`` (regex); raise with the output so far if not."""
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        seen = 0
        with self._cond:
            while True:
                for line in self.lines[seen:]:
                    match = regex.search(line)
                    if match:
                        return match
                seen = len(self.lines)
                remaining = deadline - time.monotonic()
                if remaining <= 0 or (self.popen.poll() is not None and seen == len(self.lines)):
                    if self.popen.poll() is not None:
                        # drain what the pump may still deliver
                        self._cond.wait(0.2)
                        if any(regex.search(l) for l in self.lines[seen:]):
                            continue
                    raise TimeoutError(
                        f"{self.name}: no line matching {pattern!r} within {timeout_s} s "
                        f"(exit code {self.popen.poll()}); output:\n{self.output[-4000:]}")
                self._cond.wait(min(remaining, 0.2))


class ProcessGroup:
    """Starts child processes and guarantees that none outlives the test, even on failure."""

    def __init__(self) -> None:
        self.processes: list[ManagedProcess] = []

    def start(self, cmd: list[str], name: str | None = None, env: dict[str, str] | None = None,
              cwd: str | os.PathLike | None = None) -> ManagedProcess:
        full_env = dict(os.environ)
        full_env.update(env or {})
        popen = subprocess.Popen(
            [str(c) for c in cmd], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, text=True, bufsize=1, env=full_env, cwd=cwd,
            start_new_session=True)
        proc = ManagedProcess(name=name or Path(str(cmd[0])).name, popen=popen)
        threading.Thread(target=proc._pump, daemon=True).start()
        self.processes.append(proc)
        return proc

    def python(self, *args: str, **kwargs) -> ManagedProcess:
        """Start ``sys.executable`` with ``args`` (e.g. ``"-m", "pkg.module"``)."""
        return self.start([sys.executable, *args], **kwargs)

    @staticmethod
    def stop(proc: ManagedProcess, timeout_s: float = 5.0) -> int:
        """SIGINT the process group (a node's clean shutdown path), then SIGTERM, then SIGKILL."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if proc.popen.poll() is not None:
                break
            try:
                os.killpg(proc.popen.pid, sig)
            except ProcessLookupError:
                break
            try:
                proc.popen.wait(timeout_s)
            except subprocess.TimeoutExpired:
                continue
        # children the process left in its group (started by us, so ours to end)
        try:
            os.killpg(proc.popen.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        return proc.popen.wait()

    def close(self) -> None:
        for proc in reversed(self.processes):
            self.stop(proc)
        self.processes.clear()


class RosProbe:
    """A node of the test's own, spun in a background thread, that records what it receives."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node("probe_" + secrets.token_hex(3), context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.error = None
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception as exc:      # shows in the test's captured output
            import traceback
            traceback.print_exc()
            self.error = exc

    def subscribe(self, msg_type, topic, qos, stamp: str = "receipt"):
        """Returns a list that fills with (time ns, message): the time the probe's callback ran
        (``stamp="receipt"``), or the publisher's own time of publication as the middleware stamped
        it (``"source"``: the sender's pacing, whatever the probe's executor was doing)."""
        got = []
        if stamp not in ("receipt", "source"):
            raise ValueError(f"stamp must be 'receipt' or 'source', got {stamp!r}")

        def cb(msg):
            with self.lock:
                got.append((time.time_ns(), msg))

        def cb_source(msg, info):
            with self.lock:
                got.append((int(info["source_timestamp"]), msg))

        self.node.create_subscription(msg_type, topic, cb if stamp == "receipt" else cb_source, qos)
        return got

    def snapshot(self, got):
        with self.lock:
            return list(got)

    def wait_for(self, got, n, timeout_s):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                if len(got) >= n:
                    return True
            time.sleep(0.02)
        return False

    def call(self, srv_type, name, request, timeout_s=10.0):
        client = self.node.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise TimeoutError(f"service {name} not available")
        future = client.call_async(request)
        deadline = time.monotonic() + timeout_s
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        if not future.done():
            raise TimeoutError(f"service {name} did not answer")
        return future.result()

    def close(self):
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)
        self.thread.join(2.0)
