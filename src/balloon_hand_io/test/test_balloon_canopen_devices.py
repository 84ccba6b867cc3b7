"""Master-side CANopen devices against the simulated peers on a python-can virtual bus."""
import time

import can
import canopen
import pytest

from balloon_hand_io.canopen_devices import HEIGHT_MODULE_EDS, VACUUM_IO_EDS, Valve, state_of
from balloon_hand_io.config import FixtureConfig
from balloon_hand_io.errors import DriveFaultError, HeightLimitError, SdoAbortError, SdoTimeoutError

from balloon_hand_io.fixture import Fixture
from balloon_hand_io.sim.virtual_fixture import VirtualFixture


@pytest.mark.parametrize("path, index, subs", [
    (HEIGHT_MODULE_EDS, 0x6040, None), (HEIGHT_MODULE_EDS, 0x6041, None), (HEIGHT_MODULE_EDS, 0x607D, (1, 2)),
    (HEIGHT_MODULE_EDS, 0x6098, None), (HEIGHT_MODULE_EDS, 0x1016, (1,)), (VACUUM_IO_EDS, 0x6200, (1,)),
    (VACUUM_IO_EDS, 0x6401, (1, 2, 3)), (VACUUM_IO_EDS, 0x6000, (1,)), (VACUUM_IO_EDS, 0x1017, None),
])
def test_shipped_eds_define_the_profile_objects(path, index, subs):
    od = canopen.import_od(str(path), 11)
    assert index in od
    for sub in subs or ():
        assert sub in od[index]
    assert od[0x1800][1].default == 0x180 + 11           # TPDO1 COB-ID follows the node id


def test_device_type_and_tpdo_mapping_read_back_from_the_device(rig):
    module = rig.fixture.modules[1]
    assert module.sdo_read(0x1000) & 0xFFFF == 402
    assert rig.fixture.io.sdo_read(0x1000) & 0xFFFF == 401
    mapped = [(v.index, v.subindex) for v in module.node.tpdo[1]]
    assert (0x6041, 0) in mapped and (0x6064, 0) in mapped


def test_commissioning_lands_in_the_device(rig):
    m, cfg = rig.fixture.modules[2], rig.config.modules
    assert m.sdo_read(0x607D, 2) == round(cfg.max_height_m * cfg.counts_per_m)
    assert m.sdo_read(0x6081) == round(cfg.profile_velocity_m_s * cfg.counts_per_m)
    assert m.sdo_read(0x1017) == 50
    assert m.sdo_read(0x1016, 1) == (rig.config.bus.master_node_id << 16) | 600


def test_heartbeat_comes_at_the_commissioned_period(rig):
    with can.Bus(interface="virtual", channel=rig.bus.channel) as spy:
        seen, end = [], time.monotonic() + 0.5
        while time.monotonic() < end:
            msg = spy.recv(0.05)
            if msg is not None and msg.arbitration_id == 0x700 + 13:
                seen.append(msg.data[0])
    assert 8 <= len(seen) <= 12                              # 50 ms period over 0.5 s
    assert set(seen) == {0x05}                               # OPERATIONAL


def test_homing_on_the_lower_limit_switch(config_dict):
    data = config_dict(simulation={"initial_height_m": 0.01},
                       modules={"homing_speed_m_s": 0.05, "home_offset_m": 0.001})
    config = FixtureConfig.model_validate(data)
    from balloon_hand_io.config import BusConfig
    bus = BusConfig("virtual", "balloon-homing")
    with VirtualFixture(config).start(bus) as sim, Fixture(config, bus) as fixture:
        assert not sim.hand(1).homed
        start = time.monotonic()
        fixture.start()
        took = time.monotonic() - start
        hand = sim.hand(1)
        assert hand.homed and hand.carriage_height_m == pytest.approx(0.0, abs=1e-6)
        assert fixture.modules[1].status().position_m == pytest.approx(0.001, abs=1e-6)
        assert took >= 0.01 / 0.05 * 0.9                      # the carriage travelled at homing speed


def test_move_takes_the_profile_time_and_is_confirmed(rig):
    m = rig.fixture.modules[1]
    start = time.monotonic()
    m.move_to(0.05)
    time.sleep(0.2)
    mid = rig.sim.hand(1)
    assert 0.0 < mid.height_m < 0.05 and mid.moving and not m.in_position()
    assert rig.fixture.modules[1].wait_for(m.in_position, 2.0)
    took = time.monotonic() - start
    ideal = 0.05 / 0.1 + 0.1 / 2.0                           # cruise + one ramp (accel = decel)
    assert ideal - 0.02 <= took <= ideal + 0.25
    assert rig.sim.hand(1).height_m == pytest.approx(0.05, abs=1e-6)


def test_limits_refused_locally_and_by_the_drive(rig):
    m = rig.fixture.modules[1]
    with pytest.raises(HeightLimitError):
        m.move_to(0.2)
    assert rig.sim.hand(1).target_height_m == pytest.approx(0.0)
    with pytest.raises(SdoAbortError) as info:
        m.sdo_write(0x607A, 0, 200000)                       # 0.2 m, beyond 0x607D sub2
    assert info.value.code == 0x06090031 and "0x06090031" in str(info.value)


def test_blocked_module_faults_with_following_error(rig):
    m = rig.fixture.modules[3]
    rig.sim.block_motion(3)
    m.move_to(0.04)
    assert m.wait_for(lambda: m.status().faulted, 1.0)
    assert m.error_code() == 0x8611 and m.last_emcy.code == 0x8611
    assert m.sdo_read(0x603F) == 0x8611 and m.sdo_read(0x1003, 1) == 0x8611      # error history
    with pytest.raises(DriveFaultError) as info:
        m.move_to(0.01)
    assert info.value.error_code == 0x8611
    rig.sim.block_motion(3, False)
    assert m.reset_fault() and state_of(m.status().statusword) == "SWITCH ON DISABLED"
    m.recover()
    assert m.status().enabled


def test_quick_stop_and_recover(rig):
    m = rig.fixture.modules[2]
    m.move_to(0.08)
    time.sleep(0.15)
    m.quick_stop()
    time.sleep(0.15)
    hand = rig.sim.hand(2)
    assert hand.drive_state == "QUICK STOP ACTIVE" and not hand.moving and 0.0 < hand.height_m < 0.08
    m.recover()
    assert m.status().enabled and m.in_position()             # holds where it stopped


def test_enabling_a_drive_that_stops_answering_raises_the_fixtures_sdo_timeout(rig):
    """canopen's CiA 402 state machine writes the controlword by SDO; an unanswered write is a
    named SdoTimeoutError (what reset_faults reports), not canopen's own exception."""
    m = rig.fixture.modules[2]
    m.quick_stop()
    time.sleep(0.15)
    rig.sim.bus_gone()
    try:
        with pytest.raises(SdoTimeoutError, match="0x6040"):
            m.enable(allow_homing=False)
    finally:
        rig.sim.bus_restore()
    time.sleep(0.3)
    m.recover()
    assert m.status().enabled


def test_valves_set_only_the_given_hands_and_invalid_bits_are_refused(rig):
    io = rig.fixture.io
    io.set_valves({1: Valve.VACUUM, 3: Valve.VACUUM})
    io.set_valves({2: Valve.BLOW_OFF})
    assert [rig.sim.hand(h).valve for h in (1, 2, 3)] == [Valve.VACUUM, Valve.BLOW_OFF, Valve.VACUUM]
    assert io.status().valves == {1: Valve.VACUUM, 2: Valve.BLOW_OFF, 3: Valve.VACUUM}
    with pytest.raises(SdoAbortError) as info:
        io.sdo_write(0x6200, 1, 0b11)                         # vacuum and blow-off on one channel
    assert info.value.code == 0x06090030
    assert rig.sim.hand(1).valve == Valve.VACUUM


def test_devices_react_to_a_silent_master(rig):
    rig.fixture.io.set_valves({1: Valve.VACUUM, 2: Valve.VACUUM, 3: Valve.VACUUM})
    time.sleep(2.5 * rig.config.bus.master_heartbeat_period_s)   # consumers start with the first heartbeat
    rig.fixture._hb_task.stop()                               # the master's heartbeat stops
    m = rig.fixture.modules[1]
    assert m.wait_for(lambda: m.last_emcy is not None and m.last_emcy.code == 0x8130, 1.0)
    end = time.monotonic() + 1.0
    while time.monotonic() < end and any(h.drive_state != "QUICK STOP ACTIVE"
                                         for h in rig.sim.snapshot().hands.values()):
        time.sleep(0.01)
    snap = rig.sim.snapshot()
    assert {h: s.drive_state for h, s in snap.hands.items()} == {h: "QUICK STOP ACTIVE" for h in (1, 2, 3)}  # 0x6007 = 3
    assert all(h.valve == Valve.VACUUM for h in snap.hands.values())                  # 0x6206 = 0: kept
