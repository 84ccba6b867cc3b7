"""OnRobot Screwdriver client against the virtual Compute Box (real XML-RPC over loopback)."""
import socket
import time

import pytest

from iiwa_bridge.errors import ToolCommunicationError, ToolTimeoutError
from iiwa_bridge.sim.virtual_screwdriver import VirtualScrewdriver
from iiwa_bridge.tools import onrobot_screwdriver as sd_mod
from iiwa_bridge.tools.onrobot_screwdriver import (CommandResult, OnRobotScrewdriver,
                                                    ScrewdriverCommandError, ScrewdriverDeviceError,
                                                    ScrewdriverNotConnectedError,
                                                    ScrewdriverParameterError)


@pytest.fixture
def sim():
    with VirtualScrewdriver(feed_rate_m_s=0.1, torque_build_s=0.05) as s:
        yield s


@pytest.fixture
def sd(sim):
    return OnRobotScrewdriver(sim.url)


def test_tighten_sends_wire_units_and_returns_achieved_torque(sim, sd):
    achieved = sd.tighten(force_n=20.0, screw_length_m=0.008, torque_nm=0.5)
    assert achieved == pytest.approx(0.5)
    kind, args = sim.commands[-1]
    assert kind == "tighten"
    assert args == {"force": 20, "screw_length_mm": 8.0, "torque": 0.5}   # N as int, mm, N·m
    assert not sd.busy()


def test_busy_while_loosening_and_force_reported(sim, sd):
    sd.start_loosen(18.0, 0.010)
    time.sleep(0.02)
    assert sd.busy()
    assert sim.axial_force_n() == 18.0
    assert sd.status().force_n == 18.0
    sd.wait(2.0)
    sd.finish()
    assert not sd.busy() and sim.axial_force_n() == 0.0


def test_shank_move_in_millimetres(sim, sd):
    assert sd.move_shank(0.025) == pytest.approx(0.025)
    assert sim.commands[-1] == ("move_shank", {"position_mm": 25.0})


@pytest.mark.parametrize("code, cls_name", [
    (1, "UnknownCommandError"), (2, "NotScrewingInError"), (3, "TorqueTimeoutError"),
    (4, "TorqueExceededError"), (5, "UnableToLoosenError"), (6, "ShankEndError"),
    (7, "ShankObstructedError"),
])
def test_each_result_code_raises_its_typed_failure(sim, sd, code, cls_name):
    sim.set_next_result(code)
    with pytest.raises(ScrewdriverCommandError) as err:
        if code in (2, 3, 4):
            sd.tighten(18.0, 0.005, 0.4)
        else:
            sd.loosen(18.0, 0.005)
    assert type(err.value).__name__ == cls_name
    assert isinstance(err.value, getattr(sd_mod, cls_name))
    assert err.value.code == CommandResult(code)
    assert f"result {code}" in str(err.value)


def test_failed_tighten_reports_no_torque(sim, sd):
    sim.set_next_result(4)
    with pytest.raises(sd_mod.TorqueExceededError, match="torque exceeded prematurely"):
        sd.tighten(18.0, 0.005, 0.4)
    assert sd.status().achieved_torque_nm == 0.0
    assert sd.tighten(18.0, 0.005, 0.4) == pytest.approx(0.4)      # the next one works again


def test_device_error_bits_are_decoded(sim, sd):
    sim.set_error_code(0x04 | 0x20)
    with pytest.raises(ScrewdriverDeviceError) as err:
        sd.loosen(18.0, 0.005)
    assert err.value.error_code == 0x24
    assert "safety circuit" in str(err.value) and "no shank index mark" in str(err.value)
    assert not sim.commands                                         # refused before sending


def test_missing_tool_and_bad_parameters(sim, sd):
    with pytest.raises(ScrewdriverParameterError, match="force 35"):
        sd.loosen(35.0, 0.005)
    with pytest.raises(ScrewdriverParameterError, match="screw length"):
        sd.tighten(20.0, 0.05, 0.5)
    with pytest.raises(ScrewdriverParameterError, match="torque"):
        sd.tighten(20.0, 0.005, 6.0)
    assert not sim.commands
    sim.set_connected(False)
    with pytest.raises(ScrewdriverNotConnectedError):
        sd.loosen(18.0, 0.005)


def test_timeout_stops_the_tool(sim, sd):
    sd.start_loosen(18.0, 0.035)                 # 0.4 s at 0.1 m/s
    with pytest.raises(ToolTimeoutError, match="still busy"):
        sd.wait(0.05)
    assert not sd.busy()                          # sd_stop was sent


def test_no_compute_box_is_a_communication_error():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]                 # closed port: nothing listens
    client = OnRobotScrewdriver(f"http://127.0.0.1:{port}/", timeout_s=0.5)
    with pytest.raises(ToolCommunicationError, match="sd_get|cb_is_device"):
        client.loosen(18.0, 0.005)


def test_call_recovers_when_the_compute_box_restarts_on_the_same_port():
    """The box goes away and comes back on the same address: a call made while it is away is
    retried on a new connection and succeeds once the box answers again."""
    import threading
    first = VirtualScrewdriver(feed_rate_m_s=0.1, torque_build_s=0.05).start()
    port = first.port
    client = OnRobotScrewdriver(first.url, timeout_s=0.5)     # 3 attempts 0.2 s apart
    assert client.connected()
    first.stop()
    box = {}
    timer = threading.Timer(0.15, lambda: box.setdefault(
        "sim", VirtualScrewdriver(port=port, feed_rate_m_s=0.1, torque_build_s=0.05).start()))
    timer.start()
    try:
        client.loosen(18.0, 0.005)                  # refused at first, then the new box answers
        assert client.reconnects >= 1
        assert box["sim"].commands[-1][0] == "loosen"
    finally:
        timer.join()
        if "sim" in box:
            box["sim"].stop()


def test_a_motion_command_whose_answer_was_lost_is_not_sent_twice():
    import http.client as hc
    client = OnRobotScrewdriver("http://127.0.0.1:1/")
    calls = []

    class Proxy:
        def sd_loosen(self, *args):
            calls.append(args)
            raise hc.RemoteDisconnected("connection closed without response")
    client._proxy = Proxy()
    client._new_proxy = Proxy
    with pytest.raises(ToolCommunicationError, match="127.0.0.1:1/ sd_loosen.*after 1 attempt"):
        client._call("sd_loosen", 18, 5.0)
    assert len(calls) == 1
