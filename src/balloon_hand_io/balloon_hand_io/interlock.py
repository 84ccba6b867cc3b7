"""Interlock: when the fixture may move its modules and vent its hands. Plain Python, no bus, no ROS.

Holding is an interlock, not a flag. A single stray vent command while the product is held
drops it (or leaves it to the arm alone, mid-load), so the rules below are checked by
:class:`~balloon_hand_io.fixture.Fixture` *before* anything is sent to a device; a refused
command changes nothing on the bus and raises an
:class:`~balloon_hand_io.errors.InterlockError` whose message says why.

Rules
- Arming (``require_arming``): every motion- or vent-causing command (apply heights, a module
  move, a valve RELEASE / BLOW_OFF, a release) needs :meth:`Interlock.arm` ``(True)``. Vacuum on
  is the safe direction and never needs arming. Disarming halts a running module move (the
  fixture carries that out).
- Holding: while any hand's holding latch is set, nothing vents any hand and nothing moves a
  module. The one exception is an explicit release (Grip ``release_holding``: the product is
  supported otherwise), and only while armed and while the arm is known to be idle.
- Arm idle: the arm's status (``iiwa/operation_active``, fed in by :meth:`set_arm_status`) says
  false and is no older than ``arm_status_timeout_s``. No status, an old one, or true refuses.
- Layout: once a height module rebooted or re-homed, the heights the layout put there are gone;
  a grip is refused until the layout is applied again (:meth:`invalidate_layout`,
  :meth:`layout_confirmed`).

Example::

    lock = Interlock(require_arming=True, arm_status_timeout_s=0.5)
    lock.check_motion("apply heights", holding=[])      # NotArmedError: not armed
    lock.arm(True)
    lock.set_arm_status(False)                          # the arm reports: no operation running
    lock.check_release("release", holding=[1, 2, 3], release_holding=True)   # passes
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Callable, Iterable, Optional

from cell_description.topics import IIWA_OPERATION_ACTIVE

from .errors import ArmNotIdleError, HoldingInterlockError, LayoutNotAppliedError, NotArmedError

__all__ = ["Interlock", "ArmStatus", "InterlockSnapshot"]


@dataclass(frozen=True)
class ArmStatus:
    """The arm's last reported status: an operation runs (``active``), received at ``received_s``."""

    active: bool
    received_s: float


@dataclass(frozen=True)
class InterlockSnapshot:
    """What /fixture/state and /diagnostics show of the interlock."""

    require_arming: bool
    armed: bool
    arm_status: str                 # "idle", "busy", "unknown", "stale (0.81 s old)"
    layout_applied: bool
    layout_reason: str              # why the layout is not applied ("" when it is)
    refused_commands: int
    last_refusal: str


def _hands_text(hands: Iterable[int]) -> str:
    hands = sorted(hands)
    return f"hand {hands[0]}" if len(hands) == 1 else f"hands {hands}"


class Interlock:
    """Thread-safe interlock state and checks.

    Args:
        require_arming: False: the fixture counts as armed at all times (bench set-ups without
            an operator); the holding and arm-idle rules still apply.
        arm_status_timeout_s: an arm status older than this is stale.
        arm_status_source: how refusals name the arm status (the topic).
        clock: monotonic seconds (tests may pass their own).
    """

    def __init__(self, require_arming: bool = True, arm_status_timeout_s: float = 0.5,
                 arm_status_source: str = IIWA_OPERATION_ACTIVE,
                 clock: Callable[[], float] = time.monotonic):
        if arm_status_timeout_s <= 0:
            raise ValueError(f"arm_status_timeout_s must be > 0, got {arm_status_timeout_s}")
        self.require_arming = bool(require_arming)
        self.arm_status_timeout_s = float(arm_status_timeout_s)
        self.arm_status_source = arm_status_source
        self._clock = clock
        self._lock = threading.Lock()
        self._armed = False
        self._arm_status: Optional[ArmStatus] = None
        self._layout_confirmed = False          # an apply succeeded since start
        self._stale: dict[int, str] = {}        # hand -> why its applied height is gone
        self.refused_commands = 0
        self.last_refusal = ""

    # ------------------------------------------------------------------ arming
    @property
    def armed(self) -> bool:
        with self._lock:
            return self._armed or not self.require_arming

    def arm(self, on: bool) -> bool:
        """Arm or disarm; returns True when the state changed."""
        with self._lock:
            changed = self._armed != bool(on)
            self._armed = bool(on)
            return changed

    # ------------------------------------------------------------------ arm status
    def set_arm_status(self, active: bool, received_s: Optional[float] = None) -> None:
        """The arm reported whether an operation runs (``received_s``: arrival, default now)."""
        with self._lock:
            self._arm_status = ArmStatus(bool(active), self._clock() if received_s is None else received_s)

    def arm_status_text(self) -> str:
        with self._lock:
            status = self._arm_status
        if status is None:
            return "unknown"
        age = self._clock() - status.received_s
        if age > self.arm_status_timeout_s:
            return f"stale ({age:.2f} s old)"
        return "busy" if status.active else "idle"

    def _arm_not_idle_reason(self) -> Optional[str]:
        text = self.arm_status_text()
        if text == "idle":
            return None
        if text == "busy":
            return f"arm busy ({self.arm_status_source} is true: an operation runs)"
        if text == "unknown":
            return f"arm status unknown/stale (no {self.arm_status_source} received)"
        return (f"arm status unknown/stale ({self.arm_status_source} {text}, "
                f"timeout {self.arm_status_timeout_s:.2f} s)")

    # ------------------------------------------------------------------ layout validity
    def invalidate_layout(self, hand_id: int, why: str) -> None:
        """Hand ``hand_id``'s module lost its applied height (``why``: "rebooted", "re-homed").
        The first reason stays until the layout is applied again (a reboot is followed by a
        re-home on reset; the reboot is what the operator needs to hear)."""
        with self._lock:
            self._stale.setdefault(hand_id, why)

    def layout_confirmed(self, hand_ids: Iterable[int]) -> None:
        """An apply confirmed these hands' heights."""
        with self._lock:
            self._layout_confirmed = True
            for hand_id in hand_ids:
                self._stale.pop(hand_id, None)

    @property
    def layout_applied(self) -> bool:
        """True when an apply succeeded since start and no module lost its height since."""
        with self._lock:
            return self._layout_confirmed and not self._stale

    def layout_reason(self) -> str:
        with self._lock:
            if self._stale:
                return ("layout not applied since " + ", ".join(
                    f"hand {h} {why}" for h, why in sorted(self._stale.items())) + "; apply the layout again")
            return "" if self._layout_confirmed else "no layout applied since start"

    # ------------------------------------------------------------------ checks (raise InterlockError)
    def record_refusal(self, reason: str) -> None:
        """Count a refused command (shown in /diagnostics)."""
        with self._lock:
            self.refused_commands += 1
            self.last_refusal = reason

    def check_armed(self, what: str) -> None:
        if not self.armed:
            raise NotArmedError(f"{what} refused: the fixture is not armed (call fixture/arm first)")

    def check_motion(self, what: str, holding: Iterable[int]) -> None:
        """A module move: armed, and no hand holding (a move under a held product would load it)."""
        holding = sorted(holding)
        if holding:
            raise HoldingInterlockError(f"{what} refused: the fixture holds the object with "
                                        f"{_hands_text(holding)}; release first")
        self.check_armed(what)

    def check_vent_command(self, what: str, holding: Iterable[int]) -> None:
        """A direct valve RELEASE / BLOW_OFF: armed, and never while any hand holds (that takes an
        explicit release, which says the product is supported otherwise)."""
        holding = sorted(holding)
        if holding:
            raise HoldingInterlockError(f"{what} refused: the fixture holds the object with "
                                        f"{_hands_text(holding)}; use the Grip action with "
                                        f"grip=false and release_holding=true")
        self.check_armed(what)

    def check_release(self, what: str, holding: Iterable[int], release_holding: bool) -> None:
        """A release (Grip grip=false): armed; while any hand holds only with ``release_holding``
        and an idle arm."""
        self.check_armed(what)
        holding = sorted(holding)
        if not holding:
            return
        if not release_holding:
            raise HoldingInterlockError(f"{what} refused: the fixture holds the object with "
                                        f"{_hands_text(holding)}; set release_holding once the product "
                                        f"is supported otherwise")
        reason = self._arm_not_idle_reason()
        if reason is not None:
            raise ArmNotIdleError(f"{what} refused while holding: {reason}")

    def check_grip(self, what: str, hands: Iterable[int], holding: Iterable[int]) -> None:
        """Vacuum on: never needs arming; refused at a hand not yet holding while the layout is
        not valid any more (re-asserting vacuum at a holding hand stays allowed: safe state)."""
        starting = set(hands) - set(holding)
        with self._lock:
            stale = bool(self._stale)
        if starting and stale:
            raise LayoutNotAppliedError(f"{what} refused: {self.layout_reason()}")

    def snapshot(self) -> InterlockSnapshot:
        layout_applied, reason = self.layout_applied, self.layout_reason()
        with self._lock:
            refused, last = self.refused_commands, self.last_refusal
        return InterlockSnapshot(self.require_arming, self.armed, self.arm_status_text(), layout_applied,
                                 reason, refused, last)
