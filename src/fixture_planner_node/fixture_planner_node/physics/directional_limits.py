"""The evaluator model's predicted load limit for each of the 11 directional tests (issue 14, item 5).

A directional test (:data:`cell_description.vocabulary.DIRECTIONAL_TESTS`) grasps the product at
the grip point the twin and the bridge use (the top of the stage mesh straight above the CoG,
:func:`grip_point`) and drives the tool along a translation (``x-p`` .. ``z-p``) or about a
rotation axis (``a-p`` .. ``c-n``, about z, y, x) until the fixture gives way. The model's answer
is the largest load ``lam`` along the test's unit vector ``u`` (object frame) that every check
still passes, with the product's weight acting too:

- translation: a force ``lam u`` [N] at the grip point g, i.e. the external wrench
  ``[M g0 d_g + lam u; (g - C) x lam u]`` about the CoG C (Eq. ``external_wrench``);
- rotation: the tool turns the gripped product about an axis ``u`` through the grip point (the
  TCP). With the hands' compliance known (the catalogue's assumed stiffnesses,
  :func:`rotation_load`), the load is the wrench a small turn about that axis puts on the hands:
  each hand is dragged by ``theta u x (p_i - g)`` (sideways by the TCP's height above it, axially
  by its distance from the axis) and its balloon pushes back, so a turn about a horizontal axis
  above the pads brings a lateral force with its moment. ``lam`` is the moment about the TCP along
  ``u`` [N*m]. Without compliance: a pure moment ``lam u`` (the paper's reading).

The checks, on the evaluator's own allocation (:func:`allocation.contact_demands`: the paper's
minimum-norm point forces, the discs' bending where those cannot balance the load):

- ``tension``: every active hand ``f_i >= -F_suc / alpha_sf``;
- ``bending``: a disc carrying a moment stays under ``(f_i + F_suc / alpha_sf) R_suc``;
- ``torsion``: without slip (the paper's model) the moment about z shared equally,
  ``|M_z| / n <= min T_suc`` (the evaluator's torsion rule); with slip, the product turns about
  the grip point and each hand resists with ``T_suc_i`` plus its friction
  ``mu_i max(f_i + F_suc_i / alpha_sf, 0)`` on its lever arm to the grip point;
- ``slip`` (with ``slip=True``): the shear ``|F_xy|`` stays under
  ``sum_i mu_i max(f_i + F_suc_i / alpha_sf, 0)`` (:func:`shear_capacity`; ``mu_i`` the
  catalogue's ``mu_s``, an assumption). Shear and twist are checked apart, not combined.
- ``tipping``: the nominal CoG's tipping margin (geometric, load-independent): a stage that fails
  it has a limit of 0. Under a load, losing the support by tipping is a hand in tension beyond
  its suction, which ``tension`` covers.

Every check is a function of ``lam`` through the (piecewise) linear allocation, so the limit is
found on a fine ramp (the test's own way: the first load that fails) and refined by bisection.
A limit that no check reaches below ``lam_max`` is reported as ``inf``. Each limit carries the
tool's wrench on the product there, so that a caller can give it where a sensor measures it
(:meth:`DirectionalLimit.measured_at`: the F/T sensor under the fixture reads a rotation test's
lateral force on its lever too).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
from cell_description.hands import hand_catalogue
from cell_description.vocabulary import DIRECTIONAL_TESTS, TRANSLATION

from . import allocation
from .thresholds import at_least, at_most

#: checks, in the order a tie is reported
CHECKS = ("tension", "bending", "torsion", "slip")
#: ramp end for translations [N] and rotations [N*m]
LAM_MAX = {"F": 1000.0, "M": 100.0}


@dataclass(frozen=True)
class DirectionalLimit:
    """One test's predicted limit.

    Attributes:
        direction: ``x-p`` .. ``c-n``. resistance: ``"F"`` (limit in N) or ``"M"`` (N*m).
        limit: the largest load along the test that passes every check (``inf``: none fails up to
            :data:`LAM_MAX`; 0: the stage fails under its own weight or its tipping margin).
        check: the check that fails first beyond the limit (``tension``, ``bending``, ``torsion``,
            ``slip``, ``tipping``, ``weight`` (fails at zero load), or ``None``).
        hand: index 0..2 of the hand that fails (``None`` for a global check).
    """

    direction: str
    resistance: str
    limit: float
    check: Optional[str]
    hand: Optional[int]
    #: the tool's load on the product at the limit, object frame: force [N], its moment about the
    #: grip point [N*m], the grip point [m] (zeros where the limit is 0 or ``inf``)
    force: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    moment: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    grip: Tuple[float, float, float] = (0.0, 0.0, 0.0)

    def measured_at(self, point: Sequence[float]) -> float:
        """What a force-torque sensor at ``point`` (object frame [m]) reads for this test at the
        limit: ``|F|`` for a translation, ``|M|`` about ``point`` for a rotation (the tool's load
        reaches the sensor through the fixture unchanged; the weight is its baseline). ``inf``
        where no check fails."""
        if not np.isfinite(self.limit):
            return float("inf")
        f = np.asarray(self.force, float)
        if self.resistance == "F":
            return float(np.linalg.norm(f))
        lever = np.asarray(self.grip, float) - np.asarray(point, float)
        return float(np.linalg.norm(np.asarray(self.moment, float) + np.cross(lever, f)))

    def to_dict(self) -> Dict[str, object]:
        return {"direction": self.direction, "resistance": self.resistance,
                "limit": None if not np.isfinite(self.limit) else float(self.limit),
                "check": self.check, "hand": self.hand, "force_n": list(self.force),
                "moment_about_grip_nm": list(self.moment), "grip_m": list(self.grip)}


def shear_capacity(f: np.ndarray, f_cap: np.ndarray, mu: np.ndarray, active: np.ndarray) -> np.ndarray:
    """``sum_i mu_i max(f_i + F_cap_i, 0)`` over the active hands [N]: the lateral force the hands
    carry by friction on their normal force plus the suction's (``F_cap = F_suc / alpha_sf``)
    before the product slips. ``f`` (..., 3) [N] (+ = compression); the others broadcast."""
    per = np.asarray(mu, float) * np.maximum(np.asarray(f, float) + f_cap, 0.0)
    return np.where(active, per, 0.0).sum(axis=-1)


def grip_point(vertices: np.ndarray, faces: np.ndarray, xy: Sequence[float]) -> np.ndarray:
    """The highest point of the mesh straight above ``xy`` (object frame) [m]: where the twin
    (``cell_twin.experiments.default_grasp_point``) and the bridge grasp for a directional test.
    Falls back to the mesh's top z where no triangle lies above ``xy``."""
    v = np.asarray(vertices, float)
    tri = v[np.asarray(faces, np.int64)]                      # (F, 3, 3)
    x, y = float(xy[0]), float(xy[1])
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    det = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
    ok = np.abs(det) > 1e-15
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        l1 = ((b[:, 1] - c[:, 1]) * (x - c[:, 0]) + (c[:, 0] - b[:, 0]) * (y - c[:, 1])) / det
        l2 = ((c[:, 1] - a[:, 1]) * (x - c[:, 0]) + (a[:, 0] - c[:, 0]) * (y - c[:, 1])) / det
        l3 = 1.0 - l1 - l2
    eps = -1e-12
    inside = ok & (l1 >= eps) & (l2 >= eps) & (l3 >= eps)
    if not inside.any():
        return np.array([x, y, float(v[:, 2].max())])
    with np.errstate(invalid="ignore", over="ignore"):
        z = l1 * a[:, 2] + l2 * b[:, 2] + l3 * c[:, 2]
    return np.array([x, y, float(z[inside].max())])


def rotation_load(unit: Sequence[float], grip: np.ndarray, positions: np.ndarray, active: np.ndarray,
                  compliance: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """The tool's load per N*m of a turn about the axis ``unit`` through ``grip``: (force (3,) [N],
    moment about ``grip`` (3,) [N*m]), scaled so that the moment along ``unit`` is 1.

    A turn ``theta`` moves hand i's contact at ``p_i`` by ``theta u x (p_i - g)``; its balloon
    pushes back with its axial stiffness along the pad axis (z) and its lateral stiffness across
    it, and its disc resists the turn itself with its bending (tilt) and torsional stiffness. The
    tool's load is the opposite of that reaction (quasi-static; the weight is balanced apart).

    Args:
        positions (3, 3) [m]; active (3,) bool; compliance (3, 4): per hand axial, lateral [N/m],
        bending, torsional [N*m/rad] stiffness (:attr:`cell_description.hands.HandModel.compliance`).
    """
    u = np.asarray(unit, float)
    g = np.asarray(grip, float)
    k = np.asarray(compliance, float)
    z = np.array([0.0, 0.0, 1.0])
    force, moment = np.zeros(3), np.zeros(3)
    for i in np.flatnonzero(np.asarray(active, bool)):
        arm = np.asarray(positions[i], float) - g
        d = np.cross(u, arm)
        react = -(k[i, 1] * (d - d[2] * z) + k[i, 0] * d[2] * z)
        force -= react
        moment -= np.cross(arm, react) - (k[i, 2] * (u - u[2] * z) + k[i, 3] * u[2] * z)
    about_axis = float(moment @ u)
    if about_axis <= 0.0:
        raise ValueError("rotation_load: no active hand resists the turn")
    return force / about_axis, moment / about_axis


def load_wrench(kind: str, unit: Sequence[float], lam: np.ndarray, mass: float, g0: float,
                d_g: Sequence[float], cog: np.ndarray, grip: np.ndarray,
                rotation: Optional[Tuple[np.ndarray, np.ndarray]] = None) -> np.ndarray:
    """(L, 6) external wrenches about the CoG for loads ``lam`` (L,) along a test; ``rotation``:
    :func:`rotation_load`'s (force, moment about the grip) per unit load (``None``: a pure moment)."""
    lam = np.asarray(lam, float)[:, None]
    weight = mass * g0 * np.asarray(d_g, float)[None, :]
    f_unit, m_unit = tool_load(kind, unit, rotation)
    force = weight + lam * f_unit[None]
    moment = lam * (m_unit + np.cross(np.asarray(grip, float) - np.asarray(cog, float), f_unit))[None]
    return np.concatenate([force, moment], axis=1)


def tool_load(kind: str, unit: Sequence[float], rotation: Optional[Tuple[np.ndarray, np.ndarray]] = None
              ) -> Tuple[np.ndarray, np.ndarray]:
    """The tool's load per unit ``lam`` of a test: (force (3,), moment about the grip point (3,))."""
    u = np.asarray(unit, float)
    if kind == TRANSLATION:
        return u, np.zeros(3)
    if rotation is None:
        return np.zeros(3), u
    return np.asarray(rotation[0], float), np.asarray(rotation[1], float)


def _failures(lam, kind, unit, *, mass, g0, d_g, cog, grip, pos_xy, active, r_suc, f_cap, t_cap, mu,
              det_tol, slip: bool, rotation=None):
    """Per load in ``lam`` (L,): (L, 4) failed checks (CHECKS order) and (L, 4) failing hand."""
    w = load_wrench(kind, unit, lam, mass, g0, d_g, cog, grip, rotation)    # (L, 6)
    d = pos_xy - np.asarray(cog, float)[None, :2]                            # (3, 2)
    dx, dy = d[None, None, :, 0], d[None, None, :, 1]                        # (1, 1, 3)
    act = np.asarray(active, bool)[None]
    P = allocation.min_norm_pinv(dx, dy, act[:, None, :], det_tol)
    out = allocation.contact_demands(P, dx, dy, act, np.asarray(r_suc, float)[None],
                                     np.asarray(f_cap, float)[None], w[None, :, 2:5])
    f = out["f"][0, 0]                                                       # (L, 3)
    L = len(lam)
    fail = np.zeros((L, 4), bool)
    hand = np.full((L, 4), -1)
    low = np.where(active, -f_cap, -np.inf)
    # the allocation fails (neither the point forces nor the discs hold): name it by what gives
    # way first on the ramp. Point forces that balance the load but pull a hand beyond its
    # suction: "tension" (the discs cannot rescue a hand at its suction limit, its bending
    # capacity is ~0 there); otherwise the discs' own tension, else their bending.
    bad = ~out["force_ok"][0, 0]
    f_pt = -(w[:, 2:5] @ P[0, 0].T)                                           # (L, 3)
    res = allocation.reduced_residual(dx[0, 0], dy[0, 0], active, f_pt, w[:, 2:5])
    exact = (np.abs(res) <= 1e-6 * (1.0 + np.abs(w[:, 2:5]))).all(axis=1)
    pt_bad = ~at_least(f_pt, low[None])
    disc_bad = ~at_least(f, low[None])
    by_tension = bad & ((exact & pt_bad.any(axis=1)) | disc_bad.any(axis=1))
    fail[:, 0] = by_tension
    use_pt = exact & pt_bad.any(axis=1)
    hand[:, 0] = np.where(use_pt, np.argmax(np.where(pt_bad, low[None] - f_pt, -np.inf), axis=1),
                          np.argmax(np.where(disc_bad, low[None] - f, -np.inf), axis=1))
    b_bad = ~at_most(out["bending"][0, 0], out["bending_cap"][0, 0]) & active[None]
    fail[:, 1] = bad & ~by_tension
    hand[:, 1] = np.argmax(b_bad, axis=1)
    mz = np.abs(w[:, 5])
    if slip:
        # the tool turns the product about the grip point: each hand resists with its suction
        # torque and with its friction on the lever arm to the grip point
        arm = np.hypot(pos_xy[:, 0] - grip[0], pos_xy[:, 1] - grip[1])
        per = mu * np.maximum(f + f_cap[None], 0.0) * arm[None] + t_cap[None]
        fail[:, 2] = ~at_most(mz, np.where(active[None], per, 0.0).sum(axis=1))
        hand[:, 2] = -1
        fail[:, 3] = ~at_most(np.hypot(w[:, 0], w[:, 1]), shear_capacity(f, f_cap[None], mu[None], active[None]))
    else:
        # the paper's rule: M_z shared equally, each hand within its T_suc
        n = max(int(np.sum(active)), 1)
        t_lim = np.min(np.where(active, t_cap, np.inf))
        fail[:, 2] = ~at_most(mz / n, t_lim)
        hand[:, 2] = int(np.argmin(np.where(active, t_cap, np.inf)))
    return fail, hand


def directional_limits(*, mass: float, g0: float, d_g: Sequence[float], cog: np.ndarray, grip: np.ndarray,
                       positions: np.ndarray, active: np.ndarray, r_suc: np.ndarray, f_cap: np.ndarray,
                       t_cap: np.ndarray, mu: np.ndarray, det_tol: float = 1e-10, tip_ok: bool = True,
                       slip: bool = True, directions: Optional[Sequence[str]] = None,
                       compliance: Optional[np.ndarray] = None,
                       ramp_steps: int = 2000, bisect_steps: int = 40) -> List[DirectionalLimit]:
    """The predicted limit of each directional test for one stage and one layout.

    Args:
        mass [kg], g0 [m/s^2], d_g (3,) unit gravity direction; cog (3,) C [m]; grip (3,) the grip
            point [m] (:func:`grip_point`); positions (3, 3) the hands' surface points [m] (only xy
            is used); active (3,) bool; r_suc, f_cap (= F_suc / alpha_sf), t_cap, mu (3,) per hand.
        det_tol: the evaluator's ``physics.det_tol_m2``; tip_ok: the stage passes its tipping margin.
        slip: include the slip check (else the paper's checks only).
        directions: a subset of the test names (default all 11, in table order).
        compliance: (3, 4) the hands' stiffnesses (:func:`rotation_load`); ``None``: a rotation is a
            pure moment.

    Returns:
        one :class:`DirectionalLimit` per test.
    """
    pos_xy = np.asarray(positions, float)[:, :2]
    active = np.asarray(active, bool)
    kw = dict(mass=mass, g0=g0, d_g=d_g, cog=np.asarray(cog, float), grip=np.asarray(grip, float),
              pos_xy=pos_xy, active=active, r_suc=np.asarray(r_suc, float), f_cap=np.asarray(f_cap, float),
              t_cap=np.asarray(t_cap, float), mu=np.asarray(mu, float), det_tol=det_tol, slip=slip)
    want = set(directions) if directions is not None else None
    res = []
    for t in DIRECTIONAL_TESTS:
        if want is not None and t.name not in want:
            continue
        if not active.any() or not tip_ok:
            res.append(DirectionalLimit(t.name, t.resistance, 0.0, "tipping" if active.any() else "weight", None))
            continue
        rot = (rotation_load(t.unit, kw["grip"], np.asarray(positions, float), active, compliance)
               if t.kind != TRANSLATION and compliance is not None else None)
        lim = _limit(t, rot, ramp_steps, bisect_steps, kw)
        res.append(lim)
    return res


def _limit(t, rot, ramp_steps: int, bisect_steps: int, kw) -> DirectionalLimit:
    """One test's limit: the first failing load on the ramp, refined by bisection."""
    lam = np.linspace(0.0, LAM_MAX[t.resistance], ramp_steps + 1)
    fail, hand = _failures(lam, t.kind, t.unit, rotation=rot, **kw)
    bad = fail.any(axis=1)
    if not bad.any():
        return DirectionalLimit(t.name, t.resistance, float("inf"), None, None)
    k = int(np.argmax(bad))
    if k == 0:
        return DirectionalLimit(t.name, t.resistance, 0.0, "weight", None)
    lo, hi = lam[k - 1], lam[k]
    for _ in range(bisect_steps):
        mid = 0.5 * (lo + hi)
        if _failures(np.array([mid]), t.kind, t.unit, rotation=rot, **kw)[0].any():
            hi = mid
        else:
            lo = mid
    f_hi, h_hi = _failures(np.array([hi]), t.kind, t.unit, rotation=rot, **kw)
    c = int(np.argmax(f_hi[0]))
    hnd = int(h_hi[0, c]) if h_hi[0, c] >= 0 and CHECKS[c] != "slip" else None
    f_unit, m_unit = tool_load(t.kind, t.unit, rot)
    return DirectionalLimit(t.name, t.resistance, float(lo), CHECKS[c], hnd,
                            force=tuple(float(x) for x in lo * f_unit), moment=tuple(float(x) for x in lo * m_unit),
                            grip=tuple(float(x) for x in kw["grip"]))


def layout_directional_limits(evaluator, positions: np.ndarray, models: Sequence[int], slip: bool = True,
                              alpha_sf: Optional[float] = None, compliance: bool = True
                              ) -> List[List[DirectionalLimit]]:
    """Per stage of ``evaluator`` (a :class:`~fixture_planner_node.physics.evaluator.Evaluator`),
    the 11 predicted limits of the layout ``positions`` (3, 3) [m] / ``models`` (3 indices).

    ``alpha_sf``: the suction safety factor of the capacities (default the configuration's; 1 gives
    the physical capacity F_suc, what the twin's seals hold). ``compliance``: rotations as turns
    about the TCP against the catalogue's assumed stiffnesses (:func:`rotation_load`), where every
    model of the layout has them; else (or ``False``) pure moments."""
    cfg = evaluator.config
    alpha = cfg.physics.alpha_sf if alpha_sf is None else float(alpha_sf)
    pos = np.asarray(positions, float)[None]
    mdl = np.asarray(models, np.int64)[None]
    pos, mdl = evaluator._check(pos, mdl)
    m = evaluator.models
    mu = evaluator.friction[mdl[0]]
    k = [hand_catalogue().compliance(m.names[i]) for i in mdl[0]] if compliance else [None]
    k = None if any(c is None for c in k) else np.array(k, float)
    out = []
    for s, st in enumerate(evaluator.stages):
        r = evaluator._stage(s, pos, mdl, detail=True)
        prod_stage = evaluator.product.stages[s]
        grip = grip_point(prod_stage.vertices, prod_stage.faces, st.cog[:2])
        out.append(directional_limits(
            mass=st.mass, g0=cfg.physics.g0_m_s2, d_g=cfg.physics.gravity_direction, cog=st.cog, grip=grip,
            positions=r["gp"][0], active=r["active"][0] & r["geom_ok"][0], r_suc=m.r_suc[mdl[0]],
            f_cap=m.f_suc[mdl[0]] / alpha, t_cap=m.t_suc[mdl[0]], mu=mu, det_tol=cfg.physics.det_tol_m2,
            tip_ok=bool(r["tip_ok"][0, 0]), slip=slip, compliance=k))
    return out


def sensor_point(geometry=None) -> np.ndarray:
    """The F/T sensor's origin in the object frame [m] (:mod:`cell_description.geometry`, default
    the packaged cell): where :meth:`DirectionalLimit.measured_at` gives what the cell's sensor reads."""
    from cell_description.geometry import load_cell_geometry

    geometry = geometry or load_cell_geometry()
    return geometry.frame_T("object", "ft_sensor")[:3, 3].copy()


def format_limits(stage_names: Sequence[str], limits: Sequence[Sequence[DirectionalLimit]],
                  hand_ids: Sequence[int] = (0, 1, 2)) -> str:
    """A text table: one row per test, one column per stage (``limit check`` and the hand id)."""
    head = "  dir  unit " + "".join(f" | {n[:22]:>22s}" for n in stage_names)
    lines = [head]
    for j, t in enumerate(DIRECTIONAL_TESTS):
        unit = "N  " if t.resistance == "F" else "N*m"
        cells = []
        for st in limits:
            d = st[j]
            v = "inf" if not np.isfinite(d.limit) else f"{d.limit:7.2f}"
            why = d.check or "-"
            if d.hand is not None:
                why += f" h{hand_ids[d.hand]}"
            cells.append(f" | {v:>7s} {why:>14s}")
        lines.append(f"  {t.name:4s} {unit:4s}" + "".join(cells))
    return "\n".join(lines)
