"""Typed errors of balloon_hand_io. Every error derives from :class:`BalloonHandIoError`.

Errors that come from a device carry the CANopen code they came with: an SDO abort code
(CiA 301, 32 bit) or an emergency / drive error code (CiA 301 EMCY, CiA 402 0x603F, 16 bit),
so a log line or a fault message can name exactly what the device said.
"""
from __future__ import annotations

from typing import Any

__all__ = [
    "BalloonHandIoError", "ConfigError", "CanBusError", "DeviceNotFoundError", "SdoAbortError",
    "SdoTimeoutError", "DriveFaultError", "HomingError", "HeightLimitError", "MoveTimeoutError",
    "FaultActiveError", "BusyError", "InterlockError", "NotArmedError", "HoldingInterlockError",
    "ArmNotIdleError", "LayoutNotAppliedError", "emcy_text",
]

#: Emergency / drive error codes the height modules and the vacuum I/O use, with their meaning
#: (CiA 301 error code classes, CiA 402 drive error codes).
EMCY_CODES: dict[int, str] = {
    0x0000: "no error",
    0x1000: "generic error",
    0x2310: "continuous over-current",
    0x3210: "DC link over-voltage",
    0x4310: "drive over-temperature",
    0x5000: "device hardware",
    0x6100: "internal software",
    0x7121: "motor blocked",
    0x7305: "position encoder",
    0x8130: "life guard / heartbeat error (master heartbeat lost)",
    0x8611: "following error",
    0xFF00: "device specific",
}

#: Code classes (upper nibble) for codes not in :data:`EMCY_CODES`.
_EMCY_CLASSES: dict[int, str] = {
    0x1: "generic", 0x2: "current", 0x3: "voltage", 0x4: "temperature", 0x5: "device hardware",
    0x6: "device software", 0x7: "additional modules", 0x8: "monitoring", 0x9: "external error",
    0xF: "additional functions",
}


def emcy_text(code: int) -> str:
    """A short meaning for an emergency / drive error code, e.g. ``0x8611`` -> "following error"."""
    if code in EMCY_CODES:
        return EMCY_CODES[code]
    return _EMCY_CLASSES.get((code >> 12) & 0xF, "unknown") + " error"


class BalloonHandIoError(Exception):
    """Root of every error raised by balloon_hand_io."""


class ConfigError(BalloonHandIoError, ValueError):
    """A parameter file or parameter is invalid. Names the file, the field and the offending value."""

    def __init__(self, file: str, field: str, value: Any, reason: str):
        self.file, self.field, self.value, self.reason = str(file), field, value, reason
        super().__init__(f"{self.file}: field '{field}' = {value!r}: {reason}")


class CanBusError(BalloonHandIoError):
    """The CAN interface could not be opened, or sending on it failed (bus off, interface gone)."""


class DeviceNotFoundError(BalloonHandIoError):
    """A device did not answer (no heartbeat / SDO response) within the allowed time."""

    def __init__(self, node_ids: list[int], waited_s: float):
        self.node_ids, self.waited_s = list(node_ids), waited_s
        ids = ", ".join(str(n) for n in self.node_ids)
        super().__init__(f"no answer from CANopen node(s) {ids} within {waited_s:.1f} s")


class SdoAbortError(BalloonHandIoError):
    """A device aborted an SDO transfer; ``code`` is the 32-bit CiA 301 abort code."""

    def __init__(self, node_id: int, index: int, subindex: int, code: int, text: str = ""):
        self.node_id, self.index, self.subindex, self.code = node_id, index, subindex, code
        detail = f" ({text})" if text else ""
        super().__init__(f"node {node_id}: SDO 0x{index:04X}:{subindex:02X} aborted with "
                         f"0x{code:08X}{detail}")


class SdoTimeoutError(BalloonHandIoError):
    """A device did not answer an SDO request (communication error, no abort code)."""

    def __init__(self, node_id: int, index: int, subindex: int, reason: str):
        self.node_id, self.index, self.subindex = node_id, index, subindex
        super().__init__(f"node {node_id}: SDO 0x{index:04X}:{subindex:02X} failed: {reason}")


class DriveFaultError(BalloonHandIoError):
    """A height-module drive is in FAULT; ``error_code`` is its 0x603F / EMCY code."""

    def __init__(self, hand_id: int, node_id: int, error_code: int, context: str = ""):
        self.hand_id, self.node_id, self.error_code = hand_id, node_id, error_code
        where = f" while {context}" if context else ""
        super().__init__(f"hand {hand_id} (node {node_id}) drive fault{where}: "
                         f"0x{error_code:04X} {emcy_text(error_code)}")


class HomingError(BalloonHandIoError):
    """Homing of a height module failed or timed out."""


class HeightLimitError(BalloonHandIoError, ValueError):
    """A commanded module height lies outside the configured software position limits."""

    def __init__(self, hand_id: int, height_m: float, min_m: float, max_m: float):
        self.hand_id, self.height_m, self.min_m, self.max_m = hand_id, height_m, min_m, max_m
        super().__init__(f"hand {hand_id}: module height {height_m:.4f} m outside the limits "
                         f"[{min_m:.4f}, {max_m:.4f}] m")


class MoveTimeoutError(BalloonHandIoError):
    """Height modules did not confirm their positions in time."""


class FaultActiveError(BalloonHandIoError):
    """A command was refused because a latched fixture fault interlocks it."""


class BusyError(BalloonHandIoError):
    """Another command of the same kind is still running."""


class InterlockError(BalloonHandIoError):
    """A command was refused by one of the fixture's interlocks (see :mod:`balloon_hand_io.interlock`):
    nothing was sent to the devices. The message says why and what would allow the command."""


class NotArmedError(InterlockError):
    """A motion- or vent-causing command while the fixture is not armed (``fixture/arm``)."""


class HoldingInterlockError(InterlockError):
    """A command that would vent a hand or move a module while the fixture holds the product,
    without an explicit release (Grip ``release_holding``)."""


class ArmNotIdleError(InterlockError):
    """An explicit release while holding, but the arm is not known to be idle (its status is
    missing, stale, or says an operation runs): the product would only be held by the arm."""


class LayoutNotAppliedError(InterlockError):
    """A grip while the applied layout is no longer valid (a height module rebooted or re-homed
    since the layout was applied): the hands stand at heights nobody planned."""


class GoalValidationError(BalloonHandIoError, ValueError):
    """A goal or command field is invalid (not finite, out of range, an unknown hand or kind):
    refused before the interlock is even asked and before anything is sent to a device.
    ``kind`` is "goal" (the actions) or "command" (the HandCommand topic)."""

    def __init__(self, field: str, value: Any, reason: str, kind: str = "goal"):
        self.field, self.value, self.reason, self.kind = field, value, reason, kind
        shown = repr(value)
        if len(shown) > 80:
            shown = shown[:77] + "..."
        super().__init__(f"invalid {kind}: {field} = {shown}: {reason}")
