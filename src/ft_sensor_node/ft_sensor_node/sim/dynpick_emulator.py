"""A DynPick emulator on a pseudo-terminal: a real serial peer for the driver, not a mock.

``DynPickEmulator`` opens a pty (``os.openpty``) and answers on its master side what a DynPick
answers on its serial line (see :mod:`ft_sensor_node.dynpick_protocol`): ``R`` one 27-byte
frame, ``p`` the sensitivities, ``V`` the product text, ``O`` a hardware offset reset,
``S``/``E`` continuous output at ``continuous_rate_hz``. Anything opening ``port_path`` with
pyserial (the node, a test, minicom) talks to it as to the sensor.

The load comes from a *wrench source*: a constant (:meth:`DynPickEmulator.set_wrench`), or any
callable ``t -> (fx, fy, fz, tx, ty, tz)`` of the seconds since :meth:`start`
(:meth:`DynPickEmulator.set_source`), e.g. :class:`ScriptedWrench` or the cell twin's contact
solver. Gaussian noise (N, N·m) and 14-bit saturation are applied before quantisation.

Faults, injected from any thread: :meth:`garbage` (random bytes before the next output),
:meth:`corrupt` (next frames get a non-hex digit), :meth:`drop` (next frames are counted but not
sent, so the tick counter shows a gap), :meth:`stall` (no answers for a while, requests
lost), :meth:`hold` (answers and streamed frames are sampled as usual but withheld for a while,
then sent all at once: a late burst, like a stalled USB adapter releasing its buffer),
:meth:`replace_counts` (the next frames carry given counts: a corruption that is still valid
hex, which the frame format cannot detect), :meth:`disconnect` / :meth:`reconnect` (the pty
disappears, like an unplugged USB adapter, and a new one appears; give ``link_path`` for a
stable device path across them).

Example::

    emu = DynPickEmulator(noise_force_n=0.02, link_path="/tmp/dynpick").start()
    emu.set_wrench((0.0, 0.0, -20.0), (0.0, 0.0, 0.0))
    ...  # run the node with port:=/tmp/dynpick
    emu.stop()
"""
from __future__ import annotations

import errno
import math
import os
import random
import select
import threading
import time
import tty
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence, Tuple

from ft_sensor_node import dynpick_protocol as proto
from ft_sensor_node.errors import ConfigError

WrenchSource = Callable[[float], Sequence[float]]

DEFAULT_SENSITIVITIES: proto.Wrench6 = (24.9, 24.6, 24.5, 1664.7, 1639.7, 1638.0)
"""LSB/N (Fx, Fy, Fz) and LSB/N·m (Mx, My, Mz) of a WEF-6A200-class sensor."""

DEFAULT_PRODUCT_INFO = "WEF-6A200-4-RS232 DynPick emulator (ft_sensor_node.sim) SN:EMU00001 FW:1.00"


def _as_wrench6(value: Sequence[float], what: str) -> proto.Wrench6:
    vals = [float(v) for v in value]
    if len(vals) != 6 or not all(math.isfinite(v) for v in vals):
        raise ConfigError(f"{what}: expected 6 finite numbers (N, N·m), got {list(value)!r}")
    return tuple(vals)  # type: ignore[return-value]


class ScriptedWrench:
    """A wrench source from keyframes ``(t_s, (fx, fy, fz, tx, ty, tz))``, sorted by time.

    Args:
        keyframes: at least one; times in s from the emulator's start, strictly increasing.
        interpolate: ``"linear"`` between keyframes, or ``"step"`` (hold until the next one).
        loop: repeat the script with period = last keyframe time (must be > 0).
    """

    def __init__(self, keyframes: Sequence[Tuple[float, Sequence[float]]],
                 interpolate: str = "linear", loop: bool = False):
        if not keyframes:
            raise ConfigError("script.keyframes: at least one keyframe is needed")
        if interpolate not in ("linear", "step"):
            raise ConfigError(f"script.interpolate: expected 'linear' or 'step', got {interpolate!r}")
        times = []
        wrenches = []
        for i, (t, w) in enumerate(keyframes):
            t = float(t)
            if times and not t > times[-1]:
                raise ConfigError(f"script.keyframes[{i}].t: times must increase, got {t} after {times[-1]}")
            times.append(t)
            wrenches.append(_as_wrench6(w, f"script.keyframes[{i}].wrench"))
        if loop and times[-1] <= 0.0:
            raise ConfigError("script.loop: a looping script needs a last keyframe time > 0")
        self.times = times
        self.wrenches = wrenches
        self.interpolate = interpolate
        self.loop = loop

    def __call__(self, t: float) -> proto.Wrench6:
        if self.loop:
            t = t % self.times[-1]
        if t <= self.times[0]:
            return self.wrenches[0]
        if t >= self.times[-1]:
            return self.wrenches[-1]
        # few keyframes: a linear scan is fine
        for i in range(1, len(self.times)):
            if t < self.times[i]:
                t0, t1 = self.times[i - 1], self.times[i]
                w0, w1 = self.wrenches[i - 1], self.wrenches[i]
                if self.interpolate == "step":
                    return w0
                a = (t - t0) / (t1 - t0)
                return tuple(x0 + a * (x1 - x0) for x0, x1 in zip(w0, w1))  # type: ignore
        return self.wrenches[-1]


@dataclass
class EmulatorStats:
    """Counters of what the emulator did since construction."""

    requests: int = 0            # 'R' commands received
    frames_emitted: int = 0      # frames written to the line (corrupted ones included)
    frames_corrupted: int = 0
    frames_dropped: int = 0      # frames withheld by drop() or lost to a full line
    garbage_bytes: int = 0
    requests_lost_in_stall: int = 0
    disconnects: int = 0
    frames_held: int = 0         # frames withheld by hold() (sent later, in the burst)
    bursts: int = 0              # held output released at once
    frames_replaced: int = 0     # frames whose counts replace_counts() set


class DynPickEmulator:
    """A DynPick on a pty. Thread-safe setters; start()/stop(); embeddable in the cell twin.

    Args:
        sensitivities: six LSB/N, LSB/N·m values reported by ``p`` and used to quantise.
        noise_force_n: standard deviation of Gaussian noise on each force axis [N].
        noise_torque_nm: standard deviation on each torque axis [N·m].
        seed: seed of the noise and garbage generator (None: random).
        link_path: if given, a symlink to the current pty slave is kept there, removed while
            disconnected; ``port_path`` then returns it.
        product_info: text answered to ``V``.
        supports_continuous: whether ``S`` starts continuous output (some models lack it).
        continuous_rate_hz: frame rate in continuous mode [Hz].
    """

    def __init__(self, sensitivities: Sequence[float] = DEFAULT_SENSITIVITIES, *,
                 noise_force_n: float = 0.0, noise_torque_nm: float = 0.0,
                 seed: Optional[int] = None, link_path: Optional[str | os.PathLike] = None,
                 product_info: str = DEFAULT_PRODUCT_INFO, supports_continuous: bool = True,
                 continuous_rate_hz: float = 1000.0):
        self.sensitivities = proto.validate_sensitivities(sensitivities, "emulator sensitivities")
        if noise_force_n < 0 or noise_torque_nm < 0:
            raise ConfigError(f"emulator noise must be >= 0, got force {noise_force_n} N, "
                              f"torque {noise_torque_nm} N·m")
        if not continuous_rate_hz > 0:
            raise ConfigError(f"continuous_rate_hz must be > 0, got {continuous_rate_hz}")
        self.noise_force_n = float(noise_force_n)
        self.noise_torque_nm = float(noise_torque_nm)
        self.link_path = Path(link_path) if link_path else None
        self.product_info = product_info
        self.supports_continuous = bool(supports_continuous)
        self.continuous_rate_hz = float(continuous_rate_hz)
        self.stats = EmulatorStats()

        self._lock = threading.Lock()
        self._rng = random.Random(seed)
        self._constant: proto.Wrench6 = (0.0,) * 6  # type: ignore[assignment]
        self._source: Optional[WrenchSource] = None
        self._offset: proto.Wrench6 = (0.0,) * 6  # type: ignore[assignment]
        self._tick = 0
        self._pending_garbage = bytearray()
        self._corrupt_next = 0
        self._drop_next = 0
        self._stall_until = 0.0
        self._hold_until = 0.0
        self._held = bytearray()
        self._held_frames = 0
        self._replace: list = []
        self._continuous = False

        self._t0 = time.monotonic()
        self._master: Optional[int] = None
        self._slave: Optional[int] = None
        self._slave_path: Optional[str] = None
        self._thread: Optional[threading.Thread] = None
        self._wake_r: Optional[int] = None
        self._wake_w: Optional[int] = None
        self._running = False
        self._started = False

    # ---------------------------------------------------------------- lifecycle
    def start(self) -> "DynPickEmulator":
        """Create the pty and serve it from a daemon thread. Returns self."""
        if self._started:
            return self
        self._started = True
        self._t0 = time.monotonic()
        self._open_pty()
        return self

    def stop(self) -> None:
        """Stop serving, close the pty and remove the link."""
        self._started = False
        self._close_pty()

    def __enter__(self) -> "DynPickEmulator":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    @property
    def port_path(self) -> str:
        """Path to open: the link when one was given, else the pty slave."""
        if self.link_path is not None:
            return str(self.link_path)
        if self._slave_path is None:
            raise RuntimeError("emulator not started")
        return self._slave_path

    @property
    def slave_path(self) -> Optional[str]:
        """The current pty slave device (changes on reconnect), None while disconnected."""
        return self._slave_path

    @property
    def connected(self) -> bool:
        return self._master is not None

    @property
    def continuous(self) -> bool:
        """True while continuous output is on."""
        return self._continuous

    def elapsed_s(self) -> float:
        """Seconds since start(): the time the wrench source is evaluated at."""
        return time.monotonic() - self._t0

    # ---------------------------------------------------------------- physical inputs
    def set_wrench(self, force_xyz: Sequence[float], torque_xyz: Sequence[float]) -> None:
        """Apply a constant load: force [N] and torque [N·m] in the sensor frame."""
        w = _as_wrench6(tuple(force_xyz) + tuple(torque_xyz), "set_wrench")
        with self._lock:
            self._constant = w
            self._source = None

    def set_source(self, source: Optional[WrenchSource]) -> None:
        """Drive the load from ``source(t_s) -> 6 values``; None returns to the constant."""
        if source is not None and not callable(source):
            raise ConfigError(f"set_source: expected a callable t -> wrench, got {source!r}")
        with self._lock:
            self._source = source

    def true_wrench(self, t: Optional[float] = None) -> proto.Wrench6:
        """The noise-free load at time ``t`` (default now), before the hardware offset."""
        with self._lock:
            source, constant = self._source, self._constant
        if source is None:
            return constant
        return _as_wrench6(source(self.elapsed_s() if t is None else t), "wrench source")

    @property
    def hardware_offset(self) -> proto.Wrench6:
        """Load zeroed by the last ``O`` command (N, N·m)."""
        with self._lock:
            return self._offset

    # ---------------------------------------------------------------- faults
    def garbage(self, nbytes: int = 32) -> None:
        """Send ``nbytes`` random bytes (CR and LF included) before the next output."""
        with self._lock:
            self._pending_garbage.extend(self._rng.randbytes(int(nbytes)))

    def corrupt(self, frames: int = 1) -> None:
        """Replace one hex digit by a non-hex letter in each of the next ``frames`` frames."""
        with self._lock:
            self._corrupt_next += int(frames)

    def drop(self, frames: int = 1) -> None:
        """Withhold the next ``frames`` frames (their ticks are consumed: a visible gap)."""
        with self._lock:
            self._drop_next += int(frames)

    def stall(self, seconds: float) -> None:
        """Answer nothing for ``seconds``; requests received meanwhile are lost."""
        with self._lock:
            self._stall_until = max(self._stall_until, time.monotonic() + float(seconds))

    def hold(self, seconds: float) -> None:
        """Withhold every output for ``seconds``, then send it all at once (a late burst).

        Unlike :meth:`stall`, requests are answered (sampled when they arrive, ticks consumed)
        and continuous frames keep being produced; they only reach the line when the hold ends.
        """
        with self._lock:
            self._hold_until = max(self._hold_until, time.monotonic() + float(seconds))
        self._wake()

    def replace_counts(self, counts: Sequence[int], frames: int = 1) -> None:
        """Send ``counts`` (six, 0..0xFFFF) instead of the measured ones in the next ``frames``
        frames: a corrupted line that is still a well-formed frame (the format has no checksum)."""
        c = tuple(int(x) for x in counts)
        if len(c) != 6 or not all(0 <= x <= 0xFFFF for x in c):
            raise ConfigError(f"replace_counts: expected 6 counts in 0..0xFFFF, got {counts!r}")
        with self._lock:
            self._replace.extend([c] * int(frames))

    def disconnect(self) -> None:
        """Make the device vanish: the pty closes (the peer's reads fail), the link goes."""
        if self._master is not None:
            self.stats.disconnects += 1
        self._close_pty()

    def reconnect(self) -> None:
        """Bring the device back on a new pty (and re-point the link to it)."""
        if self._started and self._master is None:
            with self._lock:
                self._continuous = False  # a re-plugged sensor starts in request mode
            self._open_pty()

    # ---------------------------------------------------------------- internals
    def _open_pty(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)          # no echo, no CR/LF translation: a clean 8-bit line
        tty.setraw(master)
        os.set_blocking(master, False)
        self._master, self._slave = master, slave
        self._slave_path = os.ttyname(slave)
        self._wake_r, self._wake_w = os.pipe()
        if self.link_path is not None:
            tmp = self.link_path.with_name(self.link_path.name + ".tmp")
            try:
                tmp.unlink()
            except FileNotFoundError:
                pass
            os.symlink(self._slave_path, tmp)
            os.replace(tmp, self.link_path)
        self._running = True
        self._thread = threading.Thread(target=self._serve, name="dynpick-emulator", daemon=True)
        self._thread.start()

    def _close_pty(self) -> None:
        self._running = False
        if self._wake_w is not None:
            try:
                os.write(self._wake_w, b"x")
            except OSError:
                pass
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(2.0)
        self._thread = None
        if self.link_path is not None:
            try:
                if self.link_path.is_symlink():
                    self.link_path.unlink()
            except FileNotFoundError:
                pass
        for name in ("_master", "_slave", "_wake_r", "_wake_w"):
            fd = getattr(self, name)
            setattr(self, name, None)
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self._slave_path = None
        with self._lock:        # what the line held is lost with it
            self._held.clear()
            self._held_frames = 0

    def _frame_bytes(self) -> Optional[bytes]:
        """Sample the source now and build the next frame (None when it is to be dropped)."""
        w = self.true_wrench()
        with self._lock:
            offset = self._offset
            tick = self._tick
            self._tick = (self._tick + 1) % proto.TICK_MODULUS
            drop = self._drop_next > 0
            if drop:
                self._drop_next -= 1
            corrupt = self._corrupt_next > 0
            if corrupt and not drop:
                self._corrupt_next -= 1
            replaced = self._replace.pop(0) if self._replace and not drop else None
            nf, nt = self.noise_force_n, self.noise_torque_nm
            noisy = [w[i] - offset[i] + (self._rng.gauss(0.0, nf if i < 3 else nt)
                                         if (nf if i < 3 else nt) > 0 else 0.0) for i in range(6)]
        if drop:
            self.stats.frames_dropped += 1
            return None
        counts = proto.wrench_to_counts(noisy, self.sensitivities)
        if replaced is not None:
            counts = replaced
            self.stats.frames_replaced += 1
        frame = bytearray(proto.encode_frame(tick, counts))
        if corrupt:
            frame[1 + self._rng.randrange(24)] = ord("G")
            self.stats.frames_corrupted += 1
        return bytes(frame)

    def _send(self, data: bytes, is_frame: bool = False) -> None:
        with self._lock:
            garbage = bytes(self._pending_garbage)
            self._pending_garbage.clear()
        if garbage:
            self.stats.garbage_bytes += len(garbage)
        out = garbage + data
        master = self._master
        if master is None:
            return
        with self._lock:
            holding = time.monotonic() < self._hold_until or bool(self._held)
            if holding:     # keep the order: behind what is held already
                self._held.extend(out)
                self._held_frames += 1 if is_frame else 0
        if holding:
            if is_frame:
                self.stats.frames_held += 1
            return
        try:
            written = os.write(master, out)
        except BlockingIOError:
            written = 0
        except OSError as exc:
            if exc.errno in (errno.EIO, errno.EBADF):
                return
            raise
        if is_frame:
            if written >= len(out):
                self.stats.frames_emitted += 1
            else:
                # the line is full (nobody reads): a real UART would lose the frame too
                self.stats.frames_dropped += 1

    def _wake(self) -> None:
        if self._wake_w is not None:
            try:
                os.write(self._wake_w, b"h")
            except OSError:
                pass

    def _release_held(self) -> Optional[float]:
        """Write held output once the hold is over; returns s until the hold ends (None: none)."""
        with self._lock:
            left = self._hold_until - time.monotonic()
            if left > 0:
                return left
            if not self._held:
                return None
            out = bytes(self._held)
            frames = self._held_frames
        master = self._master
        if master is None:
            return None
        try:
            written = os.write(master, out)   # all at once, as far as the line takes it
        except BlockingIOError:
            written = 0
        except OSError:
            return None
        with self._lock:
            del self._held[:written]
            if not self._held:
                self._held_frames = 0
                self.stats.frames_emitted += frames
                self.stats.bursts += 1
        return None if written >= len(out) else 0.001

    def _stalled(self) -> bool:
        with self._lock:
            return time.monotonic() < self._stall_until

    def _handle(self, cmd: int) -> None:
        c = bytes((cmd,))
        if c == proto.CMD_SINGLE:
            self.stats.requests += 1
            if self._stalled():
                self.stats.requests_lost_in_stall += 1
                return
            frame = self._frame_bytes()
            if frame is not None:
                self._send(frame, is_frame=True)
            return
        if self._stalled():
            return
        if c == proto.CMD_SENSITIVITY:
            self._send(proto.format_sensitivities(self.sensitivities))
        elif c == proto.CMD_PRODUCT_INFO:
            self._send(self.product_info.encode("ascii", errors="replace") + proto.TERMINATOR)
        elif c == proto.CMD_OFFSET_RESET:
            w = self.true_wrench()
            with self._lock:
                self._offset = w
        elif c == proto.CMD_START_CONTINUOUS:
            if self.supports_continuous:
                with self._lock:
                    self._continuous = True
        elif c == proto.CMD_STOP_CONTINUOUS:
            with self._lock:
                self._continuous = False
        # anything else (CR, LF, filter settings this emulator does not model) is ignored

    def _serve(self) -> None:
        master, wake = self._master, self._wake_r
        next_frame = time.monotonic()
        while self._running:
            period = 1.0 / self.continuous_rate_hz     # may be changed while running
            now = time.monotonic()
            if self._continuous:
                timeout = max(0.0, next_frame - now)
            else:
                timeout = 0.5
                next_frame = now
            held_left = self._release_held()
            if held_left is not None:
                timeout = min(timeout, held_left)
            try:
                ready, _, _ = select.select([master, wake], [], [], timeout)
            except (OSError, ValueError):
                return
            if not self._running:
                return
            if wake in ready:
                try:
                    os.read(wake, 64)
                except OSError:
                    return
                if not self._running:
                    return
            if master in ready:
                try:
                    data = os.read(master, 4096)
                except BlockingIOError:
                    data = b""
                except OSError:
                    return
                for b in data:
                    self._handle(b)
            if self._continuous:
                now = time.monotonic()
                while now >= next_frame and self._running:
                    if not self._stalled():
                        frame = self._frame_bytes()
                        if frame is not None:
                            self._send(frame, is_frame=True)
                    next_frame += period
                    if now - next_frame > 0.1:   # fell far behind (process paused): resync
                        next_frame = now + period
