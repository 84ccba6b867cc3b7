"""Validation of a RunOperation goal before anything moves (plain Python, no ROS types).

A goal arrives from another process and is trusted for nothing: a NaN target once reached the
Cartesian planner, which raised a ``ValueError`` inside the control loop and wedged the node; a
NaN pull force disabled the pull-force limit, so the pull went on until the workspace box
stopped it and the goal was refused with a misleading ``workspace`` reason. So every field is
checked first, against the bridge's own limits and the cell geometry, and the first violation
is reported in one fixed form that names the field and the value::

    invalid goal: <field> = <value>: <rule, with its unit>
    invalid goal: force = nan: must be a finite number >= 0 N

:meth:`GoalValidator.validate` checks, in this order (the first that fails is the reason):

1. ``kind``: one of ``screw_removal``, ``tightening``, ``component_removal``, ``directional``,
   or a repair's hand-over ``product_hold``, ``product_lift``, ``product_place``,
   ``product_release`` (these start where the arm is; only ``product_hold``'s target is a
   point the arm goes to).
2. ``name``: for ``directional``, one of the 11 tests (``z-n`` is excluded); free text otherwise.
3. ``target``: three finite numbers [m, object frame]; the TCP positions taken from it alone (the
   target, the approach above it, the screw standoff) inside the guard's workspace box
   ``limits.workspace_min_m..workspace_max_m`` (world frame) and not below the worktable surface.
4. ``direction``: three finite numbers for every kind; for ``component_removal`` (the pull) a
   non-zero vector (``|d| >= MIN_DIRECTION_NORM``, normalised by the primitive) whose pull end
   (``component.max_pull_distance_m`` along it) and the lift above that are inside the cell.
5. ``force`` [N]: finite and >= 0 for every kind (0 = the configured default); for the screw
   operations 0 or within the screwdriver's 18..30 N, for ``component_removal`` at most the
   guard's ``limits.max_force_n`` (a pull limit above it could never act).
6. ``torque`` [N·m]: finite for every kind; for ``tightening`` >= 0 and, unless 0 (the default),
   at most the screwdriver's 5 N·m and ``limits.max_torque_nm`` (the fixture takes the
   reaction). Other kinds ignore it (the sequencer passes the product table's signed value).
7. ``rate`` [m/s or rad/s]: finite and >= 0 for every kind (0 = default); for ``directional``
   at most ``motion.max_linear_speed_m_s`` (translations) or ``max_angular_speed_rad_s``
   (rotations).
8. ``max_displacement`` [m or rad]: finite and >= 0 for every kind (0 = default); for
   ``directional`` at most ``directional.max_translation_bound_m`` / ``max_rotation_bound_rad``,
   and a translation's end (the grip point moved by the bound) inside the cell; for
   ``product_lift`` (the lift) > 0 and at most ``handling.max_lift_m``; for ``product_place``
   (the descent allowed) at most ``handling.max_lift_m + handling.default_place_travel_m``.

Where a rule needs a point in the cell, it is the TCP position the primitive commands, mapped by
``cell_geometry.yaml`` (object and worktable frames): the same box the guard stops on, checked
before the arm moves instead of after.

Which tool the arm carries, arming, the fixture fault and the sensors are the operation's
preconditions, not the goal's: :meth:`~iiwa_bridge.runner.BridgeCore.start` checks them after
this.
"""
from __future__ import annotations

import math
import numpy as np

from cell_description.vocabulary import ARM_OPERATION_KINDS, EXCLUDED

from .config import BridgeConfig, CellGeometry
from .errors import InvalidGoalError
from .motions.primitives import DIRECTIONS

KINDS = ARM_OPERATION_KINDS
#: A pull direction shorter than this has no usable direction (the primitive normalises it).
MIN_DIRECTION_NORM = 1e-6
#: The OnRobot Screwdriver's axial force range [N] and its torque range [N·m].
SCREW_FORCE_RANGE_N = (18.0, 30.0)
SCREW_TORQUE_MAX_NM = 5.0


def _fmt(value) -> str:
    """How a value appears in a reason: numbers as Python writes them (``nan``, ``inf``,
    ``-0.5``), vectors as ``[x, y, z]``, text quoted."""
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, (tuple, list, np.ndarray)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return repr(value)


def _fail(field: str, value, rule: str) -> InvalidGoalError:
    return InvalidGoalError(field, _fmt(value), rule)


def _number(field: str, value, unit: str, minimum: float | None = 0.0, note: str = "") -> float:
    """``value`` as a float; it must be finite and, unless ``minimum`` is None, >= minimum."""
    if minimum is not None:
        rule = f"must be a finite number >= {minimum:g} {unit}" + (f" ({note})" if note else "")
    else:
        rule = f"must be a finite number ({unit}" + (f"; {note})" if note else ")")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise _fail(field, value, rule) from None
    if not math.isfinite(x) or (minimum is not None and x < minimum):
        raise _fail(field, value, rule)
    return x


def _vector(field: str, value, unit: str) -> np.ndarray:
    rule = f"must be three finite numbers [{unit}, object frame]"
    try:
        v = np.asarray(value, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise _fail(field, value, rule) from None
    if not np.all(np.isfinite(v)):
        raise _fail(field, v, rule)
    return v


class GoalValidator:
    """Checks goals against ``config`` (limits, motion, operation settings) and ``geometry``
    (object, worktable and world frames). Rebuild it when the settings change."""

    def __init__(self, config: BridgeConfig, geometry: CellGeometry):
        self.config = config
        self.world_T_object = geometry.world_T("object")
        self.worktable_T_world = geometry.world_T("worktable").inverse()
        self.box_min = np.asarray(config.limits.workspace_min_m, dtype=float)
        self.box_max = np.asarray(config.limits.workspace_max_m, dtype=float)

    # ------------------------------------------------------------------ the rules, in order
    def validate(self, goal) -> None:
        """Raise :class:`~iiwa_bridge.errors.InvalidGoalError` for the first rule ``goal``
        (an :class:`~iiwa_bridge.runner.OperationGoal` or anything with its fields) breaks."""
        kind = self._kind(goal.kind)
        code = self._name(kind, goal.name)
        target = self._target(kind, goal.target)
        self._direction(kind, target, goal.direction)
        self._force(kind, goal.force)
        self._torque(kind, goal.torque)
        self._rate(kind, code, goal.rate)
        self._max_displacement(kind, code, target, goal.max_displacement)

    def _kind(self, kind) -> str:
        if not isinstance(kind, str) or kind not in KINDS:
            raise _fail("kind", kind, f"must be one of {list(KINDS)}")
        return kind

    def _name(self, kind: str, name) -> str | None:
        """The directional test's code (``x-p`` ..), None for the other kinds."""
        if kind != "directional":
            return None
        code = name.strip().lower() if isinstance(name, str) else name
        if isinstance(code, str) and code in EXCLUDED:
            raise _fail("name", name, f"{code} is excluded: {EXCLUDED[code]}")
        if code not in DIRECTIONS:
            raise _fail("name", name, f"must be a directional test, one of {sorted(DIRECTIONS)}")
        return code

    def _target(self, kind: str, value) -> np.ndarray:
        """Finite, and the TCP positions taken from it alone (the target, the approach above
        it, the screw standoff) inside the cell: the guard would stop there too, but only after
        the arm moved."""
        target = _vector("target", value, "m")
        if kind in ("product_lift", "product_place", "product_release"):
            return target                  # they start where the arm holds the product
        up = np.array([0.0, 0.0, 1.0])
        approach = {"product_hold": self.config.component.approach_height_m,"screw_removal": self.config.screw.approach_height_m,
                    "tightening": self.config.screw.approach_height_m,
                    "component_removal": self.config.component.approach_height_m,
                    "directional": self.config.directional.approach_height_m}[kind]
        points = [("the target", target), ("the approach above it", target + up * approach)]
        if kind in ("screw_removal", "tightening"):
            points.append(("the screw standoff", target + up * self.config.screw.standoff_m))
        for what, p_obj in points:
            self._in_cell("target", value, what, p_obj)
        return target

    def _direction(self, kind: str, target: np.ndarray, value) -> None:
        """Finite for every kind; the pull of a component removal: non-zero, and its end (and
        the lift above it) inside the cell."""
        d = _vector("direction", value, "m")
        if kind != "component_removal":
            return
        norm = float(np.linalg.norm(d))
        if norm < MIN_DIRECTION_NORM:
            raise _fail("direction", value, f"must be a non-zero pull direction (|d| >= "
                                            f"{MIN_DIRECTION_NORM:g}) for component_removal")
        cc = self.config.component
        end = target + d / norm * cc.max_pull_distance_m
        for what, p_obj in (("the end of the pull", end),
                            ("the lift after it", end + np.array([0.0, 0.0, cc.lift_height_m]))):
            self._in_cell("direction", value, what, p_obj)

    def _in_cell(self, field: str, value, what: str, p_obj: np.ndarray) -> None:
        p = self.world_T_object.act(np.asarray(p_obj, dtype=float))
        if np.any(p < self.box_min) or np.any(p > self.box_max):
            raise _fail(field, value, f"{what} is at {_fmt(np.round(p, 4))} m (world), outside the "
                                      f"workspace box {_fmt(self.box_min)}..{_fmt(self.box_max)} m")
        height = float(self.worktable_T_world.act(p)[2])
        if height < 0.0:
            raise _fail(field, value, f"{what} is {-height:.3f} m below the worktable surface")

    def _force(self, kind: str, force) -> None:
        f = _number("force", force, "N")
        if f == 0.0:
            return
        if kind in ("screw_removal", "tightening"):
            lo, hi = SCREW_FORCE_RANGE_N
            if not lo <= f <= hi:
                raise _fail("force", force, f"must be 0 (default {self.config.screw.default_force_n} N) "
                                            f"or within the screwdriver's {lo:g}..{hi:g} N")
        limit = self.config.limits.max_force_n
        if kind == "component_removal" and f > limit:
            raise _fail("force", force, f"pull force limit must be at most the bridge's "
                                        f"limits.max_force_n {limit} N")

    def _torque(self, kind: str, torque) -> None:
        if kind != "tightening":
            _number("torque", torque, "N·m", minimum=None, note=f"ignored by {kind}")
            return
        t = _number("torque", torque, "N·m", note="0 = default")
        hi = min(SCREW_TORQUE_MAX_NM, self.config.limits.max_torque_nm)
        if t > hi:
            raise _fail("torque", torque, f"must be 0 (default {self.config.screw.default_torque_nm} N·m) "
                                          f"or at most {hi:g} N·m (the screwdriver's {SCREW_TORQUE_MAX_NM:g} "
                                          f"N·m, the bridge's limits.max_torque_nm "
                                          f"{self.config.limits.max_torque_nm} N·m)")

    def _motion(self, code: str | None) -> tuple[str, str]:
        """``("translation" | "rotation", unit)`` of a directional test."""
        motion = DIRECTIONS[code][0]
        return motion, "m" if motion == "translation" else "rad"

    def _rate(self, kind: str, code: str | None, value) -> None:
        if kind != "directional":
            _number("rate", value, "m/s or rad/s", note=f"ignored by {kind}")
            return
        unit = self._motion(code)[1]
        rate = _number("rate", value, f"{unit}/s", note="0 = default")
        m = self.config.motion
        key, limit = (("motion.max_linear_speed_m_s", m.max_linear_speed_m_s) if unit == "m" else
                      ("motion.max_angular_speed_rad_s", m.max_angular_speed_rad_s))
        if rate > limit:
            raise _fail("rate", value, f"must be at most the bridge's {key} {limit} {unit}/s "
                                       "(0 = default)")

    def _max_displacement(self, kind: str, code: str | None, target: np.ndarray, value) -> None:
        hc = self.config.handling
        if kind == "product_lift":
            d = _number("max_displacement", value, "m", note="the lift")
            if not 0.0 < d <= hc.max_lift_m:
                raise _fail("max_displacement", value, f"the lift must be > 0 and at most the bridge's "
                                                       f"handling.max_lift_m {hc.max_lift_m} m")
            return
        if kind == "product_place":
            d = _number("max_displacement", value, "m", note="0 = default")
            limit = hc.max_lift_m + hc.default_place_travel_m
            if d > limit:
                raise _fail("max_displacement", value, f"the descent must be at most {limit:g} m "
                                                       "(handling.max_lift_m + default_place_travel_m)")
            return
        if kind != "directional":
            _number("max_displacement", value, "m or rad", note=f"ignored by {kind}")
            return
        motion, unit = self._motion(code)
        bound = _number("max_displacement", value, unit, note="0 = default")
        dc = self.config.directional
        key, limit = (("directional.max_translation_bound_m", dc.max_translation_bound_m)
                      if motion == "translation" else
                      ("directional.max_rotation_bound_rad", dc.max_rotation_bound_rad))
        if bound > limit:
            raise _fail("max_displacement", value, f"must be at most the bridge's {key} {limit} "
                                                   f"{unit} (0 = default)")
        if motion == "translation":     # the load's end: a rotation keeps the TCP point
            bound = bound or dc.default_max_translation_m
            self._in_cell("max_displacement", value, f"the end of the {code} load",
                          target + DIRECTIONS[code][1] * bound)


def validate_goal(goal, config: BridgeConfig, geometry: CellGeometry) -> None:
    """One-off :meth:`GoalValidator.validate` (builds the validator each call)."""
    GoalValidator(config, geometry).validate(goal)
