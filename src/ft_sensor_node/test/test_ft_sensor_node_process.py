"""The ft_sensor node as its own process, against the pty emulator held by the test."""
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from ft_sensor_node.dynpick_protocol import wrench_to_counts
from ft_sensor_node.sim.dynpick_emulator import DynPickEmulator

SENS = (24.9, 24.6, 24.5, 1664.7, 1639.7, 1638.0)
RELIABLE = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
LOAD = ((2.0, -1.0, -20.0), (0.2, 0.1, -0.05))


def _vec(msg):
    f, t = msg.wrench.force, msg.wrench.torque
    return (f.x, f.y, f.z, t.x, t.y, t.z)


def _close(w, want, tol=None):
    tol = tol or [0.5 / s + 1e-9 for s in SENS]
    return all(abs(a - b) <= q for a, b, q in zip(w, want, tol))


def _node(procs, port, *params, name="ft_sensor"):
    args = ["-m", "ft_sensor_node.ft_sensor_node", "--ros-args", "-p", f"port:={port}",
            "-p", "reconnect_period_s:=0.2"]
    for p in params:
        args += ["-p", p]
    return procs.python(*args, name=name)


def _ranges_are(values, low, high, tol=None):
    got_low = [float(v) for v in values["range_min"].split(",")]
    got_high = [float(v) for v in values["range_max"].split(",")]
    assert _close(got_low, low, tol) and _close(got_high, high, tol), (values["range_min"], values["range_max"])


def _diag(diags):
    values = {kv.key: kv.value for kv in diags[-1][1].status[0].values}
    return diags[-1][1].status[0].level, values


@pytest.fixture
def emu(tmp_path):
    e = DynPickEmulator(SENS, link_path=tmp_path / "dynpick").start()
    e.set_wrench(*LOAD)
    yield e
    e.stop()


def test_values_faults_and_tare(procs, ros_probe, emu):
    want = LOAD[0] + LOAD[1]
    got = ros_probe.subscribe(WrenchStamped, "/ft_sensor/wrench", RELIABLE)
    diags = ros_probe.subscribe(DiagnosticArray, "/diagnostics", 10)
    node = _node(procs, emu.port_path, "rate_hz:=200.0", "tare_samples:=40",
                 "diagnostics_period_s:=0.5")
    node.wait_for_line(r"DynPick connected on", 20)
    assert ros_probe.wait_for(got, 100, 10)
    msgs = [m for _, m in ros_probe.snapshot(got)]
    assert all(m.header.frame_id == "ft_sensor" for m in msgs)
    assert all(_close(_vec(m), want) for m in msgs)
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs]
    assert stamps == sorted(stamps)
    period = sorted(b - a for a, b in zip(stamps, stamps[1:]))[len(stamps) // 2] / 1e9
    assert 0.004 <= period <= 0.0065                        # 200 Hz requested (median period)

    # garbage, corrupted frames and a stall: none of it may come out as a value
    n0 = len(ros_probe.snapshot(got))
    for _ in range(5):
        emu.garbage(48)
        time.sleep(0.02)
    emu.corrupt(5)
    time.sleep(0.1)
    emu.stall(0.4)
    time.sleep(0.6)
    after = ros_probe.snapshot(got)[n0:]
    assert len(after) > 20
    assert all(_close(_vec(m), want) for _, m in after)
    gaps = [(b[1].header.stamp.sec - a[1].header.stamp.sec) + (b[1].header.stamp.nanosec
            - a[1].header.stamp.nanosec) / 1e9 for a, b in zip(after, after[1:])]
    assert max(gaps) >= 0.35                                 # the stall shows as a hole
    # diagnostics count what was thrown away, and return to OK once the rate is back
    deadline = time.monotonic() + 5.0
    while True:
        level, values = _diag(ros_probe.snapshot(diags))
        if level == DiagnosticStatus.OK or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    assert int(values["frames_garbled"]) >= 5 and int(values["timeouts"]) >= 1
    assert values["connected"] == "True" and level == DiagnosticStatus.OK, str(values)
    # the range a reading can have: the 14-bit counts 0 and 0x3FFF, 8192 the zero (no tare yet)
    _ranges_are(values, [-8192 / s for s in SENS], [8191 / s for s in SENS])

    # tare: the offset is the applied load, so the output goes to zero
    result = ros_probe.call(Trigger, "/ft_sensor/tare", Trigger.Request())
    assert result.success, result.message
    n1 = len(ros_probe.snapshot(got))
    assert ros_probe.wait_for(got, n1 + 20, 5)
    for _, m in ros_probe.snapshot(got)[n1 + 5:]:
        assert _close(_vec(m), (0,) * 6, [0.05] * 3 + [0.002] * 3)
    # ... and the published range moves with it: the sensor saturates where it did
    n2 = len(ros_probe.snapshot(diags))
    assert ros_probe.wait_for(diags, n2 + 1, 5)
    _, values = _diag(ros_probe.snapshot(diags))
    _ranges_are(values, [-8192 / s - w for s, w in zip(SENS, want)], [8191 / s - w for s, w in zip(SENS, want)],
                tol=[0.05] * 3 + [0.002] * 3)


def test_disconnect_then_reconnect(procs, ros_probe, emu):
    got = ros_probe.subscribe(WrenchStamped, "/ft_sensor/wrench", RELIABLE)
    diags = ros_probe.subscribe(DiagnosticArray, "/diagnostics", 10)
    node = _node(procs, emu.port_path, "rate_hz:=100.0", "diagnostics_period_s:=0.3")
    node.wait_for_line(r"DynPick connected on", 20)
    assert ros_probe.wait_for(got, 30, 10)
    emu.disconnect()
    node.wait_for_line(r"disconnected", 5)
    time.sleep(0.2)
    n_off = len(ros_probe.snapshot(got))
    time.sleep(0.8)
    assert len(ros_probe.snapshot(got)) == n_off            # nothing published while unplugged
    level, values = _diag(ros_probe.snapshot(diags))
    assert level == DiagnosticStatus.ERROR and values["connected"] == "False"
    emu.set_wrench((0, 0, -30.0), (0, 0, 0))
    emu.reconnect()
    assert ros_probe.wait_for(got, n_off + 30, 10)
    assert node.output.count("DynPick connected on") == 2
    for _, m in ros_probe.snapshot(got)[n_off:]:
        assert _close(_vec(m), (0, 0, -30.0, 0, 0, 0))


def test_simulated_sensor_alone(procs, ros_probe):
    got = ros_probe.subscribe(WrenchStamped, "/ft_sensor/wrench", RELIABLE)
    procs.python("-m", "ft_sensor_node.ft_sensor_node", name="ft_sim").wait_for_line(
        r"DynPick connected on /dev/pts", 20)
    assert ros_probe.wait_for(got, 25, 10)
    fz = [m.wrench.force.z for _, m in ros_probe.snapshot(got)]
    assert sum(fz) / len(fz) == pytest.approx(-20.0, abs=0.05)   # default sim_wrench


def test_bad_parameter_exits_with_a_clear_error(procs):
    node = procs.python("-m", "ft_sensor_node.ft_sensor_node", "--ros-args", "-p",
                        "rate_hz:=5000.0", name="bad")
    assert node.popen.wait(20) == 2
    assert "rate_hz" in node.output and "5000" in node.output


def test_late_burst_and_corrupt_counts_never_reach_the_topic(procs, ros_probe, tmp_path):
    """The fault campaign's case through the node: a stall answered late in one burst."""
    f0, slope = -150.0, 20.0                   # Fz ramp: the value says when it was sampled
    emu = DynPickEmulator(SENS, link_path=tmp_path / "dynpick_ramp").start()
    emu.set_source(lambda t: (0.0, 0.0, f0 + slope * t, 0.0, 0.0, 0.0))
    wall_minus_mono = time.time_ns() - time.monotonic_ns()
    try:
        got = ros_probe.subscribe(WrenchStamped, "/ft_sensor/wrench", RELIABLE)
        diags = ros_probe.subscribe(DiagnosticArray, "/diagnostics", 50)
        node = _node(procs, emu.port_path, "rate_hz:=100.0", "diagnostics_period_s:=0.2",
                     "max_sample_age_s:=0.1")
        node.wait_for_line(r"DynPick connected on", 20)
        assert ros_probe.wait_for(got, 50, 10)
        n0 = len(ros_probe.snapshot(got))
        emu.hold(0.76)
        time.sleep(1.5)
        good = emu.true_wrench()
        counts = list(wrench_to_counts(good, SENS))
        emu.replace_counts([0x4000] + counts[1:], 1)                 # not a 14-bit count
        time.sleep(0.1)
        emu.replace_counts(counts[:2] + [counts[2] + 4000] + counts[3:], 1)   # +163 N in 10 ms
        time.sleep(1.0)
        msgs = ros_probe.snapshot(got)
        level_seen = {d.status[0].level for _, d in ros_probe.snapshot(diags)}
        _, values = _diag(ros_probe.snapshot(diags))
    finally:
        emu.stop()
    after = msgs[n0:]
    assert len(after) > 100
    late_at_receipt = 0
    for received_ns, m in after:
        stamp = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        true_ns = wall_minus_mono + int((emu._t0 + (m.wrench.force.z - f0) / slope) * 1e9)
        assert stamp - true_ns <= 5e6, "stamp later than the sampling"       # honest
        assert stamp <= received_ns                                           # never in the future
        late_at_receipt += received_ns - stamp > 0.15e9
    # the node drops anything older than the bound before publishing (library tests check that
    # against the delivery time); at the probe DDS delivery on 2 loaded cores adds to it, so a
    # rare late delivery is tolerated here; the honest-stamp check above is what a backlog
    # stamped at read time (0.76 s in the fault campaign) fails
    assert late_at_receipt <= len(after) // 50, f"{late_at_receipt} of {len(after)} late"
    fz = [m.wrench.force.z for _, m in after]
    # no corrupt value published: the bad count is +163 N; the ramp's own steps are 20 N/s over
    # the gaps between published samples (under 1 N idle, 2.7 N seen at load 10)
    jumps = np.diff(fz)
    assert jumps.max() < 100.0, f"a step of {jumps.max():.1f} N: a corrupt count was published"
    assert emu.stats.bursts == 1 and emu.stats.frames_replaced == 2
    for key in ("backlog_bytes_discarded", "backlog_frames_discarded", "input_backlog_bytes",
                "last_sample_age_s", "samples_dropped_stale", "samples_dropped_implausible"):
        assert key in values, key
    assert int(values["backlog_frames_discarded"]) + int(values["samples_dropped_stale"]) >= 5
    assert int(values["samples_dropped_out_of_range"]) == 1
    assert int(values["samples_dropped_jump"]) == 1
    assert float(values["last_sample_age_s"]) < 0.1
    assert DiagnosticStatus.WARN in level_seen or DiagnosticStatus.ERROR in level_seen


def test_bad_max_sample_age_exits_with_a_clear_error(procs):
    node = procs.python("-m", "ft_sensor_node.ft_sensor_node", "--ros-args", "-p",
                        "max_sample_age_s:=-0.5", name="bad_age")
    assert node.popen.wait(20) == 2
    assert "max_sample_age_s" in node.output and "-0.5" in node.output
