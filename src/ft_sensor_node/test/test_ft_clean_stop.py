"""A stop by SIGINT or SIGTERM ends the ft_sensor process cleanly: exit 0, no traceback, no C++
``terminate called``; also after an unplug/replug, while the device is unplugged, and with the
other signal arriving while the first one's shutdown runs (it used to raise KeyboardInterrupt
inside destroy_node: a traceback and exit code -2, or kill the process during the DDS teardown)."""
import os
import signal
import time

import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ft_sensor_node.sim.dynpick_emulator import DynPickEmulator

SENS = (24.9, 24.6, 24.5, 1664.7, 1639.7, 1638.0)
RELIABLE = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
BAD = ("terminate called", "Traceback", "Segmentation", "Aborted", "Exception in thread")


def _stop(node, sig, timeout_s=10.0):
    os.kill(node.popen.pid, sig)
    return node.popen.wait(timeout_s)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("when", ["replugged", "unplugged", "twice"])
@pytest.mark.parametrize("rep", range(2))
def test_stop_after_unplug_replug_is_clean(procs, ros_probe, tmp_path, sig, when, rep):
    emu = DynPickEmulator(SENS, link_path=tmp_path / "dynpick").start()
    try:
        got = ros_probe.subscribe(WrenchStamped, "/ft_sensor/wrench", RELIABLE)
        node = procs.python("-m", "ft_sensor_node.ft_sensor_node", "--ros-args",
                            "-p", f"port:={emu.port_path}", "-p", "reconnect_period_s:=0.2",
                            "-p", "rate_hz:=200.0", name="ft_sensor")
        node.wait_for_line(r"DynPick connected on", 20)
        assert ros_probe.wait_for(got, 20, 10)
        emu.disconnect()
        node.wait_for_line(r"disconnected", 5)
        if when != "unplugged":
            emu.reconnect()
            n = len(ros_probe.snapshot(got))
            assert ros_probe.wait_for(got, n + 20, 10)
        if when == "twice":     # the other signal while the first one's shutdown runs
            os.kill(node.popen.pid, sig)
            time.sleep(0.1)
            sig = signal.SIGTERM if sig == signal.SIGINT else signal.SIGINT
        rc = _stop(node, sig)
        node.wait_for_line(r"FT_SENSOR_SUMMARY", 2)
        out = node.output
        assert rc == 0, out[-3000:]
        assert not [b for b in BAD if b in out], out[-3000:]
    finally:
        emu.stop()
