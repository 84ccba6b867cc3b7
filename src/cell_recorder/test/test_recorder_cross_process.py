"""Emulator -> ft_sensor node -> recorder, each its own process; the bag read back two ways.

The test process holds the DynPick emulator (on a pty) and a probe node that publishes the
trial markers and the layout and listens to the wrench like any other consumer would.
"""
import json
import os
import signal
import time
from pathlib import Path

import pytest
from fixture_msgs.msg import BalloonHand, FixtureLayout, TrialMarker
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message

from cell_bag.qos import QosSpec
from cell_bag.reader import bag_info, iter_decoded
from cell_bag.recover import recover_bag
from cell_bag.writer import BagWriter
from ft_sensor_node.sim.dynpick_emulator import DynPickEmulator

LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
ALL_WRENCH = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _stamp(m):
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def _key(m):
    f, t = m.wrench.force, m.wrench.torque
    return (_stamp(m), m.header.frame_id, f.x, f.y, f.z, t.x, t.y, t.z)


def _rosbags(bag_dir):
    from rosbags.highlevel import AnyReader
    with AnyReader([Path(bag_dir)]) as reader:
        return [(c.topic, reader.deserialize(raw, c.msgtype)) for c, _, raw in reader.messages()]


@pytest.fixture
def emu(tmp_path):
    e = DynPickEmulator(noise_force_n=0.05, noise_torque_nm=0.002, seed=3,
                        link_path=tmp_path / "dynpick").start()
    e.set_source(lambda t: (0.0, 0.0, -20.0 - 2.0 * t, 0.0, 0.3 * t, 0.0))   # a slow push
    yield e
    e.stop()


def _recorder(procs, out_dir, name, *params):
    args = ["-m", "cell_recorder.recorder_node", "--ros-args",
            "-p", f"output_dir:={out_dir}", "-p", f"bag_name:={name}",
            "-p", "topics:=[ft_sensor/wrench, cell/trial, fixture/layout, /diagnostics]"]
    for p in params:
        args += ["-p", p]
    return procs.python(*args, name="recorder")


def _wait_discovered(probe, node_name, timeout_s=20.0):
    """Discovery can take seconds when the machine is loaded; phases that count must wait."""
    deadline = time.monotonic() + timeout_s
    while node_name not in probe.node.get_node_names():
        assert time.monotonic() < deadline, f"{node_name} not discovered in {timeout_s} s"
        time.sleep(0.05)


def _sensor(procs, port, rate_hz):
    return procs.python("-m", "ft_sensor_node.ft_sensor_node", "--ros-args", "-p", f"port:={port}",
                        "-p", f"rate_hz:={rate_hz}", "-p", "qos_depth:=5000", name="ft_sensor")


def test_what_is_published_is_what_the_bag_holds(procs, ros_probe, emu, tmp_path):
    recorder = _recorder(procs, tmp_path, "session")
    recorder.wait_for_line(r"recording \[", 20)
    wrenches = ros_probe.subscribe(WrenchStamped, "/ft_sensor/wrench", ALL_WRENCH)
    trial_pub = ros_probe.node.create_publisher(TrialMarker, "/cell/trial", LATCHED)
    layout_pub = ros_probe.node.create_publisher(FixtureLayout, "/fixture/layout", LATCHED)
    layout = FixtureLayout(product="screwdriver", objective=0.71, weights="J4",
                           hands=[BalloonHand(id=i, model="SGB30") for i in (1, 2, 3)])
    layout_pub.publish(layout)
    sensor = _sensor(procs, emu.port_path, 500.0)
    sensor.wait_for_line(r"DynPick connected on", 20)
    recorder.wait_for_line(r"recording /ft_sensor/wrench", 20)
    _wait_discovered(ros_probe, "ft_sensor")
    _wait_discovered(ros_probe, "recorder")
    trial_pub.publish(TrialMarker(object="screwdriver", kind="operation", name="removal",
                                  trial=1, active=True))
    time.sleep(1.5)
    trial_pub.publish(TrialMarker(object="screwdriver", kind="operation", name="removal",
                                  trial=1, active=False))
    time.sleep(0.3)
    procs.stop(sensor)
    published = json.loads(sensor.wait_for_line(r"FT_SENSOR_SUMMARY (.*)$", 5).group(1))["published"]
    time.sleep(0.5)
    assert procs.stop(recorder) == 0
    summary = json.loads(recorder.wait_for_line(r"RECORDER_SUMMARY (.*)$", 5).group(1))
    bag = Path(summary["bag"])
    assert bag == tmp_path / "session"

    probe = [_key(m) for _, m in ros_probe.snapshot(wrenches)]
    assert published >= 500 and len(probe) == published
    info = bag_info(bag)
    assert info.complete and info.has_metadata_yaml
    counts = {t.name: t.message_count for t in info.topics}
    assert counts["/ft_sensor/wrench"] == published and counts["/cell/trial"] == 2
    assert counts["/fixture/layout"] == 1

    # read back with mcap_ros2 (schemas embedded in the bag) ...
    decoded = list(iter_decoded(bag))
    in_bag = [_key(m) for raw, m in decoded if raw.topic == "/ft_sensor/wrench"]
    assert in_bag == probe                              # every sample, in order, bit for bit
    trials = [m for raw, m in decoded if raw.topic == "/cell/trial"]
    assert [(t.name, t.trial, t.active) for t in trials] == [("removal", 1, True), ("removal", 1, False)]
    # the slow push is in the data, not only constants
    zs = [k[4] for k in in_bag]
    assert zs[-1] < zs[0] - 1.0

    # ... and with rosbags (metadata.yaml, its own MCAP and CDR code)
    rb = _rosbags(bag)
    rb_wrench = [m for t, m in rb if t == "/ft_sensor/wrench"]
    assert [(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, m.wrench.force.z)
            for m in rb_wrench] == [(k[0], k[4]) for k in probe]
    rb_layout = [m for t, m in rb if t == "/fixture/layout"]
    assert rb_layout[0].product == "screwdriver" and [h.id for h in rb_layout[0].hands] == [1, 2, 3]


def test_kill_9_loses_at_most_a_second_and_recover_salvages(procs, ros_probe, emu, tmp_path):
    wrenches = ros_probe.subscribe(WrenchStamped, "/ft_sensor/wrench", ALL_WRENCH)
    recorder = _recorder(procs, tmp_path, "killed", "flush_period_s:=0.5")
    sensor = _sensor(procs, emu.port_path, 500.0)
    recorder.wait_for_line(r"recording /ft_sensor/wrench", 20)
    _wait_discovered(ros_probe, "ft_sensor")
    time.sleep(2.5)
    os.killpg(recorder.popen.pid, signal.SIGKILL)
    t_kill = time.time_ns()
    recorder.popen.wait(5)
    time.sleep(0.2)
    procs.stop(sensor)
    bag = tmp_path / "killed"
    assert not (bag / "metadata.yaml").exists()
    assert not bag_info(bag).complete

    result = recover_bag(bag)
    assert not result.was_complete and result.messages > 0
    assert bag_info(bag).complete and (bag / "metadata.yaml").is_file()
    recovered = [_key(m) for raw, m in iter_decoded(bag) if raw.topic == "/ft_sensor/wrench"]
    probe = [_key(m) for _, m in ros_probe.snapshot(wrenches)]
    index = {k: i for i, k in enumerate(probe)}
    assert all(k in index for k in recovered)           # nothing recovered that was not sent
    positions = [index[k] for k in recovered]
    assert positions == list(range(positions[0], positions[0] + len(positions)))   # no holes
    # everything stamped more than flush period + margin before the kill survived
    must_have = [k for k in probe if k[0] < t_kill - 1_000_000_000]
    assert must_have and set(must_have) <= set(recovered)
    assert len(recovered) >= 500
    assert len([t for t, _ in _rosbags(bag) if t == "/ft_sensor/wrench"]) == len(recovered)


def test_play_republishes_with_original_timing_and_filter(procs, ros_probe, tmp_path):
    bag = tmp_path / "replay"
    w = BagWriter(bag).open()
    w.add_topic("/ft_sensor/wrench", "geometry_msgs/msg/WrenchStamped", [QosSpec(depth=1000)])
    w.add_topic("/cell/trial", "fixture_msgs/msg/TrialMarker", [QosSpec(depth=1)])
    t0 = 1_700_000_000_000_000_000
    for i in range(40):
        m = WrenchStamped()
        m.header.stamp.sec, m.wrench.force.z = i, -float(i)
        w.write("/ft_sensor/wrench", serialize_message(m), t0 + i * 20_000_000)
    w.write("/cell/trial", serialize_message(TrialMarker(name="x-p", active=True)), t0 + 5)
    w.close()

    # the player's pacing as the middleware stamped each publication: the probe's own callbacks
    # may run late in a burst on a busy machine (CI: 40 receipts within 0.13 s of a 0.39 s playback)
    got = ros_probe.subscribe(WrenchStamped, "/ft_sensor/wrench",
                              QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE), stamp="source")
    trials = ros_probe.subscribe(TrialMarker, "/cell/trial", LATCHED)
    player = procs.python("-m", "cell_recorder.cli", "play", str(bag), "--rate", "2",
                          "--topics", "/ft_sensor/wrench", "--wait-subscribers", "10", name="play")
    done = player.wait_for_line(r"PLAY_DONE published=(\d+)", 30)
    assert int(done.group(1)) == 40
    assert ros_probe.wait_for(got, 40, 5)
    received = ros_probe.snapshot(got)
    assert [m.wrench.force.z for _, m in received] == [-float(i) for i in range(40)]
    span = (received[-1][0] - received[0][0]) / 1e9
    assert 0.25 < span < 0.7                           # 39 x 20 ms at rate 2 = 0.39 s
    assert ros_probe.snapshot(trials) == []            # filtered out
    assert player.popen.wait(10) == 0
