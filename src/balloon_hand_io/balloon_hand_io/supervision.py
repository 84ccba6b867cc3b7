"""FixtureSupervision: the fixture's watch over its devices (part of :class:`~.fixture.Fixture`).

A monitor thread evaluates the :class:`~.watchdog.Watchdog` at ``watchdog.monitor_rate_hz`` and at
once on every EMCY, drive state change and boot-up; new faults go to the ``on_fault`` listeners
before the safe state is applied (quick stop of every drive still reachable; vacuum kept on at
every holding hand). The holding latches are set here (vacuum commanded and the holding threshold
reached). Commands pass the fault gate (:meth:`_interlock`) and have their refusals counted
(:meth:`_refusals`); :meth:`reset_faults` clears what has no cause any more.

The rules themselves are plain objects (:mod:`.watchdog`, :mod:`.interlock`); this is their wiring
to the bus. A mixin, not a separate object: supervision and commands share one facade's state
(latches, commanded valves, the devices of the current connection), which :class:`~.fixture.Fixture`
owns and creates in its ``__init__``; the attributes below are the ones this part uses.
"""
from __future__ import annotations

import logging
import threading
import time
from contextlib import contextmanager
from typing import Callable, Iterable, Optional

import canopen

from .canopen_devices import HeightModule, VacuumIO, Valve
from .config import FixtureConfig
from .errors import BalloonHandIoError, FaultActiveError, HomingError, InterlockError
from .interlock import Interlock
from .watchdog import Fault, Watchdog, WatchdogInputs

__all__ = ["FixtureSupervision"]

log = logging.getLogger("balloon_hand_io.fixture")     # one logger for the whole facade, as before


class FixtureSupervision:
    """Monitoring, safe state, the fault gate and fault reset of :class:`~.fixture.Fixture`."""

    # state owned by Fixture (see Fixture.__init__)
    config: FixtureConfig
    holding_threshold_pa: float
    watchdog: Watchdog
    interlock: Interlock
    on_fault: list[Callable[[Fault], None]]
    on_cleared: list[Callable[[], None]]
    network: Optional[canopen.Network]
    modules: dict[int, HeightModule]
    io: Optional[VacuumIO]
    ready: threading.Event
    _lock: threading.RLock
    _update: threading.Condition
    _wake: threading.Event
    _stop: threading.Event
    _holding: dict[int, bool]
    _commanded: dict[int, Optional[Valve]]
    _bus_error: Optional[str]
    _rebooted: set[int]
    _stopped_for_fault: set[int]
    # and Fixture's _devices() (the devices of this connection) and _reopen_bus()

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
