"""FixtureCommands: what the cell asks of the fixture (part of :class:`~.fixture.Fixture`).

Arming, the arm's status, moving the height modules (:meth:`apply_heights`, :meth:`hand_command`)
and the vacuum (:meth:`grip`, :meth:`release`, :meth:`set_valve`). Every command passes the
:class:`~.interlock.Interlock` and the fault gate first (arming, holding, arm idle, layout
validity, latched faults); a refused one raises an :class:`~.errors.InterlockError` (or
:class:`~.errors.FaultActiveError`) before anything is sent, and is counted. Only an explicit
:meth:`release` clears a holding latch.

A mixin of :class:`~.fixture.Fixture`, like :mod:`.supervision` (see there why); the attributes
and methods below are the ones this part takes from the facade.
"""
from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import Callable, Iterable, Optional

from .canopen_devices import HeightModule, VacuumIO, Valve
from .config import FixtureConfig
from .errors import BalloonHandIoError, BusyError, FaultActiveError
from .interlock import Interlock
from .watchdog import Watchdog

__all__ = ["FixtureCommands", "MoveOutcome", "GripOutcome", "Feedback", "Cancel"]

log = logging.getLogger("balloon_hand_io.fixture")     # one logger for the whole facade, as before

Feedback = Optional[Callable[[dict[int, float]], None]]
Cancel = Optional[Callable[[], bool]]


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


class FixtureCommands:
    """Arming, motion and vacuum commands of :class:`~.fixture.Fixture`."""

    # state owned by Fixture (see Fixture.__init__)
    config: FixtureConfig
    holding_threshold_pa: float
    grip_timeout_s: float
    watchdog: Watchdog
    interlock: Interlock
    modules: dict[int, HeightModule]
    io: Optional[VacuumIO]
    ready: threading.Event
    _lock: threading.RLock
    _motion_lock: threading.Lock
    _grip_lock: threading.Lock
    _update: threading.Condition
    _holding: dict[int, bool]
    _commanded: dict[int, Optional[Valve]]
    _blow_timers: dict[int, threading.Timer]
    _disarms: int
    # and FixtureSupervision's _interlock() (the fault gate), _holding_hands() and _refusals()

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
