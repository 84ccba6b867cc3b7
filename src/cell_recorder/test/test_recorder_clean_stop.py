"""SIGINT and SIGTERM both close the recorder's bag (summary, metadata.yaml, readable by both
readers) and exit 0 with no traceback; also with the other signal arriving during the close."""
import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy

from cell_bag.reader import bag_info, iter_decoded

BAD = ("terminate called", "Traceback", "Segmentation", "Aborted", "Exception in thread")


def _rosbags_count(bag_dir):
    from rosbags.highlevel import AnyReader
    with AnyReader([Path(bag_dir)]) as reader:
        return sum(1 for _ in reader.messages())


@pytest.mark.parametrize("when", ["once", "twice"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_closes_the_bag(procs, ros_probe, tmp_path, sig, when):
    recorder = procs.python("-m", "cell_recorder.recorder_node", "--ros-args",
                            "-p", f"output_dir:={tmp_path}", "-p", "bag_name:=stopped",
                            "-p", "topics:=[ft_sensor/wrench]", "-p", "discovery_period_s:=0.1",
                            name="recorder")
    recorder.wait_for_line(r"recording \[", 20)
    pub = ros_probe.node.create_publisher(
        WrenchStamped, "/ft_sensor/wrench", QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    stop = threading.Event()

    def stream():                  # 200 Hz, force.x = sequence number
        k = 0
        while not stop.is_set():
            m = WrenchStamped()
            m.header.stamp.sec, m.wrench.force.x = k, float(k)
            pub.publish(m)
            k += 1
            time.sleep(0.005)

    thread = threading.Thread(target=stream, daemon=True)
    recorder.wait_for_line(r"recording /ft_sensor/wrench", 20)
    thread.start()
    try:
        time.sleep(1.5)
        os.kill(recorder.popen.pid, sig)      # while messages arrive
        if when == "twice":
            time.sleep(0.05)
            os.kill(recorder.popen.pid, signal.SIGTERM if sig == signal.SIGINT else signal.SIGINT)
        rc = recorder.popen.wait(10)
    finally:
        stop.set()
        thread.join(2)
    summary = json.loads(recorder.wait_for_line(r"RECORDER_SUMMARY (.*)$", 5).group(1))
    assert rc == 0, recorder.output[-3000:]
    assert not [b for b in BAD if b in recorder.output], recorder.output[-3000:]
    bag = tmp_path / "stopped"
    info = bag_info(bag)
    assert info.complete and info.has_metadata_yaml, info.problems
    n = summary["counts"]["/ft_sensor/wrench"]
    assert n > 100
    seq = [m.wrench.force.x for raw, m in iter_decoded(bag)]
    assert len(seq) == n and seq == [float(k) for k in range(int(seq[0]), int(seq[0]) + n)]
    assert _rosbags_count(bag) == n
