"""The fixture's commands (commands.py) on the virtual bus: apply, grip, release, cancel, and the
holding interlock in front of them. Arming has its own tests (test_balloon_interlock.py)."""
import threading
import time

import pytest

from balloon_hand_io.canopen_devices import Valve
from balloon_hand_io.errors import HoldingInterlockError

from balloon_test_helpers import hold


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
    hold(rig)
    with pytest.raises(HoldingInterlockError, match="release first"):
        rig.fixture.apply_heights({1: 0.05})
    assert rig.sim.hand(1).target_height_m == pytest.approx(0.02)


def test_cancel_halts_the_move(rig):
    cancel = threading.Event()
    threading.Timer(0.15, cancel.set).start()
    out = rig.fixture.apply_heights({1: 0.1}, cancel=cancel.is_set)
    assert out.canceled and not out.success
    time.sleep(0.15)
    first = rig.sim.hand(1).height_m
    time.sleep(0.1)
    assert 0.0 < first < 0.1 and rig.sim.hand(1).height_m == pytest.approx(first)
