"""Holding is an interlock, not a flag: arming, the holding interlock, the arm-idle rule for an
explicit release, a valve that fails open, and a module reboot invalidating the layout. The
plain rules first, then the same rules on the simulated devices (virtual bus)."""
import threading
import time

import pytest

from balloon_hand_io.canopen_devices import Valve
from balloon_hand_io.errors import (ArmNotIdleError, HoldingInterlockError, LayoutNotAppliedError,
                                    NotArmedError)
from balloon_hand_io.interlock import Interlock
from balloon_hand_io.watchdog import HEARTBEAT_LOST, VACUUM_LOST
from balloon_test_helpers import hold, wait_until


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


# ---------------------------------------------------------------------- the plain rules
def test_motion_and_venting_need_arming_vacuum_does_not():
    lock = Interlock(require_arming=True)
    with pytest.raises(NotArmedError, match="not armed"):
        lock.check_motion("apply heights", holding=[])
    with pytest.raises(NotArmedError):
        lock.check_vent_command("valve RELEASE at hand 1", holding=[])
    with pytest.raises(NotArmedError):
        lock.check_release("release", holding=[], release_holding=False)
    lock.check_grip("grip", hands=[1, 2, 3], holding=[])          # vacuum on: the safe direction
    assert not lock.armed
    lock.arm(True)
    lock.check_motion("apply heights", holding=[])
    lock.check_release("release", holding=[], release_holding=False)
    assert Interlock(require_arming=False).armed


def test_while_holding_only_an_explicit_release_with_an_idle_arm_vents():
    clock = Clock()
    lock = Interlock(require_arming=True, arm_status_timeout_s=0.5, clock=clock)
    lock.arm(True)
    with pytest.raises(HoldingInterlockError, match="release first"):
        lock.check_motion("apply heights", holding=[2])
    with pytest.raises(HoldingInterlockError, match="release_holding"):
        lock.check_vent_command("valve RELEASE at hand 1", holding=[1, 2, 3])
    with pytest.raises(HoldingInterlockError, match="release_holding"):
        lock.check_release("release", holding=[1, 2, 3], release_holding=False)
    with pytest.raises(ArmNotIdleError, match="arm status unknown/stale"):
        lock.check_release("release", holding=[1, 2, 3], release_holding=True)
    lock.set_arm_status(True)
    with pytest.raises(ArmNotIdleError, match="arm busy"):
        lock.check_release("release", holding=[1, 2, 3], release_holding=True)
    lock.set_arm_status(False)
    lock.check_release("release", holding=[1, 2, 3], release_holding=True)
    clock.t += 0.6                                                # no news from the arm for 0.6 s
    with pytest.raises(ArmNotIdleError, match="arm status unknown/stale"):
        lock.check_release("release", holding=[1, 2, 3], release_holding=True)
    lock.arm(False)
    lock.set_arm_status(False)
    with pytest.raises(NotArmedError):
        lock.check_release("release", holding=[1, 2, 3], release_holding=True)


def test_a_reboot_invalidates_the_layout_until_it_is_applied_again():
    lock = Interlock()
    assert not lock.layout_applied and lock.layout_reason() == "no layout applied since start"
    lock.check_grip("grip", [1, 2, 3], holding=[])                # nothing to invalidate yet
    lock.layout_confirmed([1, 2, 3])
    assert lock.layout_applied and lock.layout_reason() == ""
    lock.invalidate_layout(2, "rebooted")
    lock.invalidate_layout(2, "re-homed")                         # the first reason stays
    with pytest.raises(LayoutNotAppliedError,
                       match=r"layout not applied since hand 2 rebooted; apply the layout again"):
        lock.check_grip("grip", [1, 2, 3], holding=[])
    lock.check_grip("grip", [1, 3], holding=[1, 3])               # re-asserting vacuum where holding
    lock.layout_confirmed([1, 3])
    assert not lock.layout_applied                                # hand 2 still not applied
    lock.layout_confirmed([2])
    assert lock.layout_applied
    lock.check_grip("grip", [1, 2, 3], holding=[])


# ---------------------------------------------------------------------- on the devices
def test_unarmed_fixture_refuses_to_move_and_counts_the_refusal(armed_rig):
    rig = armed_rig
    before = rig.sim.hand(1).target_height_m
    with pytest.raises(NotArmedError, match="fixture/arm"):
        rig.fixture.apply_heights({1: 0.05})
    with pytest.raises(NotArmedError):
        rig.fixture.move_hand(2, 0.04)
    time.sleep(0.1)
    assert rig.sim.hand(1).target_height_m == before and not rig.sim.hand(2).moving
    for h in (1, 2, 3):
        rig.sim.set_sealed(h, True)                               # the object lies on the hands
    assert rig.fixture.grip().success                             # vacuum on needs no arming
    diag = {d.name: d for d in rig.fixture.diagnostics()}["interlock"]
    assert diag.values["refused_commands"] == "2" and "not armed" in diag.values["last_refusal"]
    assert diag.values["armed"] == "false"
    assert rig.fixture.arm(True)[0] and rig.fixture.armed


def test_stray_release_while_holding_is_refused_and_the_hands_keep_holding(armed_rig):
    rig = armed_rig
    rig.fixture.arm(True)
    hold(rig)
    for valve in (Valve.RELEASE, Valve.BLOW_OFF):
        with pytest.raises(HoldingInterlockError, match="holds the object"):
            rig.fixture.set_valve(1, valve)
    with pytest.raises(HoldingInterlockError, match="release_holding"):
        rig.fixture.release([2])
    time.sleep(0.3)                                               # longer than the loss debounce
    snap = rig.sim.snapshot().hands
    assert all(h.valve == Valve.VACUUM and h.pressure_pa < -40e3 for h in snap.values())
    assert rig.fixture.holding_latches() == {1: True, 2: True, 3: True}
    assert rig.faults == [] and rig.fixture.faults == []


def test_explicit_release_needs_an_idle_arm(armed_rig):
    rig = armed_rig
    rig.fixture.arm(True)
    hold(rig)
    with pytest.raises(ArmNotIdleError, match="unknown/stale"):
        rig.fixture.release(release_holding=True)
    rig.fixture.set_arm_status(True)
    with pytest.raises(ArmNotIdleError, match="arm busy"):
        rig.fixture.release(release_holding=True)
    assert rig.fixture.holding_latches() == {1: True, 2: True, 3: True}
    rig.fixture.set_arm_status(False)
    out = rig.fixture.release(release_holding=True)
    assert out.success and out.holding == {1: False, 2: False, 3: False}
    assert rig.fixture.holding_latches() == {1: False, 2: False, 3: False}
    assert all(h.valve == Valve.RELEASE for h in rig.sim.snapshot().hands.values())
    assert rig.faults == []


def test_disarming_halts_a_running_move(armed_rig):
    rig = armed_rig
    rig.fixture.arm(True)
    threading.Timer(0.15, rig.fixture.arm, args=(False,)).start()
    out = rig.fixture.apply_heights({1: 0.1})
    assert not out.success and "disarmed" in out.message
    time.sleep(0.15)
    first = rig.sim.hand(1).height_m
    time.sleep(0.1)
    assert 0.0 < first < 0.1 and rig.sim.hand(1).height_m == pytest.approx(first)
    with pytest.raises(NotArmedError):
        rig.fixture.apply_heights({1: 0.1})


def test_a_valve_that_fails_open_while_holding_is_vacuum_lost(rig):
    hold(rig)
    debounce = rig.config.vacuum.loss_debounce_s
    t0 = time.monotonic()
    rig.sim.valve_fails_open(2)
    assert wait_until(lambda: rig.faults, 2.0)
    took = time.monotonic() - t0
    (fault,) = rig.faults
    assert (fault.code, fault.hand_id) == (VACUUM_LOST, 2)
    # vent (tau 0.08 s) from -80 kPa past -25 kPa takes ~0.09 s, then the debounce
    assert debounce <= took < debounce + 0.5
    assert rig.sim.hand(2).valve_failed_open and rig.sim.hand(2).valve == Valve.VACUUM   # commanded: vacuum
    assert rig.fixture.holding_latches()[2]                       # the latch is not cleared by a vent
    assert not rig.fixture.reset_faults()[0]                      # the cause is still there
    rig.sim.valve_fails_open(2, False)
    assert wait_until(lambda: rig.sim.hand(2).pressure_pa < -40e3, 2.0)
    ok, message = rig.fixture.reset_faults()
    assert ok, message


def test_a_module_reboot_refuses_grip_until_the_layout_is_applied_again(rig):
    assert rig.fixture.apply_heights({1: 0.02, 2: 0.03, 3: 0.025}).success
    assert rig.fixture.layout_applied
    rig.sim.power_cycle(3)
    assert wait_until(lambda: rig.faults, 2.0)
    assert rig.faults[0].code == HEARTBEAT_LOST and "rebooted" in rig.faults[0].description
    assert not rig.fixture.layout_applied
    ok, message = rig.fixture.reset_faults()                      # re-commissions and re-homes hand 3
    assert ok, message
    assert rig.sim.hand(3).homed and rig.sim.hand(3).drive_state == "OPERATION ENABLED"
    with pytest.raises(LayoutNotAppliedError,
                       match=r"layout not applied since hand 3 rebooted; apply the layout again"):
        rig.fixture.grip()
    with pytest.raises(LayoutNotAppliedError):
        rig.fixture.set_valve(1, Valve.VACUUM)
    assert all(h.valve == Valve.RELEASE for h in rig.sim.snapshot().hands.values())
    assert rig.fixture.apply_heights({1: 0.02, 2: 0.03, 3: 0.025}).success
    assert rig.fixture.layout_applied
    assert rig.fixture.grip().success


def test_reset_after_a_reboot_under_a_held_object_does_not_home(rig):
    """Homing moves the module: a rebooted drive under a held product stays disabled until the
    product is released, and the reset says so."""
    hold(rig)
    rig.sim.power_cycle(1)
    assert wait_until(lambda: rig.faults, 2.0)
    ok, message = rig.fixture.reset_faults()
    assert not ok and "not homed" in message and "release" in message
    assert not rig.sim.hand(1).homed and not rig.sim.hand(1).moving
    rig.fixture.set_arm_status(False)
    assert rig.fixture.release(release_holding=True).success
    ok, message = rig.fixture.reset_faults()
    assert ok, message
    assert rig.sim.hand(1).homed and rig.sim.hand(1).drive_state == "OPERATION ENABLED"
