"""VirtualVacuumIo: the vacuum I/O node (CiA 401 style) and the pressure physics of the lines.

Valve outputs 0x6200 sub1 (two bits per hand channel: vacuum, blow-off), pressure inputs 0x6401
(signed counts), vacuum switches 0x6000 sub1 (against the thresholds 0x2100), and the error
reaction 0x6206/0x6207 when the master is lost (default: keep every valve). Each line's gauge
pressure follows a first-order lag toward the supply (sealed), the unsealed level, the blow-off
pressure or zero, integrated exactly between events; a leak and a valve that fails open are
injectable.
"""
from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Optional

import canopen
from canopen.sdo import SdoAbortedError

from ..canopen_devices import Valve, valve_from_bits
from .device import ABORT_VALUE_RANGE, EMCY_HEARTBEAT, VirtualDevice

if TYPE_CHECKING:
    from .virtual_fixture import VirtualFixture

__all__ = ["VirtualVacuumIo"]


class VirtualVacuumIo(VirtualDevice):
    """The vacuum I/O node: valve outputs, pressure inputs, vacuum switches, pressure physics."""

    def __init__(self, sim: "VirtualFixture", node: canopen.LocalNode):
        super().__init__(sim, node)
        self.outputs = 0
        self.pressure = {h.id: 0.0 for h in sim.config.hands}         # [Pa] gauge
        self.channel = {h.id: h.io_channel for h in sim.config.hands}
        self.leak = {h.id: 0.0 for h in sim.config.hands}             # [Pa/s]
        self.failed_open = {h.id: False for h in sim.config.hands}    # valve vents regardless
        self.t_last: Optional[float] = None                            # pressures are valid at this time

    def valve(self, hand_id: int) -> Valve:
        return valve_from_bits(self.outputs, self.channel[hand_id])

    def counts(self, hand_id: int) -> int:
        scale = self.sim.config.vacuum.pressure_pa_per_count
        return max(-32768, min(32767, int(round(self.pressure[hand_id] / scale))))

    def read(self, index: int, subindex: int, **_) -> Optional[int]:
        if index == 0x6401 and 1 <= subindex <= 3:
            for hand_id, ch in self.channel.items():
                if ch == subindex - 1:
                    return self.counts(hand_id)
            return 0
        if index == 0x6000 and subindex == 1:
            bits = 0
            for hand_id, ch in self.channel.items():
                if self.counts(hand_id) <= self._stored(0x2100, ch + 1):
                    bits |= 1 << ch
            return bits
        if index == 0x6200 and subindex == 1:
            return self.outputs
        return self.read_common(index, subindex)

    def write(self, index: int, subindex: int, od, data: bytes, **_) -> None:
        value = od.decode_raw(data)
        if index == 0x6200 and subindex == 1:
            for ch in range(4):
                if (value >> (2 * ch)) & 0x3 == 0x3:
                    raise SdoAbortedError(ABORT_VALUE_RANGE)
            self._integrate(time.monotonic())          # the old valve state acted until now
            self.outputs = value
        else:
            self.write_common(index, subindex, value)
        self.sim._after_write(self)

    def step(self, now: float, dt: float) -> None:
        if self.check_master(now):
            self.emergency(EMCY_HEARTBEAT, 0x11)
            mode, value = self._stored(0x6206, 1), self._stored(0x6207, 1)
            self._integrate(now)
            self.outputs = (self.outputs & ~mode) | (value & mode)
        self._integrate(now)

    def _integrate(self, now: float) -> None:
        """Advance the pressures from ``t_last`` to ``now`` (exact for the first-order lines)."""
        dt = 0.0 if self.t_last is None else max(0.0, now - self.t_last)
        self.t_last = now
        if dt == 0.0:
            return
        s = self.sim.config.simulation
        for hand_id in self.pressure:
            # a valve that fails open vents; the output byte (what TPDO1 reports) still says
            # what was commanded, as a real valve's coil output would
            valve = Valve.RELEASE if self.failed_open[hand_id] else self.valve(hand_id)
            sealed = self.sim._sealed_locked(hand_id)
            if valve == Valve.VACUUM:
                goal, tau = (s.supply_pressure_pa if sealed else s.unsealed_pressure_pa), s.evacuation_time_constant_s
            elif valve == Valve.BLOW_OFF:
                goal, tau = s.blow_off_pressure_pa, s.vent_time_constant_s
            else:
                goal, tau = 0.0, s.vent_time_constant_s
            p = self.pressure[hand_id]
            p += (goal - p) * (1.0 - math.exp(-dt / tau))
            if p < 0.0 and self.leak[hand_id] > 0.0:
                p = min(0.0, p + self.leak[hand_id] * dt)
            self.pressure[hand_id] = p
