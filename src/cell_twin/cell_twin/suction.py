"""The suction rules of a balloon hand: when a pad seals, and when its seal breaks.

Plain functions of poses and wrenches; :class:`~cell_twin.twin.CellTwin` keeps the state (which
hands are sealed, broken-seal latches, the confirmation counters) and switches the welds.

- A hand with its vacuum on seals when its pad lies within ``seal_gap_m`` of the product surface
  (not pressed deeper than :data:`SEAL_MAX_PENETRATION_M`), its centre over the contact patch,
  and its axis within 0.2 rad of the object's z: :func:`seal_weld`.
- A sealed hand's seal breaks when its pad-frame wrench exceeds one of the limits of
  :func:`seal_overload` (for ``sim.break_confirm_steps`` steps in a row; the twin counts).
"""
from __future__ import annotations

import math
from typing import List, Optional, Tuple

import numpy as np

from .frames import quat_of
from .spec import HandSpec

__all__ = ["SEAL_MAX_PENETRATION_M", "seal_weld", "seal_overload"]

# a pad pressed deeper than this into the surface first yields (contact) before it seals
SEAL_MAX_PENETRATION_M = 0.0005


def seal_weld(obj_pos: np.ndarray, obj_rot: np.ndarray, pad_pos: np.ndarray, pad_rot: np.ndarray,
              surface_z_obj: float, hand: HandSpec, seal_gap_m: float,
              patch_margin_m: float) -> Optional[Tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Whether the pad can seal against the surface now, and if so the seal weld's data.

    Args:
        obj_pos, obj_rot: the object frame in the world ((3,) m, (3, 3)).
        pad_pos, pad_rot: the pad frame (pad top centre) in the world.
        surface_z_obj: the surface height above the hand, object frame [m].
        hand: the hand (planned position, ``r_phy_m``, ``r_suc_m``).
        seal_gap_m, patch_margin_m: ``seal.seal_gap_m``, ``contact.patch_margin_m``.

    Returns:
        ``None`` (out of reach), or (anchor (3,) on the surface, object frame; the anchor's
        position (3,) in the pad frame; the object's orientation (4,) w x y z in the pad frame).
    """
    h = hand
    po, ro, p, rp = obj_pos, obj_rot, pad_pos, pad_rot
    pad_obj = ro.T @ (p - po)
    gap = surface_z_obj - pad_obj[2]
    if gap > seal_gap_m or gap < -SEAL_MAX_PENETRATION_M:
        return None
    if np.linalg.norm(pad_obj[:2] - h.position_obj[:2]) > h.r_phy_m + patch_margin_m - h.r_suc_m:
        return None
    if float(rp[:, 2] @ ro[:, 2]) < math.cos(0.2):
        return None
    anchor = np.array([pad_obj[0], pad_obj[1], surface_z_obj])
    relpos = rp.T @ (po + ro @ anchor - p)
    relquat = quat_of(rp.T @ ro)
    return anchor, relpos, relquat


def seal_overload(wrench: np.ndarray, f_suc: np.ndarray, t_suc: np.ndarray, r_suc: np.ndarray,
                  mu: np.ndarray, peel: bool = True) -> List[Optional[str]]:
    """The first limit each sealed hand's wrench exceeds, or ``None``.

    Args:
        wrench: (m, 6) pad-frame wrenches ``[Fx, Fy, Fn, Mx, My, Mz]`` (N, N*m; ``Fn`` > 0 presses).
        f_suc, t_suc, r_suc, mu: (m,) the hands' suction force [N], torque [N*m], radius [m], friction.
        peel: judge bending (``seal.peel``).

    Returns:
        per hand, in this order of precedence: ``"tension"`` (``-Fn > F_suc``), ``"shear"``
        (``|F_xy| > mu (Fn + F_suc)``), ``"torsion"`` (``|Mz| > T_suc``), ``"peel"``
        (``|M_xy| > (Fn + F_suc) r_suc``), or ``None``.
    """
    fn = wrench[:, 2]
    cap = fn + f_suc
    shear = np.hypot(wrench[:, 0], wrench[:, 1])
    bend = np.hypot(wrench[:, 3], wrench[:, 4])
    tension = -fn > f_suc
    slide = shear > mu * cap
    twist = np.abs(wrench[:, 5]) > t_suc
    peel_ = (bend > cap * r_suc) if peel else np.zeros(len(fn), bool)
    return ["tension" if tension[j] else "shear" if slide[j] else "torsion" if twist[j] else
            "peel" if peel_[j] else None for j in range(len(fn))]
