"""The 3-hand facade on the virtual bus: apply, grip, release, watchdog reactions, reset."""
import secrets
import threading
import time

import pytest

from balloon_hand_io.canopen_devices import Valve
from balloon_hand_io.config import BusConfig
from balloon_hand_io.errors import DeviceNotFoundError, FaultActiveError, HoldingInterlockError
from balloon_hand_io.fixture import Fixture
from balloon_hand_io.watchdog import BUS_ERROR, DRIVE_FAULT, VACUUM_LOST


def _wait(pred, timeout_s=2.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.01)
    return pred()


def _hold(rig, heights=(0.02, 0.03, 0.025)):
    out = rig.fixture.apply_heights(dict(zip((1, 2, 3), heights)))
    assert out.success, out.message
    grip = rig.fixture.grip()
    assert grip.success, grip.message


def _states(rig):
    return {h: s.drive_state for h, s in rig.sim.snapshot().hands.items()}


def test_apply_grip_release_cycle_with_feedback(rig):
    heights_seen, pressures_seen = [], []
    out = rig.fixture.apply_heights({1: 0.02, 2: 0.035, 3: 0.01}, feedback=heights_seen.append)
    assert out.success and out.heights == pytest.approx({1: 0.02, 2: 0.035, 3: 0.01}, abs=2e-4)
    assert heights_seen and 0.0 < heights_seen[len(heights_seen) // 2][2] < 0.035
    grip = rig.fixture.grip(feedback=pressures_seen.append)
    assert grip.success and grip.holding == {1: True, 2: True, 3: True}
    assert pressures_seen[0][1] > pressures_seen[-1][1] and grip.pressures_pa[1] <= -40e3
    state = {r.hand_id: r for r in rig.fixture.read_state()}
    assert all(r.holding and r.valve == Valve.VACUUM and r.in_position and not r.fault for r in state.values())
    rig.fixture.set_arm_status(False)                   # the arm is idle: an explicit release may vent
    released = rig.fixture.release([1, 3], release_holding=True)
    assert released.success and released.holding == {1: False, 3: False}
    snap = rig.sim.snapshot().hands
    assert (snap[1].valve, snap[2].valve, snap[3].valve) == (Valve.RELEASE, Valve.VACUUM, Valve.RELEASE)


def test_moving_is_refused_while_holding(rig):
    _hold(rig)
    with pytest.raises(HoldingInterlockError, match="release first"):
        rig.fixture.apply_heights({1: 0.05})
    assert rig.sim.hand(1).target_height_m == pytest.approx(0.02)


def test_released_hand_with_vacuum_loss_can_be_reset(rig):
    _hold(rig)
    rig.sim.set_sealed(3, False)                                           # object pulled off hand 3
    assert _wait(lambda: rig.faults)
    rig.fixture.set_arm_status(False)
    assert rig.fixture.release([3], release_holding=True).success
    assert rig.fixture.reset_faults()[0]


def test_cancel_halts_the_move(rig):
    cancel = threading.Event()
    threading.Timer(0.15, cancel.set).start()
    out = rig.fixture.apply_heights({1: 0.1}, cancel=cancel.is_set)
    assert out.canceled and not out.success
    time.sleep(0.15)
    first = rig.sim.hand(1).height_m
    time.sleep(0.1)
    assert 0.0 < first < 0.1 and rig.sim.hand(1).height_m == pytest.approx(first)


def test_start_without_devices_names_the_missing_nodes(fast_config):
    fixture = Fixture(fast_config, BusConfig("virtual", "balloon-empty-" + secrets.token_hex(3)))
    with pytest.raises(DeviceNotFoundError) as info:
        fixture.start(timeout_s=0.3)
    assert info.value.node_ids == [11, 12, 13, 21]
    fixture.stop()


def test_restarted_master_adopts_a_held_object_without_moving(rig):
    _hold(rig)
    rig.fixture.stop()                                  # master gone: drives quick-stop themselves
    assert _wait(lambda: all(s == "QUICK STOP ACTIVE" for s in _states(rig).values()), 2.0)
    heights = {h: s.height_m for h, s in rig.sim.snapshot().hands.items()}
    rig.fixture = Fixture(rig.config, rig.bus, require_arming=False)
    rig.fixture.start()
    assert rig.fixture.holding_latches() == {1: True, 2: True, 3: True}
    assert all(s == "OPERATION ENABLED" for s in _states(rig).values())
    assert {h: s.height_m for h, s in rig.sim.snapshot().hands.items()} == heights
    rig.sim.vacuum_leak(1, 2e6)                         # and it watches the adopted grip
    assert _wait(lambda: rig.fixture.faults and rig.fixture.faults[0].code == VACUUM_LOST)


def test_diagnostics_name_the_silent_device(rig):
    rig.sim.stop_heartbeat(21)
    assert _wait(lambda: rig.faults)
    diag = {d.name: d for d in rig.fixture.diagnostics()}
    assert diag["vacuum I/O"].level == "error" and "heartbeat" in diag["vacuum I/O"].message
    assert diag["hand1 height module"].values["node_id"] == "11"
    assert diag["watchdog"].level == "error" and "node 21" in diag["watchdog"].message


def test_master_bus_failure_is_a_bus_error_and_reset_reopens_the_bus(rig):
    rig.fixture.network.bus.shutdown()                  # the master's own interface goes away
    assert _wait(lambda: rig.faults, 1.0)
    (fault,) = rig.faults
    assert fault.code == BUS_ERROR and "CanOperationError" in fault.description
    with pytest.raises(FaultActiveError, match="bus_error"):
        rig.fixture.apply_heights({1: 0.01})
    ok, message = rig.fixture.reset_faults()
    assert ok and "reopened" in message
    assert rig.fixture.apply_heights({1: 0.01}).success


def test_drive_already_faulted_at_start_is_reported_with_its_code(bare_rig):
    bare_rig.sim.inject_drive_fault(2, 0x3210)          # before the master exists: no EMCY seen
    bare_rig.fixture.start()
    assert _wait(lambda: bare_rig.faults)
    (fault,) = bare_rig.faults
    assert (fault.code, fault.hand_id, fault.device_code) == (DRIVE_FAULT, 2, 0x3210)
    assert _wait(lambda: bare_rig.sim.hand(1).drive_state == "QUICK STOP ACTIVE", 1.0)  # others enabled, then stopped
    ok, message = bare_rig.fixture.reset_faults()
    assert ok, message
    assert bare_rig.fixture.apply_heights({2: 0.01}).success


def test_background_start_latches_bus_error_then_connects_when_devices_appear(config_dict):
    from balloon_hand_io.config import FixtureConfig
    from balloon_hand_io.sim.virtual_fixture import VirtualFixture
    config = FixtureConfig.model_validate(config_dict(bus={"startup_timeout_s": 0.5}))
    bus = BusConfig("virtual", "balloon-late-" + secrets.token_hex(3))
    fixture = Fixture(config, bus, require_arming=False)
    faults = []
    fixture.on_fault.append(faults.append)
    fixture.start_background(retry_s=0.2)
    try:
        assert _wait(lambda: faults, 2.0)
        assert faults[0].code == BUS_ERROR and "startup failed" in faults[0].description
        assert not fixture.ready.is_set()
        with VirtualFixture(config).start(bus):
            assert fixture.ready.wait(3.0)
            assert fixture.faults                          # latched until reset
            ok, message = fixture.reset_faults()
            assert ok, message
            assert fixture.apply_heights({3: 0.01}).success
            fixture.stop()
    finally:
        fixture.stop()
