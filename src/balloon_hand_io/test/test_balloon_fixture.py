"""The 3-hand facade's life cycle and state (fixture.py) on the virtual bus: start with devices
missing or late, a restarted master adopting a held object, diagnostics. Commands and supervision
have their own modules (test_balloon_commands.py, test_balloon_supervision.py)."""
import secrets

import pytest

from balloon_hand_io.config import BusConfig
from balloon_hand_io.errors import DeviceNotFoundError
from balloon_hand_io.fixture import Fixture
from balloon_hand_io.watchdog import BUS_ERROR, VACUUM_LOST

from balloon_test_helpers import hold, wait_until


def _states(rig):
    return {h: s.drive_state for h, s in rig.sim.snapshot().hands.items()}


def test_start_without_devices_names_the_missing_nodes(fast_config):
    fixture = Fixture(fast_config, BusConfig("virtual", "balloon-empty-" + secrets.token_hex(3)))
    with pytest.raises(DeviceNotFoundError) as info:
        fixture.start(timeout_s=0.3)
    assert info.value.node_ids == [11, 12, 13, 21]
    fixture.stop()


def test_restarted_master_adopts_a_held_object_without_moving(rig):
    hold(rig)
    rig.fixture.stop()                                  # master gone: drives quick-stop themselves
    assert wait_until(lambda: all(s == "QUICK STOP ACTIVE" for s in _states(rig).values()), 2.0)
    heights = {h: s.height_m for h, s in rig.sim.snapshot().hands.items()}
    rig.fixture = Fixture(rig.config, rig.bus, require_arming=False)
    rig.fixture.start()
    assert rig.fixture.holding_latches() == {1: True, 2: True, 3: True}
    assert all(s == "OPERATION ENABLED" for s in _states(rig).values())
    assert {h: s.height_m for h, s in rig.sim.snapshot().hands.items()} == heights
    rig.sim.vacuum_leak(1, 2e6)                         # and it watches the adopted grip
    assert wait_until(lambda: rig.fixture.faults and rig.fixture.faults[0].code == VACUUM_LOST)


def test_diagnostics_name_the_silent_device(rig):
    rig.sim.stop_heartbeat(21)
    assert wait_until(lambda: rig.faults)
    diag = {d.name: d for d in rig.fixture.diagnostics()}
    assert diag["vacuum I/O"].level == "error" and "heartbeat" in diag["vacuum I/O"].message
    assert diag["hand1 height module"].values["node_id"] == "11"
    assert diag["watchdog"].level == "error" and "node 21" in diag["watchdog"].message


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
        assert wait_until(lambda: faults, 2.0)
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
