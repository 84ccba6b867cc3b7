"""Robotiq Hand-E gripper over Modbus RTU (pymodbus).

Register map (Robotiq Hand-E instruction manual, "Control" / "Modbus RTU" sections):

- Serial: 115200 baud, 8N1, device (slave) id 9.
- Robot output (commands): holding registers from ``0x03E8`` written with FC16, 3 registers =
  bytes 0..5: ``ACTION REQUEST`` (rACT bit 0 activate, rGTO bit 3 go to position, rATR bit 4
  automatic release, rARD bit 5 release direction), reserved, reserved, ``POSITION REQUEST``
  (0 open .. 255 closed), ``SPEED`` (0 min .. 255 max), ``FORCE`` (0 min .. 255 max).
- Robot input (status): registers from ``0x07D0`` read with FC03 (FC04 also answered), bytes
  0..5: ``GRIPPER STATUS`` (gACT bit 0, gGTO bit 3, gSTA bits 4-5, gOBJ bits 6-7), reserved,
  ``FAULT STATUS`` (gFLT low nibble, controller fault high nibble), ``POSITION REQUEST ECHO``,
  ``POSITION`` (0..255), ``CURRENT`` (x 10 mA).
- gSTA: 0 reset / automatic release, 1 activation in progress, 3 activation completed.
- gOBJ: 0 fingers moving, 1 stopped by contact while opening, 2 stopped by contact while closing
  (object detected), 3 at the requested position (no object).
- gFLT: 0x00 none, 0x05 action delayed (activation must complete first), 0x07 activation bit must
  be set first, 0x08 maximum operating temperature, 0x09 no communication for 1 s, 0x0A under
  minimum voltage, 0x0B automatic release in progress, 0x0C internal fault, 0x0D activation fault,
  0x0E overcurrent, 0x0F automatic release completed.
- Physical scaling (Hand-E specification): stroke 50 mm (position byte 0 = 50 mm open, 255 =
  closed, linear), speed 20..150 mm/s and grip force 20..185 N over bytes 0..255 (linear; the
  manual gives the end points only).

Units at this API are SI: opening in m (distance between the fingers), speed m/s, force N.

Reconnection: a gripper that is power-cycled, or a USB adapter (or the simulated cell's pty)
that disappears and comes back, leaves the open file descriptor dead even when the same path
(a udev or test symlink) points at the new device. So every request that fails on the
transport closes the port, reopens it *by its path* (re-resolving the symlink) and tries again,
at most ``reconnect_attempts`` times ``reconnect_delay_s`` apart; then it raises
:class:`~iiwa_bridge.errors.ToolCommunicationError` naming the port. Both requests are
idempotent (FC16 writes the same registers again, FC03 reads), so a retry cannot do twice
what was asked once. A device that restarted is not activated; :class:`GripperTool` activates
it before its next grip.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from enum import IntEnum

from pymodbus import ModbusException
from pymodbus.client import ModbusSerialClient
from pymodbus.framer import FramerType

from ..errors import ToolCommunicationError, ToolError, ToolTimeoutError

DEVICE_ID = 9
BAUDRATE = 115200
OUTPUT_REGISTER = 0x03E8
INPUT_REGISTER = 0x07D0

RACT, RGTO, RATR, RARD = 0x01, 0x08, 0x10, 0x20
STROKE_M = 0.050
SPEED_RANGE_M_S = (0.020, 0.150)
FORCE_RANGE_N = (20.0, 185.0)


class ActivationState(IntEnum):
    RESET = 0
    IN_PROGRESS = 1
    UNUSED = 2
    COMPLETED = 3


class ObjectStatus(IntEnum):
    MOVING = 0
    CONTACT_OPENING = 1
    CONTACT_CLOSING = 2
    AT_POSITION = 3


class GripperFault(IntEnum):
    NONE = 0x00
    ACTION_DELAYED = 0x05
    ACTIVATION_BIT_NOT_SET = 0x07
    OVER_TEMPERATURE = 0x08
    NO_COMMUNICATION = 0x09
    UNDER_VOLTAGE = 0x0A
    AUTO_RELEASE_IN_PROGRESS = 0x0B
    INTERNAL_FAULT = 0x0C
    ACTIVATION_FAULT = 0x0D
    OVERCURRENT = 0x0E
    AUTO_RELEASE_COMPLETED = 0x0F


FAULT_TEXT = {
    GripperFault.NONE: "no fault",
    GripperFault.ACTION_DELAYED: "action delayed, the activation must be completed first",
    GripperFault.ACTIVATION_BIT_NOT_SET: "the activation bit must be set prior to the action",
    GripperFault.OVER_TEMPERATURE: "maximum operating temperature exceeded",
    GripperFault.NO_COMMUNICATION: "no communication during at least 1 second",
    GripperFault.UNDER_VOLTAGE: "under minimum operating voltage",
    GripperFault.AUTO_RELEASE_IN_PROGRESS: "automatic release in progress",
    GripperFault.INTERNAL_FAULT: "internal fault",
    GripperFault.ACTIVATION_FAULT: "activation fault",
    GripperFault.OVERCURRENT: "overcurrent triggered",
    GripperFault.AUTO_RELEASE_COMPLETED: "automatic release completed",
}


class GripperError(ToolError):
    """Root of Robotiq Hand-E failures."""


class GripperParameterError(GripperError, ValueError):
    """A command argument is outside the Hand-E's range (nothing was sent)."""


class GripperFaultError(GripperError):
    """The gripper reports a fault; ``code`` is the gFLT value."""

    def __init__(self, code: int):
        self.code = int(code)
        try:
            text = FAULT_TEXT[GripperFault(self.code)]
        except ValueError:
            text = "unknown fault"
        super().__init__(f"Hand-E fault 0x{self.code:02X}: {text}")


class GripperNotActivatedError(GripperError):
    """A motion was requested before the activation completed."""


class NoObjectError(GripperError):
    """A grip closed to the requested position without detecting an object."""


class GripperStoppedError(GripperError):
    """:meth:`RobotiqHandE.stop` ended the motion a grip or release was waiting for."""


def position_to_byte(opening_m: float) -> int:
    return int(round((STROKE_M - opening_m) / STROKE_M * 255))


def byte_to_opening(value: int) -> float:
    return STROKE_M * (255 - int(value)) / 255.0


def speed_to_byte(speed_m_s: float) -> int:
    lo, hi = SPEED_RANGE_M_S
    return int(round((speed_m_s - lo) / (hi - lo) * 255))


def byte_to_speed(value: int) -> float:
    lo, hi = SPEED_RANGE_M_S
    return lo + (hi - lo) * int(value) / 255.0


def force_to_byte(force_n: float) -> int:
    lo, hi = FORCE_RANGE_N
    return int(round((force_n - lo) / (hi - lo) * 255))


def byte_to_force(value: int) -> float:
    lo, hi = FORCE_RANGE_N
    return lo + (hi - lo) * int(value) / 255.0


def encode_request(action: int, position: int = 0, speed: int = 0, force: int = 0) -> list[int]:
    """Three output registers (big-endian byte pairs) for FC16 at 0x03E8."""
    for name, value in (("action", action), ("position", position), ("speed", speed),
                        ("force", force)):
        if not 0 <= int(value) <= 255:
            raise GripperParameterError(f"{name} byte {value} outside 0..255")
    return [(action & 0xFF) << 8, position & 0xFF, ((speed & 0xFF) << 8) | (force & 0xFF)]


@dataclass(frozen=True)
class HandEStatus:
    activated: bool                 # gACT
    go_to: bool                     # gGTO
    activation: ActivationState     # gSTA
    object: ObjectStatus            # gOBJ
    fault: int                      # gFLT (low nibble of the fault byte)
    controller_fault: int           # kFLT (high nibble)
    position_request_echo: int      # 0..255
    position: int                   # 0..255
    current: int                    # x 10 mA

    @classmethod
    def decode(cls, registers: list[int]) -> "HandEStatus":
        if len(registers) < 3:
            raise ToolCommunicationError(f"Hand-E status needs 3 registers, got {registers}")
        status = (registers[0] >> 8) & 0xFF
        fault_byte = (registers[1] >> 8) & 0xFF
        return cls(
            activated=bool(status & 0x01), go_to=bool(status & 0x08),
            activation=ActivationState((status >> 4) & 0x03), object=ObjectStatus((status >> 6) & 0x03),
            fault=fault_byte & 0x0F, controller_fault=(fault_byte >> 4) & 0x0F,
            position_request_echo=registers[1] & 0xFF,
            position=(registers[2] >> 8) & 0xFF, current=registers[2] & 0xFF)

    @property
    def ready(self) -> bool:
        return self.activated and self.activation == ActivationState.COMPLETED

    @property
    def opening_m(self) -> float:
        return byte_to_opening(self.position)

    @property
    def current_a(self) -> float:
        return self.current * 0.010

    @property
    def object_detected(self) -> bool:
        return self.object in (ObjectStatus.CONTACT_OPENING, ObjectStatus.CONTACT_CLOSING)


@dataclass(frozen=True)
class GripResult:
    object_detected: bool
    opening_m: float
    status: HandEStatus


class RobotiqHandE:
    """Client of one Hand-E on a serial port (e.g. ``/dev/ttyUSB0``, or the virtual gripper's pty).

    Thread-safe (one lock around the Modbus client). Example:
        >>> with RobotiqHandE("/dev/ttyUSB0") as g:
        ...     g.activate()
        ...     result = g.grip(force_n=60.0)
    """

    poll_period_s = 0.02

    def __init__(self, port: str, device_id: int = DEVICE_ID, baudrate: int = BAUDRATE,
                 timeout_s: float = 0.3, retries: int = 2, trace_packet=None,
                 reconnect_attempts: int = 3, reconnect_delay_s: float = 0.2):
        if reconnect_attempts < 1 or reconnect_delay_s < 0:
            raise GripperParameterError(f"reconnect_attempts must be >= 1 and reconnect_delay_s >= 0 "
                                        f"(got {reconnect_attempts}, {reconnect_delay_s})")
        self.port = port
        self.device_id = device_id
        self.reconnect_attempts = int(reconnect_attempts)
        self.reconnect_delay_s = float(reconnect_delay_s)
        self.reconnects = 0            # how often the port was reopened after a failure
        self._client = ModbusSerialClient(port, framer=FramerType.RTU, baudrate=baudrate,
                                          bytesize=8, parity="N", stopbits=1, timeout=timeout_s,
                                          retries=retries, trace_packet=trace_packet)
        self._lock = threading.Lock()
        # set by stop(), cleared by the next move(): a wait() in another thread ends at once
        # instead of polling for an rGTO echo that will not come until its timeout
        self._stopped = threading.Event()

    # -------------------------------------------------------------- transport
    def connect(self) -> "RobotiqHandE":
        with self._lock:
            if not self._client.connect():
                raise ToolCommunicationError(f"Hand-E: cannot open serial port {self.port}")
        return self

    def close(self) -> None:
        with self._lock:
            self._client.close()

    def __enter__(self):
        return self.connect()

    def __exit__(self, *exc):
        self.close()

    def _transact(self, what: str, request):
        """``request()`` under the lock; on a transport failure close the port, reopen it by its
        path and retry (bounded, see the module doc). A Modbus exception *response* (the device
        answered and refused) is returned, not retried."""
        last = None
        with self._lock:
            for attempt in range(self.reconnect_attempts):
                if attempt:
                    time.sleep(self.reconnect_delay_s)
                    self.reconnects += 1
                try:
                    if not self._client.connected and not self._client.connect():
                        last = "cannot open the serial port"
                        continue
                    return request()
                except ModbusException as exc:
                    last = str(exc)
                    self._client.close()        # reopened by path on the next attempt
                except OSError as exc:          # pyserial errors pymodbus does not wrap
                    last = str(exc)
                    self._client.close()
        raise ToolCommunicationError(
            f"Hand-E on {self.port}: {what} failed after {self.reconnect_attempts} attempts "
            f"(port reopened between them): {last}")

    def _write(self, registers: list[int]) -> None:
        resp = self._transact("write", lambda: self._client.write_registers(
            OUTPUT_REGISTER, registers, device_id=self.device_id))
        if resp.isError():
            raise ToolCommunicationError(f"Hand-E on {self.port}: write refused: {resp}")

    def status(self) -> HandEStatus:
        resp = self._transact("read", lambda: self._client.read_holding_registers(
            INPUT_REGISTER, count=3, device_id=self.device_id))
        if resp.isError():
            raise ToolCommunicationError(f"Hand-E on {self.port}: read refused: {resp}")
        return HandEStatus.decode(list(resp.registers))

    def _raise_fault(self, status: HandEStatus) -> None:
        if status.fault != GripperFault.NONE:
            raise GripperFaultError(status.fault)

    # -------------------------------------------------------------- commands
    def reset(self) -> None:
        """Clear rACT (resets faults and the activation)."""
        self._write(encode_request(0))

    def activate(self, timeout_s: float = 5.0) -> HandEStatus:
        """Reset, then set rACT and wait for gSTA = activation completed."""
        self.reset()
        self._write(encode_request(RACT))
        deadline = time.monotonic() + timeout_s
        while True:
            status = self.status()
            self._raise_fault(status)
            if status.ready:
                return status
            if time.monotonic() > deadline:
                raise ToolTimeoutError(f"Hand-E activation not completed after {timeout_s} s "
                                       f"(gSTA {status.activation.name})")
            time.sleep(self.poll_period_s)

    def move(self, opening_m: float, speed_m_s: float, force_n: float) -> None:
        """Start a motion to ``opening_m`` (returns at once; see :meth:`wait`)."""
        if not -1e-9 <= opening_m <= STROKE_M + 1e-9:
            raise GripperParameterError(f"opening {opening_m} m outside 0..{STROKE_M} m")
        lo, hi = SPEED_RANGE_M_S
        if not lo - 1e-9 <= speed_m_s <= hi + 1e-9:
            raise GripperParameterError(f"speed {speed_m_s} m/s outside {lo}..{hi} m/s")
        lo, hi = FORCE_RANGE_N
        if not lo - 1e-9 <= force_n <= hi + 1e-9:
            raise GripperParameterError(f"force {force_n} N outside {lo}..{hi} N")
        self._stopped.clear()
        self._write(encode_request(RACT | RGTO, position_to_byte(min(opening_m, STROKE_M)),
                                   speed_to_byte(speed_m_s), force_to_byte(force_n)))

    def wait(self, timeout_s: float = 5.0) -> HandEStatus:
        """Poll until the fingers stop (gOBJ != moving, request echoed); raise on a fault."""
        deadline = time.monotonic() + timeout_s
        while True:
            status = self.status()
            self._raise_fault(status)
            if status.go_to and status.object != ObjectStatus.MOVING:
                return status
            if self._stopped.is_set():
                raise GripperStoppedError(f"Hand-E stopped at {status.opening_m * 1e3:.1f} mm "
                                          "before reaching the requested opening")
            if time.monotonic() > deadline:
                raise ToolTimeoutError(f"Hand-E still moving after {timeout_s} s")
            time.sleep(self.poll_period_s)

    def stop(self) -> None:
        """Clear rGTO: the fingers stop where they are."""
        self._stopped.set()
        self._write(encode_request(RACT))

    def grip(self, opening_m: float = 0.0, speed_m_s: float = 0.05, force_n: float = 60.0,
             timeout_s: float = 5.0, require_object: bool = True) -> GripResult:
        """Close towards ``opening_m``; with ``require_object`` raise :class:`NoObjectError` if
        the fingers reach it without contact."""
        status = self.status()
        if not status.ready:
            raise GripperNotActivatedError("Hand-E not activated (call activate() first)")
        self.move(opening_m, speed_m_s, force_n)
        status = self.wait(timeout_s)
        detected = status.object_detected
        if require_object and not detected:
            raise NoObjectError(f"Hand-E closed to {status.opening_m * 1e3:.1f} mm without an object")
        return GripResult(detected, status.opening_m, status)

    def release(self, opening_m: float = STROKE_M, speed_m_s: float = 0.1, force_n: float = 20.0,
                timeout_s: float = 5.0) -> GripResult:
        status = self.status()
        if not status.ready:
            raise GripperNotActivatedError("Hand-E not activated (call activate() first)")
        self.move(opening_m, speed_m_s, force_n)
        status = self.wait(timeout_s)
        return GripResult(status.object_detected, status.opening_m, status)
