"""VirtualDevice: what every simulated CANopen device of the fixture has in common.

A full peer on the bus, as a real device would be: a canopen ``LocalNode`` serving the device's
EDS (SDO server), plus

- TPDO1, sent on change (after the inhibit time 0x1800 sub3) and at least every event timer (sub5),
  built from the mapping 0x1A00 as the device stores it;
- EMCY and the error register / history (0x1001, 0x1003);
- the consumer heartbeat (0x1016 sub1): the device's own watch on the master.

The profile behaviour lives in the subclasses (:mod:`.height_module`, :mod:`.vacuum_io`). Frames
go out through the :class:`~.virtual_fixture.VirtualFixture` that owns the device: it is the bus
harness (one network, the "bus gone" mute, the heartbeat subscriptions, the physics thread).
"""
from __future__ import annotations

import struct
from typing import TYPE_CHECKING, Optional

import canopen
from canopen.sdo import SdoAbortedError

if TYPE_CHECKING:                                   # the harness imports the devices, not back
    from .virtual_fixture import VirtualFixture

__all__ = ["VirtualDevice", "EMCY_HEARTBEAT", "ABORT_VALUE_RANGE"]

EMCY_HEARTBEAT = 0x8130                             # the consumed (master) heartbeat was lost
ABORT_VALUE_RANGE = 0x06090030                      # SDO abort: value range of parameter exceeded


class VirtualDevice:
    """Common part of one simulated CANopen device: its LocalNode, TPDO1 and heartbeat watch."""

    def __init__(self, sim: "VirtualFixture", node: canopen.LocalNode):
        self.sim = sim
        self.node = node
        self.last_tpdo: Optional[bytes] = None
        self.last_tpdo_s = 0.0
        self.master_hb_s: Optional[float] = None
        self.master_lost = False
        self.consumer: Optional[tuple[int, float]] = None     # (producer node id, timeout s)
        self.error_register = 0
        self.history: list[int] = []

    # -- object access helpers
    def _stored(self, index: int, subindex: int = 0) -> int:
        """Value as last written (or the EDS default), without read callbacks."""
        obj = self.node._find_object(index, subindex)
        try:
            return obj.decode_raw(self.node.data_store[index][subindex])
        except KeyError:
            return obj.value if obj.value is not None else (obj.default or 0)

    # -- TPDO1: on change (after the inhibit time) and at least every event timer
    def tpdo_payload(self) -> Optional[tuple[int, bytes, float, float]]:
        cob = self._stored(0x1800, 1)
        if cob & 0x80000000:
            return None
        inhibit_s = self._stored(0x1800, 3) * 1e-4
        event_s = self._stored(0x1800, 5) * 1e-3
        data = bytearray()
        for sub in range(1, self._stored(0x1A00, 0) + 1):
            entry = self._stored(0x1A00, sub)
            index, subindex, bits = entry >> 16, (entry >> 8) & 0xFF, entry & 0xFF
            raw = self.node.get_data(index, subindex)
            data += raw[: bits // 8]
        return cob & 0x7FF, bytes(data[:8]), inhibit_s, event_s

    def send_tpdo(self, now: float, changed_only: bool = False) -> None:
        if self.sim._muted or self.node.nmt.state != "OPERATIONAL":
            return
        spec = self.tpdo_payload()
        if spec is None:
            return
        cob, data, inhibit_s, event_s = spec
        since = now - self.last_tpdo_s
        changed = data != self.last_tpdo
        due = (changed and since >= inhibit_s) or (not changed_only and event_s > 0 and since >= event_s)
        if due:
            self.last_tpdo, self.last_tpdo_s = data, now
            self.sim._send(cob, data)

    # -- EMCY and error history (0x1001, 0x1003)
    def emergency(self, code: int, register_bits: int = 0x01) -> None:
        self.error_register |= register_bits
        if code:
            self.history.insert(0, code)
            del self.history[4:]
        if not self.sim._muted:
            self.sim._send(0x80 + self.node.id, struct.pack("<HB5s", code, self.error_register, b""))

    def clear_errors(self) -> None:
        self.error_register = 0
        if not self.sim._muted:
            self.sim._send(0x80 + self.node.id, struct.pack("<HB5s", 0, 0, b""))

    # -- consumer heartbeat (0x1016 sub1: producer id in bits 16..23, time in ms in bits 0..15)
    def configure_consumer(self, value: int) -> None:
        producer, ms = (value >> 16) & 0x7F, value & 0xFFFF
        self.consumer = (producer, ms / 1000.0) if producer and ms else None
        self.master_hb_s, self.master_lost = None, False
        if self.consumer:
            self.sim._watch_heartbeat(producer)

    def check_master(self, now: float) -> bool:
        """True once, when the consumed heartbeat has just been lost."""
        if not self.consumer or self.master_hb_s is None or self.master_lost or not self.sim.judging:
            return False
        if now - self.master_hb_s > self.consumer[1]:
            self.master_lost = True
            return True
        return False

    def read_common(self, index: int, subindex: int) -> Optional[int]:
        if index == 0x1001:
            return self.error_register
        if index == 0x1003:
            if subindex == 0:
                return len(self.history)
            return self.history[subindex - 1] if subindex <= len(self.history) else 0
        return None

    def write_common(self, index: int, subindex: int, value: int) -> None:
        if index == 0x1003 and subindex == 0:
            if value != 0:
                raise SdoAbortedError(ABORT_VALUE_RANGE)
            self.history.clear()
        elif index == 0x1016 and subindex == 1:
            self.configure_consumer(value)
