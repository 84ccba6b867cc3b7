"""DynPick driver: the protocol of :mod:`ft_sensor_node.dynpick_protocol` over one transport.

``DynPickDriver`` knows the command sequence (stop continuous output, ``V``, ``p``, then ``R``
per sample or ``S`` for continuous output) and turns frames into :class:`Sample` objects in N
and N·m. It keeps counts of what went wrong (:class:`DriverStats`): garbled lines, timeouts,
tick gaps, and the input backlog it threw away.

Honest stamps. A serial link can hold data back (a stalled USB adapter, a late burst) and then
deliver it all at once; a stamp taken when the bytes are read would then call old data new.
So the driver reads everything the OS has buffered and stamps by what it knows:

- request mode (``R``): bytes waiting *before* a request is sent answer earlier requests and are
  stale by definition: they are drained and counted (``backlog_bytes_discarded``,
  ``backlog_frames_discarded``). The sensor answers in order, so when several frames arrive for
  one request only the newest is kept. A frame is stamped with the send time of the request it
  answers (first in, first out): the sensor samples when the request arrives, so that is honest
  even when the answer itself was held back. A request the sensor lost makes the match older,
  never newer: the stamp errs towards "older", the safe side for anyone computing the age.
- continuous mode: the driver reads until the backlog is drained; when several frames arrive
  together, the newest is stamped at read time and each older one ``continuous_period_s``
  earlier per tick of the record counter.

Stamps never exceed the read time and increase strictly. The age bound itself (dropping
samples older than ``max_sample_age_s``) is applied by :class:`~ft_sensor_node.sensor_loop.SensorLoop`.

Timeouts and retries are class attributes, overridable per instance (tests shrink them).
"""
from __future__ import annotations

import collections
import time
from dataclasses import dataclass
from typing import Callable, Deque, Optional, Sequence, Tuple

from ft_sensor_node import dynpick_protocol as proto
from ft_sensor_node.errors import (DeviceDisconnectedError, DynPickTimeoutError, FrameError,
                                   ResponseError)
from ft_sensor_node.serial_transport import SerialTransport


@dataclass(frozen=True)
class Sample:
    """One wrench read from the sensor.

    Attributes:
        stamp_ns: the caller's clock at the honest sample time [ns]: the read time for a fresh
            frame, earlier for one that was delivered late (see the module docstring).
        tick: the sensor's record counter (0..9).
        counts: raw ADC counts (Fx, Fy, Fz, Mx, My, Mz).
        wrench: (Fx, Fy, Fz) [N] and (Mx, My, Mz) [N·m], sensor frame, no software tare.
    """

    stamp_ns: int
    tick: int
    counts: proto.Counts6
    wrench: proto.Wrench6


@dataclass(frozen=True)
class DeviceInfo:
    """What the sensor said about itself on connect."""

    port: str
    product_info: str
    sensitivities: proto.Wrench6
    sensitivities_from_device: bool


@dataclass
class DriverStats:
    """Counters since the driver was created (they survive reconnects)."""

    samples: int = 0           # frames decoded into samples
    frames_garbled: int = 0    # lines that were not a frame (each lost a sample)
    timeouts: int = 0          # requests the sensor did not answer in time
    tick_gaps: int = 0         # frames missing from the continuous stream, by the tick counter
    backlog_bytes_discarded: int = 0   # late bytes thrown away (waiting before a request, or
    #                                    older frames that came with an answer)
    backlog_frames_discarded: int = 0  # complete frames among them (each a late answer)
    connects: int = 0
    disconnects: int = 0


class DynPickDriver:
    """Talks to one DynPick through a :class:`SerialTransport` (or anything with its methods).

    Args:
        transport: the serial seam; opened by :meth:`connect`.
        sensitivities: six LSB/N, LSB/N·m values; None reads them from the sensor with ``p``.
        clock: returns the time to stamp samples with, in ns (default: ``time.time_ns``).
    """

    reply_timeout_s = 0.5
    """How long to wait for the answer to ``V`` or ``p`` [s]."""
    reply_quiet_s = 0.01
    """After a reply's CR LF, further lines are collected until the line is quiet this long."""
    reply_retries = 3
    frame_timeout_s = 0.05
    """How long to wait for the frame answering ``R``, or the next continuous frame [s]."""
    garbled_grace_s = 0.003
    """After a garbled line in request mode, how long a valid answer may still come [s]."""
    continuous_period_s = 0.001
    """Output period of the sensor in continuous mode [s]: older frames of a burst are stamped
    this much earlier per tick (the SensorLoop sets it from ``continuous_rate_hz``)."""
    max_outstanding = 4096
    """Unanswered requests remembered for the FIFO match; beyond this the oldest are kept (their
    older send times keep the stamps on the safe side)."""

    def __init__(self, transport: SerialTransport, sensitivities: Optional[Sequence[float]] = None,
                 clock: Callable[[], int] = time.time_ns):
        self.transport = transport
        self._given_sensitivities = (None if sensitivities is None or len(sensitivities) == 0
                                     else proto.validate_sensitivities(sensitivities))
        self.sensitivities: Optional[proto.Wrench6] = self._given_sensitivities
        self.clock = clock
        self.parser = proto.FrameParser()
        self.stats = DriverStats()
        self.info: Optional[DeviceInfo] = None
        self._frames: Deque[Tuple[int, proto.RawFrame]] = collections.deque()
        self._outstanding: Deque[int] = collections.deque()   # send stamps of unanswered 'R'
        self._continuous = False
        self._last_tick: Optional[int] = None
        self._last_stamp_ns: Optional[int] = None
        self._last_read_mono = time.monotonic()
        self.input_backlog_bytes = 0
        """Bytes the OS had buffered at the last read: in request mode what was waiting before
        the last request (all stale), in continuous mode the size of the last read."""

    # ---------------------------------------------------------------- connection
    @property
    def connected(self) -> bool:
        return self.info is not None and self.transport.is_open

    @property
    def continuous(self) -> bool:
        return self._continuous

    def connect(self) -> DeviceInfo:
        """Open the port, stop any continuous output, read ``V`` and (unless given) ``p``.

        Raises:
            DeviceDisconnectedError: the port cannot be opened or fails.
            DynPickTimeoutError / ResponseError: the sensor does not answer sensibly.
        """
        self.close()
        self.transport.open()
        try:
            self.transport.write(proto.CMD_STOP_CONTINUOUS)
            time.sleep(0.005)
            self._flush()
            product = self.query_product_info()
            if self._given_sensitivities is None:
                sens = self.query_sensitivities()
            else:
                sens = self._given_sensitivities
        except Exception:
            self.transport.close()
            raise
        self.sensitivities = sens
        self.info = DeviceInfo(self.transport.port, product, sens,
                               sensitivities_from_device=self._given_sensitivities is None)
        self.stats.connects += 1
        self._continuous = False
        self._last_tick = None
        self._outstanding.clear()
        return self.info

    def close(self) -> None:
        if self.info is not None and self.transport.is_open and self._continuous:
            try:
                self.transport.write(proto.CMD_STOP_CONTINUOUS)
            except DeviceDisconnectedError:
                pass
        self.transport.close()
        self.info = None
        self._continuous = False
        self._frames.clear()
        self._outstanding.clear()
        self.parser.reset()

    def mark_disconnected(self) -> None:
        """Record a lost device and close the port (call after DeviceDisconnectedError)."""
        self.stats.disconnects += 1
        self.close()

    def _flush(self) -> None:
        self.transport.discard_input()
        self.parser.reset()
        self._frames.clear()
        self._outstanding.clear()

    # ---------------------------------------------------------------- commands with replies
    def _reply(self, command: bytes) -> bytes:
        last: Exception = DynPickTimeoutError(f"{self.transport.port}: no reply to {command!r}")
        for _ in range(self.reply_retries):
            self._flush()
            self.transport.write(command)
            buf = bytearray()
            deadline = time.monotonic() + self.reply_timeout_s
            while proto.TERMINATOR not in buf and time.monotonic() < deadline:
                buf += self.transport.read(64)
            if proto.TERMINATOR not in buf:
                last = DynPickTimeoutError(
                    f"{self.transport.port}: no complete reply to {command!r} within "
                    f"{self.reply_timeout_s} s (got {bytes(buf)[:60]!r})")
                continue
            quiet_until = time.monotonic() + self.reply_quiet_s
            while time.monotonic() < quiet_until:
                more = self.transport.read_available()
                if more:
                    buf += more
                    quiet_until = time.monotonic() + self.reply_quiet_s
                else:
                    time.sleep(0.001)
            return bytes(buf)
        raise last

    def query_product_info(self) -> str:
        """The text the sensor answers to ``V`` (CR LF between lines replaced by ' | ')."""
        raw = self._reply(proto.CMD_PRODUCT_INFO)
        lines = [ln.strip() for ln in raw.decode("ascii", errors="replace").split("\r\n")]
        return " | ".join(ln for ln in lines if ln)

    def query_sensitivities(self) -> proto.Wrench6:
        """The six sensitivities the sensor answers to ``p`` (retried if garbled)."""
        last: Exception = ResponseError("no reply to 'p'")
        for _ in range(self.reply_retries):
            raw = self._reply(proto.CMD_SENSITIVITY)
            first = raw.split(proto.TERMINATOR)[0]
            try:
                return proto.parse_sensitivities(first)
            except ResponseError as exc:
                last = exc
        raise last

    def reset_offset(self) -> None:
        """Hardware offset reset (``O``): the present load becomes the sensor's zero."""
        self.transport.write(proto.CMD_OFFSET_RESET)

    # ---------------------------------------------------------------- samples
    def _to_sample(self, stamp_ns: int, frame: proto.RawFrame) -> Sample:
        assert self.sensitivities is not None
        if self._last_stamp_ns is not None and stamp_ns <= self._last_stamp_ns:
            # keep stamps strictly increasing; the clamp is at most the error of the period
            # estimate and never goes past the read time that bounded the earlier stamp
            stamp_ns = self._last_stamp_ns + 1
        self._last_stamp_ns = stamp_ns
        self.stats.samples += 1
        return Sample(stamp_ns, frame.tick, frame.counts,
                      proto.counts_to_wrench(frame.counts, self.sensitivities))

    def _discard_frames(self, n: int) -> None:
        self.stats.backlog_frames_discarded += n
        self.stats.backlog_bytes_discarded += n * proto.FRAME_LENGTH

    def _drain_backlog(self) -> None:
        """Throw away (and count) what arrived before a request: answers to earlier requests."""
        data = self.transport.read_available()
        self.input_backlog_bytes = len(data)
        pending = self.parser.pending
        garbled = self.parser.frames_garbled
        queued = len(self._frames)
        late = queued + len(self.parser.feed(data))
        self.stats.frames_garbled += self.parser.frames_garbled - garbled
        self._frames.clear()
        # a partial line is the start of a late answer too (its rest will be a garbled line)
        self.parser.reset()
        self.stats.backlog_frames_discarded += late
        self.stats.backlog_bytes_discarded += len(data) + pending + queued * proto.FRAME_LENGTH
        for _ in range(min(late, len(self._outstanding))):
            self._outstanding.popleft()

    backlog_refill_s = 0.002
    """After a read that brought more than the stream explains, how long the sender gets to
    refill the OS buffer before the next read decides whether the backlog is drained [s]."""

    def _read_batch(self) -> Tuple[int, list]:
        """One blocking read plus everything else buffered: (read stamp, frames).

        In continuous mode a read that returns more bytes than the stream produced since the
        previous read is a backlog; the OS hands it over in pieces (a pty: 4 KB), so reading
        goes on until a read returns no more than the stream explains. Only then is the newest
        frame the newest the sensor sent, and stamping it at read time honest.
        """
        data = self.transport.read(self.parser.bytes_needed())
        if data:
            data += self.transport.read_available()
        now = time.monotonic()
        if data and self._continuous:
            period = self.continuous_period_s
            allowance = ((now - self._last_read_mono) / period + 2) * proto.FRAME_LENGTH
            give_up = now + self.frame_timeout_s
            chunk = len(data)
            while chunk > allowance and time.monotonic() < give_up:
                time.sleep(self.backlog_refill_s)
                more = self.transport.read_available()
                later = time.monotonic()
                allowance = ((later - now) / period + 2) * proto.FRAME_LENGTH
                now, chunk = later, len(more)
                data += more
            self.input_backlog_bytes = len(data)
        self._last_read_mono = now
        stamp = self.clock()
        return stamp, self.parser.feed(data)

    def _stamp_burst(self, stamp: int, frames: list) -> None:
        """Queue a continuous-mode batch: newest at ``stamp``, older ones a period per tick earlier."""
        if not frames:
            return
        period_ns = int(self.continuous_period_s * 1e9)
        stamps = [stamp]
        for prev, cur in zip(reversed(frames[:-1]), reversed(frames)):
            steps = 1 + proto.tick_gap(prev.tick, cur.tick)
            stamps.append(stamps[-1] - steps * period_ns)
        for st, frame in zip(reversed(stamps), frames):
            self._frames.append((st, frame))

    def _next_frame(self, request_mode: bool) -> Tuple[int, proto.RawFrame]:
        deadline = time.monotonic() + self.frame_timeout_s
        garbled_seen = False
        while not self._frames:
            if time.monotonic() >= deadline:
                if garbled_seen:
                    raise FrameError(f"{self.transport.port}: garbled answer to 'R'")
                self.stats.timeouts += 1
                raise DynPickTimeoutError(
                    f"{self.transport.port}: no frame within {self.frame_timeout_s} s")
            garbled = self.parser.frames_garbled
            stamp, frames = self._read_batch()
            if request_mode:
                for frame in frames:
                    self._frames.append((stamp, frame))
            else:
                self._stamp_burst(stamp, frames)
            if self.parser.frames_garbled > garbled:
                self.stats.frames_garbled += self.parser.frames_garbled - garbled
                if request_mode and not self._frames:
                    # the answer to this request is lost; a valid one may still follow shortly
                    garbled_seen = True
                    deadline = min(deadline, time.monotonic() + self.garbled_grace_s)
        return self._frames.popleft()

    def read_once(self) -> Sample:
        """Drain the stale input, request one frame with ``R`` and return it, honestly stamped.

        Raises:
            DynPickTimeoutError: no answer within ``frame_timeout_s``.
            FrameError: the answer was garbled (its value is not published, ever).
            DeviceDisconnectedError: the device vanished.
        """
        if self._continuous:
            raise ResponseError("read_once() while continuous output is on; call stop_continuous()")
        # whatever is waiting now answers an earlier request: it would be taken for this one
        self._drain_backlog()
        sent = self.clock()
        self.transport.write(proto.CMD_SINGLE)
        if len(self._outstanding) < self.max_outstanding:
            self._outstanding.append(sent)
        read_stamp, frame = self._next_frame(request_mode=True)
        older = len(self._frames)
        if older:
            # a burst: the sensor answers in order, so all but the newest answer older requests
            read_stamp, frame = self._frames[-1]
            self._frames.clear()
            self._discard_frames(older)
        # FIFO: the newest of the 1 + older frames answers request number `older` (0-based).
        # The sensor samples when the request arrives, so that request's send time is the
        # honest stamp: earlier than the sampling by the request's transit only (~0.1 ms), and
        # right also when the answer itself was held back (a late burst)
        if older < len(self._outstanding):
            stamp = min(self._outstanding[older], read_stamp)
        else:
            stamp = read_stamp          # more frames than requests: unsolicited, take the read
        # every request up to the matched one is answered or lost; later answers are drained
        self._outstanding.clear()
        return self._to_sample(stamp, frame)

    def start_continuous(self) -> None:
        """Ask the sensor to stream frames (``S``); read them with :meth:`read_continuous`."""
        self._flush()
        self.transport.write(proto.CMD_START_CONTINUOUS)
        self._continuous = True
        self._last_tick = None

    def stop_continuous(self) -> None:
        """Stop streaming (``E``) and drop what is still in flight."""
        self.transport.write(proto.CMD_STOP_CONTINUOUS)
        self._continuous = False
        time.sleep(0.005)
        self._flush()

    def read_continuous(self) -> Sample:
        """The next streamed frame (a read takes all that is buffered; see the stamping rule).

        Tick gaps are added to ``stats.tick_gaps``.
        """
        stamp, frame = self._next_frame(request_mode=False)
        if self._last_tick is not None:
            self.stats.tick_gaps += proto.tick_gap(self._last_tick, frame.tick)
        self._last_tick = frame.tick
        return self._to_sample(stamp, frame)
