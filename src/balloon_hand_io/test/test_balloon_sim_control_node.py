"""The simulator's control node (sim/control_node.py): fault injection over the bus."""
import time

import pytest

from balloon_hand_io.errors import SdoAbortError
from balloon_hand_io.sim.control_client import SimControlClient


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
