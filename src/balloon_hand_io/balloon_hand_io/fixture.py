"""Fixture: the three balloon hands as one object (apply heights, grip, release, read state).

Owns the CANopen network, the three :class:`~balloon_hand_io.canopen_devices.HeightModule`s,
the :class:`~balloon_hand_io.canopen_devices.VacuumIO` node, the master heartbeat and the
:class:`~balloon_hand_io.watchdog.Watchdog`. A monitor thread evaluates the watchdog at
``watchdog.monitor_rate_hz`` and at once on every EMCY, drive state change and boot-up; new
faults go to the ``on_fault`` listeners before the safe state is applied (quick stop of every
drive still reachable; vacuum kept on at every holding hand).

Every command passes the :class:`~balloon_hand_io.interlock.Interlock` first (arming, holding,
arm idle, layout validity); a refused one raises an
:class:`~balloon_hand_io.errors.InterlockError` before anything is sent, and is counted in
:meth:`Fixture.diagnostics`. The holding latch of a hand is set when vacuum was commanded and
the holding threshold reached; only an explicit release clears it, so a valve that vents on its
own (fails open) is a ``vacuum_lost`` fault, never a silent release.

Example::

    fixture = Fixture(load_config(), BusConfig("virtual", "cell"))
    fixture.start()
    fixture.arm(True)
    fixture.apply_heights({1: 0.06, 2: 0.055, 3: 0.07})
    fixture.grip()
    fixture.set_arm_status(False)                       # the arm reports: no operation runs
    fixture.release(release_holding=True)               # the product is supported otherwise
    fixture.read_state()
    fixture.stop()

Heights are module heights [m]; :meth:`FixtureConfig.module_height_for` maps a layout hand's
object-frame z to one. Pressures are gauge [Pa], vacuum negative.
"""
from __future__ import annotations

import logging
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Callable, Iterable, Optional

import can
import canopen

from .canopen_devices import HeightModule, VacuumIO, Valve, open_network
from .config import BusConfig, FixtureConfig
from .errors import (BalloonHandIoError, BusyError, CanBusError, DeviceNotFoundError,
                     FaultActiveError, HomingError, InterlockError)
from .interlock import Interlock
from .watchdog import Fault, Watchdog, WatchdogInputs

__all__ = ["Fixture", "HandReading", "MoveOutcome", "GripOutcome", "DeviceDiagnostic"]

log = logging.getLogger(__name__)

Feedback = Optional[Callable[[dict[int, float]], None]]
Cancel = Optional[Callable[[], bool]]


@dataclass(frozen=True)
class HandReading:
    """Measured state of one hand (see fixture_msgs/HandState)."""

    hand_id: int
    height_m: float
    target_height_m: float
    in_position: bool
    valve: Valve
    pressure_pa: float
    holding: bool
    fault: bool
    fault_reason: str


@dataclass(frozen=True)
class MoveOutcome:
    success: bool
    heights: dict[int, float]       # confirmed (success) or last measured heights [m]
    message: str
    canceled: bool = False


@dataclass(frozen=True)
class GripOutcome:
    success: bool
    holding: dict[int, bool]        # per requested hand
    pressures_pa: dict[int, float]
    message: str
    canceled: bool = False


@dataclass(frozen=True)
class DeviceDiagnostic:
    name: str
    hardware_id: str
    level: str                      # "ok" | "warn" | "error"
    message: str
    values: dict[str, str] = field(default_factory=dict)


class Fixture:
    """The fixture's devices behind one thread-safe facade.

    Args:
        config: the parameter file.
        bus: the CAN bus to open.
        holding_threshold_pa: default grip threshold [Pa, positive magnitude]; None = YAML value.
        grip_timeout_s: default grip/release timeout [s]; None = YAML value.
        require_arming: motion and venting need :meth:`arm` (False: always armed, for benches
            and tests that are not about arming; the holding interlock applies regardless).
        arm_status_timeout_s: an arm status (:meth:`set_arm_status`) older than this is stale.
        arm_status_source: how refusals name the arm status (the node's topic).
    """

    def __init__(self, config: FixtureConfig, bus: BusConfig,
                 holding_threshold_pa: Optional[float] = None, grip_timeout_s: Optional[float] = None,
                 require_arming: bool = True, arm_status_timeout_s: float = 0.5,
                 arm_status_source: str = "iiwa/operation_active"):
        self.config = config
        self.bus = bus
        self.holding_threshold_pa = holding_threshold_pa or config.vacuum.holding_threshold_pa
        self.grip_timeout_s = grip_timeout_s or config.vacuum.grip_timeout_s
        self.watchdog = Watchdog(config.heartbeat.timeout_s, config.vacuum.loss_threshold_pa,
                                 config.vacuum.loss_debounce_s,
                                 heartbeat_grace_s=config.heartbeat.producer_period_s,
                                 stall_s=config.watchdog.stall_s,
                                 stall_settle_s=config.watchdog.stall_settle_s)
        self.interlock = Interlock(require_arming, arm_status_timeout_s, arm_status_source)
        self.on_fault: list[Callable[[Fault], None]] = []
        self.on_cleared: list[Callable[[], None]] = []
        self.network: Optional[canopen.Network] = None
        self.modules: dict[int, HeightModule] = {}
        self.io: Optional[VacuumIO] = None
        self._hb_task = None
        self._lock = threading.RLock()              # guards latches and commanded state
        self._motion_lock = threading.Lock()        # one apply_heights at a time
        self._grip_lock = threading.Lock()          # one grip/release at a time
        self._update = threading.Condition()        # notified on every TPDO
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._monitor: Optional[threading.Thread] = None
        self._supervisor: Optional[threading.Thread] = None
        self.ready = threading.Event()
        self._holding: dict[int, bool] = {h: False for h in config.hand_ids}
        self._commanded: dict[int, Optional[Valve]] = {h: None for h in config.hand_ids}
        self._bus_error: Optional[str] = None
        self._rebooted: set[int] = set()
        self._stopped_for_fault: set[int] = set()
        self._blow_timers: dict[int, threading.Timer] = {}
        self._disarms = 0                           # counts arm(False): a running move halts on a change
        self._started_once = False                  # homing after the first start = a re-home

    # ------------------------------------------------------------------ life cycle
    def start(self, timeout_s: Optional[float] = None) -> None:
        """Open the bus, find every device (heartbeat), commission and enable them (homing a drive
        that is not homed), then start monitoring. Blocks; raises on failure (and cleans up).

        Raises:
            CanBusError: the bus cannot be opened.
            DeviceNotFoundError: some device did not answer within ``timeout_s``.
            BalloonHandIoError: commissioning failed (SDO abort, homing error, ...).
        """
        timeout_s = timeout_s or self.config.bus.startup_timeout_s
        if self.ready.is_set():
            return
        try:
            self._connect(timeout_s)
        except BaseException:
            self._disconnect()
            raise
        self._bus_error = None
        self._stop.clear()
        self._monitor = threading.Thread(target=self._monitor_loop, name="fixture-monitor", daemon=True)
        self._monitor.start()
        self._started_once = True
        self.ready.set()
        log.info("fixture ready: hands %s on %s:%s", self.config.hand_ids, self.bus.interface,
                 self.bus.channel)

    def start_background(self, retry_s: float = 1.0,
                         on_error: Optional[Callable[[BaseException], None]] = None) -> None:
        """Call :meth:`start` in a thread until it succeeds (or :meth:`stop`). After the first
        ``bus.startup_timeout_s`` without success a latched ``bus_error`` fault is raised."""
        def run():
            begin = time.monotonic()
            attempt_s = min(1.0, self.config.bus.startup_timeout_s)   # short attempts: stop() stays quick
            while not self._stop.is_set():
                try:
                    self.start(timeout_s=attempt_s)
                    return
                except BalloonHandIoError as exc:
                    if time.monotonic() - begin < self.config.bus.startup_timeout_s:
                        self._stop.wait(0.1)
                        continue
                    if on_error:
                        on_error(exc)
                    self._bus_error = f"startup failed: {exc}"
                    self._evaluate()
                    self._stop.wait(retry_s)

        self._stop.clear()
        self._supervisor = threading.Thread(target=run, name="fixture-startup", daemon=True)
        self._supervisor.start()

    def _connect(self, timeout_s: float) -> None:
        cfg = self.config
        self.network = open_network(self.bus)
        try:
            self._hb_task = self.network.send_periodic(0x700 + cfg.bus.master_node_id, [0x05],
                                                       cfg.bus.master_heartbeat_period_s)
        except (can.CanError, OSError) as exc:
            raise CanBusError(f"cannot send the master heartbeat: {exc}") from None
        self.modules = {h: HeightModule(self.network, cfg, h) for h in cfg.hand_ids}
        self.io = VacuumIO(self.network, cfg)
        for device in self._devices():
            device.listeners.append(self._on_device_event)
        deadline = time.monotonic() + timeout_s
        missing = [d.node_id for d in self._devices()
                   if not d.wait_heartbeat(max(0.0, deadline - time.monotonic()))]
        if missing:
            raise DeviceNotFoundError(missing, timeout_s)
        self.io.configure()
        status = self.io.status()
        with self._lock:
            for hand_id in cfg.hand_ids:                # adopt what the valves already do
                self._commanded[hand_id] = status.valves[hand_id] if status else None
                # a latch survives a bus reopen: only an explicit release clears it
                self._holding[hand_id] = self._holding[hand_id] or bool(
                    status and status.valves[hand_id] == Valve.VACUUM
                    and status.pressures_pa[hand_id] <= -self.holding_threshold_pa)
        for module in self.modules.values():
            module.configure()
            state = module.status()
            if state is not None and state.faulted:
                log.warning("hand %d drive is in FAULT (0x%04X) at start-up; reset faults to enable it",
                            module.hand_id, module.error_code())
                continue
            if module.enable() and self._started_once:
                self.interlock.invalidate_layout(module.hand_id, "re-homed")

    def _reopen_bus(self) -> None:
        """Close and reopen the bus and re-commission every device (keeps the latched faults)."""
        self.ready.clear()
        self._stop.set()
        if self._monitor is not None and self._monitor is not threading.current_thread():
            self._monitor.join(3.0)
        self._monitor = None
        self._disconnect()
        self._stop.clear()
        self.start()

    def _disconnect(self) -> None:
        if self._hb_task is not None:
            try:
                self._hb_task.stop()
            except Exception:
                pass
            self._hb_task = None
        if self.network is not None:
            try:
                self.network.disconnect()
            except Exception as exc:
                log.debug("disconnect: %s", exc)
            self.network = None
        self.modules, self.io = {}, None

    def stop(self) -> None:
        """Stop monitoring and leave the bus. Devices keep their outputs (valves stay as they are);
        the drives see the master heartbeat stop and quick-stop themselves."""
        self._stop.set()
        self.ready.clear()
        for timer in list(self._blow_timers.values()):
            timer.cancel()
        for thread in (self._supervisor, self._monitor):
            if thread is not None and thread is not threading.current_thread():
                thread.join(3.0)
        self._supervisor = self._monitor = None
        self._disconnect()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()

    def _devices(self) -> list:
        return [*self.modules.values(), *([self.io] if self.io else [])]

    # ------------------------------------------------------------------ monitoring
    def _on_device_event(self, event: str, device) -> None:
        """Called from canopen's receive thread: never block here."""
        if event == "tpdo":
            with self._update:
                self._update.notify_all()
            return
        if event == "bootup" and device.configured:
            with self._lock:
                self._rebooted.add(device.node_id)
            if isinstance(device, HeightModule):        # its position counter starts from scratch
                self.interlock.invalidate_layout(device.hand_id, "rebooted")
        if event == "bus_error" and self.ready.is_set():
            self._bus_error = f"node {device.node_id}: {device.last_bus_error}"
        self._wake.set()

    def _monitor_loop(self) -> None:
        period = 1.0 / self.config.watchdog.monitor_rate_hz
        while not self._stop.is_set():
            self._wake.wait(period)
            self._wake.clear()
            if self._stop.is_set():
                break
            try:
                self._evaluate()
            except Exception:                               # the watchdog must keep running
                log.exception("fixture monitor step failed")

    def _inputs(self) -> WatchdogInputs:
        node_hands = {m.node_id: h for h, m in self.modules.items()}
        heartbeats = {m.node_id: m.last_heartbeat_s for m in self.modules.values()}
        if self.io is not None:
            node_hands[self.io.node_id] = 0
            heartbeats[self.io.node_id] = self.io.last_heartbeat_s
        if not heartbeats:                                  # not connected (startup failed)
            node_hands = {h.drive_node_id: h.id for h in self.config.hands}
            node_hands[self.config.vacuum.node_id] = 0
            heartbeats = {n: None for n in node_hands}
        statuswords, codes, pressures = {}, {}, {}
        for hand_id, module in self.modules.items():
            status = module.status()
            statuswords[hand_id] = status.statusword if status else None
            if status is not None and status.faulted:
                codes[hand_id] = module.cached_error_code()
        io_status = self.io.status() if self.io else None
        for hand_id in self.config.hand_ids:
            pressures[hand_id] = io_status.pressures_pa[hand_id] if io_status else None
        with self._lock:
            holding = dict(self._holding)
            rebooted = set(self._rebooted)
        return WatchdogInputs(now_s=time.monotonic(), heartbeats=heartbeats, node_hands=node_hands,
                              statuswords=statuswords, drive_error_codes=codes,
                              pressures_pa=pressures, holding=holding, bus_error=self._bus_error,
                              rebooted=rebooted)

    def _update_holding(self) -> None:
        io_status = self.io.status() if self.io else None
        if io_status is None:
            return
        with self._lock:
            for hand_id in self.config.hand_ids:
                if (self._commanded[hand_id] == Valve.VACUUM and io_status.valves[hand_id] == Valve.VACUUM
                        and io_status.pressures_pa[hand_id] <= -self.holding_threshold_pa):
                    self._holding[hand_id] = True

    def _evaluate(self) -> None:
        network = self.network
        if network is not None and self.ready.is_set():
            try:
                network.check()                             # the receive thread died?
            except Exception as exc:
                self._bus_error = f"CAN receive failed: {type(exc).__name__}: {exc}"
        self._update_holding()
        inputs = self._inputs()
        report = self.watchdog.update(inputs)
        if self.watchdog.stall_guard.just_stalled:
            log.warning("fixture monitor was not scheduled for %.2f s; heartbeat deadlines wait %.2f s "
                        "while the queued frames are worked off", self.watchdog.stall_guard.last_stall_s,
                        self.watchdog.stall_guard.settle_s)
        for fault in report.new_faults:
            log.error("fixture fault %s (hand %d): %s", fault.code, fault.hand_id, fault.description)
            for listener in list(self.on_fault):
                try:
                    listener(fault)
                except Exception:
                    log.exception("fault listener failed")
        if report.safe_state is not None:
            self._apply_safe_state(report.safe_state.keep_vacuum, inputs)

    def _alive(self, node_id: int, inputs: WatchdogInputs) -> bool:
        last = inputs.heartbeats.get(node_id)
        return (not inputs.bus_error and last is not None
                and inputs.now_s - last <= self.config.heartbeat.timeout_s)

    def _apply_safe_state(self, keep_vacuum: Iterable[int], inputs: WatchdogInputs) -> None:
        """Quick-stop every reachable drive once per fault episode; hold vacuum where holding."""
        for hand_id, module in self.modules.items():
            if hand_id in self._stopped_for_fault or not self._alive(module.node_id, inputs):
                continue
            status = module.status()
            self._stopped_for_fault.add(hand_id)
            if status is not None and status.state == "OPERATION ENABLED":
                try:
                    module.quick_stop()
                    log.warning("hand %d drive quick-stopped (safe state)", hand_id)
                except BalloonHandIoError as exc:
                    log.error("hand %d: quick stop failed: %s", hand_id, exc)
        io = self.io
        if io is None or not self._alive(io.node_id, inputs):
            return
        status = io.status()
        missing = {h: Valve.VACUUM for h in keep_vacuum if status and status.valves[h] != Valve.VACUUM}
        if missing:
            try:
                io.set_valves(missing)
                log.warning("vacuum restored at hands %s (safe state)", sorted(missing))
            except BalloonHandIoError as exc:
                log.error("cannot restore vacuum at hands %s: %s", sorted(missing), exc)

    # ------------------------------------------------------------------ faults
    @property
    def faults(self) -> list[Fault]:
        return self.watchdog.active

    def _interlock(self, what: str) -> None:
        if not self.ready.is_set():
            raise FaultActiveError(f"{what} refused: the fixture is not connected")
        active = self.watchdog.active
        if active:
            reasons = "; ".join(f"{f.code} hand {f.hand_id}: {f.description}" for f in active)
            raise FaultActiveError(f"{what} refused while a fault is latched ({reasons}); "
                                   f"call reset_faults once the cause is gone")

    def _holding_hands(self) -> list[int]:
        with self._lock:
            return [h for h in self.config.hand_ids if self._holding[h]]

    @contextmanager
    def _refusals(self):
        """Counts a command refused inside (interlock or latched fault) before passing it on."""
        try:
            yield
        except (InterlockError, FaultActiveError) as exc:
            self.interlock.record_refusal(str(exc))
            raise

    # ------------------------------------------------------------------ arming
    @property
    def armed(self) -> bool:
        return self.interlock.armed

    @property
    def layout_applied(self) -> bool:
        return self.interlock.layout_applied

    def arm(self, on: bool) -> tuple[bool, str]:
        """Arm (motion and venting allowed) or disarm. Disarming halts every module still moving
        (a running :meth:`apply_heights` ends "halted"): the operator's way to stop the fixture.

        Returns:
            (True, message saying the new state)
        """
        self.interlock.arm(on)
        if on:
            return True, "armed" if self.interlock.require_arming else "armed (require_arming is off)"
        with self._lock:
            self._disarms += 1
        moving = [h for h, m in self.modules.items()
                  if (st := m.status()) is not None and st.enabled and not m.in_position(st)]
        self._halt(moving)
        halted = f"; halted hands {moving}" if moving else ""
        return True, ("disarmed" if self.interlock.require_arming
                      else "disarmed (require_arming is off: still counts as armed)") + halted

    def set_arm_status(self, operation_active: bool) -> None:
        """The arm reported whether an operation runs (``iiwa/operation_active``), just now."""
        self.interlock.set_arm_status(operation_active)

    def reset_faults(self) -> tuple[bool, str]:
        """Try to clear every latched fault: re-commission rebooted devices, fault-reset drives,
        then clear what has no cause any more; on success re-enable quick-stopped drives.

        Returns:
            (all clear, message naming what remains or what was done)
        """
        if not self.ready.is_set():
            return False, "the fixture is not connected: " + (self._bus_error or "starting")
        actions: list[str] = []
        with self._lock:
            rebooted = set(self._rebooted)
        for device in self._devices():
            if device.node_id in rebooted:
                try:
                    device.configure()
                    with self._lock:
                        self._rebooted.discard(device.node_id)
                    actions.append(f"node {device.node_id} re-commissioned")
                except BalloonHandIoError as exc:
                    actions.append(f"node {device.node_id} not re-commissioned: {exc}")
        for hand_id, module in self.modules.items():
            status = module.status()
            if status is not None and status.faulted:
                try:
                    ok = module.reset_fault()
                    actions.append(f"hand {hand_id} drive fault reset {'done' if ok else 'refused'}")
                except BalloonHandIoError as exc:
                    actions.append(f"hand {hand_id} drive fault reset failed: {exc}")
        if self._bus_error:
            try:
                if self.network is not None:
                    self.network.check()
            except Exception as exc:                        # the receive thread died: reopen the bus
                try:
                    self._reopen_bus()
                    actions.append(f"bus reopened after {type(exc).__name__}")
                except BalloonHandIoError as reopen_exc:
                    return False, f"faults remain: the CAN bus cannot be reopened: {reopen_exc}"
            try:
                for device in self._devices():
                    device.sdo_read(0x1000)
                self._bus_error = None
            except BalloonHandIoError as exc:
                actions.append(f"bus still failing: {exc}")
        # give every device one TPDO cycle so the watchdog judges fresh values
        cycle = max(self.config.modules.tpdo_event_timer_s, self.config.vacuum.tpdo_event_timer_s)
        time.sleep(2 * cycle)
        self._update_holding()
        remaining = self.watchdog.reset(self._inputs())
        if remaining:
            reasons = "; ".join(f"{f.code} hand {f.hand_id}: {f.description}" for f in remaining)
            return False, f"faults remain: {reasons}" + (f" ({'; '.join(actions)})" if actions else "")
        holding = self._holding_hands()
        for hand_id, module in self.modules.items():
            status = module.status()
            if status is not None and status.state != "OPERATION ENABLED":
                try:
                    # homing moves the module: never under a held product
                    if module.enable(allow_homing=not holding):
                        self.interlock.invalidate_layout(hand_id, "re-homed")
                        actions.append(f"hand {hand_id} drive re-homed and re-enabled")
                    else:
                        actions.append(f"hand {hand_id} drive re-enabled")
                except HomingError as exc:
                    return False, (f"hand {hand_id} drive not re-enabled: {exc}; the fixture holds the object "
                                   f"with hands {holding}: release, then reset faults again")
                except BalloonHandIoError as exc:
                    return False, f"hand {hand_id} drive cannot be re-enabled: {exc}"
        self._stopped_for_fault.clear()
        for listener in list(self.on_cleared):
            try:
                listener()
            except Exception:
                log.exception("clear listener failed")
        return True, "faults cleared" + (f" ({'; '.join(actions)})" if actions else "")

    # ------------------------------------------------------------------ motion
    def _wait_update(self, timeout_s: float) -> None:
        with self._update:
            self._update.wait(timeout_s)

    def heights(self) -> dict[int, float]:
        out = {}
        for hand_id, module in self.modules.items():
            status = module.status()
            out[hand_id] = status.position_m if status else float("nan")
        return out

    def move_hand(self, hand_id: int, height_m: float) -> None:
        """Start one module's move (no wait). Interlocked like :meth:`apply_heights`."""
        self.hand_command(hand_id, height_m=height_m)

    def _check_move(self, what: str, heights: dict[int, float]) -> None:
        self._interlock(what)
        self.interlock.check_motion(what, self._holding_hands())
        for hand_id, height in heights.items():
            self.modules[hand_id].check_limits(height)

    def _check_valve(self, hand_id: int, valve: Valve) -> None:
        what = f"valve {valve.name} at hand {hand_id}"
        if not self.ready.is_set() or self.io is None:
            raise FaultActiveError(f"{what} refused: the fixture is not connected")
        if valve == Valve.VACUUM:
            self.interlock.check_grip(what, [hand_id], self._holding_hands())
        else:
            self.interlock.check_vent_command(what, self._holding_hands())

    def hand_command(self, hand_id: int, height_m: Optional[float] = None,
                     valve: Optional[Valve] = None) -> None:
        """One direct command (fixture_msgs/HandCommand): start a move to ``height_m`` (no wait)
        and/or switch the valve. Both parts are checked before either is carried out, so a
        refused command changes nothing.

        Raises (before anything is sent):
            KeyError (unknown hand), FaultActiveError, InterlockError, HeightLimitError.
        """
        if hand_id not in self.config.hand_ids:
            raise KeyError(f"unknown hand id {hand_id}")
        with self._refusals():
            if height_m is not None:
                self._check_move(f"moving hand {hand_id}", {hand_id: height_m})
            if valve is not None:
                self._check_valve(hand_id, Valve(valve))
        if height_m is not None:
            self.modules[hand_id].move_to(height_m)
        if valve is not None:
            self._switch_valve(hand_id, Valve(valve))

    def apply_heights(self, heights: dict[int, float], timeout_s: Optional[float] = None,
                      feedback: Feedback = None, cancel: Cancel = None) -> MoveOutcome:
        """Move the given modules to their heights [m] and wait until every one confirms.

        Confirmed means: OPERATION ENABLED, statusword target reached, set-point handshake done,
        and position actual within the position window of the set-point.

        Disarming (:meth:`arm` False) while the modules move halts them ("halted: disarmed").
        A success confirms the layout at these hands (a grip refused after a module reboot is
        allowed again once every rebooted module's height was applied).

        Raises (before anything moves):
            HeightLimitError, FaultActiveError (latched fault), InterlockError (not armed, or
            the fixture is holding), BusyError.
        """
        timeout_s = timeout_s or self.config.modules.move_timeout_s
        unknown = set(heights) - set(self.config.hand_ids)
        if unknown:
            raise KeyError(f"unknown hand ids {sorted(unknown)}")
        if not self._motion_lock.acquire(blocking=False):
            raise BusyError("another apply_heights is running")
        try:
            with self._refusals():
                self._check_move("apply heights", heights)
            with self._lock:
                disarms = self._disarms
            start = time.monotonic()
            try:
                for hand_id, height in sorted(heights.items()):
                    self.modules[hand_id].move_to(height)
            except BalloonHandIoError as exc:
                self._halt(heights)
                return MoveOutcome(False, self.heights(), f"move not started: {exc}")
            deadline = start + timeout_s
            while True:
                statuses = {h: self.modules[h].status() for h in heights}
                if all(self.modules[h].in_position(s) for h, s in statuses.items()):
                    confirmed = {h: s.position_m for h, s in statuses.items()}
                    self.interlock.layout_confirmed(confirmed)
                    return MoveOutcome(True, confirmed, f"confirmed in {time.monotonic() - start:.3f} s")
                with self._lock:
                    disarmed = self._disarms != disarms
                if disarmed:
                    self._halt(heights)
                    return MoveOutcome(False, self.heights(), "halted: the fixture was disarmed")
                if self.watchdog.active:
                    fault = self.watchdog.active[0]
                    return MoveOutcome(False, self.heights(), f"aborted by fault {fault.code} "
                                       f"(hand {fault.hand_id}): {fault.description}")
                if cancel is not None and cancel():
                    self._halt(heights)
                    return MoveOutcome(False, self.heights(), "canceled", canceled=True)
                if time.monotonic() > deadline:
                    self._halt(heights)
                    late = [h for h, s in statuses.items() if not self.modules[h].in_position(s)]
                    return MoveOutcome(False, self.heights(),
                                       f"hands {late} not in position within {timeout_s:.1f} s")
                if feedback is not None:
                    feedback(self.heights())
                self._wait_update(0.05)
        finally:
            self._motion_lock.release()

    def _halt(self, hand_ids: Iterable[int]) -> None:
        for hand_id in hand_ids:
            try:
                self.modules[hand_id].halt()
            except BalloonHandIoError as exc:
                log.error("hand %d: halt failed: %s", hand_id, exc)

    # ------------------------------------------------------------------ vacuum
    def _hands(self, hand_ids: Optional[Iterable[int]]) -> list[int]:
        hands = list(hand_ids) if hand_ids else self.config.hand_ids
        unknown = set(hands) - set(self.config.hand_ids)
        if unknown:
            raise KeyError(f"unknown hand ids {sorted(unknown)}")
        return hands

    def _pressures(self, hands: list[int]) -> dict[int, float]:
        status = self.io.status() if self.io else None
        return {h: (status.pressures_pa[h] if status else float("nan")) for h in hands}

    def set_valve(self, hand_id: int, valve: Valve) -> None:
        """Direct valve command. Vacuum needs no arming (refused only at a hand not yet holding
        while the layout is not applied); release/blow-off needs arming and is refused while any
        hand holds (that takes :meth:`release` with ``release_holding``). Blow-off is a pulse of
        ``vacuum.blow_off_s`` then vent."""
        self.hand_command(hand_id, valve=Valve(valve))

    def _switch_valve(self, hand_id: int, valve: Valve) -> None:
        self._cancel_blow(hand_id)
        with self._lock:
            self._commanded[hand_id] = valve
        self.io.set_valves({hand_id: valve})
        if valve == Valve.BLOW_OFF:
            pulse = self.config.vacuum.blow_off_s or 0.2
            timer = threading.Timer(pulse, self._end_blow, args=(hand_id,))
            timer.daemon = True
            self._blow_timers[hand_id] = timer
            timer.start()

    def _cancel_blow(self, hand_id: int) -> None:
        timer = self._blow_timers.pop(hand_id, None)
        if timer is not None:
            timer.cancel()

    def _end_blow(self, hand_id: int) -> None:
        self._blow_timers.pop(hand_id, None)
        with self._lock:
            if self._commanded[hand_id] != Valve.BLOW_OFF:
                return
            self._commanded[hand_id] = Valve.RELEASE
        try:
            if self.io is not None:
                self.io.set_valves({hand_id: Valve.RELEASE})
        except BalloonHandIoError as exc:
            log.error("hand %d: venting after blow-off failed: %s", hand_id, exc)

    def grip(self, hand_ids: Optional[Iterable[int]] = None, threshold_pa: Optional[float] = None,
             timeout_s: Optional[float] = None, feedback: Feedback = None,
             cancel: Cancel = None) -> GripOutcome:
        """Vacuum on at the hands and wait until each holds (gauge <= -threshold_pa).

        On timeout or cancel the vacuum stays on (safe); the outcome says which hands hold.
        Needs no arming. Refused (LayoutNotAppliedError) at hands not yet holding while a module
        rebooted or re-homed since the layout was applied.
        """
        hands = self._hands(hand_ids)
        threshold = threshold_pa or self.holding_threshold_pa
        timeout_s = timeout_s or self.grip_timeout_s
        if not self._grip_lock.acquire(blocking=False):
            raise BusyError("another grip/release is running")
        try:
            with self._refusals():
                if not self.ready.is_set() or self.io is None:
                    raise FaultActiveError("grip refused: the fixture is not connected")
                self.interlock.check_grip("grip", hands, self._holding_hands())
            start = time.monotonic()
            for h in hands:
                self._cancel_blow(h)
            with self._lock:
                for h in hands:
                    self._commanded[h] = Valve.VACUUM
            try:
                self.io.set_valves({h: Valve.VACUUM for h in hands})
            except BalloonHandIoError as exc:
                p = self._pressures(hands)
                return GripOutcome(False, {h: False for h in hands}, p, f"vacuum not switched on: {exc}")
            deadline = start + timeout_s
            while True:
                p = self._pressures(hands)
                holding = {h: p[h] <= -threshold for h in hands}
                if feedback is not None:
                    feedback(p)
                if all(holding.values()):
                    with self._lock:
                        for h in hands:
                            self._holding[h] = True
                    return GripOutcome(True, holding, p, f"holding in {time.monotonic() - start:.3f} s")
                if cancel is not None and cancel():
                    return GripOutcome(False, holding, p, "canceled (vacuum stays on)", canceled=True)
                if time.monotonic() > deadline:
                    weak = ", ".join(f"hand {h} at {p[h] / 1000:.1f} kPa" for h in hands if not holding[h])
                    return GripOutcome(False, holding, p, f"not holding within {timeout_s:.1f} s "
                                       f"(threshold -{threshold / 1000:.1f} kPa): {weak}; vacuum stays on")
                self._wait_update(0.05)
        finally:
            self._grip_lock.release()

    def release(self, hand_ids: Optional[Iterable[int]] = None, timeout_s: Optional[float] = None,
                feedback: Feedback = None, cancel: Cancel = None,
                release_holding: bool = False) -> GripOutcome:
        """Commanded release: blow-off pulse (``vacuum.blow_off_s``, 0 = none), then vent; waits
        until every hand's gauge is above ``-vacuum.release_threshold_pa``.

        Needs arming. While any hand holds the product it is refused unless ``release_holding``
        (the caller says the product is supported otherwise) and the arm is known to be idle
        (:meth:`set_arm_status` false, fresh); this is the only way a holding latch is cleared.

        Raises (before any valve switches):
            FaultActiveError (not connected), InterlockError, BusyError.
        """
        hands = self._hands(hand_ids)
        timeout_s = timeout_s or self.grip_timeout_s
        v = self.config.vacuum
        if not self._grip_lock.acquire(blocking=False):
            raise BusyError("another grip/release is running")
        try:
            with self._refusals():
                if not self.ready.is_set() or self.io is None:
                    raise FaultActiveError("release refused: the fixture is not connected")
                self.interlock.check_release("release", self._holding_hands(), release_holding)
            start = time.monotonic()
            with self._lock:
                latched = {h: self._holding[h] for h in hands}
                for h in hands:
                    self._holding[h] = False        # before venting: the pressure rise is commanded
                    self._commanded[h] = Valve.BLOW_OFF if v.blow_off_s > 0 else Valve.RELEASE
            try:
                for h in hands:
                    self._cancel_blow(h)
                if v.blow_off_s > 0:
                    self.io.set_valves({h: Valve.BLOW_OFF for h in hands})
                    end = start + v.blow_off_s
                    while time.monotonic() < end:
                        if feedback is not None:
                            feedback(self._pressures(hands))
                        self._wait_update(min(0.05, max(0.0, end - time.monotonic())))
                with self._lock:
                    for h in hands:
                        self._commanded[h] = Valve.RELEASE
                self.io.set_valves({h: Valve.RELEASE for h in hands})
            except BalloonHandIoError as exc:
                p = self._pressures(hands)
                holding = {h: p[h] <= -self.holding_threshold_pa for h in hands}
                with self._lock:                    # not released: still watched for vacuum loss
                    for h in hands:
                        self._holding[h] = latched[h] and holding[h]
                return GripOutcome(False, holding, p, f"release not switched: {exc}")
            deadline = start + timeout_s
            while True:
                p = self._pressures(hands)
                released = all(p[h] > -v.release_threshold_pa for h in hands)
                holding = {h: p[h] <= -self.holding_threshold_pa for h in hands}
                if feedback is not None:
                    feedback(p)
                if released:
                    return GripOutcome(True, holding, p, f"released in {time.monotonic() - start:.3f} s")
                if cancel is not None and cancel():
                    return GripOutcome(False, holding, p, "canceled", canceled=True)
                if time.monotonic() > deadline:
                    return GripOutcome(False, holding, p, f"not released within {timeout_s:.1f} s")
                self._wait_update(0.05)
        finally:
            self._grip_lock.release()

    # ------------------------------------------------------------------ state
    def read_state(self) -> list[HandReading]:
        """Every hand's measured state, ordered by hand id (from the latest TPDOs; no bus traffic)."""
        io_status = self.io.status() if self.io else None
        faults = self.watchdog.active
        out = []
        for hand_id in self.config.hand_ids:
            module = self.modules.get(hand_id)
            status = module.status() if module else None
            mine = [f for f in faults if f.hand_id in (hand_id, 0)]
            valve = io_status.valves[hand_id] if io_status else Valve.RELEASE
            pressure = io_status.pressures_pa[hand_id] if io_status else float("nan")
            out.append(HandReading(
                hand_id=hand_id,
                height_m=status.position_m if status else float("nan"),
                target_height_m=(module.target_m if module and module.target_m is not None else float("nan")),
                in_position=bool(module and module.in_position(status)),
                valve=valve, pressure_pa=pressure,
                holding=bool(io_status and valve == Valve.VACUUM and pressure <= -self.holding_threshold_pa),
                fault=bool(mine) or bool(status and status.faulted),
                fault_reason="; ".join(f.description for f in mine)))
        return out

    def holding_latches(self) -> dict[int, bool]:
        with self._lock:
            return dict(self._holding)

    def diagnostics(self) -> list[DeviceDiagnostic]:
        """One entry per device plus the watchdog summary."""
        now = time.monotonic()
        out = []
        for device in self._devices():
            values = {"node_id": str(device.node_id), "nmt_state": str(device.nmt_state)}
            hb = device.last_heartbeat_s
            values["heartbeat_age_s"] = "never" if hb is None else f"{now - hb:.3f}"
            values["tpdo_count"] = str(device.tpdo_count)
            if device.last_emcy is not None:
                values["last_emcy"] = f"0x{device.last_emcy.code:04X}"
            level, message = "ok", "operational"
            if hb is None or now - hb > self.config.heartbeat.timeout_s:
                level, message = "error", "heartbeat lost"
            if isinstance(device, HeightModule):
                status = device.status()
                if status is not None:
                    values.update(state=status.state, position_m=f"{status.position_m:.6f}",
                                  statusword=f"0x{status.statusword:04X}", mode=str(status.op_mode))
                    if status.faulted and level == "ok":
                        level, message = "error", f"drive fault 0x{device.cached_error_code():04X}"
                    elif status.state != "OPERATION ENABLED" and level == "ok":
                        level, message = "warn", status.state.lower()
            else:
                status = device.status()
                if status is not None:
                    for hand_id, p in status.pressures_pa.items():
                        values[f"hand{hand_id}_pressure_pa"] = f"{p:.0f}"
                        values[f"hand{hand_id}_valve"] = status.valves[hand_id].name.lower()
            out.append(DeviceDiagnostic(device.name, f"canopen node {device.node_id}", level, message, values))
        lock = self.interlock.snapshot()
        level = "ok" if lock.layout_applied or not lock.layout_reason.startswith("layout") else "warn"
        out.append(DeviceDiagnostic(
            "interlock", "fixture", level,
            ("armed" if lock.armed else "disarmed") + (f"; {lock.layout_reason}" if lock.layout_reason else ""),
            {"require_arming": str(lock.require_arming).lower(), "armed": str(lock.armed).lower(),
             "arm_status": lock.arm_status, "holding_hands": str(self._holding_hands()),
             "layout_applied": str(lock.layout_applied).lower(),
             "refused_commands": str(lock.refused_commands), "last_refusal": lock.last_refusal}))
        faults = self.watchdog.active
        out.append(DeviceDiagnostic(
            "watchdog", "fixture", "error" if faults else ("ok" if self.ready.is_set() else "warn"),
            "; ".join(f.description for f in faults) if faults else ("no faults" if self.ready.is_set()
                                                                   else "connecting"),
            {"active_faults": str(len(faults)), "bus": f"{self.bus.interface}:{self.bus.channel}",
             # passes that came late because this process was not scheduled (see cell_common.timing)
             "monitor_stalls": str(self.watchdog.stall_guard.stalls),
             "last_stall_s": f"{self.watchdog.stall_guard.last_stall_s:.3f}"}))
        return out
