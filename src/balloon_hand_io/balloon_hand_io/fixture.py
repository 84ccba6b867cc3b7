"""Fixture: the three balloon hands as one object (apply heights, grip, release, read state).

Owns the CANopen network, the three :class:`~balloon_hand_io.canopen_devices.HeightModule`s,
the :class:`~balloon_hand_io.canopen_devices.VacuumIO` node, the master heartbeat and the
:class:`~balloon_hand_io.watchdog.Watchdog`. A monitor thread evaluates the watchdog at
``watchdog.monitor_rate_hz`` and at once on every EMCY, drive state change and boot-up; new
faults go to the ``on_fault`` listeners before the safe state is applied (quick stop of every
drive still reachable; vacuum kept on at every holding hand).

One facade in three parts, one concern each: this module is the connection's life cycle (open the
bus, find, commission and enable the devices, reopen, stop) and the state read back
(:meth:`Fixture.read_state`, :meth:`Fixture.diagnostics`); :mod:`.supervision` watches (monitor,
watchdog, safe state, fault gate, :meth:`Fixture.reset_faults`); :mod:`.commands` acts (arming,
motion, vacuum).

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
from dataclasses import dataclass, field
from typing import Callable, Optional

import can
import canopen
from cell_description.topics import IIWA_OPERATION_ACTIVE

from .canopen_devices import HeightModule, VacuumIO, Valve, open_network
from .commands import FixtureCommands, GripOutcome, MoveOutcome
from .config import BusConfig, FixtureConfig
from .errors import BalloonHandIoError, CanBusError, DeviceNotFoundError
from .interlock import Interlock
from .supervision import FixtureSupervision
from .watchdog import Fault, Watchdog

__all__ = ["Fixture", "HandReading", "MoveOutcome", "GripOutcome", "DeviceDiagnostic"]

log = logging.getLogger(__name__)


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
class DeviceDiagnostic:
    name: str
    hardware_id: str
    level: str                      # "ok" | "warn" | "error"
    message: str
    values: dict[str, str] = field(default_factory=dict)


class Fixture(FixtureSupervision, FixtureCommands):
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
                 arm_status_source: str = IIWA_OPERATION_ACTIVE):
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
