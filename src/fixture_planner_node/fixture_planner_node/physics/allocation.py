"""External wrench and least-squares contact demands (Eqs. ``external_wrench``, ``force_torque_demand``).

Sign convention (paper): hand i pushes on the object with f_i along +z at its centre p_i and a
torsional moment mu_i about +z; f_i < 0 is a tensile demand held by suction. The wrench mapping
A^F (6 x n) has columns [z; (p_i - C) x z] = [0, 0, 1, d_y, -d_x, 0] with d = p_i - C, so only the
rows F_z, M_x, M_y of A^F are non-zero: the rows F_x, F_y, M_z of the external wrench are never
represented by the contact forces and stay in the residual, which is reported as a diagnostic
only. The minimum-Euclidean-norm least-squares solution of ``A^F f + w = 0`` therefore equals
``f = -pinv(A) w_r`` with the reduced 3 x n matrix A and w_r = (w_Fz, w_Mx, w_My). It is computed
in closed form (3 non-collinear hands: adjugate inverse; 2 hands: 2 x 2 normal equations; 1 hand:
projection) with ``numpy.linalg.pinv`` only for the degenerate rest. The torsion problem
``min || sum_i mu_i z + tau_op ||`` has the minimum-norm solution mu_i = -T_op / n.
"""
from __future__ import annotations

import numpy as np

from .thresholds import at_least, at_most


def external_wrench(mass: float, g0: float, d_g: np.ndarray, cog: np.ndarray, f_op: np.ndarray,
                    p_op: np.ndarray, t_op: np.ndarray) -> np.ndarray:
    """External wrench about the CoG, Eq. ``external_wrench``.

    Args:
        mass: M_s [kg]; g0 [m/s^2]; d_g: (3,) unit gravity direction.
        cog: (..., 3) CoG C_s [m]; f_op: (..., 3) task force [N]; p_op: (..., 3) application point [m];
        t_op: (...,) direct torque about +z [N*m]. Leading shapes broadcast.

    Returns:
        (..., 6) [force; moment] = [M g0 d_g + F_op; (p_op - C) x F_op + T_op z].
    """
    f_op = np.asarray(f_op, float)
    cog = np.asarray(cog, float)
    p_op = np.asarray(p_op, float)
    t_op = np.asarray(t_op, float)
    shape = np.broadcast_shapes(f_op.shape, cog.shape, p_op.shape, t_op.shape + (3,))
    force = mass * g0 * np.asarray(d_g, float) + np.broadcast_to(f_op, shape)
    moment = np.cross(np.broadcast_to(p_op, shape) - np.broadcast_to(cog, shape), np.broadcast_to(f_op, shape))
    moment = moment + np.stack([np.zeros(shape[:-1]), np.zeros(shape[:-1]), np.broadcast_to(t_op, shape[:-1])], axis=-1)
    return np.concatenate([force, moment], axis=-1)


def wrench_matrix(positions: np.ndarray, cog: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Full 6 x n mapping A^F (inactive columns zero). positions (..., n, 3), cog (..., 3)."""
    d = positions - cog[..., None, :]
    z = np.zeros(d.shape[:-1])
    cols = np.stack([z, z, np.ones_like(z), d[..., 1], -d[..., 0], z], axis=-2)  # (..., 6, n)
    return cols * active[..., None, :]


def reduced_matrix(dx: np.ndarray, dy: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Reduced 3 x n mapping (rows F_z, M_x, M_y) from d = p_i - C: columns [1, d_y, -d_x]."""
    a = np.stack([np.ones_like(dx), dy, -dx], axis=-2)  # (..., 3, n)
    return a * active[..., None, :]


def _cross_a(ay, az, by, bz):
    """Cross product of a = (1, ay, az) and b = (1, by, bz), componentwise arrays."""
    return ay * bz - az * by, az - bz, by - ay


def min_norm_pinv(dx: np.ndarray, dy: np.ndarray, active: np.ndarray, det_tol: float) -> np.ndarray:
    """Pseudo-inverse of the reduced 3 x 3 mapping for 3 hands (inactive columns zero), batched.

    Args:
        dx, dy: (..., 3) hand offsets from the CoG [m]; active: (..., 3) bool.
        det_tol: |det| below which 3 active hands count as collinear [m^2].

    Returns:
        (..., 3, 3) P (hand x reduced-wrench component) with f = -P @ w_r the minimum-norm
        least-squares demand; rows of inactive hands are zero.
    """
    shape = dx.shape[:-1]
    dx = np.asarray(dx, float).reshape(-1, 3)
    dy = np.asarray(dy, float).reshape(-1, 3)
    act = np.asarray(active, bool).reshape(-1, 3)
    M = len(dx)
    ay = dy * act
    az = -dx * act
    a1 = act.astype(float)  # first component of a_i (1 if active)
    P = np.zeros((M, 3, 3))
    n = act.sum(axis=1)
    # three active hands: adjugate inverse, row i = (a_j x a_k) / det
    c = [_cross_a(ay[:, (i + 1) % 3], az[:, (i + 1) % 3], ay[:, (i + 2) % 3], az[:, (i + 2) % 3]) for i in range(3)]
    det = c[0][0] + ay[:, 0] * c[0][1] + az[:, 0] * c[0][2]
    full = (n == 3) & (np.abs(det) > det_tol)
    if full.any():
        inv_det = 1.0 / det[full]
        for i in range(3):
            P[full, i, 0] = c[i][0][full] * inv_det
            P[full, i, 1] = c[i][1][full] * inv_det
            P[full, i, 2] = c[i][2][full] * inv_det
    degenerate = (n == 3) & ~full
    # two active hands (k inactive): 2 x 2 normal equations
    for k in range(3):
        m2 = (n == 2) & ~act[:, k]
        if not m2.any():
            continue
        i, j = (k + 1) % 3, (k + 2) % 3
        yi, zi, yj, zj = ay[m2, i], az[m2, i], ay[m2, j], az[m2, j]
        gii = 1.0 + yi * yi + zi * zi
        gjj = 1.0 + yj * yj + zj * zj
        gij = 1.0 + yi * yj + zi * zj
        dg = gii * gjj - gij * gij
        ok = dg > det_tol * det_tol
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(ok, 1.0 / dg, 0.0)
        rows = np.zeros((int(m2.sum()), 3, 3))
        rows[:, i, 0] = (gjj - gij) * inv
        rows[:, i, 1] = (gjj * yi - gij * yj) * inv
        rows[:, i, 2] = (gjj * zi - gij * zj) * inv
        rows[:, j, 0] = (gii - gij) * inv
        rows[:, j, 1] = (gii * yj - gij * yi) * inv
        rows[:, j, 2] = (gii * zj - gij * zi) * inv
        P[m2] = rows
        bad = np.zeros(M, bool)
        bad[np.nonzero(m2)[0][~ok]] = True
        degenerate |= bad
    # one active hand: projection onto a_k
    for k in range(3):
        m1 = (n == 1) & act[:, k]
        if not m1.any():
            continue
        yk, zk = ay[m1, k], az[m1, k]
        inv = 1.0 / (1.0 + yk * yk + zk * zk)
        P[m1, k, 0] = inv
        P[m1, k, 1] = yk * inv
        P[m1, k, 2] = zk * inv
    if degenerate.any():
        A = np.stack([a1, ay, az], axis=1)[degenerate]  # (m, 3 comps, 3 hands)
        P[degenerate] = np.linalg.pinv(A)
    return P.reshape(shape + (3, 3))


def force_demand(P: np.ndarray, w_reduced: np.ndarray) -> np.ndarray:
    """f* = -P w_r. P (..., 3, 3), w_reduced (..., 3) broadcastable; returns (..., 3) [N]."""
    return -np.einsum("...ij,...j->...i", P, w_reduced)


def torsion_demand(t_op: np.ndarray, active: np.ndarray) -> np.ndarray:
    """mu* = -T_op / n for the active hands (0 elsewhere). t_op (...,), active (..., 3) -> (..., 3)."""
    n = active.sum(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        mu = np.where(n > 0, -np.asarray(t_op, float) / np.maximum(n, 1), 0.0)
    return mu[..., None] * active


def force_residual(positions: np.ndarray, cog: np.ndarray, active: np.ndarray, f: np.ndarray,
                   wrench: np.ndarray, t_op: np.ndarray, disc_moments=None) -> np.ndarray:
    """Diagnostic residual norm ``|A^F f + w_F|`` of the force problem of Eq. force_torque_demand,
    where w_F is the external wrench without the direct torque (that one is the torsion problem's,
    which the hands always balance exactly when any is active).

    Args:
        positions (..., 3, 3) [m], cog (..., 3) [m], active (..., 3), f (..., 3) [N],
        wrench (..., 6) the full external wrench, t_op (...,) the direct torque about z [N*m],
        disc_moments (..., 3, 2) the discs' bending moments (M_x, M_y) where they carry any.

    Returns:
        (...,) residual norms (N and N*m mixed, as in the paper's least-squares problem).
    """
    A = wrench_matrix(positions, cog, active)
    w_f = np.array(wrench, dtype=float, copy=True)
    w_f[..., 5] -= t_op
    r = np.einsum("...ij,...j->...i", A, f) + w_f
    if disc_moments is not None:
        r[..., 3:5] += np.asarray(disc_moments, float).sum(axis=-2)
    return np.linalg.norm(r, axis=-1)


def disc_allocation(dx: np.ndarray, dy: np.ndarray, active: np.ndarray, r_disc: np.ndarray,
                    w_reduced: np.ndarray):
    """Demands when each active hand may also carry a bending moment on its suction disc.

    The point forces alone cannot balance a moment about the line of two hands, or of three
    collinear ones; the paper leaves that moment in the residual. A suction disc of radius R
    carries a bending moment ``m_i`` (about an axis in its plane) by shifting its pressure
    toward the rim, up to ``(f_i + F_cap) R`` (:func:`bending_capacity`, the twin's peel
    criterion). Here the reduced equilibrium ``sum_i f_i a_i + sum_i (0, m_i) + w_r = 0`` is
    solved exactly, with the minimum of ``sum_i f_i^2 + sum_i |m_i|^2 / R_i^2``: a newton on the
    disc's rim costs what a newton of point force costs, so the units agree and the solution is
    a smooth function of the hand positions (no jump at collinearity). It is
    ``f = A^T y``, ``m_i = R_i^2 (y_Mx, y_My)`` with ``(A A^T + diag(0, S, S)) y = -w_r``,
    ``S = sum_active R_i^2``; that matrix is positive definite whenever a hand is active.

    Args:
        dx, dy: (..., 3) hand offsets from the CoG [m]; active: (..., 3) bool; r_disc: (..., 3)
            disc radii R_suc [m] (broadcast against dx); w_reduced: (..., L, 3) reduced external
            wrenches (F_z, M_x, M_y) about the CoG, L load cases sharing the geometry.

    Returns:
        ``(f, moments)``: (..., L, 3) point forces [N] and (..., L, 3, 2) the discs' bending
        moments (M_x, M_y) [N*m] (0 for inactive hands).
    """
    act = np.asarray(active, bool)
    a = reduced_matrix(np.asarray(dx, float), np.asarray(dy, float), act)         # (..., 3, n)
    r2 = np.where(act, np.asarray(r_disc, float) ** 2, 0.0)                       # (..., 3)
    s = r2.sum(axis=-1)
    m = a @ np.swapaxes(a, -1, -2)
    m[..., 1, 1] += s
    m[..., 2, 2] += s
    none = ~act.any(axis=-1)
    m[none] = np.eye(3)                       # no active hand: nothing to allocate
    # one inverse per geometry, shared by its L load cases
    y = -(np.asarray(w_reduced, float) @ np.linalg.inv(m))   # (..., L, 3); the inverse is symmetric
    f = y @ a
    moments = r2[..., None, :, None] * y[..., None, 1:]
    return f, moments


def bending_capacity(f: np.ndarray, f_cap: np.ndarray, r_disc: np.ndarray) -> np.ndarray:
    """``(f_i + F_cap_i) R_i``: the moment a suction disc pressed with ``f_i`` (+ = compression) and
    held by a suction capacity ``F_cap_i`` carries before it peels [N*m] (0 once in net tension
    beyond the capacity)."""
    return np.maximum(np.asarray(f, float) + f_cap, 0.0) * r_disc


def reduced_residual(dx: np.ndarray, dy: np.ndarray, active: np.ndarray, f: np.ndarray,
                     w_reduced: np.ndarray) -> np.ndarray:
    """``|A f + w_r|`` per load case: what the point forces leave unbalanced of (F_z, M_x, M_y).

    dx, dy, active: (..., 3); f: (..., L, 3); w_reduced: (..., L, 3). Returns (..., L, 3)."""
    a = reduced_matrix(np.asarray(dx, float), np.asarray(dy, float), np.asarray(active, bool))
    return f @ np.swapaxes(a, -1, -2) + w_reduced


def contact_demands(P: np.ndarray, dx: np.ndarray, dy: np.ndarray, active: np.ndarray, r_disc: np.ndarray,
                    f_cap: np.ndarray, w_reduced: np.ndarray) -> dict:
    """The demands of every (candidate, CoG case, load case) and whether the contacts hold them.

    The paper's minimum-norm point forces (Eq. force_torque_demand, ``P`` from
    :func:`min_norm_pinv`) decide wherever they balance the load exactly and hold in tension.
    Where they cannot, because the hands lie on one line (two hands, three collinear) or their
    lever is too short for the suction, the discs may carry bending as well
    (:func:`disc_allocation`): a moment that neither can carry makes the load case infeasible
    instead of vanishing into the residual, and the verdict no longer jumps at collinearity.

    Args:
        P: (N, Cc, 3, 3); dx, dy: (N, Cc, 3) hand offsets from each CoG case [m]; active: (N, 3);
        r_disc: (N, 3) R_suc [m]; f_cap: (N, 3) F_suc / alpha_sf [N]; w_reduced: (Cc, L, 3).

    Returns:
        dict of (N, Cc, L, ...) arrays: ``f`` point forces [N], ``force_ok`` (the allocation holds
        in tension and bending), ``use_disc`` (the discs carry bending),
        ``bending`` / ``bending_cap`` per hand [N*m], ``moments`` (..., 3, 2) [N*m].
    """
    act_b = np.broadcast_to(active[:, None, :], dx.shape)
    w = np.asarray(w_reduced, float)[None]
    f_pt = -(w @ np.swapaxes(P, -1, -2))                          # (N, Cc, L, 3)
    low = np.where(active, -f_cap, -np.inf)[:, None, None, :]       # inactive: no tensile limit
    residual = reduced_residual(dx, dy, act_b, f_pt, w)
    exact = (np.abs(residual) <= 1e-6 * (1.0 + np.abs(w))).all(axis=-1)
    point_ok = at_least(f_pt, low).all(axis=-1) & exact
    f_disc, moments = disc_allocation(dx, dy, act_b, r_disc[:, None, :], w)
    bending = np.hypot(moments[..., 0], moments[..., 1])
    cap = bending_capacity(f_disc, f_cap[:, None, None, :], r_disc[:, None, None, :])
    disc_tension = at_least(f_disc, low).all(axis=-1)
    disc_ok = disc_tension & (at_most(bending, cap) | ~active[:, None, None, :]).all(axis=-1)
    use_disc = ~point_ok
    return dict(f=np.where(use_disc[..., None], f_disc, f_pt), force_ok=point_ok | disc_ok,
                use_disc=use_disc,
                bending=np.where(use_disc[..., None], bending, 0.0),
                bending_cap=np.where(use_disc[..., None], cap, np.inf),
                moments=np.where(use_disc[..., None, None], moments, 0.0))
