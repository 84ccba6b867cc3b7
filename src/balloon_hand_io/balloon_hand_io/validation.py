"""Goal and command validation: every field checked before anything moves. Plain Python, no rclpy.

Why: a field the fixture cannot carry out must be refused with its name and value, never
half-executed. A ``timeout_s`` of NaN made ``time.monotonic() > deadline`` false forever (the
goal never ended), a negative one started the modules and gave up at once, an unknown hand id
reached the devices' dictionaries as a ``KeyError``. These checks run first, before the
:class:`~balloon_hand_io.interlock.Interlock` (which asks whether the fixture *may* do a valid
command now) and before any frame is sent. Each error is a :class:`GoalValidationError` whose
message is ``invalid goal: FIELD = VALUE: REASON`` (``invalid command: ...`` for the
HandCommand topic), e.g. ``invalid goal: timeout_s = nan: must be a finite number >= 0 s``.

Rules (SI units; 0 = the node's default wherever the message says so):

ApplyLayout
  ``layout.hands``: at least one hand; each ``id`` one of the fixture's hands, each at most once;
  ``position.x/y/z`` finite and within :data:`MAX_POSITION_M` of the object origin; the module
  height ``z + height_offset_m`` of that hand within ``[modules.min_height_m,
  modules.max_height_m]``. ``timeout_s`` finite, 0 (``modules.move_timeout_s``) or in
  (0, :data:`MAX_TIMEOUT_S`].
Grip
  ``hand_ids``: each one of the fixture's hands, each at most once (empty = all).
  ``threshold_pa`` finite: 0 (the node's threshold) or in [``vacuum.loss_threshold_pa``,
  :data:`MAX_VACUUM_PA`]: a hand "holding" above the loss threshold would be reported lost at
  once, and no gauge reads below -1 atm. ``timeout_s`` as for ApplyLayout.
  ``release_holding`` only with ``grip=false`` (it says the product may be let go).
HandCommand
  ``hand_id`` one of the fixture's hands; with ``move``, ``height`` finite and within the module
  limits; ``valve`` one of KEEP (0), VACUUM (1), RELEASE (2), BLOW_OFF (3).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Optional, Sequence

from .config import FixtureConfig
from .errors import GoalValidationError

__all__ = ["GoalValidationError", "LayoutHand", "MAX_TIMEOUT_S", "MAX_VACUUM_PA", "MAX_POSITION_M",
           "VALVE_VALUES", "validate_apply_goal", "validate_grip_goal", "validate_hand_command",
           "check_timeout"]

#: longest accepted goal timeout [s]: a goal that may wait longer is a goal that hangs
MAX_TIMEOUT_S = 600.0
#: deepest gauge vacuum a threshold may ask for [Pa magnitude]: one standard atmosphere
MAX_VACUUM_PA = 101325.0
#: a layout hand farther from the object origin than this is not in metres [m]
MAX_POSITION_M = 5.0
#: HandCommand valve values: KEEP, VACUUM, RELEASE, BLOW_OFF
VALVE_VALUES = {0: "KEEP", 1: "VACUUM", 2: "RELEASE", 3: "BLOW_OFF"}


@dataclass(frozen=True)
class LayoutHand:
    """One hand of an ApplyLayout goal's layout (object frame [m])."""

    id: Any
    x: Any
    y: Any
    z: Any


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _finite(value: Any) -> bool:
    return _is_number(value) and math.isfinite(value)


def check_timeout(value: Any, kind: str = "goal", field: str = "timeout_s") -> Optional[float]:
    """A goal timeout [s]: None for 0 (the default), else the value; GoalValidationError if not
    finite, negative or above :data:`MAX_TIMEOUT_S`."""
    if not _finite(value) or value < 0:
        raise GoalValidationError(field, value, "must be a finite number >= 0 s", kind)
    if value > MAX_TIMEOUT_S:
        raise GoalValidationError(field, value, f"must be at most {MAX_TIMEOUT_S:g} s (0 = the default)", kind)
    return float(value) or None


def _check_hand_id(field: str, value: Any, config: FixtureConfig, kind: str) -> int:
    if not _is_number(value) or value != int(value) or int(value) not in config.hand_ids:
        raise GoalValidationError(field, value, f"unknown hand: this fixture has hands {config.hand_ids}", kind)
    return int(value)


def _check_module_height(field: str, height: float, hand_id: int, config: FixtureConfig, kind: str,
                         z: Optional[float] = None) -> None:
    lo, hi = config.modules.min_height_m, config.modules.max_height_m
    if not lo <= height <= hi:
        how = (f"module height {height:.4f} m (z + height_offset_m {config.height_offset_m(hand_id):.4f} m)"
               if z is not None else f"module height {height:.4f} m")
        raise GoalValidationError(field, z if z is not None else height,
                                  f"hand {hand_id}: {how} is outside the limits [{lo:.4f}, {hi:.4f}] m", kind)


def validate_apply_goal(hands: Sequence[LayoutHand], timeout_s: Any, config: FixtureConfig,
                        source: str = "layout") -> tuple[dict[int, float], Optional[float]]:
    """Check an ApplyLayout goal; returns ({hand: module height [m]}, timeout or None).

    ``source`` names where the hands came from in the field path (``layout`` for the goal's,
    ``fixture/layout`` for the latest received layout an empty goal applies).
    """
    timeout = check_timeout(timeout_s)
    if not hands:
        raise GoalValidationError(f"{source}.hands", [], "no hand to apply")
    heights: dict[int, float] = {}
    for i, hand in enumerate(hands):
        where = f"{source}.hands[{i}]"
        hand_id = _check_hand_id(f"{where}.id", hand.id, config, "goal")
        if hand_id in heights:
            raise GoalValidationError(f"{where}.id", hand.id, "hand appears twice in the layout")
        for axis in ("x", "y", "z"):
            value = getattr(hand, axis)
            if not _finite(value):
                raise GoalValidationError(f"{where}.position.{axis}", value, "must be a finite number [m]")
            if abs(value) > MAX_POSITION_M:
                raise GoalValidationError(f"{where}.position.{axis}", value,
                                          f"more than {MAX_POSITION_M:g} m from the object origin "
                                          f"(positions are in metres)")
        height = config.module_height_for(hand_id, float(hand.z))
        _check_module_height(f"{where}.position.z", height, hand_id, config, "goal", z=float(hand.z))
        heights[hand_id] = height
    return heights, timeout


def validate_grip_goal(grip: Any, hand_ids: Iterable[Any], threshold_pa: Any, timeout_s: Any,
                       release_holding: Any, config: FixtureConfig
                       ) -> tuple[list[int], Optional[float], Optional[float]]:
    """Check a Grip goal; returns (hands, threshold [Pa] or None, timeout [s] or None)."""
    hands: list[int] = []
    for i, value in enumerate(list(hand_ids)):
        hand_id = _check_hand_id(f"hand_ids[{i}]", value, config, "goal")
        if hand_id in hands:
            raise GoalValidationError(f"hand_ids[{i}]", value, "hand appears twice")
        hands.append(hand_id)
    if not _finite(threshold_pa) or threshold_pa < 0:
        raise GoalValidationError("threshold_pa", threshold_pa, "must be a finite number >= 0 Pa (0 = the default)")
    lo = config.vacuum.loss_threshold_pa
    if threshold_pa and not lo <= threshold_pa <= MAX_VACUUM_PA:
        raise GoalValidationError("threshold_pa", threshold_pa,
                                  f"must be 0 (the default) or in [{lo:g}, {MAX_VACUUM_PA:g}] Pa: below "
                                  f"vacuum.loss_threshold_pa a holding hand counts as lost, and no gauge "
                                  f"reads below -1 atm")
    timeout = check_timeout(timeout_s)
    if release_holding and grip:
        raise GoalValidationError("release_holding", bool(release_holding),
                                  "only with grip=false (it allows a release while holding)")
    return hands or list(config.hand_ids), float(threshold_pa) or None, timeout


def validate_hand_command(hand_id: Any, move: Any, height: Any, valve: Any, config: FixtureConfig
                          ) -> tuple[int, Optional[float], Optional[int]]:
    """Check a HandCommand; returns (hand, module height [m] or None, valve value or None for KEEP)."""
    hand = _check_hand_id("hand_id", hand_id, config, "command")
    target = None
    if move:
        if not _finite(height):
            raise GoalValidationError("height", height, "must be a finite number [m]", "command")
        _check_module_height("height", float(height), hand, config, "command")
        target = float(height)
    if not _is_number(valve) or valve not in VALVE_VALUES:
        raise GoalValidationError("valve", valve, "must be one of " + ", ".join(
            f"{v} ({n})" for v, n in VALVE_VALUES.items()), "command")
    return hand, target, (int(valve) or None)
