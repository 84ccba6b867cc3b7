"""BagWriter output read back by mcap_ros2 and by rosbags; truncation and recovery.

The CDR bytes come from rclpy's serialiser (an independent source of what a ROS publisher
sends); the module is skipped where rclpy or the message packages are not installed.
"""
import shutil
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader

from cell_bag.errors import BagError, ConfigError, TruncatedBagError
from cell_bag.qos import QosSpec, parse_qos_profiles, qos_profiles_yaml
from cell_bag.reader import bag_info, iter_decoded, iter_messages
from cell_bag.recover import recover_bag
from cell_bag.writer import BagWriter

serialize_message = pytest.importorskip("rclpy.serialization").serialize_message
TrialMarker = pytest.importorskip("fixture_msgs.msg").TrialMarker
WrenchStamped = pytest.importorskip("geometry_msgs.msg").WrenchStamped

WRENCH = "geometry_msgs/msg/WrenchStamped"
TRIAL = "fixture_msgs/msg/TrialMarker"
Q_WRENCH = QosSpec(history="keep_last", depth=1000)
Q_TRIAL = QosSpec(depth=1, durability="transient_local")


def _wrench(i):
    m = WrenchStamped()
    m.header.frame_id = "ft_sensor"
    m.header.stamp.sec, m.header.stamp.nanosec = 1000 + i // 1000, (i % 1000) * 1_000_000
    m.wrench.force.z = -20.0 - 0.01 * i
    m.wrench.torque.x = 0.001 * i
    return m


def _write_bag(bag_dir, n=300, t0=1_700_000_000_000_000_000, **kw):
    w = BagWriter(bag_dir, **kw).open()
    w.add_topic("/ft_sensor/wrench", WRENCH, [Q_WRENCH])
    w.add_topic("/cell/trial", TRIAL, [Q_TRIAL])
    for i in range(n):
        w.write("/ft_sensor/wrench", serialize_message(_wrench(i)), t0 + i * 1_000_000)
        if i in (10, n - 10):
            w.write("/cell/trial", serialize_message(TrialMarker(
                object="screwdriver", kind="operation", name="removal", trial=0, active=i == 10)),
                t0 + i * 1_000_000 + 1)
    return w


def _rosbags_read(bag_dir):
    from rosbags.highlevel import AnyReader
    out = []
    with AnyReader([Path(bag_dir)]) as reader:
        for conn, ts, raw in reader.messages():
            out.append((conn.topic, ts, reader.deserialize(raw, conn.msgtype)))
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    return out, qos


def test_bag_readable_by_mcap_ros2_and_rosbags(tmp_path):
    bag = tmp_path / "b"
    info = _write_bag(bag).close()
    assert info["message_count"] == 302
    assert (bag / "metadata.yaml").is_file() and (bag / "b_0.mcap").is_file()

    # mcap_ros2, from the embedded schemas
    decoded = [(raw.topic, raw.log_time_ns, msg) for raw, msg in iter_decoded(bag)]
    wrenches = [m for t, _, m in decoded if t == "/ft_sensor/wrench"]
    assert len(wrenches) == 300
    for i, m in enumerate(wrenches):
        assert m.wrench.force.z == _wrench(i).wrench.force.z
        assert m.header.stamp.nanosec == _wrench(i).header.stamp.nanosec
    trials = [m for t, _, m in decoded if t == "/cell/trial"]
    assert [(m.name, m.active) for m in trials] == [("removal", True), ("removal", False)]

    # rosbags, through metadata.yaml and its own MCAP reader
    msgs, qos = _rosbags_read(bag)
    rw = [m for t, _, m in msgs if t == "/ft_sensor/wrench"]
    assert [m.wrench.force.z for m in rw] == [m.wrench.force.z for m in wrenches]
    assert [m.active for t, _, m in msgs if t == "/cell/trial"] == [True, False]
    assert qos["/cell/trial"][0].durability.name == "TRANSIENT_LOCAL"
    assert qos["/ft_sensor/wrench"][0].depth == 1000


def test_file_layout_is_what_rosbag2_expects(tmp_path):
    bag = tmp_path / "layout"
    _write_bag(bag, n=30).close()
    with open(bag / "layout_0.mcap", "rb") as f:
        reader = make_reader(f)
        header, summary = reader.get_header(), reader.get_summary()
        metadata = list(reader.iter_metadata())
    assert header.profile == "ros2"
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {s.name for s in summary.schemas.values()} == {WRENCH, TRIAL}
    for ch in summary.channels.values():
        assert ch.message_encoding == "cdr"
        assert parse_qos_profiles(ch.metadata["offered_qos_profiles"])
        assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
    st = summary.statistics
    assert st.message_count == 32 and sorted(st.channel_message_counts.values()) == [2, 30]
    assert summary.chunk_indexes and st.message_end_time > st.message_start_time
    rosbag2 = [m for m in metadata if m.name == "rosbag2"]
    assert len(rosbag2) == 1
    inner = yaml.safe_load(rosbag2[0].metadata["serialized_metadata"])
    assert inner["version"] == 9 and inner["message_count"] == 32
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["relative_file_paths"] == ["layout_0.mcap"]
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert topics["/ft_sensor/wrench"]["message_count"] == 30
    assert topics["/cell/trial"]["topic_metadata"]["offered_qos_profiles"][0]["durability"] == \
        "transient_local"


def test_qos_yaml_round_trip_and_old_integer_enums():
    specs = [Q_WRENCH, QosSpec(reliability="best_effort", deadline_ns=1_500_000_000)]
    assert parse_qos_profiles(qos_profiles_yaml(specs)) == specs
    v8 = ("- history: 1\n  depth: 5\n  reliability: 2\n  durability: 1\n"
          "  deadline: {sec: 0, nsec: 0}\n  lifespan: {sec: 0, nsec: 0}\n  liveliness: 1\n"
          "  liveliness_lease_duration: {sec: 0, nsec: 0}\n  avoid_ros_namespace_conventions: false\n")
    q = parse_qos_profiles(v8)[0]
    assert (q.history, q.depth, q.reliability, q.durability) == (
        "keep_last", 5, "best_effort", "transient_local")
    with pytest.raises(ConfigError, match="reliability"):
        parse_qos_profiles(v8.replace("reliability: 2", "reliability: sometimes"))


def test_writer_refuses_bad_settings(tmp_path):
    with pytest.raises(ConfigError, match="flush_period_s"):
        BagWriter(tmp_path / "x", flush_period_s=2.0)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "something").write_text("x")
    with pytest.raises(BagError, match="not an empty directory"):
        BagWriter(tmp_path / "full").open()


def test_unflushed_tail_is_the_only_loss_after_a_crash(tmp_path):
    """Copy the open file as a kill -9 would leave it: everything flushed is recovered."""
    bag = tmp_path / "live"
    w = BagWriter(bag, flush_period_s=0.1).open()
    w.add_topic("/ft_sensor/wrench", WRENCH, [Q_WRENCH])
    t0 = time.time_ns()
    for i in range(60):
        w.write("/ft_sensor/wrench", serialize_message(_wrench(i)), t0 + i)
        time.sleep(0.005)
    w.flush()
    for i in range(60, 65):          # written after the last flush: may be lost
        w.write("/ft_sensor/wrench", serialize_message(_wrench(i)), t0 + i)
    crashed = tmp_path / "crashed"
    crashed.mkdir()
    shutil.copy(w.mcap_path, crashed / "crashed_0.mcap")
    w.close()

    info = bag_info(crashed)
    assert not info.complete and any("recover" in p for p in info.problems)
    with pytest.raises(TruncatedBagError):
        list(iter_messages(crashed))
    result = recover_bag(crashed)
    assert not result.was_complete and 60 <= result.messages <= 65
    assert result.backup is not None and result.backup.exists()
    assert bag_info(crashed).complete
    zs = [m.wrench.force.z for _, m in iter_decoded(crashed)]
    assert zs == [_wrench(i).wrench.force.z for i in range(len(zs))]
    msgs, _ = _rosbags_read(crashed)
    assert len(msgs) == result.messages


def test_recover_any_cut_point(tmp_path):
    bag = tmp_path / "whole"
    _write_bag(bag, n=400, chunk_size=2048).close()
    data = (bag / "whole_0.mcap").read_bytes()
    last = -1
    for i, cut in enumerate(range(200, len(data), max(1, len(data) // 23))):
        src = tmp_path / f"cut{i}.mcap"
        src.write_bytes(data[:cut])
        out = tmp_path / f"rec{i}.mcap"
        result = recover_bag(src, out)
        assert result.messages >= last          # a longer file never yields fewer messages
        last = result.messages
        zs = [m.wrench.force.z for raw, m in iter_decoded(out) if raw.topic == "/ft_sensor/wrench"]
        assert zs == [_wrench(k).wrench.force.z for k in range(len(zs))]
    assert last >= 380                          # at most the last chunk or two were cut off


def test_recover_rejects_what_is_not_a_bag(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"hello world, not an mcap file")
    with pytest.raises(BagError):
        recover_bag(junk, tmp_path / "out.mcap")
