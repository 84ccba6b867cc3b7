"""VirtualHeightModule: one height module as a CiA 402 drive, profile-position and homing modes.

The CiA 402 state machine (controlword 0x6040 -> statusword 0x6041), a trapezoidal profile from
0x6081/0x6083/0x6084 (:func:`profile_step`), quick stop on 0x6085 (:func:`stop_step`), homing on
the lower limit switch (method 17) or at the current position (35, 37), software limits 0x607D
(SDO abort), the following-error window 0x6065/0x6066 (EMCY 0x8611), and the reaction to a lost
master heartbeat per 0x6007. Positions are counts (``modules.counts_per_m``).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Optional

import canopen
from canopen.sdo import SdoAbortedError

from ..config import HandSection
from .device import ABORT_VALUE_RANGE, EMCY_HEARTBEAT, VirtualDevice

if TYPE_CHECKING:
    from .virtual_fixture import VirtualFixture

__all__ = ["VirtualHeightModule", "profile_step", "stop_step", "MODE_PP", "MODE_HOMING"]

# CiA 402 states (names as canopen.profiles.p402 spells them)
NRTSO, SOD, RTSO, SO, OE, QSA, FRA, FAULT = (
    "NOT READY TO SWITCH ON", "SWITCH ON DISABLED", "READY TO SWITCH ON", "SWITCHED ON",
    "OPERATION ENABLED", "QUICK STOP ACTIVE", "FAULT REACTION ACTIVE", "FAULT")
_STATE_BITS = {NRTSO: 0x00, SOD: 0x40, RTSO: 0x21, SO: 0x23, OE: 0x27, QSA: 0x07, FRA: 0x0F, FAULT: 0x08}
MODE_PP, MODE_HOMING = 1, 6
EMCY_FOLLOWING_ERROR = 0x8611
ABORT_TOO_HIGH, ABORT_TOO_LOW = 0x06090031, 0x06090032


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


class VirtualHeightModule(VirtualDevice):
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
