"""DynPick serial protocol: bytes in, samples out (no I/O, no ROS).

Wacoh-Tech DynPick six-axis force/torque sensors (WEF-6A200, WDF-6M200 and relatives with the
USB/RS-232 serial interface) speak a small ASCII protocol at 921600 baud, 8 data bits, no
parity, 1 stop bit. Sources (Wacoh-Tech's own communication manual ships with the sensor and is
not public; these open-source drivers follow it and were read for this module):

- tork-a/dynpick_driver (ROS 1 driver, ``src/main.cpp``; https://github.com/tork-a/dynpick_driver,
  docs at https://docs.ros.org/en/hydro/api/dynpick_driver/html/): 921600 8N1, ``V`` then ``p``
  at start-up, ``R`` per sample answered by 27 bytes parsed as one decimal tick digit and six
  4-digit hex counts, value = (count - 8192) / sensitivity, ``O`` resets the offset;
- Amelia10007/dynpick-force-torque-sensor-rs (Rust crate, docs.rs
  ``dynpick-force-torque-sensor``): the same frame layout, ``p`` answered by six
  comma-separated decimals in LSB/N (force) and LSB/N·m (torque), ``V`` by product text;
- UmemotoCtrl/Matlab-Python-for-Dynpick (``DynPick.py``): ``S`` starts and ``E`` stops the
  continuous output mode, frames terminated by CR LF.

Nothing here is copied from those sources; this is an independent implementation.

Wire format of one data frame (27 bytes)::

    T HHHH HHHH HHHH HHHH HHHH HHHH CR LF      (no spaces on the wire)
    T      one decimal digit, the sensor's record counter (0..9, wraps)
    HHHH   ADC count of Fx, Fy, Fz, Mx, My, Mz in hexadecimal; 8192 (0x2000) is zero load

Units: forces in N, torques in N·m, sensitivities in LSB/N and LSB/N·m, in the sensor frame.

The frame has no checksum. A corruption that leaves 25 decimal/hex characters between CR LF
(one hex digit turned into another) decodes as a valid frame; only what is *not* a digit, a
wrong length or a lost terminator is caught here (:class:`FrameParser`). The count range
(:func:`counts_in_range`: a 14-bit ADC never reports more than 0x3FFF, so a first hex digit of
4..F is corruption) and the physical rate limit of
:class:`~ft_sensor_node.plausibility.PlausibilityFilter` catch part of the rest.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Iterable, List, Sequence, Tuple

from ft_sensor_node.errors import ConfigError, FrameError, ResponseError

BAUDRATE = 921600
"""Serial speed of the DynPick interface, bit/s (8 data bits, no parity, 1 stop bit)."""

FRAME_LENGTH = 27
"""Bytes in one data frame, CR LF included."""

PAYLOAD_LENGTH = FRAME_LENGTH - 2
TERMINATOR = b"\r\n"
ZERO_COUNT = 8192
"""ADC count that means zero load on every axis."""

COUNT_MAX = 0x3FFF
"""Largest count a 14-bit DynPick ADC reports; the emulator saturates here."""

TICK_MODULUS = 10
AXES = ("fx", "fy", "fz", "tx", "ty", "tz")

CMD_SINGLE = b"R"
"""Request one data frame."""
CMD_SENSITIVITY = b"p"
"""Request the six sensitivities (comma-separated decimals, CR LF)."""
CMD_PRODUCT_INFO = b"V"
"""Request the product information text (CR LF terminated)."""
CMD_OFFSET_RESET = b"O"
"""Hardware offset reset: the present load becomes the zero point. No reply."""
CMD_START_CONTINUOUS = b"S"
"""Start continuous output (models that support it): frames follow without requests."""
CMD_STOP_CONTINUOUS = b"E"
"""Stop continuous output."""

Wrench6 = Tuple[float, float, float, float, float, float]
Counts6 = Tuple[int, int, int, int, int, int]

_FRAME_RE = re.compile(rb"^[0-9][0-9A-Fa-f]{24}$")


@dataclass(frozen=True)
class RawFrame:
    """One decoded data frame.

    Attributes:
        tick: the sensor's record counter, 0..9.
        counts: ADC counts (Fx, Fy, Fz, Mx, My, Mz), 8192 = zero load.
    """

    tick: int
    counts: Counts6


def encode_frame(tick: int, counts: Sequence[int]) -> bytes:
    """Build the 27 wire bytes of one frame (used by the emulator and by tests).

    Args:
        tick: record counter; taken modulo 10.
        counts: six ADC counts, each 0..0xFFFF.
    """
    if len(counts) != 6:
        raise ValueError(f"a DynPick frame carries 6 counts, got {len(counts)}")
    for axis, count in zip(AXES, counts):
        if not 0 <= int(count) <= 0xFFFF:
            raise ValueError(f"count for {axis} out of 0..0xFFFF: {count}")
    return (b"%d" % (int(tick) % TICK_MODULUS)
            + b"".join(b"%04X" % int(c) for c in counts) + TERMINATOR)


def decode_frame(line: bytes) -> RawFrame:
    """Decode one frame; ``line`` may include its CR LF.

    Raises:
        FrameError: wrong length or a character that is not a digit where one must be.
    """
    body = bytes(line)
    if body.endswith(TERMINATOR):
        body = body[:-2]
    if len(body) != PAYLOAD_LENGTH:
        raise FrameError(f"frame has {len(body)} bytes before CR LF, expected {PAYLOAD_LENGTH}: "
                         f"{body[:40]!r}", body)
    if not _FRAME_RE.match(body):
        raise FrameError(f"frame has a non-digit character: {body!r}", body)
    counts = tuple(int(body[1 + 4 * i:5 + 4 * i], 16) for i in range(6))
    return RawFrame(tick=body[0] - 0x30, counts=counts)  # type: ignore[arg-type]


def validate_sensitivities(values: Iterable[float], source: str = "sensitivities") -> Wrench6:
    """Six finite, positive sensitivities (LSB/N x3, LSB/N·m x3), or a ConfigError naming ``source``."""
    vals = list(values)
    if len(vals) != 6:
        raise ConfigError(f"{source}: expected 6 sensitivities (Fx Fy Fz in LSB/N, Mx My Mz in "
                          f"LSB/N·m), got {len(vals)}: {vals!r}")
    out = []
    for axis, v in zip(AXES, vals):
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ConfigError(f"{source}: sensitivity of {axis} is not a number: {v!r}") from None
        if not math.isfinite(f) or f <= 0.0:
            raise ConfigError(f"{source}: sensitivity of {axis} must be finite and > 0, got {v!r}")
        out.append(f)
    return tuple(out)  # type: ignore[return-value]


def parse_sensitivities(reply: bytes) -> Wrench6:
    """Parse the reply to ``p``: six comma-separated decimals, CR LF terminated.

    Raises:
        ResponseError: not six positive numbers.
    """
    text = bytes(reply).decode("ascii", errors="replace").strip()
    fields = [f.strip() for f in text.split(",")]
    if fields and fields[-1] == "":
        fields = fields[:-1]
    try:
        return validate_sensitivities((float(f) for f in fields), source="reply to 'p'")
    except (ValueError, ConfigError) as exc:
        raise ResponseError(f"cannot read sensitivities from reply {text!r}: {exc}") from None


def format_sensitivities(sensitivities: Sequence[float]) -> bytes:
    """The reply to ``p`` for these sensitivities (emulator side)."""
    return ",".join(f"{float(s):.3f}" for s in sensitivities).encode("ascii") + TERMINATOR


def counts_to_wrench(counts: Sequence[int], sensitivities: Sequence[float]) -> Wrench6:
    """(count - 8192) / sensitivity per axis: N for Fx..Fz, N·m for Mx..Mz."""
    return tuple((c - ZERO_COUNT) / s for c, s in zip(counts, sensitivities))  # type: ignore


def wrench_to_counts(wrench: Sequence[float], sensitivities: Sequence[float]) -> Counts6:
    """Inverse of :func:`counts_to_wrench`, rounded and saturated to 0..COUNT_MAX."""
    out = []
    for w, s in zip(wrench, sensitivities):
        c = ZERO_COUNT + round(float(w) * float(s))
        out.append(min(COUNT_MAX, max(0, c)))
    return tuple(out)  # type: ignore[return-value]


def measuring_range(sensitivities: Sequence[float]) -> Tuple[Wrench6, Wrench6]:
    """(lowest, highest) wrench the sensor can report per axis (N, N·m): the counts 0 and
    COUNT_MAX through :func:`counts_to_wrench`. A load beyond reads as the limit (the ADC
    saturates), so a reading at either end is no measurement of the load. The software tare
    shifts the published range by its offset (the node's diagnostics report it shifted)."""
    sens = validate_sensitivities(sensitivities)
    return (counts_to_wrench((0,) * 6, sens), counts_to_wrench((COUNT_MAX,) * 6, sens))


def counts_in_range(counts: Sequence[int]) -> bool:
    """True when every count is one a 14-bit DynPick can report (0..COUNT_MAX).

    Four hex digits can carry up to 0xFFFF; a count above 0x3FFF cannot come from the ADC, so
    such a frame was corrupted on the line (the frame has no checksum to say so).
    """
    return all(0 <= int(c) <= COUNT_MAX for c in counts)


def tick_gap(previous: int, current: int) -> int:
    """Frames missing between two consecutive ticks (modulo 10; 0 when in sequence)."""
    return (current - previous - 1) % TICK_MODULUS


class FrameParser:
    """Incremental frame decoder that resynchronises on CR LF.

    Feed it whatever the serial port returned; it returns the frames completed so far. Bytes
    between two CR LF that do not form exactly one valid frame (garbage, a frame with a corrupted
    digit, a frame truncated by a stall) are discarded as one *garbled* line: nothing is guessed,
    so no undecodable value ever leaves the parser. A corrupted digit that is still a hex digit
    is not seen here (no checksum): see :func:`counts_in_range` and the plausibility filter.

    Attributes:
        frames_ok: frames decoded.
        frames_garbled: non-empty lines that were not a valid frame.
        bytes_discarded: bytes thrown away (garbled lines, empty lines, overflow).
    """

    MAX_LINE = 256
    """A line longer than this without CR LF is garbage; its bytes are dropped as they come."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self._overflowed = False
        self.frames_ok = 0
        self.frames_garbled = 0
        self.bytes_discarded = 0

    def reset(self) -> None:
        """Forget any partial line (after flushing the port); the counters stay."""
        self.bytes_discarded += len(self._buf)
        self._buf.clear()
        self._overflowed = False

    @property
    def pending(self) -> int:
        """Bytes of an incomplete line held back."""
        return len(self._buf)

    def bytes_needed(self) -> int:
        """How many more bytes complete a frame if the pending ones are its start (>= 1)."""
        return max(1, FRAME_LENGTH - len(self._buf))

    def feed(self, data: bytes) -> List[RawFrame]:
        """Add received bytes; return the frames they completed, in order."""
        frames: List[RawFrame] = []
        if not data:
            return frames
        self._buf.extend(data)
        while True:
            end = self._buf.find(TERMINATOR)
            if end < 0:
                break
            line = bytes(self._buf[:end])
            del self._buf[:end + 2]
            if self._overflowed:
                self._overflowed = False
                self.frames_garbled += 1
                self.bytes_discarded += len(line) + 2
                continue
            if not line:
                self.bytes_discarded += 2
                continue
            try:
                frames.append(decode_frame(line))
                self.frames_ok += 1
            except FrameError:
                self.frames_garbled += 1
                self.bytes_discarded += len(line) + 2
        if len(self._buf) > self.MAX_LINE:
            # keep a trailing CR: it may be the first half of the next terminator
            keep = 1 if self._buf.endswith(b"\r") else 0
            self.bytes_discarded += len(self._buf) - keep
            del self._buf[:len(self._buf) - keep]
            self._overflowed = True
        return frames
