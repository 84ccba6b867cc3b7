"""Reading interface wrenches out of MuJoCo's constraint solver (after ``mj_step``).

The twin measures what the hands and the grasp carry from the constraint forces, never from a
model of its own: a generalized force ``efc_J^T efc_force`` restricted to a free body's six DOFs,
turned into a force and a torque, then into the pad frame. Plain functions of ``(model, data)``
and the ids of :class:`~cell_twin.model_builder.ModelIndex`, so the rules that use the wrenches
(:mod:`cell_twin.suction`, :mod:`cell_twin.loads`) stay free of solver bookkeeping.

Conventions: wrenches are ``[Fx, Fy, Fz, Mx, My, Mz]`` in N and N*m; a pad-frame wrench is the one
the pad exerts on the object at the pad centre, ``Fz = F_n`` (+ = compression).
"""
from __future__ import annotations

from typing import Optional, Tuple

import mujoco
import numpy as np

__all__ = ["row_labels", "gen_force", "body_wrench", "weld_blocks", "pad_wrenches", "hand_wrenches"]

_EQ = int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)
_CONTACT_TYPES = (int(mujoco.mjtConstraint.mjCNSTR_CONTACT_PYRAMIDAL),
                  int(mujoco.mjtConstraint.mjCNSTR_CONTACT_ELLIPTIC),
                  int(mujoco.mjtConstraint.mjCNSTR_CONTACT_FRICTIONLESS))


def row_labels(data: mujoco.MjData, seal_eq: np.ndarray, geom_hand: np.ndarray) -> np.ndarray:
    """Per constraint row: hand list index (seal weld ``seal_eq[k]`` or a ring contact of hand k,
    by ``geom_hand``), or -1."""
    d = data
    nefc = d.nefc
    lab = -np.ones(nefc, dtype=int)
    if nefc == 0:
        return lab
    types = d.efc_type[:nefc]
    ids = d.efc_id[:nefc]
    eqm = types == _EQ
    if np.any(eqm):
        eq_ids = ids[eqm]
        hl = -np.ones(eq_ids.shape, dtype=int)
        for k, e in enumerate(seal_eq):
            hl[eq_ids == e] = k
        lab[eqm] = hl
    cm = np.isin(types, _CONTACT_TYPES)
    if np.any(cm):
        cg = d.contact.geom[ids[cm]]
        lab[cm] = np.maximum(geom_hand[cg[:, 0]], geom_hand[cg[:, 1]])
    return lab


def gen_force(model: mujoco.MjModel, data: mujoco.MjData, rows: np.ndarray, dofs: slice) -> np.ndarray:
    """(6,) generalized force of the constraint ``rows`` (bool mask) on the free-joint ``dofs``."""
    d = data
    nefc = d.nefc
    if nefc == 0 or not np.any(rows):
        return np.zeros(6)
    J = d.efc_J[:nefc * model.nv].reshape(nefc, model.nv)
    return J[rows, dofs].T @ d.efc_force[:nefc][rows]


def body_wrench(data: mujoco.MjData, gen: np.ndarray, body: int) -> Tuple[np.ndarray, np.ndarray]:
    """Free-joint generalized force -> (force world, torque world about the body origin)."""
    rot = data.xmat[body].reshape(3, 3)
    return gen[:3].copy(), rot @ gen[3:]


def weld_blocks(model: mujoco.MjModel, data: mujoco.MjData,
                dofs: slice) -> Tuple[Optional[np.ndarray], Optional[np.ndarray]]:
    """Generalized force of each active weld on ``dofs``: (eq ids (m,), forces (m, 6)).

    Every equality of the model is a weld, i.e. 6 consecutive constraint rows at the top of efc.
    """
    d = data
    ne = int(d.ne)
    if ne == 0:
        return None, None
    nv = model.nv
    J = d.efc_J[:ne * nv].reshape(ne, nv)
    w = (J[:, dofs] * d.efc_force[:ne, None]).reshape(ne // 6, 6, 6).sum(axis=1)
    return d.efc_id[:ne:6], w


def pad_wrenches(data: mujoco.MjData, object_body: int, pad_bodies: np.ndarray, gen: np.ndarray) -> np.ndarray:
    """(m, 6) pad-frame wrench on the object for the pads ``pad_bodies`` (m,) from object-DOF
    generalized forces ``gen`` (m, 6)."""
    d = data
    ob = object_body
    ro = d.xmat[ob].reshape(3, 3)
    f = gen[:, :3]
    t = gen[:, 3:] @ ro.T                          # torque about the object origin, world
    pads = pad_bodies
    r = d.xpos[ob] - d.xpos[pads]                  # object origin relative to pad centre
    t = t + np.stack([r[:, 1] * f[:, 2] - r[:, 2] * f[:, 1],
                      r[:, 2] * f[:, 0] - r[:, 0] * f[:, 2],
                      r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]], axis=1)
    rp = d.xmat[pads].reshape(-1, 3, 3)
    return np.concatenate([np.einsum("kji,kj->ki", rp, f), np.einsum("kji,kj->ki", rp, t)], axis=1)


def hand_wrenches(model: mujoco.MjModel, data: mujoco.MjData, seal_eq: np.ndarray, geom_hand: np.ndarray,
                  object_body: int, pad_bodies: np.ndarray, object_dofs: slice) -> np.ndarray:
    """(n, 6) pad-frame wrench of every hand on the object, weld and ring contacts together."""
    labels = row_labels(data, seal_eq, geom_hand)
    out = np.zeros((len(pad_bodies), 6))
    for k in range(len(pad_bodies)):
        rows = labels == k
        if np.any(rows):
            out[k] = pad_wrenches(data, object_body, pad_bodies[np.array([k])],
                                  gen_force(model, data, rows, object_dofs)[None, :])[0]
    return out
