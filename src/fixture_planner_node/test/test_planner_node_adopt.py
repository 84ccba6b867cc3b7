"""The planner node's planner/adopt_layout across processes: a layout the cell adopted (a repair
it applied) becomes the one on fixture/layout; one that does not fit the node's product is
dropped with its reason named, and the layout in force stays."""
import copy
import json
import math
import sys
import time
from pathlib import Path

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from fixture_msgs.msg import BalloonHand, FixtureLayout
from fixture_msgs.srv import GetLayout

EXAMPLE = Path(__file__).parents[1] / "examples" / "shaver_layout.json"
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def _msg(layout):
    msg = FixtureLayout(product=layout.get("product", ""))
    for h in layout["hands"]:
        hand = BalloonHand(id=int(h["id"]), model=str(h["model"]))
        hand.position.x, hand.position.y, hand.position.z = (float(v) for v in h["position"])
        msg.hands.append(hand)
    return msg


def _hands(msg):
    return [(h.id, h.model, [round(v, 6) for v in (h.position.x, h.position.y, h.position.z)]) for h in msg.hands]


def _with(layout, hand_id=None, **change):
    out = copy.deepcopy(layout)
    for h in out["hands"]:
        if h["id"] == hand_id:
            h.update(change)
    return out


def test_bad_adopted_layouts_are_dropped_with_the_reason_and_the_layout_in_force_stays(procs, ros_probe, tmp_path,
                                                                                       tiny_config):
    node = procs.start([sys.executable, "-m", "fixture_planner_node.planner_node", "--ros-args",
                        "-p", f"output_dir:={tmp_path / 'out'}", "-p", f"config_file:={tiny_config}",
                        "-p", "product:=shaver", "-p", f"layout_file:={EXAMPLE}"], name="planner")
    node.wait_for_line(r"planner ready", timeout_s=60)
    layouts = ros_probe.subscribe(FixtureLayout, "fixture/layout", LATCHED)
    assert ros_probe.wait_for(layouts, 1, 20)
    original = json.loads(EXAMPLE.read_text())
    in_force = _hands(ros_probe.snapshot(layouts)[0][1])
    pub = ros_probe.node.create_publisher(FixtureLayout, "planner/adopt_layout", RELIABLE)
    end = time.monotonic() + 30
    while pub.get_subscription_count() == 0 and time.monotonic() < end:
        time.sleep(0.05)
    two = copy.deepcopy(original)
    two["hands"] = two["hands"][:2]
    four = copy.deepcopy(original)
    four["hands"].append(dict(original["hands"][0], id=4))
    bad = [
        (two, r"hands: List should have at least 3 items"),
        (four, r"hands: List should have at most 3 items"),
        (_with(original, 3, id=2), r"hand ids must be 1, 2 and 3, each once"),
        (dict(original, product="screwdriver"), r"product: the layout is for 'screwdriver', the node's product is 'shaver'"),
        (_with(original, 2, position=[0.5, 0.3, 0.0]), r"hands.1.position: hand 2 is not on the product 'shaver' at stage 0"),
        (_with(original, 1, position=[math.nan, 0.0, 0.0]), r"hands.0.position"),
        (_with(original, 1, position=[0.09, math.inf, 0.0]), r"hands.0.position"),
        (_with(original, 1, model="SGB99"), r"hands.0.model: unknown balloon-hand model 'SGB99'"),
    ]
    for layout, reason in bad:
        pub.publish(_msg(layout))
        node.wait_for_line(r"planner/adopt_layout: layout dropped, the layout in force kept: .*" + reason, timeout_s=20)
    time.sleep(0.5)
    assert len(ros_probe.snapshot(layouts)) == 1                          # nothing else went out
    got = ros_probe.call(GetLayout, "planner/get_layout", GetLayout.Request(), timeout_s=20)
    assert got.available and _hands(got.layout) == in_force
    # a layout that fits (hand 3 2 mm further along x) is adopted: on fixture/layout, in GetLayout
    good = _with(original, 3, position=[0.144, 0.007, 0.006])
    pub.publish(_msg(good))
    assert ros_probe.wait_for(layouts, 2, 20)
    assert _hands(ros_probe.snapshot(layouts)[-1][1])[2] == (3, "SGB20", [0.144, 0.007, 0.006])
    assert node.popen.poll() is None
