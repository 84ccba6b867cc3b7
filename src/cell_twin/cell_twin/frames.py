"""Small rotation and vector helpers in MuJoCo's conventions (quaternions w, x, y, z; row-major 3x3).

Kept apart from the twin so that the twin, its rules and the experiments share one definition.
"""
from __future__ import annotations

from typing import Sequence

import mujoco
import numpy as np

__all__ = ["quat_of", "rot_of", "cross3"]


def quat_of(rot: np.ndarray) -> np.ndarray:
    """(4,) w, x, y, z of the rotation matrix ``rot`` (3, 3)."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=float).reshape(9))
    return q


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (np.cross is slow on tiny arrays)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def rot_of(quat: Sequence[float]) -> np.ndarray:
    """(3, 3) rotation matrix of the quaternion ``quat`` (w, x, y, z)."""
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, np.asarray(quat, dtype=float))
    return r.reshape(3, 3)
