"""The evaluator model's predicted load limit for each of the 11 directional tests (issue 14, item 5).

A directional test (:data:`cell_description.vocabulary.DIRECTIONAL_TESTS`) grasps the product at
the grip point the twin and the bridge use (the top of the stage mesh straight above the CoG,
:func:`grip_point`) and drives the tool along a translation (``x-p`` .. ``z-p``) or about a
rotation axis (``a-p`` .. ``c-n``, about z, y, x) until the fixture gives way. The model's answer
is the largest load ``lam`` along the test's unit vector ``u`` (object frame) that every check
still passes, with the product's weight acting too:

- the paper's reading (no compliance given): a translation is a force ``lam u`` [N] at the grip
  point g, i.e. the external wrench ``[M g0 d_g + lam u; (g - C) x lam u]`` about the CoG C
  (Eq. ``external_wrench``); a rotation a pure moment ``lam u`` [N*m];
- the cell's reading (the hands' compliance given, :func:`kinematic_load`): the iiwa is
  position-controlled and its gripper holds the product stiffly, so a test is a motion of the TCP
  (a translation, or a turn about the axis ``u`` through g) and the load is what the balloons'
  compliance pushes back with. A sideways move drags every pad sideways with no tilt (the grip
  holds the orientation); a turn about a horizontal axis drags the pads sideways by the TCP's
  height above them, which brings a lateral force with the moment. ``lam`` is the force along
  ``u`` [N] or the moment about the TCP along ``u`` [N*m]. The hands' shear forces are then known
  per hand and act at the pads.

The checks, on the evaluator's own allocation (:func:`allocation.contact_demands`: the paper's
minimum-norm point forces, the discs' bending where those cannot balance the load):

- ``tension``: every active hand ``f_i >= -F_suc / alpha_sf``;
- ``bending``: a disc carrying a moment stays under ``(f_i + F_suc / alpha_sf) R_suc``;
- ``torsion``: with compliance, each hand's disc torque within its ``T_suc``; without slip (the
  paper's model) the moment about z shared equally,
  ``|M_z| / n <= min T_suc`` (the evaluator's torsion rule); with slip, the product turns about
  the grip point and each hand resists with ``T_suc_i`` plus its friction
  ``mu_i max(f_i + F_suc_i / alpha_sf, 0)`` on its lever arm to the grip point;
- ``slip`` (with ``slip=True``): the shear ``|F_xy|`` stays under
  ``sum_i mu_i max(f_i + F_suc_i / alpha_sf, 0)`` (:func:`shear_capacity`; ``mu_i`` the
  catalogue's ``mu_s``, an assumption); with compliance each hand's shear against its own
  ``mu_i max(f_i + F_suc_i / alpha_sf, 0)``. Shear and twist are checked apart, not combined.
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
            :data:`LAM_MAX`; 0: the stage fails under its own weight or its tipping margin); with
            compliance, the load the motion would bring with every pad still stuck (the tool's
            load itself, with the pads that slid at their friction, is ``force``/``moment``).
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


@dataclass(frozen=True)
class KinematicLoad:
    """The tool's load per unit of a test (per N along its axis, per N*m about it) when the tool
    moves the gripped product and the hands' compliance resists (:func:`kinematic_load`).

    Attributes:
        force (3,) [N] and moment about the grip point (3,) [N*m]: the tool's load on the product.
        lateral (3, 3) [N]: each hand's shear force on the product (zero rows for inactive hands).
        twist (3,) [N*m]: each hand's disc torque on the product about its axis.
    """

    force: np.ndarray
    moment: np.ndarray
    lateral: np.ndarray
    twist: np.ndarray


def kinematic_load(kind: str, unit: Sequence[float], grip: np.ndarray, positions: np.ndarray,
                   active: np.ndarray, compliance: np.ndarray) -> KinematicLoad:
    """The load of a test whose tool moves the gripped product, against the hands' compliance.

    The tool is position-controlled and holds the product stiffly, so a test is a motion: a
    translation ``s u`` moves every contact by ``s u``; a turn ``theta`` about the axis ``u``
    through the grip point ``g`` moves hand i's contact at ``p_i`` by ``theta u x (p_i - g)``
    (sideways by the TCP's height above it, axially by its distance from the axis) and tilts or
    twists its disc by ``theta u``. Each balloon pushes back with its axial stiffness along the pad
    axis (z), its lateral stiffness across it, and its disc's bending and torsional stiffness; the
    tool's load is the opposite of that reaction (quasi-static; the weight is balanced apart),
    scaled so that its force along ``u`` (translation) or its moment about the TCP along ``u``
    (rotation) is 1.

    Args:
        kind: :data:`cell_description.vocabulary.TRANSLATION` or a rotation; unit (3,) the axis;
        positions (3, 3) [m]; active (3,) bool; compliance (3, 4): per hand axial, lateral [N/m],
        bending, torsional [N*m/rad] stiffness (:attr:`cell_description.hands.HandModel.compliance`).
    """
    u = np.asarray(unit, float)
    g = np.asarray(grip, float)
    k = np.asarray(compliance, float)
    z = np.array([0.0, 0.0, 1.0])
    force, moment = np.zeros(3), np.zeros(3)
    lateral, twist = np.zeros((3, 3)), np.zeros(3)
    for i in np.flatnonzero(np.asarray(active, bool)):
        arm = np.asarray(positions[i], float) - g
        move, turn = (u, np.zeros(3)) if kind == TRANSLATION else (np.cross(u, arm), u)
        push = -(k[i, 1] * (move - move[2] * z) + k[i, 0] * move[2] * z)       # the pad on the product
        disc = -(k[i, 2] * (turn - turn[2] * z) + k[i, 3] * turn[2] * z)
        force -= push
        moment -= np.cross(arm, push) + disc
        lateral[i] = push - push[2] * z
        twist[i] = disc[2]
    scale = float((force if kind == TRANSLATION else moment) @ u)
    if scale <= 0.0:
        raise ValueError("kinematic_load: no active hand resists the motion")
    return KinematicLoad(force / scale, moment / scale, lateral / scale, twist / scale)


def load_wrench(kind: str, unit: Sequence[float], lam: np.ndarray, mass: float, g0: float,
                d_g: Sequence[float], cog: np.ndarray, grip: np.ndarray,
                load: Optional[KinematicLoad] = None) -> np.ndarray:
    """(L, 6) external wrenches about the CoG for loads ``lam`` (L,) along a test (``load``: the
    test against the hands' compliance, else a force at the grip point or a pure moment)."""
    lam = np.asarray(lam, float)[:, None]
    weight = mass * g0 * np.asarray(d_g, float)[None, :]
    f_unit, m_unit = tool_load(kind, unit, load)
    force = weight + lam * f_unit[None]
    moment = lam * (m_unit + np.cross(np.asarray(grip, float) - np.asarray(cog, float), f_unit))[None]
    return np.concatenate([force, moment], axis=1)


def tool_load(kind: str, unit: Sequence[float], load: Optional[KinematicLoad] = None
              ) -> Tuple[np.ndarray, np.ndarray]:
    """The tool's load per unit ``lam`` of a test: (force (3,), moment about the grip point (3,))."""
    if load is not None:
        return np.asarray(load.force, float), np.asarray(load.moment, float)
    u = np.asarray(unit, float)
    return (u, np.zeros(3)) if kind == TRANSLATION else (np.zeros(3), u)


def _failures(lam, kind, unit, *, mass, g0, d_g, cog, grip, positions, active, r_suc, f_cap, t_cap, mu,
              det_tol, slip: bool, load: Optional[KinematicLoad] = None):
    """Per load in ``lam`` (L,): (L, 4) failed checks (CHECKS order), (L, 4) failing hand and
    (L, 3) each hand's friction capacity ``mu_i max(f_i + F_cap_i, 0)`` [N].

    With a :class:`KinematicLoad` the hands' shear forces are known: they act at the pads, so
    their moment about the CoG is theirs, not the normal forces' (the allocation balances the rest),
    and each hand is checked on its own: its shear against its friction, its disc torque against
    its T_suc (as the twin's seals are)."""
    pos_xy = positions[:, :2]
    w = load_wrench(kind, unit, lam, mass, g0, d_g, cog, grip, load)        # (L, 6)
    w_alloc = w[:, 2:5]
    if load is not None:
        sheared = np.cross(positions - np.asarray(cog, float)[None], load.lateral).sum(axis=0)
        w_alloc = w_alloc + np.asarray(lam, float)[:, None] * np.array([0.0, sheared[0], sheared[1]])[None]
    d = pos_xy - np.asarray(cog, float)[None, :2]                            # (3, 2)
    dx, dy = d[None, None, :, 0], d[None, None, :, 1]                        # (1, 1, 3)
    act = np.asarray(active, bool)[None]
    P = allocation.min_norm_pinv(dx, dy, act[:, None, :], det_tol)
    out = allocation.contact_demands(P, dx, dy, act, np.asarray(r_suc, float)[None],
                                     np.asarray(f_cap, float)[None], w_alloc[None])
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
    f_pt = -(w_alloc @ P[0, 0].T)                                             # (L, 3)
    res = allocation.reduced_residual(dx[0, 0], dy[0, 0], active, f_pt, w_alloc)
    exact = (np.abs(res) <= 1e-6 * (1.0 + np.abs(w_alloc))).all(axis=1)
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
    caps = mu[None] * np.maximum(f + f_cap[None], 0.0)                      # (L, 3) each hand's friction
    if load is not None:
        lam_ = np.asarray(lam, float)[:, None]
        twist_bad = ~at_most(lam_ * np.abs(load.twist)[None], t_cap[None]) & active[None]
        fail[:, 2] = twist_bad.any(axis=1)
        hand[:, 2] = np.argmax(twist_bad, axis=1)
        if slip:
            # the motion sets each pad's shear (the hands do not share it): a pad whose shear
            # passes its friction slides, and the product slips off its support once two pads
            # have slid (all of them where fewer are active), the twin's rule
            # (cell_twin.support, "slip")
            shear = lam_ * np.linalg.norm(load.lateral, axis=1)[None]
            slid = ~at_most(shear, caps) & active[None]
            need = min(2, int(active.sum()))
            fail[:, 3] = slid.sum(axis=1) >= need
            ratio = np.where(active[None], shear / np.maximum(caps, 1e-300), -np.inf)
            hand[:, 3] = np.argsort(-ratio, axis=1)[:, need - 1]
    elif slip:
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
    return fail, hand, caps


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
        compliance: (3, 4) the hands' stiffnesses: each test is the tool's motion against them
            (:func:`kinematic_load`); ``None``: a force at the grip point or a pure moment.

    Returns:
        one :class:`DirectionalLimit` per test.
    """
    positions = np.asarray(positions, float)
    active = np.asarray(active, bool)
    kw = dict(mass=mass, g0=g0, d_g=d_g, cog=np.asarray(cog, float), grip=np.asarray(grip, float),
              positions=positions, active=active, r_suc=np.asarray(r_suc, float), f_cap=np.asarray(f_cap, float),
              t_cap=np.asarray(t_cap, float), mu=np.asarray(mu, float), det_tol=det_tol, slip=slip)
    want = set(directions) if directions is not None else None
    res = []
    for t in DIRECTIONAL_TESTS:
        if want is not None and t.name not in want:
            continue
        if not active.any() or not tip_ok:
            res.append(DirectionalLimit(t.name, t.resistance, 0.0, "tipping" if active.any() else "weight", None))
            continue
        load = (None if compliance is None else
                kinematic_load(t.kind, t.unit, kw["grip"], positions, active, compliance))
        res.append(_limit(t, load, ramp_steps, bisect_steps, kw))
    return res


def _limit(t, load, ramp_steps: int, bisect_steps: int, kw) -> DirectionalLimit:
    """One test's limit: the first failing load on the ramp, refined by bisection."""
    lam = np.linspace(0.0, LAM_MAX[t.resistance], ramp_steps + 1)
    fail, hand, _ = _failures(lam, t.kind, t.unit, load=load, **kw)
    bad = fail.any(axis=1)
    if not bad.any():
        return DirectionalLimit(t.name, t.resistance, float("inf"), None, None)
    k = int(np.argmax(bad))
    if k == 0:
        return DirectionalLimit(t.name, t.resistance, 0.0, "weight", None)
    lo, hi = lam[k - 1], lam[k]
    for _ in range(bisect_steps):
        mid = 0.5 * (lo + hi)
        if _failures(np.array([mid]), t.kind, t.unit, load=load, **kw)[0].any():
            hi = mid
        else:
            lo = mid
    f_hi, h_hi, _ = _failures(np.array([hi]), t.kind, t.unit, load=load, **kw)
    c = int(np.argmax(f_hi[0]))
    hnd = int(h_hi[0, c]) if h_hi[0, c] >= 0 and (CHECKS[c] != "slip" or load is not None) else None
    f_unit, m_unit = tool_load(t.kind, t.unit, load)
    force, moment = lo * f_unit, lo * m_unit
    if load is not None and kw["slip"]:
        # a pad that slid before the limit carries its friction, not its elastic shear
        caps = _failures(np.array([lo]), t.kind, t.unit, load=load, **kw)[2][0]
        for i in np.flatnonzero(kw["active"]):
            shear = lo * load.lateral[i]
            size = float(np.linalg.norm(shear))
            if size > caps[i]:
                relief = shear * (1.0 - caps[i] / size)
                force = force + relief
                moment = moment + np.cross(kw["positions"][i] - kw["grip"], relief)
    return DirectionalLimit(t.name, t.resistance, float(lo), CHECKS[c], hnd,
                            force=tuple(float(x) for x in force), moment=tuple(float(x) for x in moment),
                            grip=tuple(float(x) for x in kw["grip"]))


def layout_directional_limits(evaluator, positions: np.ndarray, models: Sequence[int], slip: bool = True,
                              alpha_sf: Optional[float] = None, compliance: bool = True
                              ) -> List[List[DirectionalLimit]]:
    """Per stage of ``evaluator`` (a :class:`~fixture_planner_node.physics.evaluator.Evaluator`),
    the 11 predicted limits of the layout ``positions`` (3, 3) [m] / ``models`` (3 indices).

    ``alpha_sf``: the suction safety factor of the capacities (default the configuration's; 1 gives
    the physical capacity F_suc, what the twin's seals hold). ``compliance``: each test as the
    tool's motion against the models' assumed stiffnesses (:func:`kinematic_load`; the product's
    rows, else the catalogue's by name), where every model of the layout has them; else (or
    ``False``) forces at the grip point and pure moments."""
    cfg = evaluator.config
    alpha = cfg.physics.alpha_sf if alpha_sf is None else float(alpha_sf)
    pos = np.asarray(positions, float)[None]
    mdl = np.asarray(models, np.int64)[None]
    pos, mdl = evaluator._check(pos, mdl)
    m = evaluator.models
    mu = evaluator.friction[mdl[0]]
    table = m.compliance or tuple(hand_catalogue().compliance(n) for n in m.names)
    k = [table[i] for i in mdl[0]] if compliance else [None]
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
