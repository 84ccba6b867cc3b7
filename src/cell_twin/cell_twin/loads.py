"""Loads on the product from outside the fixture, and what the tool's grasp withstands.

- An applied wrench (:meth:`~cell_twin.twin.CellTwin.apply_wrench_at`): a force at a point plus a
  pure couple, in the world frame or moving with the product.
- The tool's press (:meth:`~cell_twin.twin.CellTwin.tool_press`): a compliant point contact along
  the tool's z axis, plus a drive torque about it (a screwdriver).
- The grasp (a weld from the tool to the body) detaches above its limits: :func:`grip_detach_reason`.

Plain functions of ``(data, index)`` and the load parameters; the twin keeps which loads act.
"""
from __future__ import annotations

import math
from typing import Optional, Tuple

import mujoco
import numpy as np

from .frames import cross3, rot_of
from .model_builder import ModelIndex
from .spec import GripConfig

__all__ = ["Wrench", "Press", "press_wrench", "object_wrench", "grip_detach_reason"]

#: (point (3,) object frame m, force (3,) N, torque (3,) N*m, frame "world" | "object")
Wrench = Tuple[np.ndarray, np.ndarray, np.ndarray, str]
#: (point (3,) object frame m, stiffness N/m, drive torque N*m, max force N)
Press = Tuple[np.ndarray, float, float, float]


def press_wrench(data: mujoco.MjData, index: ModelIndex, press: Press) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(force (3,) N, torque (3,) N*m, point (3,) m), world frame, of the tool's press on the product:
    ``stiffness * penetration`` (capped) along tool z while the TCP is past the point, else zero."""
    d, ix = data, index
    pt, k, tq, fmax = press
    ro = d.xmat[ix.object_body].reshape(3, 3)
    p_w = d.xpos[ix.object_body] + ro @ pt
    z_t = rot_of(d.mocap_quat[ix.tool_mocap])[:, 2]
    pen = float((d.mocap_pos[ix.tool_mocap] - p_w) @ z_t)
    if pen <= 0.0:
        return np.zeros(3), np.zeros(3), p_w
    return min(k * pen, fmax) * z_t, tq * z_t, p_w


def object_wrench(data: mujoco.MjData, index: ModelIndex, ext: Optional[Wrench],
                  press: Optional[Press]) -> Tuple[np.ndarray, np.ndarray]:
    """(force (3,), torque (3,) about the CoG), world frame: the applied wrench and the press together,
    as MuJoCo's ``xfrc_applied`` of the object body wants them."""
    d, ix = data, index
    ro = d.xmat[ix.object_body].reshape(3, 3)
    com = d.xipos[ix.object_body]
    f_tot = np.zeros(3)
    t_tot = np.zeros(3)
    if ext is not None:
        pt, f, t, frame = ext
        if frame == "object":
            f, t = ro @ f, ro @ t
        p_w = d.xpos[ix.object_body] + ro @ pt
        f_tot += f
        t_tot += t + cross3(p_w - com, f)
    if press is not None:
        f, t, p_w = press_wrench(d, ix, press)
        f_tot += f
        t_tot += t + cross3(p_w - com, f)
    return f_tot, t_tot


def grip_detach_reason(f_w: np.ndarray, t_tcp: np.ndarray, tool_quat: np.ndarray,
                       grip: GripConfig) -> Optional[str]:
    """The grasp limit the tool weld's load exceeds, or ``None``.

    Args:
        f_w: (3,) force of the grasp on the body, world [N].
        t_tcp: (3,) its torque about the TCP, world [N*m].
        tool_quat: (4,) the tool's orientation, w x y z (pull-out is along -tool z).
        grip: the limits.

    Returns:
        ``"pull_out_force_n"``, ``"max_force_n"``, ``"twist_torque_nm"`` (the moment about the
        tool axis: the fingers turn on the product), ``"max_torque_nm"`` (in this order), or ``None``.
    """
    gc = grip
    qw, qx, qy, qz = tool_quat
    z_tool = (2.0 * (qx * qz + qw * qy), 2.0 * (qy * qz - qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy))
    fx, fy, fz = f_w
    pull_out = -(fx * z_tool[0] + fy * z_tool[1] + fz * z_tool[2])
    reason = None
    if pull_out > gc.pull_out_force_n:
        reason = "pull_out_force_n"
    elif math.sqrt(fx * fx + fy * fy + fz * fz) > gc.max_force_n:
        reason = "max_force_n"
    elif abs(float(t_tcp[0] * z_tool[0] + t_tcp[1] * z_tool[1] + t_tcp[2] * z_tool[2])) > gc.twist_torque_nm:
        reason = "twist_torque_nm"
    elif math.sqrt(float(t_tcp @ t_tcp)) > gc.max_torque_nm:
        reason = "max_torque_nm"
    return reason
