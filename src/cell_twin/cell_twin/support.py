"""Support of the product on the fixture, judged from its motion relative to the pads.

The twin takes a reference after placement (the product's CoG and orientation, and where each pad
top sits in the object frame); :func:`judge_support` compares the present with it and returns a
:class:`SupportState`. Never from the planner's model: loss of support is what the simulation shows.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Sequence

import mujoco
import numpy as np

from .model_builder import ModelIndex
from .spec import SupportThresholds

__all__ = ["SupportState", "judge_support", "pads_in_object"]


@dataclass
class SupportState:
    """How the product sits on the fixture relative to the reference taken after placement.

    Attributes:
        lost: support lost (``reason`` says how).
        reason: ``"lift-off"`` (every hand with a surface above it has lost contact, tilt below
            ``support.tilt_rad``), ``"tipping"`` (some or all hands lost contact and the product tilted
            by more than ``support.tilt_rad``),
            ``"slip"`` (at least two hands, or all in contact if fewer, slid more than
            ``support.slip_m`` relative to the product surface), or ``None``.
        displacement_m: CoG translation since the reference.
        tilt_rad: rotation of the product's z axis since the reference.
        yaw_rad: rotation about z since the reference.
        gaps_m: (n,) per hand, distance of the pad top below the product surface (> 0 = separated;
            NaN for a hand with no surface above it).
        slides_m: (n,) per hand, sliding of the pad over the surface since the reference.
        sealed: per hand seal state; unsealed_hands, lifted_hands, slipped_hands: hand ids.
    """

    lost: bool
    reason: Optional[str]
    displacement_m: float
    tilt_rad: float
    yaw_rad: float
    gaps_m: np.ndarray
    slides_m: np.ndarray
    sealed: List[bool]
    unsealed_hands: List[int]
    lifted_hands: List[int]
    slipped_hands: List[int]


def pads_in_object(data: mujoco.MjData, index: ModelIndex) -> np.ndarray:
    """(n, 3) each pad top in the object frame [m]."""
    d, ix = data, index
    po = d.xpos[ix.object_body]
    ro = d.xmat[ix.object_body].reshape(3, 3)
    return np.array([ro.T @ (d.xpos[h.pad_body] - po) for h in ix.hands])


def judge_support(rot: np.ndarray, cog: np.ndarray, pads: np.ndarray, ref_rot: np.ndarray, ref_cog: np.ndarray,
                  ref_pads: np.ndarray, surface_z: Sequence[Optional[float]], hand_ids: Sequence[int],
                  sealed: Sequence[bool], thresholds: SupportThresholds) -> SupportState:
    """The support state now against the reference.

    Args:
        rot, cog: the product's orientation (3, 3) and CoG (3,) [m], world, now.
        pads: (n, 3) pad tops in the object frame now (:func:`pads_in_object`).
        ref_rot, ref_cog, ref_pads: the same at the reference.
        surface_z: (n,) the surface height above each hand, object frame, ``None`` where none.
        hand_ids, sealed: (n,) the hands' ids and seal states.
        thresholds: the ``support`` section.
    """
    th = thresholds
    rel = ref_rot.T @ rot
    tilt = math.acos(max(-1.0, min(1.0, float(ref_rot[:, 2] @ rot[:, 2]))))
    yaw = math.atan2(rel[1, 0], rel[0, 0])
    disp = float(np.linalg.norm(cog - ref_cog))
    n = len(hand_ids)
    gaps = np.full(n, np.nan)
    slides = np.linalg.norm(pads[:, :2] - ref_pads[:, :2], axis=1)
    active = np.zeros(n, dtype=bool)
    for k, sz in enumerate(surface_z):
        if sz is not None:
            gaps[k] = sz - pads[k, 2]
            active[k] = True
    lifted = active & (np.nan_to_num(gaps, nan=-1.0) > th.liftoff_m)
    contact = active & ~lifted
    slipped = contact & (slides > th.slip_m)
    reason = None
    if np.any(active) and np.all(lifted[active]):
        reason = "tipping" if tilt > th.tilt_rad else "lift-off"
    elif np.any(lifted) and tilt > th.tilt_rad:
        reason = "tipping"
    else:
        need = min(2, int(np.count_nonzero(contact)))
        if need > 0 and np.count_nonzero(slipped) >= need:
            reason = "slip"
    ids = list(hand_ids)
    return SupportState(
        lost=reason is not None, reason=reason, displacement_m=disp, tilt_rad=tilt, yaw_rad=yaw,
        gaps_m=gaps, slides_m=slides, sealed=list(sealed),
        unsealed_hands=[ids[k] for k in range(n) if not sealed[k]],
        lifted_hands=[ids[k] for k in range(n) if lifted[k]],
        slipped_hands=[ids[k] for k in range(n) if slipped[k]])
