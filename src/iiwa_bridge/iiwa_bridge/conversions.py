"""The only library-side module that touches message types: ROS messages <-> plain values."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
from geometry_msgs.msg import Pose, Wrench

from .runner import OperationGoal


def wrench_to_array(msg: Wrench) -> np.ndarray:
    return np.array([msg.force.x, msg.force.y, msg.force.z,
                     msg.torque.x, msg.torque.y, msg.torque.z], dtype=float)


def stamp_age_s(stamp, now_ns: int) -> float:
    """How old a message stamped ``stamp`` (``builtin_interfaces/Time``) is at ``now_ns`` (the
    receiver's ROS clock, ns), clamped at 0 (a stamp from the future counts as fresh). An unset
    stamp (0) gives 0: the publisher did not say when, so only the arrival time can be judged."""
    stamp_ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    if stamp_ns == 0:
        return 0.0
    return max(0.0, (int(now_ns) - stamp_ns) * 1e-9)


def array_to_wrench(values) -> Wrench:
    w = Wrench()
    v = [float(x) for x in values]
    w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z = v
    return w


def se3_to_pose(pose: pin.SE3) -> Pose:
    msg = Pose()
    msg.position.x, msg.position.y, msg.position.z = (float(v) for v in pose.translation)
    quat = pin.Quaternion(pose.rotation)
    msg.orientation.x, msg.orientation.y = float(quat.x), float(quat.y)
    msg.orientation.z, msg.orientation.w = float(quat.z), float(quat.w)
    return msg


def goal_from_msg(goal) -> OperationGoal:
    """``fixture_msgs/action/RunOperation.Goal`` -> :class:`OperationGoal`."""
    return OperationGoal(
        kind=goal.kind, name=goal.name,
        target=(goal.target.x, goal.target.y, goal.target.z),
        direction=(goal.direction.x, goal.direction.y, goal.direction.z),
        force=goal.force, torque=goal.torque, rate=goal.rate,
        max_displacement=goal.max_displacement)
