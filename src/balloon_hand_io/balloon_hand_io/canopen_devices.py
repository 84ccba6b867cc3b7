"""Master side of the fixture's CANopen devices: the height modules and the vacuum I/O node.

Transport seam: a ``canopen.Network`` on a python-can bus (:func:`open_network`). Every
device is a canopen ``RemoteNode`` loading the package's EDS; the height modules use canopen's
CiA 402 profile (``BaseNode402``) for the state machine and homing.

Traffic (both devices): set-points and commissioning go by SDO, so every write is confirmed
and a refusal comes back as an abort code (:class:`~balloon_hand_io.errors.SdoAbortError`);
state comes back by TPDO1 (event-driven: on change, at least every event timer), which is what
``status()`` returns without touching the bus. Heartbeats (0x1017 producer, master's 0x1016
consumer in each device) and EMCY messages are tracked per device.

Units: the public API is SI (m, Pa); counts and Pa-per-count scaling come from the YAML file.
"""
from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path
from typing import Callable, Optional

import can
import canopen
from canopen.emcy import EmcyError
from canopen.objectdictionary import ODVariable
from canopen.profiles.p402 import BaseNode402
from canopen.sdo import SdoAbortedError, SdoCommunicationError

from cell_common.timing import arrival_monotonic

from .config import BusConfig, FixtureConfig
from .errors import (BalloonHandIoError, CanBusError, DriveFaultError, HeightLimitError, HomingError,
                     SdoAbortError, SdoTimeoutError)

__all__ = ["EDS_DIR", "HEIGHT_MODULE_EDS", "VACUUM_IO_EDS", "Valve", "valve_bits", "valve_from_bits",
           "open_network", "DriveStatus", "IoStatus", "HeightModule", "VacuumIO", "Device"]

log = logging.getLogger(__name__)

EDS_DIR = Path(__file__).resolve().with_name("eds")
HEIGHT_MODULE_EDS = EDS_DIR / "height_module.eds"
VACUUM_IO_EDS = EDS_DIR / "vacuum_io.eds"

# controlword (0x6040) values used in profile-position mode
CW_ENABLE = 0x000F
CW_CHANGE_IMMEDIATELY = 0x0020
CW_NEW_SETPOINT = 0x0010
CW_HALT = 0x0100
CW_QUICK_STOP = 0x0002
CW_FAULT_RESET = 0x0080
# statusword (0x6041) bits
SW_TARGET_REACHED = 1 << 10
SW_SETPOINT_ACK = 1 << 12        # profile position; homing attained in homing mode
SW_FOLLOWING_ERROR = 1 << 13     # profile position; homing error in homing mode
MODE_PP, MODE_HOMING = 1, 6
_STATES = (("FAULT REACTION ACTIVE", 0x4F, 0x0F), ("FAULT", 0x4F, 0x08),
           ("NOT READY TO SWITCH ON", 0x4F, 0x00), ("SWITCH ON DISABLED", 0x4F, 0x40),
           ("READY TO SWITCH ON", 0x6F, 0x21), ("SWITCHED ON", 0x6F, 0x23),
           ("OPERATION ENABLED", 0x6F, 0x27), ("QUICK STOP ACTIVE", 0x6F, 0x07))


def state_of(statusword: int) -> str:
    """CiA 402 state name of a statusword."""
    for name, mask, bits in _STATES:
        if statusword & mask == bits:
            return name
    return "UNKNOWN"


class Valve(IntEnum):
    """Valve state of one hand (values equal fixture_msgs HandCommand/HandState VALVE_*)."""

    VACUUM = 1      # ejector on: the hand sucks
    RELEASE = 2     # both off: vented to atmosphere
    BLOW_OFF = 3    # short positive pressure


def valve_bits(valve: Valve, channel: int) -> int:
    """The two output bits (0x6200 sub1) of ``valve`` on I/O ``channel``."""
    return {Valve.VACUUM: 0b01, Valve.BLOW_OFF: 0b10, Valve.RELEASE: 0b00}[Valve(valve)] << (2 * channel)


def valve_from_bits(outputs: int, channel: int) -> Valve:
    bits = (outputs >> (2 * channel)) & 0b11
    return Valve.VACUUM if bits == 0b01 else Valve.BLOW_OFF if bits & 0b10 else Valve.RELEASE


#: receive-thread poll period: bounds how long disconnect() waits for canopen's notifier
NOTIFIER_CYCLE_S = 0.1


def open_network(bus: BusConfig) -> canopen.Network:
    """Open the CAN bus and start canopen's receive thread.

    Raises:
        CanBusError: the interface does not exist or cannot be opened.
    """
    network = canopen.Network()
    network.NOTIFIER_CYCLE = NOTIFIER_CYCLE_S
    try:
        network.connect(**bus.python_can_kwargs())
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise CanBusError(f"cannot open CAN bus {bus.interface}:{bus.channel}: {exc}") from None
    return network


def _ms(seconds: float) -> int:
    return max(0, min(0xFFFF, int(round(seconds * 1000.0))))


class Device:
    """What every fixture device shares: SDO access with typed errors, heartbeat and EMCY tracking,
    TPDO1 reception and waiting for a status predicate."""

    TPDO_TIMEOUT_S = 1.0

    def __init__(self, network: canopen.Network, node: canopen.RemoteNode, config: FixtureConfig,
                 name: str):
        self.network = network
        self.node = node
        self.config = config
        self.name = name
        node.sdo.RESPONSE_TIMEOUT = config.bus.sdo_timeout_s
        network.add_node(node)
        self._sdo_lock = threading.RLock()
        self._cond = threading.Condition()
        self.last_heartbeat_s: Optional[float] = None
        self.nmt_state: Optional[str] = None
        self.bootups = 0
        self.last_emcy: Optional[EmcyError] = None
        self.last_emcy_s: Optional[float] = None
        self.last_tpdo_s: Optional[float] = None
        self.tpdo_count = 0
        self.configured = False
        self.last_bus_error: Optional[str] = None
        #: ``listener(event, device)`` with event "tpdo", "state", "emcy", "bootup" or "bus_error"; called from
        #: canopen's receive thread, so a listener must not block (no SDO from inside it).
        self.listeners: list[Callable[[str, "Device"], None]] = []
        node.nmt.add_heartbeat_callback(self._on_heartbeat)
        node.emcy.add_callback(self._on_emcy)

    @property
    def node_id(self) -> int:
        return self.node.id

    # -- background callbacks (canopen receive thread)
    def _notify(self, event: str) -> None:
        for listener in list(self.listeners):
            try:
                listener(event, self)
            except Exception:
                log.exception("listener failed on %s of %s", event, self.name)

    def _notify_bus_error(self, exc: BaseException) -> None:
        self.last_bus_error = f"{type(exc).__name__}: {exc}"
        self._notify("bus_error")

    def _on_heartbeat(self, state: int) -> None:
        # canopen stores the frame's receive stamp just before calling back
        arrived = arrival_monotonic(getattr(self.node.nmt, "timestamp", None))
        with self._cond:
            self.last_heartbeat_s = max(arrived, self.last_heartbeat_s or arrived)
            self.nmt_state = canopen.nmt.NMT_STATES.get(state & 0x7F, f"0x{state:02X}")
            if state == 0:
                self.bootups += 1
            self._cond.notify_all()
        if state == 0:
            self._notify("bootup")

    def _on_emcy(self, emcy: EmcyError) -> None:
        with self._cond:
            self.last_emcy, self.last_emcy_s = emcy, time.monotonic()
            self._cond.notify_all()
        self._notify("emcy")

    def _on_tpdo(self, pdo_map) -> None:
        with self._cond:
            self.last_tpdo_s = time.monotonic()
            self.tpdo_count += 1
            changed = self._decode_tpdo(pdo_map)
            self._cond.notify_all()
        self._notify("tpdo")
        if changed:
            self._notify("state")

    def _decode_tpdo(self, pdo_map) -> bool:
        """Store the TPDO's values; True when the device's state changed (worth a watchdog look)."""
        raise NotImplementedError

    # -- SDO with typed errors
    def _var(self, index: int, subindex: int):
        entry = self.node.sdo[index]
        if isinstance(self.node.object_dictionary[index], ODVariable):
            return entry
        return entry[subindex]

    def sdo_write(self, index: int, subindex: int, value: int) -> None:
        """Write one object by SDO (expedited); raises SdoAbortError / SdoTimeoutError / CanBusError."""
        try:
            with self._sdo_lock:
                self._var(index, subindex).raw = value
        except SdoAbortedError as exc:
            raise SdoAbortError(self.node_id, index, subindex, exc.code, str(exc)) from None
        except SdoCommunicationError as exc:
            raise SdoTimeoutError(self.node_id, index, subindex, str(exc)) from None
        except (can.CanError, OSError, RuntimeError) as exc:
            self._notify_bus_error(exc)
            raise CanBusError(f"node {self.node_id}: sending SDO failed: {exc}") from None

    def sdo_read(self, index: int, subindex: int = 0) -> int:
        try:
            with self._sdo_lock:
                return self._var(index, subindex).raw
        except SdoAbortedError as exc:
            raise SdoAbortError(self.node_id, index, subindex, exc.code, str(exc)) from None
        except SdoCommunicationError as exc:
            raise SdoTimeoutError(self.node_id, index, subindex, str(exc)) from None
        except (can.CanError, OSError, RuntimeError) as exc:
            self._notify_bus_error(exc)
            raise CanBusError(f"node {self.node_id}: sending SDO failed: {exc}") from None

    def wait_heartbeat(self, timeout_s: float) -> bool:
        """Wait until a heartbeat (or boot-up) has been seen at all."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while self.last_heartbeat_s is None:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._cond.wait(remaining)
        return True

    def wait_for(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        """Wait (on TPDO/heartbeat/EMCY arrivals) until ``predicate()`` holds."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not predicate():
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._cond.wait(min(remaining, 0.05))
        return True

    def _commission_common(self) -> None:
        hb = self.config.heartbeat
        self.sdo_write(0x1017, 0, _ms(hb.producer_period_s))
        consumer = 0
        if hb.device_master_timeout_s > 0:
            consumer = (self.config.bus.master_node_id << 16) | _ms(hb.device_master_timeout_s)
        self.sdo_write(0x1016, 1, consumer)

    def _start_tpdo(self, event_timer_s: float) -> None:
        self.sdo_write(0x1800, 3, 10)                          # inhibit time 1 ms (100 us units)
        self.sdo_write(0x1800, 5, _ms(event_timer_s))
        try:
            self.node.tpdo.read()                              # the device's own mapping, by SDO
        except SdoAbortedError as exc:
            raise SdoAbortError(self.node_id, 0x1A00, 0, exc.code, str(exc)) from None
        except SdoCommunicationError as exc:
            raise SdoTimeoutError(self.node_id, 0x1A00, 0, str(exc)) from None
        tpdo = self.node.tpdo[1]
        if not tpdo.enabled:
            raise BalloonHandIoError(f"{self.name} (node {self.node_id}): TPDO1 is disabled")
        if self._on_tpdo not in tpdo.callbacks:
            tpdo.add_callback(self._on_tpdo)

    def _go_operational(self) -> None:
        before = self.tpdo_count
        try:
            self.node.nmt.state = "OPERATIONAL"
        except (can.CanError, OSError, RuntimeError) as exc:
            raise CanBusError(f"node {self.node_id}: NMT start failed: {exc}") from None
        if not self.wait_for(lambda: self.tpdo_count > before, self.TPDO_TIMEOUT_S):
            raise SdoTimeoutError(self.node_id, 0x1800, 1, "no TPDO1 after NMT start")


@dataclass(frozen=True)
class DriveStatus:
    """One height module as its last TPDO1 reported it."""

    statusword: int
    op_mode: int
    position_counts: int
    position_m: float
    received_s: float           # time.monotonic() of reception

    @property
    def state(self) -> str:
        return state_of(self.statusword)

    @property
    def faulted(self) -> bool:
        return self.state in ("FAULT", "FAULT REACTION ACTIVE")

    @property
    def enabled(self) -> bool:
        return self.state == "OPERATION ENABLED"

    @property
    def target_reached(self) -> bool:
        return bool(self.statusword & SW_TARGET_REACHED)

    @property
    def setpoint_ack(self) -> bool:
        return self.op_mode == MODE_PP and bool(self.statusword & SW_SETPOINT_ACK)

    @property
    def following_error(self) -> bool:
        return self.op_mode == MODE_PP and bool(self.statusword & SW_FOLLOWING_ERROR)


class HeightModule(Device):
    """One balloon hand's height-adjustment module: a CiA 402 drive in profile-position mode.

    Life cycle: ``configure()`` (commissioning by SDO, TPDO1, NMT operational) -> ``enable()``
    (CiA 402 state machine to OPERATION ENABLED, homing when not homed, profile-position mode)
    -> ``move_to(height_m)`` ... ; ``halt()``, ``quick_stop()`` and ``reset_fault()`` for the
    watchdog. Heights are module heights [m] (module frame, after homing).
    """

    ACK_TIMEOUT_S = 0.5

    def __init__(self, network: canopen.Network, config: FixtureConfig, hand_id: int):
        hand = config.hand(hand_id)
        node = BaseNode402(hand.drive_node_id, str(HEIGHT_MODULE_EDS))
        super().__init__(network, node, config, f"hand{hand_id} height module")
        self.hand_id = hand_id
        self.m = config.modules
        self._status: Optional[DriveStatus] = None
        self._last_cw = 0
        self.target_m: Optional[float] = None
        self.target_counts: Optional[int] = None
        self._read_error_code = 0

    # -- status
    def _decode_tpdo(self, pdo_map) -> None:
        values = {var.index: var.raw for var in pdo_map}
        previous = self._status
        sw = int(values.get(0x6041, previous.statusword if previous else 0))
        pos = int(values.get(0x6064, previous.position_counts if previous else 0))
        mode = int(values.get(0x6061, previous.op_mode if previous else 0))
        self._status = DriveStatus(sw, mode, pos, self.m.metres(pos), time.monotonic())
        return previous is None or state_of(previous.statusword) != state_of(sw)

    def status(self) -> Optional[DriveStatus]:
        """Latest TPDO1 content, or None before the first one."""
        with self._cond:
            return self._status

    def error_code(self) -> int:
        """The drive's error code: latest EMCY while faulted, else 0x603F by SDO."""
        with self._cond:
            emcy = self.last_emcy
        if emcy is not None and emcy.code:
            return emcy.code
        self._read_error_code = self.sdo_read(0x603F)
        return self._read_error_code

    def cached_error_code(self) -> int:
        """Code of the latest EMCY, else the last 0x603F read (0 if none), without bus traffic."""
        with self._cond:
            if self.last_emcy is not None and self.last_emcy.code:
                return self.last_emcy.code
            return self._read_error_code

    def in_position(self, status: Optional[DriveStatus] = None) -> bool:
        status = status or self.status()
        if status is None or self.target_counts is None:
            return False
        window = self.m.counts(self.m.position_window_m)
        return (status.enabled and status.target_reached and not status.setpoint_ack
                and abs(status.position_counts - self.target_counts) <= window)

    # -- commissioning
    def configure(self) -> None:
        """Commission the drive by SDO (heartbeat, limits, profile, windows, homing), start TPDO1
        and switch the node to OPERATIONAL."""
        m = self.m
        self._commission_common()
        self.sdo_write(0x607D, 1, m.counts(m.min_height_m))
        self.sdo_write(0x607D, 2, m.counts(m.max_height_m))
        self.sdo_write(0x6081, 0, m.counts(m.profile_velocity_m_s))
        self.sdo_write(0x6083, 0, m.counts(m.profile_acceleration_m_s2))
        self.sdo_write(0x6084, 0, m.counts(m.profile_acceleration_m_s2))
        self.sdo_write(0x6085, 0, m.counts(m.quick_stop_deceleration_m_s2))
        self.sdo_write(0x6067, 0, max(1, m.counts(m.position_window_m)))
        self.sdo_write(0x6068, 0, _ms(m.position_window_time_s))
        self.sdo_write(0x6065, 0, max(1, m.counts(m.following_error_window_m)))
        self.sdo_write(0x6066, 0, _ms(m.following_error_timeout_s))
        self.sdo_write(0x6098, 0, m.homing_method)
        self.sdo_write(0x6099, 1, max(1, m.counts(m.homing_speed_m_s)))
        self.sdo_write(0x6099, 2, max(1, m.counts(m.homing_zero_speed_m_s)))
        self.sdo_write(0x609A, 0, m.counts(m.profile_acceleration_m_s2))
        self.sdo_write(0x607C, 0, m.counts(m.home_offset_m))
        self.sdo_write(0x6007, 0, 3)                        # master lost -> quick stop
        self._start_tpdo(m.tpdo_event_timer_s)
        if not self.configured:
            self.node.setup_pdos(upload=False)              # canopen's 402 view of the TPDO
        self._go_operational()
        self.configured = True

    def _write_cw(self, value: int) -> None:
        self.sdo_write(0x6040, 0, value)
        self._last_cw = value

    def _require_no_fault(self, context: str) -> DriveStatus:
        status = self.status()
        if status is None:
            raise SdoTimeoutError(self.node_id, 0x6041, 0, "no status received")
        if status.faulted:
            raise DriveFaultError(self.hand_id, self.node_id, self.error_code(), context)
        return status

    def _switch_mode(self, mode: int) -> None:
        self.sdo_write(0x6060, 0, mode)
        if not self.wait_for(lambda: self._status is not None and self._status.op_mode == mode, 1.0):
            raise SdoTimeoutError(self.node_id, 0x6061, 0, f"mode {mode} not confirmed")

    def _enable_operation(self) -> None:
        try:
            self.node.state = "OPERATION ENABLED"           # canopen's CiA 402 state machine
        # its controlword goes by SDO: an unanswered one is the fixture's SdoTimeoutError like any
        # other (unmapped, it escaped reset_faults and ended the node's spin)
        except SdoAbortedError as exc:
            raise SdoAbortError(self.node_id, 0x6040, 0, exc.code, str(exc)) from None
        except SdoCommunicationError as exc:
            raise SdoTimeoutError(self.node_id, 0x6040, 0, str(exc)) from None
        except (can.CanError, OSError) as exc:
            self._notify_bus_error(exc)
            raise CanBusError(f"node {self.node_id}: sending the controlword failed: {exc}") from None
        except (RuntimeError, ValueError) as exc:
            status = self._require_no_fault("enabling")
            raise BalloonHandIoError(f"hand {self.hand_id} (node {self.node_id}): cannot enable "
                                     f"operation from {status.state}: {exc}") from None
        self._last_cw = CW_ENABLE

    def enable(self, home: Optional[bool] = None, allow_homing: bool = True) -> bool:
        """Bring the drive to OPERATION ENABLED in profile-position mode, homing first when the
        drive reports that it is not homed (and ``home``/``modules.home_on_start`` allows).

        Returns True when it homed (the module moved and its position counter is new).

        Raises:
            HomingError: homing is needed but ``allow_homing`` is False (the fixture holds the
                object: homing would move the module under it); the drive is left switched on,
                not enabled, so a later call tries again.
        """
        self._require_no_fault("enabling")
        self._enable_operation()
        self._switch_mode(MODE_HOMING)
        homed = bool(self._status and self._status.statusword & SW_SETPOINT_ACK)
        homing = not homed and (self.m.home_on_start if home is None else home)
        if homing and not allow_homing:
            self._write_cw(0x0006)                          # shutdown: READY TO SWITCH ON
            raise HomingError(f"hand {self.hand_id} (node {self.node_id}) is not homed and homing "
                              f"would move it")
        if homing:
            self.home()
        self._write_cw(CW_ENABLE)
        self._switch_mode(MODE_PP)
        status = self.status()
        if status is not None:
            self.target_counts = status.position_counts
            self.target_m = status.position_m
        return homing

    def home(self, timeout_s: Optional[float] = None) -> None:
        """Run the configured homing method (0x6098) and wait until homing is attained."""
        timeout_s = timeout_s or self.m.homing_timeout_s
        self._switch_mode(MODE_HOMING)
        self._write_cw(CW_ENABLE)
        self._write_cw(CW_ENABLE | CW_NEW_SETPOINT)          # bit 4: homing operation start

        def done() -> bool:
            s = self._status
            return s is not None and (s.faulted or bool(s.statusword & (SW_SETPOINT_ACK | SW_FOLLOWING_ERROR)))

        ok = self.wait_for(done, timeout_s)
        self._write_cw(CW_ENABLE)
        status = self._require_no_fault("homing")
        if not ok:
            raise HomingError(f"hand {self.hand_id} (node {self.node_id}): homing not attained "
                              f"within {timeout_s:.1f} s")
        if status.statusword & SW_FOLLOWING_ERROR:
            raise HomingError(f"hand {self.hand_id} (node {self.node_id}): homing error "
                              f"(method {self.m.homing_method}, statusword 0x{status.statusword:04X})")

    # -- motion
    def check_limits(self, height_m: float) -> None:
        if not self.m.min_height_m <= height_m <= self.m.max_height_m:
            raise HeightLimitError(self.hand_id, height_m, self.m.min_height_m, self.m.max_height_m)

    def move_to(self, height_m: float) -> None:
        """Send a profile-position set-point (absolute, change immediately) and wait for the
        drive's set-point acknowledge; does not wait for the move to end (see in_position)."""
        self.check_limits(height_m)
        status = self._require_no_fault("moving")
        if not status.enabled or status.op_mode != MODE_PP:
            raise BalloonHandIoError(f"hand {self.hand_id} (node {self.node_id}) is not ready to "
                                     f"move: {status.state}, mode {status.op_mode}")
        counts = self.m.counts(height_m)
        with self._sdo_lock:
            self.sdo_write(0x607A, 0, counts)
            if self._last_cw & CW_NEW_SETPOINT or self._last_cw & CW_HALT:
                self._write_cw(CW_ENABLE | CW_CHANGE_IMMEDIATELY)
            self.target_counts, self.target_m = counts, height_m
            self._write_cw(CW_ENABLE | CW_CHANGE_IMMEDIATELY | CW_NEW_SETPOINT)
            acked = self.wait_for(lambda: self._status is not None and
                                  (self._status.setpoint_ack or self._status.faulted), self.ACK_TIMEOUT_S)
            self._write_cw(CW_ENABLE | CW_CHANGE_IMMEDIATELY)
        self._require_no_fault("moving")
        if not acked:
            raise SdoTimeoutError(self.node_id, 0x6041, 0, "set-point not acknowledged")

    def halt(self) -> None:
        """Stop the current move with the profile deceleration (controlword bit 8)."""
        self._write_cw(CW_ENABLE | CW_CHANGE_IMMEDIATELY | CW_HALT)

    def quick_stop(self) -> None:
        """CiA 402 quick stop: brake with 0x6085 and stay in QUICK STOP ACTIVE (0x605A = 6)."""
        self._write_cw(CW_QUICK_STOP)

    def reset_fault(self, timeout_s: float = 0.5) -> bool:
        """Fault reset (rising edge of controlword bit 7); True when the drive left FAULT."""
        self._write_cw(0)
        self._write_cw(CW_FAULT_RESET)
        ok = self.wait_for(lambda: self._status is not None and not self._status.faulted, timeout_s)
        self._write_cw(0)
        if ok:
            with self._cond:
                self.last_emcy = None
                self._read_error_code = 0
        return ok

    def recover(self) -> None:
        """After a fault reset or a quick stop: back to OPERATION ENABLED in profile position,
        holding the current position (no move)."""
        self._require_no_fault("recovering")
        self._enable_operation()
        if self._status is not None and self._status.op_mode != MODE_PP:
            self._switch_mode(MODE_PP)
        status = self.status()
        if status is not None:
            self.target_counts, self.target_m = status.position_counts, status.position_m


@dataclass(frozen=True)
class IoStatus:
    """The vacuum I/O node as its last TPDO1 reported it."""

    pressures_pa: dict[int, float]      # by hand id, gauge [Pa]
    switches: dict[int, bool]           # vacuum switch per hand
    valves: dict[int, Valve]            # valve state per hand (from the output byte)
    outputs: int                        # raw 0x6200 sub1
    received_s: float


class VacuumIO(Device):
    """The vacuum I/O node: per hand a valve pair (0x6200) and a pressure input (0x6401)."""

    def __init__(self, network: canopen.Network, config: FixtureConfig):
        node = canopen.RemoteNode(config.vacuum.node_id, str(VACUUM_IO_EDS))
        super().__init__(network, node, config, "vacuum I/O")
        self.v = config.vacuum
        self.channels = {h.id: h.io_channel for h in config.hands}
        self._status: Optional[IoStatus] = None

    def _decode_tpdo(self, pdo_map) -> None:
        raw = {(var.index, var.subindex): var.raw for var in pdo_map}
        prev = self._status
        outputs = int(raw.get((0x6200, 1), prev.outputs if prev else 0))
        switches_raw = int(raw.get((0x6000, 1), 0))
        pressures, switches, valves = {}, {}, {}
        for hand_id, ch in self.channels.items():
            counts = raw.get((0x6401, ch + 1))
            pressures[hand_id] = (self.v.pascal(int(counts)) if counts is not None
                                  else (prev.pressures_pa[hand_id] if prev else 0.0))
            switches[hand_id] = bool(switches_raw >> ch & 1)
            valves[hand_id] = valve_from_bits(outputs, ch)
        self._status = IoStatus(pressures, switches, valves, outputs, time.monotonic())
        return prev is None or prev.outputs != outputs

    def status(self) -> Optional[IoStatus]:
        with self._cond:
            return self._status

    def configure(self) -> None:
        """Commission the node (heartbeat, vacuum switch thresholds, keep valves on master loss),
        start TPDO1, switch to OPERATIONAL."""
        self._commission_common()
        threshold = -self.v.counts(self.v.holding_threshold_pa)
        for ch in sorted(self.channels.values()):
            self.sdo_write(0x2100, ch + 1, threshold)
        self.sdo_write(0x6206, 1, 0x00)                     # master lost: keep every valve
        self.sdo_write(0x6207, 1, 0x00)
        self._start_tpdo(self.v.tpdo_event_timer_s)
        self._go_operational()
        self.configured = True

    def set_valves(self, valves: dict[int, Valve]) -> None:
        """Set the valves of the given hands, leaving the others as they are (one SDO write)."""
        with self._sdo_lock:
            status = self.status()
            outputs = status.outputs if status else self.sdo_read(0x6200, 1)
            for hand_id, valve in valves.items():
                ch = self.channels[hand_id]
                outputs = (outputs & ~(0b11 << (2 * ch))) | valve_bits(Valve(valve), ch)
            self.sdo_write(0x6200, 1, outputs)
            self.wait_for(lambda: self._status is not None and self._status.outputs == outputs, 0.2)
