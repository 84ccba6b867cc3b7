"""Shared fixtures of balloon_hand_io's tests: a fast parameter file and an in-process rig
(simulated devices and the master on a private python-can ``virtual`` channel). Plain helpers
live in balloon_test_helpers.py."""
import copy
import itertools
import os
import secrets
import sys

import pytest
import yaml

_HERE = os.path.dirname(os.path.abspath(__file__))
if _HERE not in sys.path:                   # --import-mode=importlib: the helpers' folder is not on the path
    sys.path.insert(0, _HERE)

from balloon_hand_io.config import BusConfig, FixtureConfig, default_config_path
from balloon_hand_io.fixture import Fixture
from balloon_hand_io.sim.virtual_fixture import VirtualFixture

#: faster than the shipped file (test time), otherwise the same devices
FAST = {
    "heartbeat": {"producer_period_s": 0.05, "timeout_s": 0.4, "device_master_timeout_s": 0.6},
    "modules": {"profile_velocity_m_s": 0.1, "profile_acceleration_m_s2": 2.0, "move_timeout_s": 3.0},
    "vacuum": {"grip_timeout_s": 1.0},
    "simulation": {"initial_height_m": 0.0, "physics_rate_hz": 100.0},
    "bus": {"startup_timeout_s": 3.0},
}


def fast_dict(**overrides) -> dict:
    data = yaml.safe_load(default_config_path().read_text())
    for section, values in itertools.chain(FAST.items(), overrides.items()):
        data.setdefault(section, {}).update(copy.deepcopy(values))
    return data


@pytest.fixture(scope="session")
def config_dict():
    """``config_dict(**overrides)`` -> the fast parameter file as a dict (sections merged)."""
    return fast_dict


@pytest.fixture
def fast_config() -> FixtureConfig:
    return FixtureConfig.model_validate(fast_dict())


@pytest.fixture
def fast_config_file(tmp_path):
    path = tmp_path / "balloon_hands_fast.yaml"
    path.write_text(yaml.safe_dump(fast_dict()))
    return path


class Rig:
    """Simulated devices and a master on a private channel. The master does not require arming
    (``require_arming=False``): arming has its own tests; the holding interlock applies as ever."""

    def __init__(self, config: FixtureConfig, require_arming: bool = False):
        self.config = config
        self.bus = BusConfig("virtual", "balloon-test-" + secrets.token_hex(4))
        self.sim = VirtualFixture(config).start(self.bus)
        self.fixture = Fixture(config, self.bus, require_arming=require_arming)
        self.faults = []
        self.fixture.on_fault.append(self.faults.append)

    def close(self):
        self.fixture.stop()
        self.sim.stop()


@pytest.fixture
def rig(fast_config):
    """Simulated devices + started master, on a private virtual channel."""
    r = Rig(fast_config)
    try:
        r.fixture.start()
        yield r
    finally:
        r.close()


@pytest.fixture
def armed_rig(fast_config):
    """Like ``rig``, but the master requires arming (as the node does by default)."""
    r = Rig(fast_config, require_arming=True)
    try:
        r.fixture.start()
        yield r
    finally:
        r.close()


@pytest.fixture
def bare_rig(fast_config):
    """Simulated devices + master object, not started."""
    r = Rig(fast_config)
    try:
        yield r
    finally:
        r.close()
