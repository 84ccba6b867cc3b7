"""The simulator's bus harness (sim/virtual_fixture.py): the sealing rule, step listeners, argument
checks. The devices have their own tests (test_balloon_sim_*.py)."""
import secrets
import time

import pytest

from balloon_hand_io.config import BusConfig, FixtureConfig
from balloon_hand_io.sim.virtual_fixture import VirtualFixture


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


def test_api_validates_arguments(rig):
    with pytest.raises(KeyError):
        rig.sim.set_sealed(9, True)
    with pytest.raises(ValueError):
        rig.sim.vacuum_leak(1, -5)
    with pytest.raises(KeyError):
        rig.sim.stop_heartbeat(99)
