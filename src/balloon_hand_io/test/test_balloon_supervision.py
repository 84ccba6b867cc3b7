"""The fixture's supervision (supervision.py) on the virtual bus: faults the watchdog latches (vacuum
loss, the master's own bus, a drive faulted before the master came), the safe state, and reset."""
import pytest

from balloon_hand_io.errors import FaultActiveError
from balloon_hand_io.watchdog import BUS_ERROR, DRIVE_FAULT

from balloon_test_helpers import hold, wait_until


def test_released_hand_with_vacuum_loss_can_be_reset(rig):
    hold(rig)
    rig.sim.set_sealed(3, False)                                           # object pulled off hand 3
    assert wait_until(lambda: rig.faults)
    rig.fixture.set_arm_status(False)
    assert rig.fixture.release([3], release_holding=True).success
    assert rig.fixture.reset_faults()[0]


def test_master_bus_failure_is_a_bus_error_and_reset_reopens_the_bus(rig):
    rig.fixture.network.bus.shutdown()                  # the master's own interface goes away
    assert wait_until(lambda: rig.faults, 1.0)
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
    assert wait_until(lambda: bare_rig.faults)
    (fault,) = bare_rig.faults
    assert (fault.code, fault.hand_id, fault.device_code) == (DRIVE_FAULT, 2, 0x3210)
    assert wait_until(lambda: bare_rig.sim.hand(1).drive_state == "QUICK STOP ACTIVE", 1.0)  # others enabled, then stopped
    ok, message = bare_rig.fixture.reset_faults()
    assert ok, message
    assert bare_rig.fixture.apply_heights({2: 0.01}).success
