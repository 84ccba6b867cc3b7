"""VirtualFixture: the fixture's CANopen devices as real peers on a python-can bus.

Three height modules (CiA 402 drives, profile-position and homing modes) and one vacuum I/O
node (CiA 401 style) are served by canopen ``LocalNode``s loading the *same* EDS files the master
uses. A physics thread moves the modules at finite speed (trapezoidal profile from 0x6081/0x6083/
0x6084, quick stop on 0x6085), builds vacuum only where a hand is sealed against the object, and
sends each device's TPDO1 on change and at least every event timer. Heartbeats (0x1017) and the
devices' own watch on the master's heartbeat (0x1016) run as on real devices: a drive that loses
the master reacts per 0x6007 (default quick stop), the vacuum I/O keeps its valves (0x6206 = 0).

One concept per module: each device is a peer of its own (:mod:`.device` what they share,
:mod:`.height_module` the CiA 402 drive, :mod:`.vacuum_io` the I/O node and its pressure
physics, :mod:`.control_node` the fault-injection port); this module is the bus harness that
assembles them: one network, their life cycle, the physics thread, the sealing rule, snapshots,
and the injection API.

Embedding (the cell twin does this in its own process)::

    sim = VirtualFixture(load_config())
    sim.start(BusConfig("udp_multicast", "239.74.163.2"))
    sim.set_sealed(2, True)          # the twin's contact model says hand 2 touches the object
    sim.snapshot().hands[2].height_m # the module height to pose the twin's hand body
    sim.stop()

Sealing. ``set_sealed(hand_id, True|False)`` overrides; ``set_sealed(hand_id, None)`` returns the
hand to the default rule (``simulation.auto_seal``): a hand is sealed while its module has
accepted a position set-point since power-on, is not moving, and stands within the position
window (0x6067) of that set-point. With ``auto_seal: false`` and no override a hand never seals.

Fault injection (thread-safe): :meth:`inject_drive_fault`, :meth:`clear_drive_fault`,
:meth:`block_motion` (following error), :meth:`stop_heartbeat` / :meth:`resume_heartbeat`,
:meth:`vacuum_leak`, :meth:`valve_fails_open`, :meth:`power_cycle`, :meth:`bus_gone` / :meth:`bus_restore`. The same injections are reachable
over the bus from another process through the simulator's own *control node* (an extra
``LocalNode``, id ``simulation.control_node_id``, objects 0x2000..0x2030; see
:mod:`balloon_hand_io.sim.control_client`). The control node is not part of the fixture: it
sends no heartbeat and stays on the bus when the fixture's devices are "gone".
"""
from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import Callable, Optional

import canopen

from cell_common.timing import StallGuard, arrival_monotonic

from ..canopen_devices import HEIGHT_MODULE_EDS, NOTIFIER_CYCLE_S, VACUUM_IO_EDS, Valve
from ..config import BusConfig, FixtureConfig
# the control node's objects stay importable from here (they were defined here first)
from .control_node import (BUS_GONE_FOREVER, CONTROL_OBJECTS, SEAL_AUTO, SEAL_OPEN, SEAL_SEALED,
                           VirtualControlNode, control_dictionary)
from .device import VirtualDevice
from .height_module import VirtualHeightModule
from .vacuum_io import VirtualVacuumIo

__all__ = ["VirtualFixture", "SimHand", "SimSnapshot", "control_dictionary", "CONTROL_OBJECTS",
           "SEAL_AUTO", "SEAL_SEALED", "SEAL_OPEN", "BUS_GONE_FOREVER"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SimHand:
    """What the simulated devices physically do at one hand (for the twin and for tests)."""

    hand_id: int
    height_m: float             # module height as the drive counts it [m] (after homing: above the switch + home offset)
    carriage_height_m: float    # carriage height above the lower limit switch [m]
    target_height_m: float      # last accepted set-point [m]
    moving: bool
    drive_state: str            # CiA 402 state name
    drive_error_code: int       # 0x603F
    homed: bool
    valve: Valve
    pressure_pa: float          # gauge, negative = vacuum
    sealed: bool
    valve_failed_open: bool = False   # injected: the valve vents whatever the outputs say


@dataclass(frozen=True)
class SimSnapshot:
    hands: dict[int, SimHand]
    bus_up: bool
    heartbeats: dict[int, bool]     # node id -> heartbeat enabled
    time_s: float                   # time.monotonic() of the snapshot


class VirtualFixture:
    """The simulated fixture devices on one python-can bus. Embeddable: start()/stop().

    Args:
        config: the fixture's parameter file (node ids, scaling, physics constants).
        control_node_id: node id of the simulator's control node (sim-only fault injection
            over the bus); ``None`` disables it.
    """

    def __init__(self, config: FixtureConfig, control_node_id: Optional[int] = 100):
        self.config = config
        self.control_node_id = control_node_id
        self._lock = threading.RLock()
        self._network: Optional[canopen.Network] = None
        self._drives: dict[int, VirtualHeightModule] = {}
        self._io: Optional[VirtualVacuumIo] = None
        self._devices: dict[int, VirtualDevice] = {}
        self._seal_override: dict[int, Optional[bool]] = {h.id: None for h in config.hands}
        self._hb_enabled: dict[int, bool] = {}
        self._watched: set[int] = set()
        self._muted = False
        self._restore_at: Optional[float] = None
        self._thread: Optional[threading.Thread] = None
        self._stop = threading.Event()
        self._on_step: list[Callable[[SimSnapshot], None]] = []
        # the devices' master-heartbeat check runs in this process's physics thread: when that
        # thread was not scheduled, the master's queued heartbeats are not processed yet either
        self._stall_guard = StallGuard(config.watchdog.stall_s, config.watchdog.stall_settle_s)
        self.judging = True
        ids = [h.drive_node_id for h in config.hands] + [config.vacuum.node_id, config.bus.master_node_id]
        if control_node_id is not None and control_node_id in ids:
            raise ValueError(f"control_node_id {control_node_id} collides with a fixture node id")

    # ------------------------------------------------------------------ life cycle
    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    @property
    def node_ids(self) -> dict[str, int]:
        """Node ids by role: ``hand1``.. and ``vacuum_io``."""
        ids = {f"hand{h.id}": h.drive_node_id for h in self.config.hands}
        ids["vacuum_io"] = self.config.vacuum.node_id
        return ids

    def start(self, bus: BusConfig | None = None) -> "VirtualFixture":
        """Open the bus, boot the devices (boot-up message, heartbeat, PRE-OPERATIONAL) and run physics."""
        if self.running:
            raise RuntimeError("VirtualFixture already started")
        bus = bus or BusConfig()
        if bus.interface == "socketcan":
            raise ValueError("VirtualFixture runs on 'virtual' or 'udp_multicast', not on real hardware")
        network = canopen.Network()
        network.NOTIFIER_CYCLE = NOTIFIER_CYCLE_S
        network.connect(**bus.python_can_kwargs())
        self._network = network
        with self._lock:
            for hand in self.config.hands:
                node = canopen.LocalNode(hand.drive_node_id, str(HEIGHT_MODULE_EDS))
                drive = VirtualHeightModule(self, node, hand)
                self._attach(node, drive)
                self._drives[hand.id] = drive
            node = canopen.LocalNode(self.config.vacuum.node_id, str(VACUUM_IO_EDS))
            self._io = VirtualVacuumIo(self, node)
            self._attach(node, self._io)
            if self.control_node_id is not None:
                control = canopen.LocalNode(self.control_node_id, control_dictionary())
                network.add_node(control)
                handlers = VirtualControlNode(self)
                control.add_read_callback(handlers.read)
                control.add_write_callback(handlers.write)
            for device in self._devices.values():
                device.node.nmt.send_command(0x81)      # -> INITIALISING: boot-up message
                device.node.nmt.send_command(0x80)      # -> PRE-OPERATIONAL: heartbeat starts
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="virtual-fixture", daemon=True)
        self._thread.start()
        log.info("VirtualFixture up on %s %s: nodes %s", bus.interface, bus.channel, self.node_ids)
        return self

    def stop(self) -> None:
        """Stop physics and heartbeats and leave the bus."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
            self._thread = None
        with self._lock:
            for device in self._devices.values():
                device.node.nmt.stop_heartbeat()
            network, self._network = self._network, None
            self._devices.clear()
            self._drives.clear()
            self._io = None
            self._watched.clear()
        if network is not None:
            network.disconnect()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()

    def _attach(self, node: canopen.LocalNode, device: VirtualDevice) -> None:
        assert self._network is not None
        self._network.add_node(node)
        # wrap the SDO server so that a "gone" device ignores requests
        self._network.unsubscribe(node.sdo.rx_cobid, node.sdo.on_request)
        original = node.sdo.on_request

        def on_request(can_id, data, timestamp, _orig=original):
            if not self._muted:
                with self._lock:
                    _orig(can_id, data, timestamp)

        self._network.subscribe(node.sdo.rx_cobid, on_request)
        node.add_read_callback(device.read)
        node.add_write_callback(device.write)
        self._devices[node.id] = device
        self._hb_enabled[node.id] = True

    # ------------------------------------------------------------------ bus plumbing
    def _send(self, can_id: int, data: bytes) -> None:
        network = self._network
        if network is None or network.bus is None:
            return
        try:
            network.send_message(can_id, data)
        except Exception as exc:                        # the bus itself went away
            log.warning("VirtualFixture: send 0x%03X failed: %s", can_id, exc)

    def _watch_heartbeat(self, producer: int) -> None:
        if producer in self._watched or self._network is None:
            return
        self._watched.add(producer)

        def on_heartbeat(can_id, data, timestamp):
            if self._muted:
                return
            now = arrival_monotonic(timestamp)
            with self._lock:
                for device in self._devices.values():
                    if device.consumer and device.consumer[0] == producer:
                        device.master_hb_s = now
                        device.master_lost = False

        self._network.subscribe(0x700 + producer, on_heartbeat)

    def _after_write(self, device: VirtualDevice) -> None:
        """After an SDO write: heartbeat switch-offs stay off; status changes go out at once."""
        if not self._hb_enabled.get(device.node.id, True) or self._muted:
            device.node.nmt.stop_heartbeat()
        device.send_tpdo(time.monotonic(), changed_only=True)

    # ------------------------------------------------------------------ physics loop
    def _run(self) -> None:
        period = 1.0 / self.config.simulation.physics_rate_hz
        last = time.monotonic()
        next_tick = last
        while not self._stop.is_set():
            next_tick += period
            delay = next_tick - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            else:
                next_tick = time.monotonic()
            now = time.monotonic()
            dt, last = now - last, now
            self.judging = self._stall_guard.may_judge(now)
            with self._lock:
                if self._restore_at is not None and now >= self._restore_at:
                    self._restore_locked()
                for device in self._devices.values():
                    device.step(now, dt)
                for device in self._devices.values():
                    device.send_tpdo(now)
                listeners = list(self._on_step)
                snap = self._snapshot_locked(now) if listeners else None
            for listener in listeners:
                try:
                    listener(snap)
                except Exception:                       # a twin callback must not kill physics
                    log.exception("VirtualFixture step listener failed")

    def add_step_listener(self, callback: Callable[[SimSnapshot], None]) -> None:
        """Call ``callback(snapshot)`` after every physics step (from the physics thread)."""
        with self._lock:
            self._on_step.append(callback)

    # ------------------------------------------------------------------ state for the twin
    def _sealed_locked(self, hand_id: int) -> bool:
        override = self._seal_override.get(hand_id)
        if override is not None:
            return override
        drive = self._drives.get(hand_id)
        return bool(self.config.simulation.auto_seal and drive is not None and drive.in_window())

    def _snapshot_locked(self, now: float) -> SimSnapshot:
        hands = {}
        for hand_id, drive in self._drives.items():
            assert self._io is not None
            hands[hand_id] = SimHand(hand_id=hand_id, valve=self._io.valve(hand_id),
                                     pressure_pa=self._io.pressure[hand_id],
                                     sealed=self._sealed_locked(hand_id),
                                     valve_failed_open=self._io.failed_open[hand_id], **drive.snapshot_parts())
        return SimSnapshot(hands=hands, bus_up=not self._muted, heartbeats=dict(self._hb_enabled),
                           time_s=now)

    def snapshot(self) -> SimSnapshot:
        """Thread-safe picture of every hand (heights, valves, pressures, sealing, drive states)."""
        with self._lock:
            return self._snapshot_locked(time.monotonic())

    def hand(self, hand_id: int) -> SimHand:
        return self.snapshot().hands[hand_id]

    # ------------------------------------------------------------------ twin inputs
    def set_sealed(self, hand_id: int, sealed: Optional[bool]) -> None:
        """Thread-safe: the twin says whether hand ``hand_id`` is sealed against the object;
        ``None`` returns to the default rule (see module docstring)."""
        self._check_hand(hand_id)
        with self._lock:
            self._seal_override[hand_id] = None if sealed is None else bool(sealed)

    # ------------------------------------------------------------------ fault injection
    def inject_drive_fault(self, hand_id: int, code: int = 0x2310, persistent: bool = False) -> None:
        """Put hand ``hand_id``'s drive into FAULT with EMCY/0x603F ``code``. A persistent cause
        survives fault resets until :meth:`clear_drive_fault`."""
        self._check_hand(hand_id)
        if not 0 < code <= 0xFFFF:
            raise ValueError(f"EMCY code must be 1..0xFFFF, got {code}")
        with self._lock:
            self._drives[hand_id].fault(code, persistent)
            self._drives[hand_id].send_tpdo(time.monotonic(), changed_only=True)

    def clear_drive_fault(self, hand_id: int) -> None:
        """Remove a persistent fault cause; the drive stays in FAULT until the master resets it."""
        self._check_hand(hand_id)
        with self._lock:
            self._drives[hand_id].persistent = False

    def block_motion(self, hand_id: int, blocked: bool = True) -> None:
        """Mechanically block the module: the actual position stops following the demand, so the
        drive runs into its following-error window (0x6065/0x6066) and faults with 0x8611."""
        self._check_hand(hand_id)
        with self._lock:
            self._drives[hand_id].blocked = bool(blocked)

    def stop_heartbeat(self, node_id: int) -> None:
        """Stop node ``node_id``'s heartbeat producer (the device keeps working otherwise)."""
        with self._lock:
            device = self._device(node_id)
            self._hb_enabled[node_id] = False
            device.node.nmt.stop_heartbeat()

    def resume_heartbeat(self, node_id: int) -> None:
        with self._lock:
            device = self._device(node_id)
            self._hb_enabled[node_id] = True
            if not self._muted:
                device.node.nmt.start_heartbeat(device._stored(0x1017))

    def vacuum_leak(self, hand_id: int, rate_pa_s: float) -> None:
        """Add a leak at hand ``hand_id``: the gauge pressure rises toward 0 at ``rate_pa_s`` [Pa/s]
        on top of the ejector dynamics (0 removes it). Vacuum is lost when the rate exceeds about
        (|supply| - loss threshold) / evacuation time constant, i.e. 460 kPa/s with the defaults."""
        self._check_hand(hand_id)
        if rate_pa_s < 0:
            raise ValueError(f"leak rate must be >= 0 Pa/s, got {rate_pa_s}")
        with self._lock:
            assert self._io is not None
            self._io.leak[hand_id] = float(rate_pa_s)

    def valve_fails_open(self, hand_id: int, failed: bool = True) -> None:
        """Hand ``hand_id``'s valve fails open: the line vents (pressure toward 0) whatever the
        commanded outputs are, and the I/O keeps reporting the commanded outputs. ``False``
        repairs it. While the fixture holds with that hand this must end in ``vacuum_lost``."""
        self._check_hand(hand_id)
        with self._lock:
            assert self._io is not None
            self._io._integrate(time.monotonic())       # the old state acted until now
            self._io.failed_open[hand_id] = bool(failed)

    def power_cycle(self, hand_id: int) -> None:
        """Hand ``hand_id``'s height module loses power and boots again: its object dictionary is
        back to the EDS values, the position counter restarts at 0 where the carriage stands (not
        homed), the drive is in SWITCH ON DISABLED, and it sends a boot-up message and its EDS
        heartbeat. The master must see the reboot and re-commission the drive."""
        self._check_hand(hand_id)
        with self._lock:
            old = self._drives[hand_id]
            node = old.node
            node.nmt.stop_heartbeat()
            node.data_store.clear()
            new = VirtualHeightModule(self, node, next(h for h in self.config.hands if h.id == hand_id))
            new.switch_pos = old.switch_pos - old.pos           # the carriage did not move
            node._read_callbacks[node._read_callbacks.index(old.read)] = new.read
            node._write_callbacks[node._write_callbacks.index(old.write)] = new.write
            self._drives[hand_id] = self._devices[node.id] = new
            if not self._muted:
                node.nmt.send_command(0x81)                     # boot-up message
                node.nmt.send_command(0x80)                     # PRE-OPERATIONAL, heartbeat
                if not self._hb_enabled.get(node.id, True):
                    node.nmt.stop_heartbeat()

    def bus_gone(self, duration_s: Optional[float] = None) -> None:
        """All fixture devices drop off the bus (no frames in or out; physics goes on), for
        ``duration_s`` seconds or until :meth:`bus_restore`."""
        with self._lock:
            self._muted = True
            self._restore_at = None if duration_s is None else time.monotonic() + duration_s
            for device in self._devices.values():
                device.node.nmt.stop_heartbeat()

    def bus_restore(self) -> None:
        with self._lock:
            self._restore_locked()

    def _restore_locked(self) -> None:
        self._restore_at = None
        if not self._muted:
            return
        self._muted = False
        for node_id, device in self._devices.items():
            if self._hb_enabled.get(node_id, True):
                device.node.nmt.start_heartbeat(device._stored(0x1017))

    def _check_hand(self, hand_id: int) -> None:
        if hand_id not in self._seal_override:
            raise KeyError(f"no hand {hand_id} (hands: {sorted(self._seal_override)})")
        if self._network is None:
            raise RuntimeError("VirtualFixture is not started")

    def _device(self, node_id: int) -> VirtualDevice:
        if node_id not in self._devices:
            raise KeyError(f"no simulated device with node id {node_id} (nodes: {sorted(self._devices)})")
        return self._devices[node_id]
