"""The reader thread: connect, poll (or stream) at a fixed rate, reconnect, hand samples over.

``SensorLoop`` owns one :class:`~ft_sensor_node.dynpick_driver.DynPickDriver` and runs it in a
dedicated thread, so a 1 kHz sample rate does not depend on an executor's timer jitter. Every
decoded sample goes to ``on_sample(sample)``; frames that could not be decoded, timeouts and
disconnects are only counted and reported through ``log(level, text)``, never delivered.
Plain Python: the node passes callbacks that publish.

Before a sample is delivered it passes two gates, because a consumer (the arm's force limits)
acts on it as on the present load:

1. the :class:`~ft_sensor_node.plausibility.PlausibilityFilter` (count range, rate limit);
2. the age bound: a sample whose honest stamp (see :mod:`~ft_sensor_node.dynpick_driver`) is
   more than ``max_sample_age_s`` older than the clock at delivery is dropped and counted
   (``samples_dropped_stale``), so a backlog that arrives late never comes out as new data.
"""
from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import math

from ft_sensor_node.dynpick_driver import DeviceInfo, DynPickDriver, Sample
from ft_sensor_node.errors import (ConfigError, DeviceDisconnectedError, DynPickError,
                                   DynPickTimeoutError, FrameError)
from ft_sensor_node.plausibility import (DEFAULT_MAX_FORCE_RATE_N_S, DEFAULT_MAX_TORQUE_RATE_NM_S,
                                         PlausibilityFilter)
from ft_sensor_node.serial_transport import SerialTransport

MAX_RATE_HZ = 1000.0
MAX_CATCH_UP = 20
DEFAULT_MAX_SAMPLE_AGE_S = 0.1
"""A sample older than this at delivery is dropped [s] (the arm's force limits act on it)."""
DEFAULT_CONTINUOUS_RATE_HZ = 1000.0
"""Output rate of the DynPick in continuous mode [Hz] (the emulator's default too)."""

LogFn = Callable[[str, str], None]


def _no_log(level: str, text: str) -> None:
    pass


@dataclass(frozen=True)
class LoopStatus:
    """A consistent snapshot of the loop's state and counters."""

    port: str
    connected: bool
    continuous: bool
    device: Optional[DeviceInfo]
    samples: int          # delivered to on_sample
    frames_garbled: int
    timeouts: int
    tick_gaps: int
    overruns: int         # sample periods skipped because the loop fell far behind
    connects: int
    disconnects: int
    last_error: str
    backlog_bytes_discarded: int = 0    # late bytes drained before requests / older frames of a burst
    backlog_frames_discarded: int = 0   # complete frames among them
    input_backlog_bytes: int = 0        # bytes the OS had buffered at the last read
    samples_dropped_stale: int = 0      # older than max_sample_age_s at delivery
    samples_dropped_out_of_range: int = 0
    samples_dropped_jump: int = 0
    steps_confirmed: int = 0            # rate-limit jumps confirmed by the next sample (published)
    max_sample_age_s: float = DEFAULT_MAX_SAMPLE_AGE_S
    last_stamp_ns: Optional[int] = None  # stamp of the last delivered sample (the loop's clock)
    last_sample_age_s: Optional[float] = None  # clock now - last_stamp_ns, at status() [s]
    last_delivery_age_s: Optional[float] = None  # that sample's age when it was delivered [s]

    @property
    def samples_dropped_implausible(self) -> int:
        return self.samples_dropped_out_of_range + self.samples_dropped_jump


class SensorLoop:
    """Reads a DynPick at ``rate_hz`` in its own thread and survives disconnects.

    Pacing: request *k* is due at ``start + k / rate_hz``. A request that is late by up to
    ``max_catch_up`` periods is sent at once (the schedule catches up, the average rate holds);
    beyond that the missed periods are skipped and counted as ``overruns``.

    Args:
        port: serial device path.
        rate_hz: request rate in polling mode, 0 < rate_hz <= 1000 [Hz].
        on_sample: called in the reader thread with each decoded :class:`Sample`.
        sensitivities: six values, or None/empty to read them from the sensor (``p``).
        reconnect_period_s: wait between attempts to (re)open the device [s].
        continuous: use the sensor's continuous output (``S``) instead of ``R`` polling; if
            no frame comes, the loop falls back to polling.
        frame_timeout_s: longest wait for one frame [s].
        max_sample_age_s: samples older than this at delivery are dropped [s].
        max_force_rate_n_s, max_torque_rate_nm_s: rate limits of the plausibility filter
            [N/s, N·m/s].
        continuous_rate_hz: the sensor's output rate in continuous mode [Hz]; older frames of
            a burst are stamped one period earlier per tick.
        clock: stamps samples [ns]; the node passes its ROS clock.
        log: ``log(level, text)`` with level in debug/info/warn/error.
        transport_factory: builds the transport from the port (the seam tests may replace).
    """

    def __init__(self, port: str, rate_hz: float, on_sample: Callable[[Sample], None], *,
                 sensitivities: Optional[Sequence[float]] = None, reconnect_period_s: float = 1.0,
                 continuous: bool = False, frame_timeout_s: float = 0.05,
                 max_sample_age_s: float = DEFAULT_MAX_SAMPLE_AGE_S,
                 max_force_rate_n_s: float = DEFAULT_MAX_FORCE_RATE_N_S,
                 max_torque_rate_nm_s: float = DEFAULT_MAX_TORQUE_RATE_NM_S,
                 continuous_rate_hz: float = DEFAULT_CONTINUOUS_RATE_HZ,
                 clock: Callable[[], int] = time.time_ns, log: LogFn = _no_log,
                 transport_factory: Callable[[str], SerialTransport] = SerialTransport):
        if not 0.0 < float(rate_hz) <= MAX_RATE_HZ:
            raise ConfigError(f"rate_hz must be in (0, {MAX_RATE_HZ:g}], got {rate_hz!r}")
        for name, value in (("max_sample_age_s", max_sample_age_s),
                            ("continuous_rate_hz", continuous_rate_hz)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be finite and > 0, got {value!r}")
        if not float(reconnect_period_s) > 0.0:
            raise ConfigError(f"reconnect_period_s must be > 0, got {reconnect_period_s!r}")
        if not float(frame_timeout_s) > 0.0:
            raise ConfigError(f"read_timeout_s must be > 0, got {frame_timeout_s!r}")
        self.port = port
        self.rate_hz = float(rate_hz)
        self.max_catch_up = MAX_CATCH_UP
        self.on_sample = on_sample
        self.reconnect_period_s = float(reconnect_period_s)
        self.want_continuous = bool(continuous)
        self.log = log
        self.driver = DynPickDriver(transport_factory(port), sensitivities, clock=clock)
        self.driver.frame_timeout_s = float(frame_timeout_s)
        self.driver.continuous_period_s = 1.0 / float(continuous_rate_hz)
        self.max_sample_age_s = float(max_sample_age_s)
        self._max_age_ns = int(self.max_sample_age_s * 1e9)
        self.plausibility = PlausibilityFilter(max_force_rate_n_s, max_torque_rate_nm_s)
        self.clock = clock
        self._stale = 0
        self._last_stamp_ns: Optional[int] = None
        self._last_delivery_age_s: Optional[float] = None
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._commands: "queue.Queue[tuple[str, threading.Event, list]]" = queue.Queue()
        self._lock = threading.Lock()
        self._delivered = 0
        self._overruns = 0
        self._last_error = ""

    # ---------------------------------------------------------------- control
    def start(self) -> "SensorLoop":
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="dynpick-reader", daemon=True)
            self._thread.start()
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop the reader thread (waits up to ``timeout_s``) and close the port."""
        self._stop.set()
        thread = self._thread
        if thread is not None:
            thread.join(timeout_s)
            if not thread.is_alive():
                self._thread = None
        if self._thread is None:
            self.driver.close()

    @property
    def running(self) -> bool:
        """True while the reader thread is alive (also after a :meth:`stop` that timed out)."""
        return self._thread is not None and self._thread.is_alive()

    def request_offset_reset(self, timeout_s: float = 1.0) -> bool:
        """Send the hardware offset reset (``O``) from the reader thread; True once sent."""
        done = threading.Event()
        result: list = []
        self._commands.put(("offset_reset", done, result))
        return done.wait(timeout_s) and bool(result and result[0])

    def status(self) -> LoopStatus:
        d = self.driver
        with self._lock:
            return LoopStatus(
                port=self.port, connected=d.connected, continuous=d.continuous, device=d.info,
                samples=self._delivered, frames_garbled=d.stats.frames_garbled,
                timeouts=d.stats.timeouts, tick_gaps=d.stats.tick_gaps, overruns=self._overruns,
                connects=d.stats.connects, disconnects=d.stats.disconnects,
                last_error=self._last_error,
                backlog_bytes_discarded=d.stats.backlog_bytes_discarded,
                backlog_frames_discarded=d.stats.backlog_frames_discarded,
                input_backlog_bytes=d.input_backlog_bytes,
                samples_dropped_stale=self._stale,
                samples_dropped_out_of_range=self.plausibility.stats.out_of_range,
                samples_dropped_jump=self.plausibility.stats.jumps,
                steps_confirmed=self.plausibility.stats.steps_confirmed,
                max_sample_age_s=self.max_sample_age_s, last_stamp_ns=self._last_stamp_ns,
                last_sample_age_s=(None if self._last_stamp_ns is None
                                   else (self.clock() - self._last_stamp_ns) / 1e9),
                last_delivery_age_s=self._last_delivery_age_s)

    # ---------------------------------------------------------------- thread
    def _error(self, level: str, text: str) -> None:
        with self._lock:
            self._last_error = text
        self.log(level, text)

    def _run_commands(self) -> None:
        while True:
            try:
                name, done, result = self._commands.get_nowait()
            except queue.Empty:
                return
            ok = False
            if name == "offset_reset" and self.driver.connected:
                self.driver.reset_offset()
                self.plausibility.reset()    # the zero moves: a step is expected, not corruption
                ok = True
            result.append(ok)
            done.set()

    def _connect(self) -> bool:
        try:
            info = self.driver.connect()
        except DynPickError as exc:
            text = (f"DynPick on {self.port} not available: {exc}; retrying every "
                    f"{self.reconnect_period_s:g} s")
            # say it once, not every retry
            self._error("debug" if text == self._last_error else "warn", text)
            return False
        src = "device ('p')" if info.sensitivities_from_device else "parameter"
        self.log("info", f"DynPick connected on {self.port}: {info.product_info!r}; sensitivities "
                         f"{list(info.sensitivities)} LSB/N, LSB/N·m from {src}")
        self.plausibility.reset()
        if self.want_continuous:
            self.driver.start_continuous()
        return True

    def _accept(self, sample: Sample) -> None:
        """Pass a driver sample through the plausibility filter and the age bound."""
        for s in self.plausibility.push(sample):
            self._deliver(s)

    def _deliver(self, sample: Sample) -> None:
        age_ns = self.clock() - sample.stamp_ns
        if age_ns > self._max_age_ns:
            with self._lock:
                self._stale += 1
            return
        try:
            self.on_sample(sample)
        except Exception as exc:  # a failing consumer must not stop the sensor
            self._error("error", f"on_sample failed: {exc!r}")
            return
        with self._lock:
            self._delivered += 1
            self._last_stamp_ns = sample.stamp_ns
            self._last_delivery_age_s = age_ns / 1e9

    def _run(self) -> None:
        period = 1.0 / self.rate_hz
        quiet_stream = 0
        while not self._stop.is_set():
            if not self.driver.connected:
                self._run_commands()
                if not self._connect():
                    self._stop.wait(self.reconnect_period_s)
                    continue
                next_t = time.monotonic()
                quiet_stream = 0
            try:
                self._run_commands()
                if self.driver.continuous:
                    try:
                        sample = self.driver.read_continuous()
                        quiet_stream = 0
                    except DynPickTimeoutError:
                        quiet_stream += 1
                        if quiet_stream >= 3 and self.driver.stats.samples == 0:
                            self.log("warn", "the sensor does not stream (no frames after 'S'); "
                                             f"polling with 'R' at {self.rate_hz:g} Hz instead")
                            self.driver.stop_continuous()
                            self.want_continuous = False
                        continue
                else:
                    now = time.monotonic()
                    if next_t > now:
                        time.sleep(next_t - now)
                    next_t += period
                    late = time.monotonic() - next_t
                    if late > self.max_catch_up * period:
                        # too far behind (the process was not scheduled): give those periods up
                        skipped = int(late / period)
                        with self._lock:
                            self._overruns += skipped
                        next_t += skipped * period
                    # a shorter delay is caught up: the next requests go out back to back
                    sample = self.driver.read_once()
                self._accept(sample)
            except (DynPickTimeoutError, FrameError) as exc:
                self.log("debug", str(exc))
            except DeviceDisconnectedError as exc:
                self.driver.mark_disconnected()
                self._error("error", f"DynPick on {self.port} disconnected: {exc}")
            except DynPickError as exc:
                self._error("error", f"DynPick error: {exc}")
                self.driver.mark_disconnected()
        if self._stop.is_set() and self._thread is None:
            self.driver.close()      # stop() gave up waiting: the port is closed here instead
