"""Fixture watchdog: turns device observations into latched faults and a safe-state decision.

Plain class, no bus and no ROS: the inputs are heartbeat arrival times, statuswords, drive
error codes, vacuum pressures and which hands the fixture is holding with; the outputs are
:class:`Fault` records and a :class:`SafeState`. :class:`~balloon_hand_io.fixture.Fixture` feeds
it at ``watchdog.monitor_rate_hz`` and on every EMCY / drive state change, and carries out the
safe state on the devices.

Rules
- ``heartbeat_lost`` (hand of that drive, 0 for the vacuum I/O): no heartbeat from a node for
  ``heartbeat.timeout_s`` while another node was heard more than ``heartbeat_grace_s`` (one
  producer period) after that deadline: nodes that resume together after their host stalled
  are heard within one period of each other, a lost node is not.
  A boot-up message from a commissioned node counts as ``heartbeat_lost`` too (it rebooted).
- ``bus_error`` (hand 0): every node silent past its deadline with none heard since (the bus, not
  one device, is gone), or the master's own bus reported an error.
- ``drive_fault`` (that hand): statusword in FAULT / FAULT REACTION ACTIVE; carries the error code.
- ``vacuum_lost`` (that hand): while the hand is holding, gauge pressure above
  ``-vacuum.loss_threshold_pa`` for ``vacuum.loss_debounce_s``.

Heartbeat times are frame arrival times (see :mod:`cell_common.timing`). When the watchdog
itself was not run for longer than ``stall_s`` its picture is stale (frames queued unprocessed
meanwhile): heartbeat deadlines are not judged for ``stall_settle_s`` after it runs again.

Latching: a fault stays active until :meth:`Watchdog.reset` is called *and* its cause is gone.
While a ``bus_error`` is latched, per-node ``heartbeat_lost`` faults are not latched on top (nodes
resume at different phases when a bus comes back); :meth:`Watchdog.reset` re-evaluates them.
Safe state (never drop the object): on any active fault stop all motion (quick stop) and keep
vacuum on at every hand that is holding; nothing is released unless a release is commanded.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from cell_common.timing import StallGuard

from .errors import emcy_text

__all__ = ["HEARTBEAT_LOST", "VACUUM_LOST", "DRIVE_FAULT", "BUS_ERROR", "Fault", "WatchdogInputs",
           "SafeState", "WatchdogReport", "Watchdog"]

HEARTBEAT_LOST = "heartbeat_lost"
VACUUM_LOST = "vacuum_lost"
DRIVE_FAULT = "drive_fault"
BUS_ERROR = "bus_error"


@dataclass(frozen=True)
class Fault:
    """One fault. ``hand_id`` 0 means the whole fixture (bus, vacuum I/O node)."""

    code: str
    hand_id: int
    description: str
    node_id: Optional[int] = None
    device_code: Optional[int] = None     # EMCY / 0x603F code for drive faults

    @property
    def key(self) -> tuple:
        return (self.code, self.hand_id, self.node_id)


@dataclass
class WatchdogInputs:
    """One observation of the fixture. Times are ``time.monotonic()`` seconds.

    Attributes:
        now_s: time of the observation.
        heartbeats: node id -> time of the last heartbeat (None: never heard).
        node_hands: node id -> hand id (0 for the vacuum I/O node).
        statuswords: hand id -> last statusword (None: unknown).
        drive_error_codes: hand id -> error code to report with a drive fault.
        pressures_pa: hand id -> gauge pressure [Pa] (None: unknown).
        holding: hand id -> True while the fixture holds the object with that hand
            (vacuum commanded and holding reached since; cleared only by an explicit release).
        bus_error: text of an error the master's own bus reported, or None.
        rebooted: node ids that sent a boot-up after commissioning (their settings are lost).
    """

    now_s: float
    heartbeats: dict[int, Optional[float]]
    node_hands: dict[int, int]
    statuswords: dict[int, Optional[int]] = field(default_factory=dict)
    drive_error_codes: dict[int, int] = field(default_factory=dict)
    pressures_pa: dict[int, Optional[float]] = field(default_factory=dict)
    holding: dict[int, bool] = field(default_factory=dict)
    bus_error: Optional[str] = None
    rebooted: set[int] = field(default_factory=set)


@dataclass(frozen=True)
class SafeState:
    """What the outputs must do: stop motion, and keep vacuum on at these hands."""

    stop_motion: bool
    keep_vacuum: frozenset[int]


@dataclass(frozen=True)
class WatchdogReport:
    new_faults: list[Fault]          # raised by this update (publish at once)
    active: list[Fault]              # every latched fault
    safe_state: Optional[SafeState]  # None while no fault is active


def _is_faulted(statusword: int) -> bool:
    return statusword & 0x4F in (0x08, 0x0F)


class Watchdog:
    """Latched fault detection for the fixture.

    Args:
        heartbeat_timeout_s: a node is late after this long without a heartbeat.
        loss_threshold_pa: vacuum is lost when gauge > -loss_threshold_pa while holding.
        loss_debounce_s: ... for at least this long.
        heartbeat_grace_s: a late node is lost on its own once another node was heard this long
            after its deadline (the producer period; 0 = at once).
        stall_s, stall_settle_s: an :meth:`update` more than ``stall_s`` after the previous one
            holds heartbeat judgement for ``stall_settle_s`` (``stall_s=None``: never).
    """

    def __init__(self, heartbeat_timeout_s: float, loss_threshold_pa: float, loss_debounce_s: float,
                 heartbeat_grace_s: float = 0.0, stall_s: Optional[float] = None,
                 stall_settle_s: float = 0.0):
        if heartbeat_timeout_s <= 0 or loss_threshold_pa <= 0 or loss_debounce_s < 0 or heartbeat_grace_s < 0:
            raise ValueError("heartbeat_timeout_s and loss_threshold_pa must be > 0, "
                             "loss_debounce_s and heartbeat_grace_s >= 0")
        self.heartbeat_timeout_s = heartbeat_timeout_s
        self.heartbeat_grace_s = heartbeat_grace_s
        self.stall_guard = StallGuard(stall_s, stall_settle_s) if stall_s is not None else None
        self.loss_threshold_pa = loss_threshold_pa
        self.loss_debounce_s = loss_debounce_s
        self._latched: dict[tuple, Fault] = {}
        self._loss_since: dict[int, float] = {}

    @property
    def active(self) -> list[Fault]:
        return list(self._latched.values())

    def causes(self, inputs: WatchdogInputs, judge_heartbeats: bool = True) -> list[Fault]:
        """The faults whose cause is present in ``inputs`` (no latching, debounce state updated);
        ``judge_heartbeats=False`` leaves heartbeat deadlines out (the picture is stale)."""
        found: list[Fault] = []
        if judge_heartbeats:
            found += self._heartbeat_causes(inputs)
        for node in sorted(inputs.rebooted):
            hand = inputs.node_hands.get(node, 0)
            what = "vacuum I/O" if hand == 0 else f"hand {hand} drive"
            found.append(Fault(HEARTBEAT_LOST, hand, f"{what} (node {node}) rebooted (boot-up message): "
                                                     f"its commissioning is lost", node))
        for hand_id, sw in sorted(inputs.statuswords.items()):
            if sw is not None and _is_faulted(sw):
                code = inputs.drive_error_codes.get(hand_id, 0)
                node = next((n for n, h in inputs.node_hands.items() if h == hand_id), None)
                found.append(Fault(DRIVE_FAULT, hand_id,
                                   f"hand {hand_id} drive (node {node}) in FAULT: error code "
                                   f"0x{code:04X} {emcy_text(code)}", node, code))
        for hand_id, holding in sorted(inputs.holding.items()):
            pressure = inputs.pressures_pa.get(hand_id)
            if not holding or pressure is None or pressure <= -self.loss_threshold_pa:
                self._loss_since.pop(hand_id, None)
                continue
            since = self._loss_since.setdefault(hand_id, inputs.now_s)
            if inputs.now_s - since >= self.loss_debounce_s:
                found.append(Fault(VACUUM_LOST, hand_id,
                                   f"hand {hand_id} lost vacuum while holding: {pressure / 1000:.1f} kPa "
                                   f"> -{self.loss_threshold_pa / 1000:.1f} kPa for "
                                   f"{inputs.now_s - since:.2f} s"))
        return found

    def _heartbeat_causes(self, inputs: WatchdogInputs) -> list[Fault]:
        if inputs.bus_error:
            return [Fault(BUS_ERROR, 0, f"CAN bus error: {inputs.bus_error}")]
        late = {}
        for node, last in inputs.heartbeats.items():
            if last is None or inputs.now_s - last > self.heartbeat_timeout_s:
                late[node] = last
        if not late:
            return []
        heard = [t for t in inputs.heartbeats.values() if t is not None]
        newest = max(heard) if heard else None

        def deadline(node: int) -> float:
            last = late[node]
            return (last if last is not None else -float("inf")) + self.heartbeat_timeout_s

        # a late node is lost on its own when some other node was heard well after its deadline
        individually = [n for n in late
                        if newest is not None and newest > deadline(n) + self.heartbeat_grace_s]
        rest = [n for n in late if n not in individually]
        faults = []
        if rest and len(late) == len(inputs.heartbeats):
            names = ", ".join(str(n) for n in sorted(rest))
            faults.append(Fault(BUS_ERROR, 0, f"no frames from fixture nodes {names} for more than "
                                              f"{self.heartbeat_timeout_s:.2f} s and none heard since: "
                                              f"bus gone"))
        for node in sorted(individually):
            hand = inputs.node_hands.get(node, 0)
            last = inputs.heartbeats[node]
            age = "never heard" if last is None else f"silent for {inputs.now_s - last:.2f} s"
            what = "vacuum I/O" if hand == 0 else f"hand {hand} drive"
            faults.append(Fault(HEARTBEAT_LOST, hand, f"{what} (node {node}) heartbeat lost: {age}", node))
        return faults

    def update(self, inputs: WatchdogInputs) -> WatchdogReport:
        """Evaluate one observation; new faults are latched and returned in ``new_faults``."""
        new = []
        bus_episode = any(f.code == BUS_ERROR for f in self._latched.values())
        judge = self.stall_guard.may_judge(inputs.now_s) if self.stall_guard else True
        for fault in self.causes(inputs, judge_heartbeats=judge):
            if bus_episode and fault.code == HEARTBEAT_LOST:
                continue            # nodes resuming at different phases after the bus came back
            if fault.key not in self._latched:
                self._latched[fault.key] = fault
                new.append(fault)
        return WatchdogReport(new, self.active, self.safe_state(inputs))

    def safe_state(self, inputs: WatchdogInputs) -> Optional[SafeState]:
        if not self._latched:
            return None
        keep = frozenset(h for h, holding in inputs.holding.items() if holding)
        return SafeState(stop_motion=True, keep_vacuum=keep)

    def reset(self, inputs: WatchdogInputs) -> list[Fault]:
        """Clear every latched fault whose cause is gone; returns the faults that remain."""
        present = {f.key: f for f in self.causes(inputs)}
        self._latched = {k: present.get(k, f) for k, f in self._latched.items() if k in present}
        for key, fault in present.items():      # a cause without a latched fault stays visible
            self._latched.setdefault(key, fault)
        return self.active
