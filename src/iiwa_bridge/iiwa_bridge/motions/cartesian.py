"""Cartesian straight-line and orientation moves of a TCP frame, as sampled joint trajectories.

A move from the current TCP pose ``T0`` to ``T1`` (both in the robot base frame) follows
``p(s) = p0 + s (p1 - p0)`` and ``R(s) = R0 exp(s log(R0^T R1))`` for ``s`` in ``[0, 1]``: a straight
line with the orientation slerped on the same parameter, so a pure rotation keeps the TCP point
fixed. Planning:

1. IK (damped least squares, joint-limit aware, warm-started) at waypoints every
   ``path_step_m`` / ``path_step_rad`` along the path; a joint jump between neighbours larger than
   ``max_joint_jump_rad`` (a flip through a singularity) is refused.
2. ``q(s)``: a cubic spline through the waypoints.
3. Time law: one trapezoid on ``s`` limited by the Cartesian linear and angular speed and
   acceleration; then uniformly stretched (``k >= 1``, velocity / k, acceleration / k^2) until every
   joint respects its velocity and acceleration limit.
4. Sampled every control period ``dt``.

Example:
    >>> plan = plan_cartesian_move(kin, "tcp_gripper", q, target, cart, joints, dt=0.01)
    >>> plan.trajectory.q.shape   # N x 7
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.interpolate import make_interp_spline

from ..errors import MotionError
from ..kinematics import IiwaKinematics, IkOptions
from .trajectory import JointLimits, JointTrajectory, TrapezoidProfile, sample_times


@dataclass(frozen=True)
class CartesianLimits:
    """TCP speed limits: linear [m/s, m/s^2], angular [rad/s, rad/s^2]."""

    linear_speed: float
    linear_acc: float
    angular_speed: float
    angular_acc: float

    def with_linear_speed(self, v: float) -> "CartesianLimits":
        return CartesianLimits(v, self.linear_acc, self.angular_speed, self.angular_acc)

    def with_angular_speed(self, w: float) -> "CartesianLimits":
        return CartesianLimits(self.linear_speed, self.linear_acc, w, self.angular_acc)


@dataclass(frozen=True)
class PathOptions:
    path_step_m: float = 0.002
    path_step_rad: float = 0.02
    max_joint_jump_rad: float = 0.3
    ik: IkOptions = IkOptions()


@dataclass
class CartesianPlan:
    """A planned Cartesian move: the sampled joint trajectory plus what it was planned for."""

    trajectory: JointTrajectory
    frame: str
    start: pin.SE3
    target: pin.SE3
    stretch: float            # time-stretch factor applied for the joint limits (1 = none)
    waypoints: int


def offset_pose(pose: pin.SE3, translation=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0)) -> pin.SE3:
    """``pose`` moved by ``translation`` [m] and rotated by the rotation vector ``rotation`` [rad],
    both in base-frame axes, about the pose's own origin (the TCP point stays put on rotation)."""
    return pin.SE3(pin.exp3(np.asarray(rotation, dtype=float)) @ pose.rotation,
                   pose.translation + np.asarray(translation, dtype=float))


def interpolate_pose(start: pin.SE3, target: pin.SE3, s: float) -> pin.SE3:
    omega = pin.log3(start.rotation.T @ target.rotation)
    return pin.SE3(start.rotation @ pin.exp3(s * omega),
                   start.translation + s * (target.translation - start.translation))


def plan_cartesian_move(kin: IiwaKinematics, frame: str, q_start, target: pin.SE3,
                        cart: CartesianLimits, joints: JointLimits, dt: float,
                        options: PathOptions | None = None, q_posture=None) -> CartesianPlan:
    """Straight line + slerp of ``frame`` from its pose at ``q_start`` to ``target`` (base frame).

    Raises:
        MotionError: a waypoint is unreachable within the joint limits, or the path flips.
    """
    opt = options or PathOptions()
    if not np.all(np.isfinite(target.homogeneous)):
        # a NaN reached math.ceil below as a ValueError once (goals are validated before this)
        raise MotionError(f"target pose is not finite: {np.round(target.translation, 4).tolist()} m")
    q_start = kin.check_q(q_start)
    start = kin.fk(q_start, frame)
    delta_p = target.translation - start.translation
    omega = pin.log3(start.rotation.T @ target.rotation)
    length = float(np.linalg.norm(delta_p))
    angle = float(np.linalg.norm(omega))
    if length < 1e-9 and angle < 1e-9:
        traj = JointTrajectory.hold(q_start, dt)
        return CartesianPlan(traj, frame, start, target, 1.0, 0)
    n = max(1, math.ceil(length / opt.path_step_m), math.ceil(angle / opt.path_step_rad))
    s_knots = np.linspace(0.0, 1.0, n + 1)
    qs = np.empty((n + 1, 7))
    qs[0] = q_start
    posture = q_start if q_posture is None else np.asarray(q_posture, dtype=float)
    for i in range(1, n + 1):
        s = s_knots[i]
        pose = pin.SE3(start.rotation @ pin.exp3(s * omega), start.translation + s * delta_p)
        result = kin.ik(pose, qs[i - 1], frame, q_posture=posture, options=opt.ik)
        if not result.success:
            raise MotionError(
                f"{frame}: waypoint {i}/{n} at {pose.translation.round(4).tolist()} m unreachable "
                f"(residual {result.position_error_m * 1e3:.2f} mm, "
                f"{math.degrees(result.rotation_error_rad):.2f} deg)")
        jump = float(np.max(np.abs(result.q - qs[i - 1])))
        if jump > opt.max_joint_jump_rad:
            raise MotionError(f"{frame}: joint jump of {jump:.3f} rad between waypoints {i - 1} and "
                              f"{i} (singularity or configuration flip)")
        qs[i] = result.q
    spline = make_interp_spline(s_knots, qs, k=min(3, n))
    d1 = spline.derivative(1)
    d2 = spline.derivative(2) if n >= 2 else None

    v_s, a_s = math.inf, math.inf
    if length > 1e-9:
        v_s, a_s = cart.linear_speed / length, cart.linear_acc / length
    if angle > 1e-9:
        v_s = min(v_s, cart.angular_speed / angle)
        a_s = min(a_s, cart.angular_acc / angle)
    profile = TrapezoidProfile.plan(1.0, v_s, a_s)

    def sample(prof: TrapezoidProfile):
        t = sample_times(prof.duration, dt)
        s, sd, sdd = prof.sample(t)
        s[-1] = 1.0
        q = spline(s)
        qd_s = d1(s)
        dq = qd_s * sd[:, None]
        ddq = qd_s * sdd[:, None]
        if d2 is not None:
            ddq = ddq + d2(s) * (sd ** 2)[:, None]
        return q, dq, ddq

    q, dq, ddq = sample(profile)
    ratio_v = float(np.max(np.abs(dq) / joints.velocity))
    ratio_a = float(np.max(np.abs(ddq) / joints.acceleration))
    stretch = max(1.0, ratio_v, math.sqrt(ratio_a))
    if stretch > 1.0:
        stretch *= 1.01
        profile = profile.scaled(stretch)
        q, dq, ddq = sample(profile)
    q = np.clip(q, kin.lower, kin.upper)   # a spline may overshoot a knot at a limit by < 1e-6
    traj = JointTrajectory(dt, q, dq, ddq, {"kind": "cartesian", "duration_s": profile.duration,
                                            "length_m": length, "angle_rad": angle})
    return CartesianPlan(traj, frame, start, target, stretch, n)
