"""The simulated vacuum I/O (sim/vacuum_io.py): pressure physics at a sealed and an unsealed hand,
and a leak."""
import math
import time

import pytest

from balloon_hand_io.canopen_devices import Valve


def test_pressure_builds_only_when_sealed(rig):
    f, sim = rig.fixture, rig.sim
    sim.set_sealed(1, True)
    sim.set_sealed(2, False)
    start = time.monotonic()
    out = f.grip([1], timeout_s=1.0)
    took = time.monotonic() - start
    s = rig.config.simulation
    ideal = s.evacuation_time_constant_s * math.log(s.supply_pressure_pa / (s.supply_pressure_pa + 40e3))
    assert out.success and ideal <= took <= ideal + 0.1
    out = f.grip([2], timeout_s=0.4)
    assert not out.success and out.holding == {2: False}
    assert out.pressures_pa[2] == pytest.approx(s.unsealed_pressure_pa, abs=50)
    assert sim.hand(2).valve == Valve.VACUUM                  # a failed grip leaves the vacuum on


def test_leak_settles_between_supply_and_zero(rig):
    rig.sim.set_sealed(3, True)
    assert rig.fixture.grip([3]).success
    rig.sim.vacuum_leak(3, 200e3)
    time.sleep(0.6)                                           # 5 time constants
    s = rig.config.simulation
    expected = s.supply_pressure_pa + 200e3 * s.evacuation_time_constant_s    # balance of ejector and leak
    assert rig.sim.hand(3).pressure_pa == pytest.approx(expected, rel=0.08)
