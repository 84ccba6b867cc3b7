"""cell-bag info / recover as a user runs them, and the replay timing."""
import json
import shutil
import subprocess
import sys
import threading

import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import serialize_message

from cell_bag.qos import QosSpec
from cell_bag.reader import RawMessage
from cell_bag.writer import BagWriter

from cell_recorder.errors import ConfigError
from cell_recorder.player import play


def _cell_bag(*args):
    return subprocess.run([sys.executable, "-m", "cell_recorder.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=60)


def _bag(path, n=50):
    w = BagWriter(path).open()
    w.add_topic("/ft_sensor/wrench", "geometry_msgs/msg/WrenchStamped", [QosSpec(depth=1000)])
    for i in range(n):
        m = WrenchStamped()
        m.wrench.force.z = float(i)
        w.write("/ft_sensor/wrench", serialize_message(m), 1_000_000_000 + i * 10_000_000)
    return w


def test_info_lists_topics_types_counts_duration(tmp_path):
    _bag(tmp_path / "b").close()
    out = _cell_bag("info", tmp_path / "b")
    assert out.returncode == 0, out.stderr
    assert "/ft_sensor/wrench" in out.stdout and "geometry_msgs/msg/WrenchStamped" in out.stdout
    assert " 50 " in out.stdout and "0.490 s" in out.stdout and "Complete:     yes" in out.stdout
    js = json.loads(_cell_bag("info", tmp_path / "b" / "b_0.mcap", "--json").stdout)
    assert js["topics"][0]["count"] == 50 and js["duration_s"] == pytest.approx(0.49)


def test_info_flags_and_recover_fixes_a_truncated_bag(tmp_path):
    w = _bag(tmp_path / "live")
    w.flush()
    crashed = tmp_path / "crashed"
    crashed.mkdir()
    shutil.copy(w.mcap_path, crashed / "crashed_0.mcap")
    w.close()
    out = _cell_bag("info", crashed)
    assert out.returncode == 1 and "Complete:     NO" in out.stdout and "recover" in out.stdout
    out = _cell_bag("recover", crashed, "--json")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["messages"] == 50 and res["topics"] == {"/ft_sensor/wrench": 50}
    assert _cell_bag("info", crashed).returncode == 0
    again = json.loads(_cell_bag("recover", crashed, "--json").stdout)   # a good bag is left alone
    assert again["was_complete"] and again["backup"] is None and again["messages"] == 50
    assert len(list(crashed.glob("*.truncated*"))) == 1


def test_info_on_a_missing_bag_is_a_clear_error(tmp_path):
    out = _cell_bag("info", tmp_path / "nope")
    assert out.returncode == 2 and "nope" in out.stderr


def _raw(t_ns):
    return RawMessage("/x", "std_msgs/msg/Empty", t_ns, t_ns, b"", None, None)


class _Clock:
    """Simulated time for play(): sleep advances it."""

    def __init__(self):
        self.t = 100.0

    def now(self):
        return self.t

    def sleep(self, dt):
        self.t += dt


def test_play_keeps_relative_timing_scaled_by_rate():
    clock = _Clock()
    sent = []
    msgs = [_raw(t) for t in (5_000_000_000, 5_100_000_000, 5_400_000_000)]
    stats = play(lambda: iter(msgs), lambda m: sent.append(clock.now()), rate=2.0,
                 clock=clock.now, sleep=clock.sleep)
    assert stats.published == 3
    assert [round(t - sent[0], 6) for t in sent] == [0.0, 0.05, 0.2]


def test_play_loops_until_stopped_and_rejects_bad_rate():
    clock = _Clock()
    stop = threading.Event()
    sent = []

    def publish(m):
        sent.append(m)
        if len(sent) == 7:
            stop.set()

    stats = play(lambda: iter([_raw(0), _raw(10_000_000), _raw(20_000_000)]), publish,
                 loop=True, stop=stop, clock=clock.now, sleep=clock.sleep)
    assert stats.published == 7 and stats.loops == 3
    with pytest.raises(ConfigError):
        play(lambda: iter([]), publish, rate=0.0)


def test_qos_adaptation_for_recording_and_replay():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    from cell_recorder.ros_types import publisher_qos, subscription_qos

    latched = QosSpec(history="unknown", depth=0, durability="transient_local")
    lossy = QosSpec(reliability="best_effort")
    sub = subscription_qos([latched, latched], depth=0)
    assert sub.history == HistoryPolicy.KEEP_ALL
    assert sub.reliability == ReliabilityPolicy.RELIABLE
    assert sub.durability == DurabilityPolicy.TRANSIENT_LOCAL
    mixed = subscription_qos([latched, lossy], depth=50)
    assert mixed.reliability == ReliabilityPolicy.BEST_EFFORT      # matches both publishers
    assert mixed.durability == DurabilityPolicy.VOLATILE and mixed.depth == 50
    pub = publisher_qos([latched])
    assert pub.durability == DurabilityPolicy.TRANSIENT_LOCAL and pub.depth >= 10
    assert publisher_qos([lossy]).reliability == ReliabilityPolicy.BEST_EFFORT


def test_default_topics_record_the_stage_status_and_match_the_config_file():
    from pathlib import Path

    import yaml

    from cell_recorder.recorder_node import DEFAULT_TOPICS

    config = Path(__file__).resolve().parents[1] / "config" / "recorder.yaml"
    topics = yaml.safe_load(config.read_text())["recorder"]["ros__parameters"]["topics"]
    assert topics == DEFAULT_TOPICS
    assert {"cell/trial", "cell/stage", "cell/stage_status"} <= set(DEFAULT_TOPICS)
