"""VirtualFixture: the fixture's CANopen devices as real peers on a python-can bus.

Three height modules (CiA 402 drives, profile-position and homing modes) and one vacuum I/O
node (CiA 401 style) are served by canopen ``LocalNode``s loading the *same* EDS files the master
uses. A physics thread moves the modules at finite speed (trapezoidal profile from 0x6081/0x6083/
0x6084, quick stop on 0x6085), builds vacuum only where a hand is sealed against the object, and
sends each device's TPDO1 on change and at least every event timer. Heartbeats (0x1017) and the
devices' own watch on the master's heartbeat (0x1016) run as on real devices: a drive that loses
the master reacts per 0x6007 (default quick stop), the vacuum I/O keeps its valves (0x6206 = 0).

Embedding (the cell twin does this in its own process)::

    sim = VirtualFixture(load_config())
    sim.start(BusConfig("udp_multicast", "239.74.163.2"))
    sim.set_sealed(2, True)          # the twin's contact model says hand 2 touches the object
    sim.snapshot().hands[2].height_m # the module height to pose the twin's hand body
    sim.stop()

Sealing. ``set_sealed(hand_id, True|False)`` overrides; ``set_sealed(hand_id, None)`` returns the
hand to the default rule (``simulation.auto_seal``): a hand is sealed while its module has
accepted a position set-point since power-on, is not moving, and stands within the position
window (0x6067) of that set-point. With ``auto_seal: false`` and no override a hand never seals.

Fault injection (thread-safe): :meth:`inject_drive_fault`, :meth:`clear_drive_fault`,
:meth:`block_motion` (following error), :meth:`stop_heartbeat` / :meth:`resume_heartbeat`,
:meth:`vacuum_leak`, :meth:`valve_fails_open`, :meth:`power_cycle`, :meth:`bus_gone` / :meth:`bus_restore`. The same injections are reachable
over the bus from another process through the simulator's own *control node* (an extra
``LocalNode``, id ``simulation.control_node_id``, objects 0x2000..0x2030; see
:mod:`balloon_hand_io.sim.control_client`). The control node is not part of the fixture: it
sends no heartbeat and stays on the bus when the fixture's devices are "gone".
"""
from __future__ import annotations

import logging
import math
import struct
import threading
import time
from dataclasses import dataclass
from typing import Callable, Optional

import canopen
from canopen import objectdictionary as od
from canopen.sdo import SdoAbortedError

from cell_common.timing import StallGuard, arrival_monotonic

from ..canopen_devices import HEIGHT_MODULE_EDS, NOTIFIER_CYCLE_S, VACUUM_IO_EDS, Valve, valve_from_bits
from ..config import BusConfig, FixtureConfig, HandSection

__all__ = ["VirtualFixture", "SimHand", "SimSnapshot", "control_dictionary", "CONTROL_OBJECTS",
           "SEAL_AUTO", "SEAL_SEALED", "SEAL_OPEN", "BUS_GONE_FOREVER"]

log = logging.getLogger(__name__)

# CiA 402 states (names as canopen.profiles.p402 spells them)
NRTSO, SOD, RTSO, SO, OE, QSA, FRA, FAULT = (
    "NOT READY TO SWITCH ON", "SWITCH ON DISABLED", "READY TO SWITCH ON", "SWITCHED ON",
    "OPERATION ENABLED", "QUICK STOP ACTIVE", "FAULT REACTION ACTIVE", "FAULT")
_STATE_BITS = {NRTSO: 0x00, SOD: 0x40, RTSO: 0x21, SO: 0x23, OE: 0x27, QSA: 0x07, FRA: 0x0F, FAULT: 0x08}
MODE_PP, MODE_HOMING = 1, 6
EMCY_FOLLOWING_ERROR, EMCY_HEARTBEAT = 0x8611, 0x8130
ABORT_VALUE_RANGE, ABORT_TOO_HIGH, ABORT_TOO_LOW = 0x06090030, 0x06090031, 0x06090032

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


@dataclass(frozen=True)
class SimHand:
    """What the simulated devices physically do at one hand (for the twin and for tests)."""

    hand_id: int
    height_m: float             # module height as the drive counts it [m] (after homing: above the switch + home offset)
    carriage_height_m: float    # carriage height above the lower limit switch [m]
    target_height_m: float      # last accepted set-point [m]
    moving: bool
    drive_state: str            # CiA 402 state name
    drive_error_code: int       # 0x603F
    homed: bool
    valve: Valve
    pressure_pa: float          # gauge, negative = vacuum
    sealed: bool
    valve_failed_open: bool = False   # injected: the valve vents whatever the outputs say


@dataclass(frozen=True)
class SimSnapshot:
    hands: dict[int, SimHand]
    bus_up: bool
    heartbeats: dict[int, bool]     # node id -> heartbeat enabled
    time_s: float                   # time.monotonic() of the snapshot


def _sign(x: float) -> float:
    return 1.0 if x > 0 else -1.0 if x < 0 else 0.0


def profile_step(demand: float, vel: float, target: float, vmax: float, acc: float, dec: float,
                 dt: float) -> tuple[float, float, bool]:
    """One step of a trapezoidal move toward ``target`` (any consistent units). Returns
    (demand, velocity, arrived). Position is integrated exactly for the piecewise-constant
    acceleration of each phase (ramp up, cruise, braking curve v = sqrt(2 dec d))."""
    dist = target - demand
    direction = _sign(dist)
    if direction == 0.0 and abs(vel) <= dec * dt:
        return target, 0.0, True
    speed = vel * direction                                  # > 0 toward the target
    v_brake = math.sqrt(2.0 * dec * abs(dist))               # fastest speed that still stops at target
    if speed < 0.0:                                          # moving away: brake first
        new_speed = min(0.0, speed + dec * dt)
    elif speed >= v_brake - dec * dt * 1e-9:                 # on the braking curve: constant deceleration
        if v_brake <= dec * dt:
            return target, 0.0, True
        speed, new_speed = v_brake, v_brake - dec * dt
    else:                                                    # ramp up toward the profile velocity
        new_speed = min(vmax, speed + acc * dt)
        # switch to braking within the step where the ramp meets the braking curve
        if new_speed > v_brake:
            new_speed = max(speed, v_brake - dec * dt)
    step = 0.5 * (speed + new_speed) * dt                    # trapezoidal: exact for constant acceleration
    if step >= abs(dist):
        return target, 0.0, True
    return demand + direction * step, direction * new_speed, False


def stop_step(demand: float, vel: float, dec: float, dt: float) -> tuple[float, float]:
    """One step of braking to standstill with deceleration ``dec``."""
    new_vel = vel - _sign(vel) * min(abs(vel), dec * dt)
    return demand + 0.5 * (vel + new_vel) * dt, new_vel


class _Device:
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


class _Drive(_Device):
    """One height module: CiA 402 state machine, profile position, homing, following error."""

    def __init__(self, sim: "VirtualFixture", node: canopen.LocalNode, hand: HandSection):
        super().__init__(sim, node)
        self.hand_id = hand.id
        cfg = sim.config
        self.counts_per_m = cfg.modules.counts_per_m
        self.state = SOD
        self.cw = 0
        self.mode = 0
        self.pos = 0.0                   # actual position [counts] (power-on counter starts at 0)
        self.demand = 0.0
        self.vel = 0.0                   # [counts/s]
        self.target = 0                  # accepted set-point [counts]
        self.target_set = False          # a PP set-point was accepted since power-on
        self.moving = False
        self.ack = False
        self.homing = "idle"             # idle | running | error
        self.homed = False
        self.switch_pos = -cfg.simulation.initial_height_m * self.counts_per_m
        self.fault_code = 0
        self.persistent = False
        self.persistent_next = False
        self.blocked = False
        self.ferr_since: Optional[float] = None
        self.window_since: Optional[float] = None

    # -- statusword
    def target_reached(self) -> bool:
        window = self._stored(0x6067)
        if self.mode == MODE_PP:
            if self.cw & 0x100:                      # halt: reached = standing still
                return self.vel == 0.0
            return (not self.moving) and abs(self.pos - self.target) <= window
        return not self.moving

    def statusword(self) -> int:
        sw = _STATE_BITS[self.state] | 0x0200                  # remote
        if self.state in (RTSO, SO, OE, QSA):
            sw |= 0x10                                          # voltage enabled
        if self.mode == MODE_HOMING:
            if self.homing == "running":
                pass                                            # 000: in progress
            elif self.homing == "error":
                sw |= 0x2000 | (0x400 if self.vel == 0.0 else 0)
            elif self.homed:
                sw |= 0x1400                                    # attained, target reached
            else:
                sw |= 0x0400                                    # not started / interrupted
        else:
            if self.target_reached():
                sw |= 0x0400
            if self.ack:
                sw |= 0x1000
            if self.ferr_since is not None:
                sw |= 0x2000
        return sw

    def read(self, index: int, subindex: int, **_) -> Optional[int]:
        if index == 0x6041:
            return self.statusword()
        if index == 0x6064:
            return int(round(self.pos))
        if index == 0x6062:
            return int(round(self.demand))
        if index == 0x6061:
            return self.mode
        if index == 0x60F4:
            return int(round(self.demand - self.pos))
        if index == 0x603F:
            return self.fault_code
        return self.read_common(index, subindex)

    # -- writes (SDO server thread)
    def write(self, index: int, subindex: int, od, data: bytes, **_) -> None:
        value = od.decode_raw(data)
        if index == 0x607A:
            lo, hi = self._stored(0x607D, 1), self._stored(0x607D, 2)
            if lo < hi and not self.cw & 0x40:          # limits active, absolute target
                if value > hi:
                    raise SdoAbortedError(ABORT_TOO_HIGH)
                if value < lo:
                    raise SdoAbortedError(ABORT_TOO_LOW)
        elif index == 0x6098 and value not in (17, 35, 37):
            raise SdoAbortedError(ABORT_VALUE_RANGE)
        elif index == 0x6060:
            if value not in (0, MODE_PP, MODE_HOMING):
                raise SdoAbortedError(ABORT_VALUE_RANGE)
            if value != self.mode:
                self._stop_motion(keep_power=True)
                if self.homing == "running":
                    self.homing = "idle"
            self.mode = value
        elif index == 0x6040:
            self._controlword(value)
        else:
            self.write_common(index, subindex, value)
        self.sim._after_write(self)

    def _stop_motion(self, keep_power: bool) -> None:
        self.moving = False
        if not keep_power:
            self.vel = 0.0
            self.demand = self.pos

    def _enter(self, state: str) -> None:
        if state == OE and self.state != OE:
            self.demand, self.vel, self.moving = self.pos, 0.0, False
            self.target = int(round(self.pos))
        if state not in (OE, QSA):
            self._stop_motion(keep_power=False)
            if self.homing == "running":
                self.homing = "idle"
        self.state = state

    def _controlword(self, cw: int) -> None:
        prev, self.cw = self.cw, cw
        if self.state in (FAULT, FRA):
            if cw & 0x80 and not prev & 0x80:
                if self.persistent:
                    self.emergency(self.fault_code)      # the cause is still there
                    return
                self.fault_code = 0
                self.clear_errors()
                self.state = SOD
            return
        if cw & 0x80:
            return
        low = cw & 0x0F
        if not low & 0x02:
            command = "disable_voltage"
        elif low & 0x06 == 0x02:
            command = "quick_stop"
        elif low & 0x07 == 0x06:
            command = "shutdown"
        elif low == 0x07:
            command = "switch_on"
        else:
            command = "enable_operation"
        table = {
            SOD: {"shutdown": RTSO},
            RTSO: {"switch_on": SO, "enable_operation": OE, "disable_voltage": SOD, "quick_stop": SOD},
            SO: {"enable_operation": OE, "shutdown": RTSO, "disable_voltage": SOD, "quick_stop": SOD},
            OE: {"switch_on": SO, "shutdown": RTSO, "disable_voltage": SOD, "quick_stop": QSA},
            QSA: {"enable_operation": OE, "disable_voltage": SOD},
        }
        new = table.get(self.state, {}).get(command)
        if new is not None and new != self.state:
            if new == QSA:
                self.moving = False
            self._enter(new)
        if self.state != OE:
            return
        rising, falling = cw & 0x10 and not prev & 0x10, prev & 0x10 and not cw & 0x10
        if self.mode == MODE_PP:
            if rising:
                value = self._stored(0x607A)
                self.target = int(self.target + value) if cw & 0x40 else int(value)
                self.target_set = True
                self.moving = True
                self.ack = True
                self.window_since = None
            elif falling:
                self.ack = False
        elif self.mode == MODE_HOMING:
            if rising:
                self._start_homing()
            elif falling and self.homing == "running":
                self.homing = "idle"
                self.vel = 0.0

    def _start_homing(self) -> None:
        method = self._stored(0x6098)
        offset = self._stored(0x607C)
        if method in (35, 37):
            self._homed_at(offset)
        elif method == 17:
            if self.pos <= self.switch_pos:
                self._homed_at(offset)
            else:
                self.homing = "running"
        else:
            self.homing = "error"

    def _homed_at(self, offset: int) -> None:
        shift = offset - self.pos                   # the counter is re-zeroed; the switch moves with it
        self.pos += shift
        self.demand = self.pos
        self.switch_pos += shift
        self.vel = 0.0
        self.homing = "idle"
        self.homed = True

    def fault(self, code: int, persistent: bool = False) -> None:
        self.fault_code = code
        self.persistent = persistent
        register = 0x01 | {0x2: 0x02, 0x3: 0x04, 0x4: 0x08, 0x8: 0x10}.get(code >> 12, 0)
        self._enter(FAULT)
        self.ack = False
        self.ferr_since = None
        self.emergency(code, register)

    # -- physics
    def step(self, now: float, dt: float) -> None:
        if self.check_master(now):
            self.emergency(EMCY_HEARTBEAT, 0x11)
            reaction = self._stored(0x6007)
            if reaction == 1 and self.state not in (FAULT, FRA):
                self.fault(EMCY_HEARTBEAT)
            elif reaction == 2 and self.state in (RTSO, SO, OE, QSA):
                self._enter(SOD)
            elif reaction == 3 and self.state == OE:
                self._enter(QSA)
        vmax, acc, dec = self._stored(0x6081), self._stored(0x6083), self._stored(0x6084)
        if self.state == OE and self.mode == MODE_PP:
            if self.cw & 0x100:
                self.demand, self.vel = stop_step(self.demand, self.vel, dec, dt)
            elif self.moving:
                self.demand, self.vel, arrived = profile_step(
                    self.demand, self.vel, float(self.target), float(vmax), float(acc), float(dec), dt)
                if arrived:
                    self.moving = False
        elif self.state == OE and self.mode == MODE_HOMING and self.homing == "running":
            speed = float(self._stored(0x6099, 1))
            self.vel = max(-speed, self.vel - self._stored(0x609A) * dt)
            self.demand += self.vel * dt
            if self.demand <= self.switch_pos:
                self.demand = self.switch_pos
                self.pos = self.switch_pos
                self._homed_at(self._stored(0x607C))
        elif self.state == QSA:
            self.demand, self.vel = stop_step(self.demand, self.vel, float(self._stored(0x6085)), dt)
        else:
            self.vel = 0.0
        if not self.blocked:
            self.pos = self.demand
        if self.state == OE:
            window = self._stored(0x6065)
            if abs(self.demand - self.pos) > window:
                self.ferr_since = self.ferr_since if self.ferr_since is not None else now
                if now - self.ferr_since >= self._stored(0x6066) * 1e-3:
                    self.fault(EMCY_FOLLOWING_ERROR)
            else:
                self.ferr_since = None

    def in_window(self) -> bool:
        return self.target_set and not self.moving and abs(self.pos - self.target) <= self._stored(0x6067)

    def snapshot_parts(self) -> dict:
        cpm = self.counts_per_m
        return dict(height_m=self.pos / cpm, carriage_height_m=(self.pos - self.switch_pos) / cpm,
                    target_height_m=self.target / cpm, moving=self.moving or self.vel != 0.0,
                    drive_state=self.state, drive_error_code=self.fault_code, homed=self.homed)


class _VacuumIo(_Device):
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


class VirtualFixture:
    """The simulated fixture devices on one python-can bus. Embeddable: start()/stop().

    Args:
        config: the fixture's parameter file (node ids, scaling, physics constants).
        control_node_id: node id of the simulator's control node (sim-only fault injection
            over the bus); ``None`` disables it.
    """

    def __init__(self, config: FixtureConfig, control_node_id: Optional[int] = 100):
        self.config = config
        self.control_node_id = control_node_id
        self._lock = threading.RLock()
        self._network: Optional[canopen.Network] = None
        self._drives: dict[int, _Drive] = {}
        self._io: Optional[_VacuumIo] = None
        self._devices: dict[int, _Device] = {}
        self._seal_override: dict[int, Optional[bool]] = {h.id: None for h in config.hands}
        self._hb_enabled: dict[int, bool] = {}
        self._watched: set[int] = set()
        self._muted = False
        self._restore_at: Optional[float] = None
        self._thread: Optional[threading.Thread] = None
        self._stop = threading.Event()
        self._on_step: list[Callable[[SimSnapshot], None]] = []
        # the devices' master-heartbeat check runs in this process's physics thread: when that
        # thread was not scheduled, the master's queued heartbeats are not processed yet either
        self._stall_guard = StallGuard(config.watchdog.stall_s, config.watchdog.stall_settle_s)
        self.judging = True
        ids = [h.drive_node_id for h in config.hands] + [config.vacuum.node_id, config.bus.master_node_id]
        if control_node_id is not None and control_node_id in ids:
            raise ValueError(f"control_node_id {control_node_id} collides with a fixture node id")

    # ------------------------------------------------------------------ life cycle
    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    @property
    def node_ids(self) -> dict[str, int]:
        """Node ids by role: ``hand1``.. and ``vacuum_io``."""
        ids = {f"hand{h.id}": h.drive_node_id for h in self.config.hands}
        ids["vacuum_io"] = self.config.vacuum.node_id
        return ids

    def start(self, bus: BusConfig | None = None) -> "VirtualFixture":
        """Open the bus, boot the devices (boot-up message, heartbeat, PRE-OPERATIONAL) and run physics."""
        if self.running:
            raise RuntimeError("VirtualFixture already started")
        bus = bus or BusConfig()
        if bus.interface == "socketcan":
            raise ValueError("VirtualFixture runs on 'virtual' or 'udp_multicast', not on real hardware")
        network = canopen.Network()
        network.NOTIFIER_CYCLE = NOTIFIER_CYCLE_S
        network.connect(**bus.python_can_kwargs())
        self._network = network
        with self._lock:
            for hand in self.config.hands:
                node = canopen.LocalNode(hand.drive_node_id, str(HEIGHT_MODULE_EDS))
                drive = _Drive(self, node, hand)
                self._attach(node, drive)
                self._drives[hand.id] = drive
            node = canopen.LocalNode(self.config.vacuum.node_id, str(VACUUM_IO_EDS))
            self._io = _VacuumIo(self, node)
            self._attach(node, self._io)
            if self.control_node_id is not None:
                control = canopen.LocalNode(self.control_node_id, control_dictionary())
                network.add_node(control)
                control.add_read_callback(self._control_read)
                control.add_write_callback(self._control_write)
            for device in self._devices.values():
                device.node.nmt.send_command(0x81)      # -> INITIALISING: boot-up message
                device.node.nmt.send_command(0x80)      # -> PRE-OPERATIONAL: heartbeat starts
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="virtual-fixture", daemon=True)
        self._thread.start()
        log.info("VirtualFixture up on %s %s: nodes %s", bus.interface, bus.channel, self.node_ids)
        return self

    def stop(self) -> None:
        """Stop physics and heartbeats and leave the bus."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
            self._thread = None
        with self._lock:
            for device in self._devices.values():
                device.node.nmt.stop_heartbeat()
            network, self._network = self._network, None
            self._devices.clear()
            self._drives.clear()
            self._io = None
            self._watched.clear()
        if network is not None:
            network.disconnect()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()

    def _attach(self, node: canopen.LocalNode, device: _Device) -> None:
        assert self._network is not None
        self._network.add_node(node)
        # wrap the SDO server so that a "gone" device ignores requests
        self._network.unsubscribe(node.sdo.rx_cobid, node.sdo.on_request)
        original = node.sdo.on_request

        def on_request(can_id, data, timestamp, _orig=original):
            if not self._muted:
                with self._lock:
                    _orig(can_id, data, timestamp)

        self._network.subscribe(node.sdo.rx_cobid, on_request)
        node.add_read_callback(device.read)
        node.add_write_callback(device.write)
        self._devices[node.id] = device
        self._hb_enabled[node.id] = True

    # ------------------------------------------------------------------ bus plumbing
    def _send(self, can_id: int, data: bytes) -> None:
        network = self._network
        if network is None or network.bus is None:
            return
        try:
            network.send_message(can_id, data)
        except Exception as exc:                        # the bus itself went away
            log.warning("VirtualFixture: send 0x%03X failed: %s", can_id, exc)

    def _watch_heartbeat(self, producer: int) -> None:
        if producer in self._watched or self._network is None:
            return
        self._watched.add(producer)

        def on_heartbeat(can_id, data, timestamp):
            if self._muted:
                return
            now = arrival_monotonic(timestamp)
            with self._lock:
                for device in self._devices.values():
                    if device.consumer and device.consumer[0] == producer:
                        device.master_hb_s = now
                        device.master_lost = False

        self._network.subscribe(0x700 + producer, on_heartbeat)

    def _after_write(self, device: _Device) -> None:
        """After an SDO write: heartbeat switch-offs stay off; status changes go out at once."""
        if not self._hb_enabled.get(device.node.id, True) or self._muted:
            device.node.nmt.stop_heartbeat()
        device.send_tpdo(time.monotonic(), changed_only=True)

    # ------------------------------------------------------------------ physics loop
    def _run(self) -> None:
        period = 1.0 / self.config.simulation.physics_rate_hz
        last = time.monotonic()
        next_tick = last
        while not self._stop.is_set():
            next_tick += period
            delay = next_tick - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            else:
                next_tick = time.monotonic()
            now = time.monotonic()
            dt, last = now - last, now
            self.judging = self._stall_guard.may_judge(now)
            with self._lock:
                if self._restore_at is not None and now >= self._restore_at:
                    self._restore_locked()
                for device in self._devices.values():
                    device.step(now, dt)
                for device in self._devices.values():
                    device.send_tpdo(now)
                listeners = list(self._on_step)
                snap = self._snapshot_locked(now) if listeners else None
            for listener in listeners:
                try:
                    listener(snap)
                except Exception:                       # a twin callback must not kill physics
                    log.exception("VirtualFixture step listener failed")

    def add_step_listener(self, callback: Callable[[SimSnapshot], None]) -> None:
        """Call ``callback(snapshot)`` after every physics step (from the physics thread)."""
        with self._lock:
            self._on_step.append(callback)

    # ------------------------------------------------------------------ state for the twin
    def _sealed_locked(self, hand_id: int) -> bool:
        override = self._seal_override.get(hand_id)
        if override is not None:
            return override
        drive = self._drives.get(hand_id)
        return bool(self.config.simulation.auto_seal and drive is not None and drive.in_window())

    def _snapshot_locked(self, now: float) -> SimSnapshot:
        hands = {}
        for hand_id, drive in self._drives.items():
            assert self._io is not None
            hands[hand_id] = SimHand(hand_id=hand_id, valve=self._io.valve(hand_id),
                                     pressure_pa=self._io.pressure[hand_id],
                                     sealed=self._sealed_locked(hand_id),
                                     valve_failed_open=self._io.failed_open[hand_id], **drive.snapshot_parts())
        return SimSnapshot(hands=hands, bus_up=not self._muted, heartbeats=dict(self._hb_enabled),
                           time_s=now)

    def snapshot(self) -> SimSnapshot:
        """Thread-safe picture of every hand (heights, valves, pressures, sealing, drive states)."""
        with self._lock:
            return self._snapshot_locked(time.monotonic())

    def hand(self, hand_id: int) -> SimHand:
        return self.snapshot().hands[hand_id]

    # ------------------------------------------------------------------ twin inputs
    def set_sealed(self, hand_id: int, sealed: Optional[bool]) -> None:
        """Thread-safe: the twin says whether hand ``hand_id`` is sealed against the object;
        ``None`` returns to the default rule (see module docstring)."""
        self._check_hand(hand_id)
        with self._lock:
            self._seal_override[hand_id] = None if sealed is None else bool(sealed)

    # ------------------------------------------------------------------ fault injection
    def inject_drive_fault(self, hand_id: int, code: int = 0x2310, persistent: bool = False) -> None:
        """Put hand ``hand_id``'s drive into FAULT with EMCY/0x603F ``code``. A persistent cause
        survives fault resets until :meth:`clear_drive_fault`."""
        self._check_hand(hand_id)
        if not 0 < code <= 0xFFFF:
            raise ValueError(f"EMCY code must be 1..0xFFFF, got {code}")
        with self._lock:
            self._drives[hand_id].fault(code, persistent)
            self._drives[hand_id].send_tpdo(time.monotonic(), changed_only=True)

    def clear_drive_fault(self, hand_id: int) -> None:
        """Remove a persistent fault cause; the drive stays in FAULT until the master resets it."""
        self._check_hand(hand_id)
        with self._lock:
            self._drives[hand_id].persistent = False

    def block_motion(self, hand_id: int, blocked: bool = True) -> None:
        """Mechanically block the module: the actual position stops following the demand, so the
        drive runs into its following-error window (0x6065/0x6066) and faults with 0x8611."""
        self._check_hand(hand_id)
        with self._lock:
            self._drives[hand_id].blocked = bool(blocked)

    def stop_heartbeat(self, node_id: int) -> None:
        """Stop node ``node_id``'s heartbeat producer (the device keeps working otherwise)."""
        with self._lock:
            device = self._device(node_id)
            self._hb_enabled[node_id] = False
            device.node.nmt.stop_heartbeat()

    def resume_heartbeat(self, node_id: int) -> None:
        with self._lock:
            device = self._device(node_id)
            self._hb_enabled[node_id] = True
            if not self._muted:
                device.node.nmt.start_heartbeat(device._stored(0x1017))

    def vacuum_leak(self, hand_id: int, rate_pa_s: float) -> None:
        """Add a leak at hand ``hand_id``: the gauge pressure rises toward 0 at ``rate_pa_s`` [Pa/s]
        on top of the ejector dynamics (0 removes it). Vacuum is lost when the rate exceeds about
        (|supply| - loss threshold) / evacuation time constant, i.e. 460 kPa/s with the defaults."""
        self._check_hand(hand_id)
        if rate_pa_s < 0:
            raise ValueError(f"leak rate must be >= 0 Pa/s, got {rate_pa_s}")
        with self._lock:
            assert self._io is not None
            self._io.leak[hand_id] = float(rate_pa_s)

    def valve_fails_open(self, hand_id: int, failed: bool = True) -> None:
        """Hand ``hand_id``'s valve fails open: the line vents (pressure toward 0) whatever the
        commanded outputs are, and the I/O keeps reporting the commanded outputs. ``False``
        repairs it. While the fixture holds with that hand this must end in ``vacuum_lost``."""
        self._check_hand(hand_id)
        with self._lock:
            assert self._io is not None
            self._io._integrate(time.monotonic())       # the old state acted until now
            self._io.failed_open[hand_id] = bool(failed)

    def power_cycle(self, hand_id: int) -> None:
        """Hand ``hand_id``'s height module loses power and boots again: its object dictionary is
        back to the EDS values, the position counter restarts at 0 where the carriage stands (not
        homed), the drive is in SWITCH ON DISABLED, and it sends a boot-up message and its EDS
        heartbeat. The master must see the reboot and re-commission the drive."""
        self._check_hand(hand_id)
        with self._lock:
            old = self._drives[hand_id]
            node = old.node
            node.nmt.stop_heartbeat()
            node.data_store.clear()
            new = _Drive(self, node, next(h for h in self.config.hands if h.id == hand_id))
            new.switch_pos = old.switch_pos - old.pos           # the carriage did not move
            node._read_callbacks[node._read_callbacks.index(old.read)] = new.read
            node._write_callbacks[node._write_callbacks.index(old.write)] = new.write
            self._drives[hand_id] = self._devices[node.id] = new
            if not self._muted:
                node.nmt.send_command(0x81)                     # boot-up message
                node.nmt.send_command(0x80)                     # PRE-OPERATIONAL, heartbeat
                if not self._hb_enabled.get(node.id, True):
                    node.nmt.stop_heartbeat()

    def bus_gone(self, duration_s: Optional[float] = None) -> None:
        """All fixture devices drop off the bus (no frames in or out; physics goes on), for
        ``duration_s`` seconds or until :meth:`bus_restore`."""
        with self._lock:
            self._muted = True
            self._restore_at = None if duration_s is None else time.monotonic() + duration_s
            for device in self._devices.values():
                device.node.nmt.stop_heartbeat()

    def bus_restore(self) -> None:
        with self._lock:
            self._restore_locked()

    def _restore_locked(self) -> None:
        self._restore_at = None
        if not self._muted:
            return
        self._muted = False
        for node_id, device in self._devices.items():
            if self._hb_enabled.get(node_id, True):
                device.node.nmt.start_heartbeat(device._stored(0x1017))

    def _check_hand(self, hand_id: int) -> None:
        if hand_id not in self._seal_override:
            raise KeyError(f"no hand {hand_id} (hands: {sorted(self._seal_override)})")
        if self._network is None:
            raise RuntimeError("VirtualFixture is not started")

    def _device(self, node_id: int) -> _Device:
        if node_id not in self._devices:
            raise KeyError(f"no simulated device with node id {node_id} (nodes: {sorted(self._devices)})")
        return self._devices[node_id]

    # ------------------------------------------------------------------ control node
    def _control_read(self, index: int, subindex: int, **_) -> Optional[int]:
        with self._lock:
            if index == 0x2010 and subindex:
                return int(self._hb_enabled.get(subindex, False))
            if subindex and subindex in self._drives:
                drive = self._drives[subindex]
                if index == 0x2000:
                    return drive.fault_code
                if index == 0x2001:
                    return int(drive.persistent_next)
                if index == 0x2002:
                    return int(drive.blocked)
                if index == 0x2020 and self._io:
                    return int(self._io.leak[subindex])
                if index == 0x2021:
                    override = self._seal_override[subindex]
                    return SEAL_AUTO if override is None else SEAL_SEALED if override else SEAL_OPEN
                if index == 0x2022 and self._io:
                    return int(self._io.failed_open[subindex])
                if index == 0x2023:
                    return 0
            if index == 0x2030:
                return BUS_GONE_FOREVER if self._muted else 0
        return None

    def _control_write(self, index: int, subindex: int, od, data: bytes, **_) -> None:
        value = od.decode_raw(data)
        with self._lock:
            if index == 0x2030:
                if value == 0:
                    self._restore_locked()
                else:
                    # leave the bus just after this SDO answer has gone out
                    delay = 0.02
                    threading.Timer(delay, self.bus_gone,
                                    args=(None if value == BUS_GONE_FOREVER else value / 1000.0,)).start()
                return
            if index == 0x2010:
                if subindex not in self._devices:
                    raise SdoAbortedError(ABORT_VALUE_RANGE)
                (self.resume_heartbeat if value else self.stop_heartbeat)(subindex)
                return
            if subindex not in self._drives:
                raise SdoAbortedError(ABORT_VALUE_RANGE)
            if index == 0x2000:
                if value:
                    self.inject_drive_fault(subindex, value, self._drives[subindex].persistent_next)
                else:
                    self.clear_drive_fault(subindex)
            elif index == 0x2001:
                self._drives[subindex].persistent_next = bool(value)
            elif index == 0x2002:
                self.block_motion(subindex, bool(value))
            elif index == 0x2020:
                self.vacuum_leak(subindex, float(value))
            elif index == 0x2021:
                if value not in (SEAL_AUTO, SEAL_SEALED, SEAL_OPEN):
                    raise SdoAbortedError(ABORT_VALUE_RANGE)
                self.set_sealed(subindex, None if value == SEAL_AUTO else value == SEAL_SEALED)
            elif index == 0x2022:
                self.valve_fails_open(subindex, bool(value))
            elif index == 0x2023 and value:
                self.power_cycle(subindex)
