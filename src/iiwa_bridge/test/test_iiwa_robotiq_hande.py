"""Robotiq Hand-E client against the virtual gripper: Modbus RTU over a pty pair."""
import pytest

from iiwa_bridge.errors import ToolCommunicationError
from iiwa_bridge.sim.virtual_hande import VirtualHandE
from iiwa_bridge.tools import robotiq_hande as hande
from iiwa_bridge.tools.robotiq_hande import (GripperFaultError, GripperNotActivatedError,
                                             GripperParameterError, GripperStoppedError,
                                             NoObjectError, ObjectStatus, RobotiqHandE)


@pytest.fixture(scope="module")
def sim():
    with VirtualHandE(object_width_m=0.02, activation_time_s=0.05) as s:
        yield s


@pytest.fixture
def frames():
    return []


@pytest.fixture
def gripper(sim, frames):
    sim.set_object_width(0.02)

    def trace(sending, data):
        frames.append((sending, data.hex()))
        return data

    with RobotiqHandE(sim.port, trace_packet=trace) as g:
        yield g


def test_frames_are_byte_exact_with_the_manual(gripper, frames):
    gripper.reset()
    gripper._write(hande.encode_request(hande.RACT))
    gripper.status()
    sent = [f for s, f in frames if s]
    received = [f for s, f in frames if not s]
    # Robotiq Hand-E manual, Modbus RTU example: "activation request" and its echo response,
    # "read gripper status" (FC03, 3 registers from 0x07D0)
    assert "091003e800030601000000000072e1" in sent
    assert "091003e800030130" in received
    assert "090307d00003040e" in sent


def test_activation_then_grip_detects_the_object(sim, gripper):
    status = gripper.activate(timeout_s=2.0)
    assert status.ready and status.activated
    result = gripper.grip(opening_m=0.0, speed_m_s=0.15, force_n=100.0)
    assert result.object_detected
    assert result.status.object == ObjectStatus.CONTACT_CLOSING
    assert result.opening_m == pytest.approx(0.02, abs=0.0005)
    assert sim.grip_force_n() == pytest.approx(100.0, abs=1.0)
    released = gripper.release(opening_m=0.05, speed_m_s=0.15)
    assert released.status.object == ObjectStatus.AT_POSITION
    assert released.opening_m == pytest.approx(0.05, abs=0.0005)


def test_grip_without_object_fails(sim, gripper):
    gripper.activate(timeout_s=2.0)
    sim.set_object_width(None)
    with pytest.raises(NoObjectError, match="without an object"):
        gripper.grip(speed_m_s=0.15)
    assert sim.opening_m() == pytest.approx(0.0, abs=0.0005)
    gripper.release(speed_m_s=0.15)


def test_stop_ends_a_waiting_release_at_once(sim, gripper):
    """An abort's stop() from another thread ends the release it interrupts, instead of the
    release polling until its timeout while the next operation's tool request waits behind it."""
    import threading
    import time
    gripper.activate(timeout_s=2.0)
    gripper.grip(opening_m=0.0, speed_m_s=0.15, force_n=50.0)
    threading.Timer(0.1, gripper.stop).start()
    t0 = time.monotonic()
    with pytest.raises(GripperStoppedError, match="stopped at"):
        gripper.release(opening_m=0.05, speed_m_s=0.02, timeout_s=5.0)   # 1.5 s of travel
    assert time.monotonic() - t0 < 1.0
    assert 0.02 < sim.opening_m() < 0.05                                 # stopped on the way
    released = gripper.release(opening_m=0.05, speed_m_s=0.15)          # the next move works
    assert released.opening_m == pytest.approx(0.05, abs=0.0005)


def test_motion_without_activation_reports_fault_07(sim, gripper):
    gripper.reset()
    with pytest.raises(GripperNotActivatedError):
        gripper.grip()
    gripper._write(hande.encode_request(hande.RGTO, 255, 255, 0))   # rGTO without rACT
    with pytest.raises(GripperFaultError) as err:
        gripper.wait(timeout_s=1.0)
    assert err.value.code == 0x07 and "activation bit" in str(err.value)


def test_injected_fault_is_typed_and_cleared_by_reset(sim, gripper):
    gripper.activate(timeout_s=2.0)
    sim.inject_fault(0x0E)
    with pytest.raises(GripperFaultError) as err:
        gripper.move(0.01, 0.1, 50.0)
        gripper.wait(1.0)
    assert err.value.code == 0x0E and "overcurrent" in str(err.value)
    assert gripper.activate(timeout_s=2.0).fault == 0


def test_scaling_and_ranges():
    assert hande.position_to_byte(0.05) == 0 and hande.position_to_byte(0.0) == 255
    assert hande.speed_to_byte(0.150) == 255 and hande.force_to_byte(20.0) == 0
    assert hande.byte_to_force(255) == pytest.approx(185.0)
    assert hande.byte_to_opening(hande.position_to_byte(0.021)) == pytest.approx(0.021, abs=0.0002)
    with pytest.raises(GripperParameterError, match="force 200"):
        RobotiqHandE.move(None, 0.01, 0.1, 200.0)
    with pytest.raises(GripperParameterError, match="speed"):
        RobotiqHandE.move(None, 0.01, 0.5, 50.0)


def test_missing_port_is_a_communication_error(tmp_path):
    with pytest.raises(ToolCommunicationError, match="cannot open"):
        RobotiqHandE(str(tmp_path / "ttyNONE")).connect()


def test_fixed_link_path_for_an_external_bridge(tmp_path):
    link = tmp_path / "virtual_hande"
    with VirtualHandE(activation_time_s=0.01, link_path=str(link)) as sim:
        assert sim.port == str(link) and link.is_symlink()
        with RobotiqHandE(str(link)) as g:
            assert g.activate(timeout_s=2.0).ready
    assert not link.exists()


def test_next_grip_works_after_the_device_restarts_behind_the_same_path(tmp_path):
    """The simulated cell's restart: the old pty vanishes, a new one appears behind the same
    symlink (``gripper_port``). The next grip reopens the port by its path, finds a gripper that
    is not activated, activates it and grips."""
    from iiwa_bridge.tools.adapters import GripperTool
    link = str(tmp_path / "hande")
    sim = VirtualHandE(object_width_m=0.02, activation_time_s=0.05, link_path=link).start()
    driver = RobotiqHandE(link).connect()
    tool = GripperTool(driver, timeout_s=5.0)
    try:
        assert tool.grip(60.0, 0.15).object_detected
        old_device = __import__("os").path.realpath(link)
        sim.stop()
        sim = VirtualHandE(object_width_m=0.02, activation_time_s=0.05, link_path=link).start()
        assert __import__("os").path.realpath(link) != old_device       # a new pty
        result = tool.grip(60.0, 0.15)
        assert result.object_detected and result.opening_m == pytest.approx(0.02, abs=0.0005)
        assert driver.reconnects >= 1
    finally:
        driver.close()
        sim.stop()


def test_absent_device_fails_bounded_naming_the_port(tmp_path):
    import time
    link = str(tmp_path / "hande")
    driver = RobotiqHandE(link)                       # 3 attempts 0.2 s apart
    t0 = time.monotonic()
    with pytest.raises(ToolCommunicationError, match=f"{link}.*after 3 attempts"):
        driver.status()
    assert time.monotonic() - t0 < 2.0
    with VirtualHandE(activation_time_s=0.01, link_path=link):        # it comes (back): works
        assert driver.activate(timeout_s=2.0).ready
    driver.close()
