"""Full ros2msg definitions from the .msg files, checked by decoding real CDR with them."""
import re

import pytest
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from cell_bag.errors import DefinitionNotFoundError
from cell_bag.msg_definitions import SEPARATOR, MessageDefinitions, field_types


def _decode(type_name, text, data):
    schema = Schema(id=1, name=type_name, encoding="ros2msg", data=text.encode())
    return DecoderFactory().decoder_for("cdr", schema)(data)


def test_wrench_stamped_has_every_dependency_once_in_rosbag2_layout():
    text = MessageDefinitions().full_text("geometry_msgs/msg/WrenchStamped")
    sections = re.findall(r"^MSG: (\S+)$", text, flags=re.MULTILINE)
    assert sorted(sections) == sorted(["std_msgs/Header", "builtin_interfaces/Time",
                                       "geometry_msgs/Wrench", "geometry_msgs/Vector3"])
    assert text.count("\n" + SEPARATOR + "\nMSG: ") == 4 and len(SEPARATOR) == 80
    assert text.startswith(MessageDefinitions().text("geometry_msgs/msg/WrenchStamped"))


def test_definitions_decode_what_rclpy_serialises():
    serialize_message = pytest.importorskip("rclpy.serialization").serialize_message
    pytest.importorskip("fixture_msgs.msg")
    from fixture_msgs.msg import BalloonHand, FixtureLayout, TrialMarker
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState

    defs = MessageDefinitions()
    w = WrenchStamped()
    w.header.frame_id, w.header.stamp.sec, w.header.stamp.nanosec = "ft_sensor", 12, 345
    w.wrench.force.z, w.wrench.torque.y = -18.0, 2.3
    d = _decode("geometry_msgs/msg/WrenchStamped", defs.full_text("geometry_msgs/msg/WrenchStamped"),
                serialize_message(w))
    assert (d.header.frame_id, d.header.stamp.nanosec, d.wrench.force.z, d.wrench.torque.y) == (
        "ft_sensor", 345, -18.0, 2.3)

    layout = FixtureLayout(product="screwdriver", objective=0.8, stage_quality=[0.9, 0.5],
                           stage_feasible=[True, False], weights="J4")
    layout.hands = [BalloonHand(id=i, model=f"SGB{10 * i}") for i in (1, 2, 3)]
    layout.hands[2].position.y = -0.04
    d = _decode("fixture_msgs/msg/FixtureLayout", defs.full_text("fixture_msgs/msg/FixtureLayout"),
                serialize_message(layout))
    assert [h.model for h in d.hands] == ["SGB10", "SGB20", "SGB30"]
    assert d.hands[2].position.y == -0.04 and list(d.stage_feasible) == [True, False]

    tm = TrialMarker(object="screwdriver", kind="directional", name="x-p", trial=3, active=True,
                     stage=2)
    d = _decode("fixture_msgs/msg/TrialMarker", defs.full_text("fixture_msgs/msg/TrialMarker"),
                serialize_message(tm))
    assert (d.kind, d.name, d.trial, d.active, d.stage) == ("directional", "x-p", 3, True, 2)

    js = JointState(name=["a1", "a2"], position=[0.1, -0.2], velocity=[], effort=[1.0, 2.0])
    d = _decode("sensor_msgs/msg/JointState", defs.full_text("sensor_msgs/msg/JointState"),
                serialize_message(js))
    assert list(d.name) == ["a1", "a2"] and list(d.effort) == [1.0, 2.0]


def test_field_types_skip_constants_and_primitives():
    text = """# comment Foo/Bar x
uint8 MODE_A=1
string<=10 label
other_pkg/Thing[] things
Local[<=3] locals
Header header
float64[6] vals
"""
    assert field_types(text, "my_pkg") == ["other_pkg/Thing", "my_pkg/Local", "std_msgs/Header"]


def test_extra_prefix_and_missing_type(tmp_path):
    share = tmp_path / "share" / "probe_msgs" / "msg"
    share.mkdir(parents=True)
    (share / "Tip.msg").write_text("geometry_msgs/Point where\nNote note\n")
    (share / "Note.msg").write_text("string text\n")
    defs = MessageDefinitions(extra_prefixes=[tmp_path])
    text = defs.full_text("probe_msgs/msg/Tip")
    assert re.findall(r"^MSG: (\S+)$", text, flags=re.MULTILINE) == [
        "geometry_msgs/Point", "probe_msgs/Note"]
    with pytest.raises(DefinitionNotFoundError) as err:
        MessageDefinitions().full_text("probe_msgs/msg/Tip")
    assert "probe_msgs/msg/Tip" in str(err.value)
