"""Simulator physics (profile, vacuum, sealing) and fault injection over the bus."""
import math
import secrets
import time

import pytest

from balloon_hand_io.canopen_devices import Valve
from balloon_hand_io.config import BusConfig, FixtureConfig
from balloon_hand_io.errors import SdoAbortError
from balloon_hand_io.sim.control_client import SimControlClient
from balloon_hand_io.sim.virtual_fixture import VirtualFixture, profile_step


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


def test_auto_seal_rule_and_override(rig):
    sim = rig.sim
    assert not sim.hand(1).sealed                             # no set-point yet
    assert rig.fixture.apply_heights({1: 0.02}).success
    assert sim.hand(1).sealed                                 # in position at a commanded target
    rig.fixture.modules[1].move_to(0.04)
    time.sleep(0.05)
    assert not sim.hand(1).sealed                             # moving away
    sim.set_sealed(1, True)
    assert sim.hand(1).sealed
    sim.set_sealed(1, None)
    assert not sim.hand(1).sealed


def test_auto_seal_can_be_switched_off(config_dict):
    config = FixtureConfig.model_validate(config_dict(simulation={"auto_seal": False}))
    from balloon_hand_io.fixture import Fixture
    bus = BusConfig("virtual", "balloon-noseal-" + secrets.token_hex(3))
    with VirtualFixture(config).start(bus) as sim, Fixture(config, bus, require_arming=False) as fixture:
        fixture.start()
        assert fixture.apply_heights({1: 0.01}).success
        assert not sim.hand(1).sealed


def test_step_listener_sees_every_physics_step(rig):
    seen = []
    rig.sim.add_step_listener(seen.append)
    time.sleep(0.2)
    assert 0.2 * rig.config.simulation.physics_rate_hz * 0.6 <= len(seen)
    assert set(seen[-1].hands) == {1, 2, 3}


def test_fault_injection_over_the_bus_through_the_control_node(rig):
    with SimControlClient.connect(rig.bus) as client:
        client.inject_drive_fault(2, 0x4310, persistent=True)
        assert rig.sim.hand(2).drive_state == "FAULT" and rig.sim.hand(2).drive_error_code == 0x4310
        assert client.drive_fault_code(2) == 0x4310
        client.set_sealed(1, True)
        assert rig.sim.hand(1).sealed
        client.vacuum_leak(1, 1234)
        assert rig.sim._io.leak[1] == 1234
        client.stop_heartbeat(13)
        assert rig.sim.snapshot().heartbeats[13] is False
        client.resume_heartbeat(13)
        client.bus_gone(0.3)
        time.sleep(0.1)
        assert not rig.sim.snapshot().bus_up
        time.sleep(0.35)
        assert rig.sim.snapshot().bus_up
        with pytest.raises(SdoAbortError) as info:
            client.set_sealed(7, True)                        # no hand 7
        assert info.value.code == 0x06090030


def test_api_validates_arguments(rig):
    with pytest.raises(KeyError):
        rig.sim.set_sealed(9, True)
    with pytest.raises(ValueError):
        rig.sim.vacuum_leak(1, -5)
    with pytest.raises(KeyError):
        rig.sim.stop_heartbeat(99)
