"""The simulator's control node: fault injection over the bus, from another process.

An extra ``LocalNode`` (id ``simulation.control_node_id``, objects :data:`CONTROL_OBJECTS`,
0x2000..0x2030) whose SDO reads and writes call the :class:`~.virtual_fixture.VirtualFixture`'s
own injection API, so ``balloon-hand-sim inject`` (:mod:`.control_client`) reaches a simulator in
the cell twin's process. It is not part of the fixture: it sends no heartbeat and stays on the
bus when the fixture's devices are "gone". Simulation only: no EDS, no real device has it.
"""
from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Optional

from canopen import objectdictionary as od
from canopen.sdo import SdoAbortedError

from .device import ABORT_VALUE_RANGE

if TYPE_CHECKING:
    from .virtual_fixture import VirtualFixture

__all__ = ["VirtualControlNode", "control_dictionary", "CONTROL_OBJECTS", "SEAL_AUTO", "SEAL_SEALED",
           "SEAL_OPEN", "BUS_GONE_FOREVER"]

SEAL_AUTO, SEAL_SEALED, SEAL_OPEN = 0, 1, 2
BUS_GONE_FOREVER = 0xFFFFFFFF

#: Objects of the simulator's control node: index -> (name, data type, array?)
CONTROL_OBJECTS = {
    0x2000: ("Inject drive fault (sub = hand id; EMCY code, 0 clears a persistent cause)", od.UNSIGNED16),
    0x2001: ("Drive fault persistent (sub = hand id)", od.UNSIGNED8),
    0x2002: ("Motion blocked (sub = hand id)", od.UNSIGNED8),
    0x2010: ("Heartbeat enabled (sub = node id)", od.UNSIGNED8),
    0x2020: ("Vacuum leak rate [Pa/s] (sub = hand id)", od.UNSIGNED32),
    0x2021: ("Seal mode (sub = hand id; 0 auto, 1 sealed, 2 open)", od.UNSIGNED8),
    0x2022: ("Valve fails open (sub = hand id; 0/1)", od.UNSIGNED8),
    0x2023: ("Power cycle the height module (sub = hand id; write 1)", od.UNSIGNED8),
    0x2030: ("Bus gone for [ms] (0 = restore, 0xFFFFFFFF = until restored)", od.UNSIGNED32),
}


def control_dictionary() -> od.ObjectDictionary:
    """Object dictionary of the simulator's control node (sim-only; no EDS on real hardware)."""
    dictionary = od.ObjectDictionary()
    for index, (name, dtype) in CONTROL_OBJECTS.items():
        if index == 0x2030:
            var = od.ODVariable(name, index, 0)
            var.data_type, var.access_type, var.default = dtype, "rw", 0
            dictionary.add_object(var)
            continue
        array = od.ODArray(name, index)
        count = od.ODVariable("Highest sub-index supported", index, 0)
        count.data_type, count.access_type, count.default = od.UNSIGNED8, "ro", 127 if index == 0x2010 else 3
        array.add_member(count)
        first = od.ODVariable(f"{name} 1", index, 1)
        first.data_type, first.access_type, first.default = dtype, "rw", 1 if index == 0x2010 else 0
        array.add_member(first)
        dictionary.add_object(array)
    return dictionary


class VirtualControlNode:
    """The control node's SDO callbacks (register :meth:`read` / :meth:`write` on its LocalNode)."""

    def __init__(self, sim: "VirtualFixture"):
        self.sim = sim

    def read(self, index: int, subindex: int, **_) -> Optional[int]:
        sim = self.sim
        with sim._lock:
            if index == 0x2010 and subindex:
                return int(sim._hb_enabled.get(subindex, False))
            if subindex and subindex in sim._drives:
                drive = sim._drives[subindex]
                if index == 0x2000:
                    return drive.fault_code
                if index == 0x2001:
                    return int(drive.persistent_next)
                if index == 0x2002:
                    return int(drive.blocked)
                if index == 0x2020 and sim._io:
                    return int(sim._io.leak[subindex])
                if index == 0x2021:
                    override = sim._seal_override[subindex]
                    return SEAL_AUTO if override is None else SEAL_SEALED if override else SEAL_OPEN
                if index == 0x2022 and sim._io:
                    return int(sim._io.failed_open[subindex])
                if index == 0x2023:
                    return 0
            if index == 0x2030:
                return BUS_GONE_FOREVER if sim._muted else 0
        return None

    def write(self, index: int, subindex: int, od, data: bytes, **_) -> None:
        sim = self.sim
        value = od.decode_raw(data)
        with sim._lock:
            if index == 0x2030:
                if value == 0:
                    sim._restore_locked()
                else:
                    # leave the bus just after this SDO answer has gone out
                    delay = 0.02
                    threading.Timer(delay, sim.bus_gone,
                                    args=(None if value == BUS_GONE_FOREVER else value / 1000.0,)).start()
                return
            if index == 0x2010:
                if subindex not in sim._devices:
                    raise SdoAbortedError(ABORT_VALUE_RANGE)
                (sim.resume_heartbeat if value else sim.stop_heartbeat)(subindex)
                return
            if subindex not in sim._drives:
                raise SdoAbortedError(ABORT_VALUE_RANGE)
            if index == 0x2000:
                if value:
                    sim.inject_drive_fault(subindex, value, sim._drives[subindex].persistent_next)
                else:
                    sim.clear_drive_fault(subindex)
            elif index == 0x2001:
                sim._drives[subindex].persistent_next = bool(value)
            elif index == 0x2002:
                sim.block_motion(subindex, bool(value))
            elif index == 0x2020:
                sim.vacuum_leak(subindex, float(value))
            elif index == 0x2021:
                if value not in (SEAL_AUTO, SEAL_SEALED, SEAL_OPEN):
                    raise SdoAbortedError(ABORT_VALUE_RANGE)
                sim.set_sealed(subindex, None if value == SEAL_AUTO else value == SEAL_SEALED)
            elif index == 0x2022:
                sim.valve_fails_open(subindex, bool(value))
            elif index == 0x2023 and value:
                sim.power_cycle(subindex)
