"""Disassembly primitives as step generators, one setpoint per control cycle.

Every primitive is a generator: the caller (``iiwa_bridge.runner.BridgeCore`` or a test) gets
the first :class:`Setpoint` with ``next(gen)``, commands it for one control period, then sends the
:class:`Observation` of the cycle with ``gen.send(obs)`` to get the next setpoint, until
``StopIteration.value`` is the :class:`Outcome`. A primitive fails by raising
:class:`~iiwa_bridge.errors.MotionError` or a :class:`~iiwa_bridge.errors.ToolError`; the caller
then holds the arm. Tool work is requested with ``Setpoint.tool`` and its progress comes back in
``Observation.tool``; the generator waits (holding the arm) until it is done.

Frames: targets and directions arrive in the object frame (cell geometry "object", z up, screw
axes along +z); the tool works "down": its TCP z axis along -z of the object frame
(``TOOL_DOWN`` = rotation of pi about the object y axis). Wrenches are the fixture F/T wrench
minus the operation's baseline, sensor frame, ``[Fx, Fy, Fz, Mx, My, Mz]``.

Primitives:
- :func:`screw_removal`: approach above the screw, descend to the standoff, press (the
  screwdriver's shank pushes with the commanded axial force; confirmed at the fixture sensor),
  loosen, retract.
- :func:`tightening`: the same with a tighten to a torque target (achieved torque checked).
- :func:`component_removal`: open, approach, descend, grasp, pull along a direction until
  separation (support-loss-style rise then collapse of the pull force), lift, place, retract.
- :func:`directional_load`: grasp, settle and re-take the baseline, move at a fixed rate in one of
  the paper's 11 directions until loss of stable support is detected or the displacement bound is
  reached, stop, back off, release, retract.
- the product hand-over of a layout repair, one operation per step so that the fixture acts in
  between with the arm idle (README "Repairing the layout"): :func:`product_hold` (open,
  approach, descend, close on the product; ends holding it), :func:`product_lift` (move the held
  product along a direction: up clear of the pads), :func:`product_place` (lower it until the
  fixture sensor sees the pads take it), :func:`product_release` (open, retract).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Generator

import numpy as np
import pinocchio as pin
from cell_description.vocabulary import DIRECTIONAL_TESTS, EXCLUDED

from ..config import BridgeConfig
from ..errors import MotionError
from ..kinematics import IiwaKinematics, IkOptions
from ..support_loss import SupportLossDetector
from .cartesian import CartesianLimits, PathOptions, offset_pose, plan_cartesian_move
from .trajectory import JointLimits, JointTrajectory

TOOL_DOWN = pin.SE3(pin.rpy.rpyToMatrix(0.0, math.pi, 0.0), np.zeros(3))

#: The paper's 11 directional-load tests: code -> (kind, unit axis in the object frame, signed), from
#: the one table of :mod:`cell_description.vocabulary` (its docstring gives the convention): x, y, z
#: are translations of the TCP along the object axes; a, b, c rotations about axes through the TCP
#: parallel to the object z, y, x axes (KUKA's A, B, C). z-n is excluded (it only compresses the
#: balloon hands and their linear modules).
DIRECTIONS: dict[str, tuple[str, np.ndarray]] = {t.name: (t.kind, np.array(t.unit)) for t in DIRECTIONAL_TESTS}


@dataclass
class ToolRequest:
    """Tool work for the caller to run asynchronously: ``action`` is a method name of the tool
    adapter (``loosen``, ``tighten``, ``move_shank``, ``grip``, ``release``, ``activate``)."""

    action: str
    kwargs: dict = field(default_factory=dict)
    seq: int = 0


@dataclass
class ToolState:
    """Progress of the latest tool request (``seq`` matches :attr:`ToolRequest.seq`)."""

    seq: int
    action: str
    done: bool
    result: Any = None
    error: Exception | None = None


@dataclass
class Observation:
    """One control cycle's inputs: time [s], commanded and measured joints, fixture wrench minus
    baseline (or None without F/T data), the time of that wrench sample, tool progress."""

    t: float
    q_cmd: np.ndarray
    q: np.ndarray
    wrench: np.ndarray | None = None
    wrench_time: float | None = None
    tool: ToolState | None = None


@dataclass
class Setpoint:
    phase: str
    q: np.ndarray
    dq: np.ndarray
    tool: ToolRequest | None = None
    rebaseline: bool = False     # ask the caller to re-take the F/T baseline now


@dataclass
class Outcome:
    success: bool
    reason: str = ""
    data: dict = field(default_factory=dict)


Step = Generator[Setpoint, Observation, Any]


@dataclass
class MotionContext:
    """Everything a primitive needs; build it with :meth:`from_config`."""

    kin: IiwaKinematics
    frame: str                       # TCP frame (tcp_screwdriver / tcp_gripper)
    base_T_object: pin.SE3
    base_T_place: pin.SE3
    config: BridgeConfig
    dt: float
    cart: CartesianLimits
    joints: JointLimits
    path: PathOptions
    _seq: int = 0

    @classmethod
    def from_config(cls, kin: IiwaKinematics, frame: str, base_T_object: pin.SE3,
                    base_T_place: pin.SE3, config: BridgeConfig) -> "MotionContext":
        m = config.motion
        ik = IkOptions(**config.motion.ik.model_dump())
        return cls(
            kin=kin, frame=frame, base_T_object=base_T_object, base_T_place=base_T_place,
            config=config, dt=config.control.period_s,
            cart=CartesianLimits(m.max_linear_speed_m_s, m.max_linear_acc_m_s2,
                                 m.max_angular_speed_rad_s, m.max_angular_acc_rad_s2),
            joints=JointLimits(kin.velocity_limits * m.joint_velocity_scale,
                               np.asarray(m.joint_acceleration_limits_rad_s2, dtype=float)),
            path=PathOptions(m.path_step_m, m.path_step_rad, ik=ik))

    @property
    def tool(self) -> str:
        """The tool at the TCP (``tcp_screwdriver`` -> ``screwdriver``): named in timeouts."""
        return self.frame.removeprefix("tcp_")

    def next_seq(self) -> int:
        self._seq += 1
        return self._seq

    def object_pose(self, p_obj, height: float = 0.0) -> pin.SE3:
        """TCP pose in the base frame: tool down at object-frame point ``p_obj`` + ``height`` z."""
        p = np.asarray(p_obj, dtype=float) + np.array([0.0, 0.0, height])
        return self.base_T_object * pin.SE3(TOOL_DOWN.rotation, p)

    def place_pose(self, height: float = 0.0) -> pin.SE3:
        return self.base_T_place * pin.SE3(TOOL_DOWN.rotation, np.array([0.0, 0.0, height]))

    def object_axis_in_base(self, axis) -> np.ndarray:
        return self.base_T_object.rotation @ np.asarray(axis, dtype=float)


# ---------------------------------------------------------------------------- building blocks
def follow(traj: JointTrajectory, phase: str,
           check: Callable[[Observation], str | None] | None = None,
           brake_acc: np.ndarray | None = None) -> Step:
    """Command every sample of ``traj`` after the first; ``check(obs)`` returning a string stops
    early. An early stop brakes along the current direction at ``brake_acc`` (rad/s^2, per
    joint; None: stop at once). Returns ``(q_last_commanded, stop_string_or_None, samples_done)``."""
    q_last = traj.q[0]
    for i in range(1, len(traj)):
        obs = yield Setpoint(phase, traj.q[i], traj.dq[i])
        q_last = traj.q[i]
        if check is not None:
            stop = check(obs)
            if stop:
                if brake_acc is not None:
                    q_last = yield from brake(q_last, traj.dq[i], brake_acc, traj.dt, phase)
                return q_last, stop, i
    return q_last, None, len(traj) - 1


def brake(q, dq, acc, dt: float, phase: str) -> Step:
    """Decelerate every joint together from ``dq`` to rest within ``acc``; returns the rest pose."""
    q = np.array(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    steps = int(np.ceil(np.max(np.abs(dq) / np.asarray(acc)) / dt - 1e-9))
    for k in range(1, steps + 1):
        v = dq * (1.0 - k / steps)
        q = q + 0.5 * (dq * (1.0 - (k - 1) / steps) + v) * dt
        yield Setpoint(phase, q.copy(), v)
    return q


def move_to(ctx: MotionContext, q_from, target: pin.SE3, phase: str,
            cart: CartesianLimits | None = None,
            check: Callable[[Observation], str | None] | None = None) -> Step:
    """Cartesian straight line of the TCP to ``target`` (base frame). Returns like :func:`follow`
    plus the plan: ``(q_last, stop, samples_done, plan)``."""
    plan = plan_cartesian_move(ctx.kin, ctx.frame, q_from, target, cart or ctx.cart, ctx.joints,
                               ctx.dt, ctx.path)
    q_last, stop, done = yield from follow(plan.trajectory, phase, check, ctx.joints.acceleration)
    return q_last, stop, done, plan


def hold(q, phase: str, duration_s: float, dt: float,
         check: Callable[[Observation], str | None] | None = None) -> Step:
    n = max(1, int(round(duration_s / dt)))
    zero = np.zeros(7)
    for _ in range(n):
        obs = yield Setpoint(phase, q, zero)
        if check is not None and (stop := check(obs)):
            return stop
    return None


def run_tool(ctx: MotionContext, q, phase: str, action: str, timeout_s: float,
             check: Callable[[Observation], str | None] | None = None,
             phase_of: Callable[[Observation], str] | None = None, **kwargs) -> Step:
    """Request tool work and hold ``q`` until it is done, at most ``timeout_s`` (then a
    :class:`MotionError` naming the tool, the action and the bound); raises the tool's error.
    ``check`` may abort (returns its string via MotionError); ``phase_of(obs)`` may relabel the
    phase."""
    request = ToolRequest(action, kwargs, ctx.next_seq())
    zero = np.zeros(7)
    obs = yield Setpoint(phase, q, zero, tool=request)
    deadline = time.monotonic() + timeout_s     # wall clock: the tool works in real time
    label = phase
    while True:
        state = obs.tool
        if state is not None and state.seq == request.seq and state.done:
            if state.error is not None:
                raise state.error
            return state.result
        if check is not None and (stop := check(obs)):
            raise MotionError(stop)
        if time.monotonic() > deadline:
            raise MotionError(f"{label}: waited {timeout_s:g} s for the {ctx.tool}'s {action} to "
                              "finish (tool_timeout_s)")
        if phase_of is not None:
            label = phase_of(obs)
        obs = yield Setpoint(label, q, zero)


def _norm_f(w) -> float:
    return float(np.linalg.norm(np.asarray(w)[:3])) if w is not None else 0.0


# ---------------------------------------------------------------------------- screw operations
def _screw_operation(ctx: MotionContext, q_start, target_obj, force_n: float, mode: str,
                     torque_nm: float = 0.0) -> Step:
    cfg = ctx.config.screw
    force = float(force_n) if force_n else cfg.default_force_n
    if not 18.0 <= force <= 30.0:
        raise MotionError(f"screw axial force {force} N outside the screwdriver's 18..30 N")
    limit = force * (1.0 + cfg.axial_force_tolerance)

    def axial_guard(obs: Observation) -> str | None:
        f = _norm_f(obs.wrench)
        if f > limit:
            return f"fixture force {f:.1f} N exceeds the commanded axial force {force} N (+{cfg.axial_force_tolerance:.0%})"
        return None

    approach = ctx.object_pose(target_obj, cfg.approach_height_m)
    work = ctx.object_pose(target_obj, cfg.standoff_m)
    q, *_ = yield from move_to(ctx, q_start, approach, "approach")
    slow = ctx.cart.with_linear_speed(cfg.descend_speed_m_s)
    q, stop, *_ = yield from move_to(ctx, q, work, "descend", slow, axial_guard)
    if stop:
        raise MotionError(f"descend: {stop}")

    press = {"confirmed": False, "t0": None}

    def phase_of(obs: Observation) -> str:
        if press["t0"] is None:
            press["t0"] = obs.t
        if not press["confirmed"]:
            if _norm_f(obs.wrench) >= cfg.press_confirm_fraction * force:
                press["confirmed"] = True
            elif obs.t - press["t0"] < cfg.press_timeout_s:
                return "press"
        return "loosen" if mode == "loosen" else "tighten"

    if mode == "loosen":
        yield from run_tool(ctx, q, "press", "loosen", cfg.tool_timeout_s, axial_guard, phase_of,
                            force_n=force, screw_length_m=cfg.screw_length_m)
        achieved = None
    else:
        achieved = yield from run_tool(ctx, q, "press", "tighten", cfg.tool_timeout_s, axial_guard,
                                       phase_of, force_n=force, screw_length_m=cfg.screw_length_m,
                                       torque_nm=torque_nm)
        if achieved is None or achieved < torque_nm * (1.0 - cfg.torque_tolerance):
            raise MotionError(f"tighten: achieved torque {achieved} N·m below the target "
                              f"{torque_nm} N·m (-{cfg.torque_tolerance:.0%})")
    yield from run_tool(ctx, q, "retract", "move_shank", cfg.tool_timeout_s, position_m=0.0)
    q, *_ = yield from move_to(ctx, q, approach, "retract")
    data = {"force_n": force, "press_confirmed": press["confirmed"], "q_end": q}
    if achieved is not None:
        data["achieved_torque_nm"] = achieved
    return Outcome(True, "", data)


def screw_removal(ctx: MotionContext, q_start, target_obj, force_n: float = 0.0) -> Step:
    """Remove the screw whose head is at ``target_obj`` (object frame, m) with axial ``force_n``
    (18..30 N; 0 = configured default)."""
    return (yield from _screw_operation(ctx, q_start, target_obj, force_n, "loosen"))


def tightening(ctx: MotionContext, q_start, target_obj, torque_nm: float = 0.0,
               force_n: float = 0.0) -> Step:
    """Tighten the screw at ``target_obj`` to ``torque_nm`` (0 = configured default)."""
    torque = float(torque_nm) if torque_nm else ctx.config.screw.default_torque_nm
    if not 0.0 < torque <= 5.0:
        raise MotionError(f"tightening torque {torque} N·m outside the screwdriver's 0..5 N·m")
    return (yield from _screw_operation(ctx, q_start, target_obj, force_n, "tighten", torque))


# ---------------------------------------------------------------------------- gripper operations
def _grasp(ctx: MotionContext, q_start, target_obj, approach_h: float, force: float) -> Step:
    cc = ctx.config.component
    yield from run_tool(ctx, q_start, "open", "release", cc.tool_timeout_s,
                        opening_m=cc.open_width_m)
    approach = ctx.object_pose(target_obj, approach_h)
    grasp_pose = ctx.object_pose(target_obj, 0.0)
    q, *_ = yield from move_to(ctx, q_start, approach, "approach")
    q, *_ = yield from move_to(ctx, q, grasp_pose, "descend",
                               ctx.cart.with_linear_speed(min(ctx.cart.linear_speed, cc.descend_speed_m_s)))
    result = yield from run_tool(ctx, q, "grasp", "grip", cc.tool_timeout_s, force_n=force,
                                 speed_m_s=cc.grasp_speed_m_s)
    return q, approach, result


def component_removal(ctx: MotionContext, q_start, target_obj, direction_obj,
                      pull_force_limit_n: float = 0.0) -> Step:
    """Grip the component at ``target_obj`` and pull it along ``direction_obj`` (object frame,
    normalised here; zero = +z) until it separates; then lift, place and release it."""
    cc = ctx.config.component
    d = np.asarray(direction_obj, dtype=float)
    if not np.all(np.isfinite(d)):      # goals are validated first; this guards direct callers
        raise MotionError(f"pull direction {d.tolist()} is not finite")
    d = np.array([0.0, 0.0, 1.0]) if np.linalg.norm(d) < 1e-9 else d / np.linalg.norm(d)
    limit = float(pull_force_limit_n) if pull_force_limit_n else cc.default_pull_force_limit_n
    q, _, grip = yield from _grasp(ctx, q_start, target_obj, cc.approach_height_m, cc.grasp_force_n)

    detector = SupportLossDetector(ctx.config.support_loss)

    def pull_check(obs: Observation) -> str | None:
        if obs.wrench is None:
            return None
        if _norm_f(obs.wrench) > limit:
            return f"limit:pull force {_norm_f(obs.wrench):.1f} N exceeds the limit {limit} N"
        if detector.update(obs.wrench_time if obs.wrench_time is not None else obs.t, obs.wrench):
            return "separated"
        return None

    start = ctx.kin.fk(q, ctx.frame)
    pull_target = offset_pose(start, ctx.object_axis_in_base(d) * cc.max_pull_distance_m)
    q, stop, *_ = yield from move_to(ctx, q, pull_target, "pull",
                                     ctx.cart.with_linear_speed(cc.pull_speed_m_s), pull_check)
    if stop and stop.startswith("limit:"):
        raise MotionError(stop[len("limit:"):])
    separated = stop == "separated"
    if not separated and detector.armed:
        raise MotionError(f"no separation within {cc.max_pull_distance_m} m of pull "
                          f"(peak {detector.peak_force_n:.1f} N without collapse)")
    lifted = offset_pose(ctx.kin.fk(q, ctx.frame), ctx.object_axis_in_base([0, 0, 1]) * cc.lift_height_m)
    q, *_ = yield from move_to(ctx, q, lifted, "lift")
    above_place = ctx.place_pose(cc.approach_height_m)
    q, *_ = yield from move_to(ctx, q, above_place, "place")
    q, *_ = yield from move_to(ctx, q, ctx.place_pose(0.0), "place")
    yield from run_tool(ctx, q, "place", "release", cc.tool_timeout_s, opening_m=cc.open_width_m)
    q, *_ = yield from move_to(ctx, q, above_place, "retract")
    return Outcome(True, "", {
        "separation_detected": separated, "peak_pull_force_n": detector.peak_force_n,
        "grip_opening_m": getattr(grip, "opening_m", None), "q_end": q,
        "note": "" if separated else "no resistance measured during the pull"})


# ---------------------------------------------------------------------------- directional load
def direction_of(name: str) -> tuple[str, str, np.ndarray]:
    """``(code, "translation" | "rotation", unit axis in the object frame)`` of a test name."""
    code = name.strip().lower()
    if code in EXCLUDED:
        raise MotionError(f"direction {code} is excluded: {EXCLUDED[code]}")
    if code not in DIRECTIONS:
        raise MotionError(f"unknown directional test {name!r}; expected one of {sorted(DIRECTIONS)}")
    kind, axis = DIRECTIONS[code]
    return code, kind, axis.copy()


def directional_load(ctx: MotionContext, q_start, target_obj, direction: str, rate: float = 0.0,
                     max_displacement: float = 0.0) -> Step:
    """The paper's directional-load test in ``direction`` (one of :data:`DIRECTIONS`): grip the
    object at ``target_obj``, then drive the TCP at ``rate`` (m/s or rad/s; 0 = default) until
    support loss is detected or ``max_displacement`` (m or rad; 0 = default) is reached."""
    dc = ctx.config.directional
    code, kind, axis = direction_of(direction)
    if kind == "translation":
        rate = float(rate) if rate else dc.default_translation_rate_m_s
        bound = float(max_displacement) if max_displacement else dc.default_max_translation_m
        back = dc.back_off_m
    else:
        rate = float(rate) if rate else dc.default_rotation_rate_rad_s
        bound = float(max_displacement) if max_displacement else dc.default_max_rotation_rad
        back = dc.back_off_rad
    if rate <= 0 or bound <= 0:
        raise MotionError(f"directional rate {rate} and bound {bound} must be positive")
    q, approach, _ = yield from _grasp(ctx, q_start, target_obj, dc.approach_height_m, dc.grasp_force_n)

    # settle, then take the pre-load baseline (median just before loading, as in the paper)
    yield from hold(q, "settle", dc.settle_s, ctx.dt)
    yield Setpoint("settle", q, np.zeros(7), rebaseline=True)

    detector = SupportLossDetector(ctx.config.support_loss)

    def load_check(obs: Observation) -> str | None:
        if obs.wrench is not None and detector.update(
                obs.wrench_time if obs.wrench_time is not None else obs.t, obs.wrench):
            return "support_lost"
        return None

    start = ctx.kin.fk(q, ctx.frame)
    axis_base = ctx.object_axis_in_base(axis)
    if kind == "translation":
        target = offset_pose(start, axis_base * bound)
        cart = ctx.cart.with_linear_speed(rate)
    else:
        target = offset_pose(start, rotation=axis_base * bound)
        cart = ctx.cart.with_angular_speed(rate)
    q_load_start = q
    q, stop, done, plan = yield from move_to(ctx, q, target, "load", cart, load_check)
    reached = ctx.kin.fk(q, ctx.frame)
    if kind == "translation":
        displacement = float(np.dot(reached.translation - start.translation, axis_base))
    else:
        displacement = float(np.dot(pin.log3(reached.rotation @ start.rotation.T), axis_base))
    support_lost = stop == "support_lost"

    # stop (we are holding the last commanded setpoint), then back off while still holding
    back_by = min(back, max(displacement, 0.0))
    if back_by > 0:
        if kind == "translation":
            back_target = offset_pose(reached, -axis_base * back_by)
        else:
            back_target = offset_pose(reached, rotation=-axis_base * back_by)
        q, *_ = yield from move_to(ctx, q, back_target, "back_off")
    yield from run_tool(ctx, q, "back_off", "release", ctx.config.component.tool_timeout_s,
                        opening_m=ctx.config.component.open_width_m)
    up = offset_pose(ctx.kin.fk(q, ctx.frame),
                     ctx.object_axis_in_base([0, 0, 1]) * dc.approach_height_m)
    q, *_ = yield from move_to(ctx, q, up, "retract")
    data = {"direction": code, "support_lost": support_lost, "displacement": displacement,
            "rate": rate, "bound": bound, "peak_force_n": detector.peak_force_n,
            "peak_moment_nm": detector.peak_moment_nm, "detected_at": detector.detected_at,
            "q_end": q, "q_load_start": q_load_start}
    if support_lost:
        return Outcome(True, "", data)
    return Outcome(False, f"bound_reached: {bound} {'m' if kind == 'translation' else 'rad'} "
                          f"without loss of stable support (peak |dF| {detector.peak_force_n:.2f} N, "
                          f"|dM| {detector.peak_moment_nm:.3f} N·m)", data)


# ---------------------------------------------------------------------------- product hand-over
def product_hold(ctx: MotionContext, q_start, target_obj) -> Step:
    """Close the Hand-E on the product at ``target_obj`` (object frame) where it lies on the
    fixture; the operation ends with the arm holding it (the fixture still holds it too, until
    it releases)."""
    hc = ctx.config.handling
    q, _, grip = yield from _grasp(ctx, q_start, target_obj, ctx.config.component.approach_height_m,
                                   hc.grasp_force_n)
    return Outcome(True, "", {"q_end": q, "grip_opening_m": getattr(grip, "opening_m", None)})


def product_lift(ctx: MotionContext, q_start, direction_obj, distance_m: float) -> Step:
    """Move the held product ``distance_m`` along ``direction_obj`` (object frame, normalised;
    zero = +z, off the pads) at ``handling.lift_speed_m_s``; ends holding it there."""
    hc = ctx.config.handling
    d = np.asarray(direction_obj, dtype=float)
    d = np.array([0.0, 0.0, 1.0]) if np.linalg.norm(d) < 1e-9 else d / np.linalg.norm(d)
    distance = float(distance_m)
    if not 0.0 < distance <= hc.max_lift_m:
        raise MotionError(f"lift distance {distance} m outside (0, {hc.max_lift_m}] m")
    target = offset_pose(ctx.kin.fk(q_start, ctx.frame), ctx.object_axis_in_base(d) * distance)
    q, *_ = yield from move_to(ctx, q_start, target, "lift", ctx.cart.with_linear_speed(hc.lift_speed_m_s))
    return Outcome(True, "", {"q_end": q, "lifted_m": distance})


def product_place(ctx: MotionContext, q_start, travel_m: float = 0.0) -> Step:
    """Lower the held product along the object's -z at ``handling.place_speed_m_s`` until the
    fixture sensor's |dFz| (against the baseline taken as the descent starts: the product in
    the air) passes ``handling.place_contact_force_n``: the pads carry it. No landing within
    ``travel_m`` (0: ``handling.default_place_travel_m``) fails: nothing is under it."""
    hc = ctx.config.handling
    travel = float(travel_m) if travel_m else hc.default_place_travel_m
    yield Setpoint("place", q_start, np.zeros(7), rebaseline=True)

    def landed(obs: Observation) -> str | None:
        if obs.wrench is not None and abs(float(obs.wrench[2])) > hc.place_contact_force_n:
            return "landed"
        return None

    target = offset_pose(ctx.kin.fk(q_start, ctx.frame), ctx.object_axis_in_base([0, 0, -1]) * travel)
    q, stop, *_ = yield from move_to(ctx, q_start, target, "place",
                                     ctx.cart.with_linear_speed(hc.place_speed_m_s), landed)
    if stop != "landed":
        raise MotionError(f"place: the fixture took no load within {travel} m of descent")
    return Outcome(True, "", {"q_end": q})


def product_release(ctx: MotionContext, q_start) -> Step:
    """Open the Hand-E (the fixture holds the product again) and retract above it."""
    cc = ctx.config.component
    yield from run_tool(ctx, q_start, "release", "release", cc.tool_timeout_s, opening_m=cc.open_width_m)
    up = offset_pose(ctx.kin.fk(q_start, ctx.frame), ctx.object_axis_in_base([0, 0, 1]) * cc.approach_height_m)
    q, *_ = yield from move_to(ctx, q_start, up, "retract")
    return Outcome(True, "", {"q_end": q})
