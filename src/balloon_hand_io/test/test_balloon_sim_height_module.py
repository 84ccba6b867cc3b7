"""The simulated height module (sim/height_module.py): its trapezoidal profile. The drive's
behaviour on the bus (commissioning, homing, limits, following error, quick stop) is tested from
the master side in test_balloon_canopen_devices.py."""
import math

import pytest

from balloon_hand_io.sim.height_module import profile_step


def _run_profile(start, target, vmax, acc, dt=0.001):
    demand, vel, t, peak = start, 0.0, 0.0, 0.0
    while True:
        demand, vel, arrived = profile_step(demand, vel, target, vmax, acc, acc, dt)
        t += dt
        peak = max(peak, abs(vel))
        if arrived:
            return demand, t, peak
        assert t < 100


@pytest.mark.parametrize("distance, vmax, acc", [(0.05, 0.1, 2.0), (-0.03, 0.02, 0.2), (0.001, 0.1, 2.0)])
def test_profile_reaches_target_within_trapezoid_time(distance, vmax, acc):
    end, t, peak = _run_profile(0.0, distance, vmax, acc)
    d = abs(distance)
    ideal = d / vmax + vmax / acc if d > vmax ** 2 / acc else 2 * math.sqrt(d / acc)   # trapezoid / triangle
    assert end == distance
    assert peak <= vmax + 1e-12
    assert abs(t - ideal) <= 0.02 * ideal + 0.002
