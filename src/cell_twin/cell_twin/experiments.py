"""The paper's physical experiments, run on a :class:`~cell_twin.twin.CellTwin`.

Each function drives the twin, records the F/T sensor under the fixture at every timestep and returns
a :class:`LoadTrial`: the raw and baseline-subtracted wrench histories (the paper subtracts the median
stationary wrench before loading), how the trial ended, the support state and the discrete events.
:func:`trial_peaks` extracts the pre-termination peaks the way the paper's Table
tab:directional_limits does, with the one peak definition the margin analysis of recorded bags
uses too (:func:`cell_bag.peaks.extract_peaks`: a centred 0.1 s window of time, cut at the
interval's ends, then the max of the absolute incremental components and resultants).

Directions (:data:`DIRECTIONS`): ``x-p x-n y-p y-n z-p`` translate the grasping tool along world
axes; ``a-p a-n b-p b-n c-p c-n`` rotate it about axes through the TCP parallel to world z, y, x
(KUKA's A, B, C). The tool moves at a fixed rate until support is lost, the gripper detaches (the
paper's z-p ending), or the travel limit is reached.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Dict, Iterable, List, Optional, Sequence, Tuple

import numpy as np
from cell_bag.peaks import COLUMNS, SMOOTHING_S, extract_peaks
from cell_description.vocabulary import DIRECTIONAL_TESTS, TRANSLATION

from .errors import TwinSpecError, TwinStateError
from .model_builder import topside_z
from .spec import _vec
from .twin import CellTwin, SupportState, TwinEvent, _quat_of, _rot_of

#: direction -> (kind "t" | "r", world axis index, sign), from the one table of
#: :mod:`cell_description.vocabulary`: rotations a/b/c are about z/y/x (KUKA A, B, C)
DIRECTIONS: Dict[str, Tuple[str, int, int]] = {
    t.name: ("t" if t.kind == TRANSLATION else "r", t.axis_index, t.sign) for t in DIRECTIONAL_TESTS}

#: the peak columns, N and N*m (:data:`cell_bag.peaks.COLUMNS`)
PEAK_KEYS = COLUMNS


@dataclass
class LoadTrial:
    """One simulated trial.

    Attributes:
        name: what was run (``"x-p"``, ``"screw"``, ``"component"``, ``"hold"``).
        t: (n,) s, twin time of each sample (one per timestep).
        force, torque: (n, 3) raw sensor wrench (sensor frame, see ``CellTwin.sensor_wrench``).
        baseline: (6,) median wrench over the stationary window before loading.
        load_start_s: time loading began. end_s: termination time.
        termination: ``"support-lost" | "gripper-detached" | "max-travel" | "completed" |
            "lost-before-load" | "separated" | "not-separated"``.
        lost: support was lost during the trial (``reason`` how, ``lost_at_s`` when).
        support: the support state at termination.
        events: twin events during the trial.
    """

    name: str
    t: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    baseline: np.ndarray
    load_start_s: float
    end_s: float
    termination: str
    lost: bool
    reason: Optional[str]
    lost_at_s: Optional[float]
    support: SupportState
    events: List[TwinEvent] = field(default_factory=list)

    @property
    def d_force(self) -> np.ndarray:
        """(n, 3) incremental force (baseline subtracted)."""
        return self.force - self.baseline[:3]

    @property
    def d_torque(self) -> np.ndarray:
        """(n, 3) incremental moment (baseline subtracted)."""
        return self.torque - self.baseline[3:]

    def peaks(self, smooth_s: float = SMOOTHING_S) -> Dict[str, float]:
        """Pre-termination peaks, see :func:`trial_peaks`."""
        return trial_peaks(self, smooth_s)


def trial_peaks(trial: LoadTrial, smooth_s: float = SMOOTHING_S) -> Dict[str, float]:
    """Peaks of ``|dFx| |dFy| |dFz| |dF| |dMx| |dMy| |dMz| |dM|`` between load start and termination.

    :func:`cell_bag.peaks.extract_peaks` on the baseline-subtracted samples of
    ``[load_start_s, end_s]``: each incremental component and resultant is smoothed with a centred
    ``smooth_s`` window of time (the paper: 0.1 s), cut at the interval's ends, then the maximum
    of its absolute value is taken. Keys: :data:`PEAK_KEYS`; N and N*m; all 0 where the interval
    holds no sample.
    """
    sel = (trial.t >= trial.load_start_s) & (trial.t <= trial.end_s + 1e-12)
    if not np.any(sel):
        return {k: 0.0 for k in PEAK_KEYS}
    stamps_ns = np.round(trial.t[sel] * 1e9).astype(np.int64)
    corrected = np.hstack([trial.d_force[sel], trial.d_torque[sel]])
    return extract_peaks(stamps_ns, corrected, smooth_s).values


class _Recorder:
    def __init__(self, twin: CellTwin):
        self.twin = twin
        self.t: List[float] = []
        self.w: List[np.ndarray] = []

    def step(self, n: int = 1):
        twin = self.twin
        for _ in range(n):
            twin.step(1)
            self.t.append(twin.time)
            self.w.append(twin.sensor_wrench6())

    def baseline(self, since: float) -> np.ndarray:
        t = np.asarray(self.t)
        w = np.asarray(self.w)
        sel = t >= since - 1e-12
        return np.median(w[sel], axis=0) if np.any(sel) else np.zeros(6)

    def arrays(self):
        w = np.asarray(self.w).reshape(-1, 6)
        return np.asarray(self.t), w[:, :3], w[:, 3:]


def _finish(rec: _Recorder, name: str, baseline: np.ndarray, load_start: float, end: float, termination: str,
            lost_at: Optional[float], lost_state: Optional[SupportState], n_events0: int) -> LoadTrial:
    t, f, m = rec.arrays()
    st = lost_state if lost_state is not None else rec.twin.support_state()
    return LoadTrial(name=name, t=t, force=f, torque=m, baseline=baseline, load_start_s=load_start, end_s=end,
                     termination=termination, lost=lost_at is not None, reason=st.reason if lost_at else None,
                     lost_at_s=lost_at, support=st, events=list(rec.twin.events[n_events0:]))


def default_grasp_point(twin: CellTwin) -> np.ndarray:
    """Top of the stage mesh straight above the product's CoG (object frame)."""
    cog = twin.index.object_cog_obj
    z = topside_z(twin.stage.mesh, cog[:2])
    return np.array([cog[0], cog[1], z if z is not None else cog[2]])


def _tool_down_quat(twin: CellTwin) -> np.ndarray:
    """Tool z pointing down (into the product), tool x along the object's x."""
    _, q = twin.object_pose()
    r_obj = _rot_of(q)
    yaw = math.atan2(r_obj[1, 0], r_obj[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    r = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])     # Rz(yaw) @ Rx(pi)
    return _quat_of(r)


def _axis_rot(axis: int, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    if axis == 0:
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], float)
    if axis == 1:
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], float)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], float)


def _check_start(twin: CellTwin, name: str, rec: _Recorder, n_events0: int) -> Optional[LoadTrial]:
    st = twin.support_state()
    if st.lost:
        rec.step(1)
        return _finish(rec, name, np.zeros(6), twin.time, twin.time, "lost-before-load", twin.time, st, n_events0)
    return None


def directional_load(twin: CellTwin, direction: str, grasp_point_obj: Optional[Sequence[float]] = None,
                     rate_m_s: float = 0.005, rate_rad_s: float = 0.1, max_travel_m: float = 0.05,
                     max_rotation_rad: float = 0.8, baseline_s: float = 0.1, post_s: float = 0.3,
                     check_every: int = 5, release: bool = True) -> LoadTrial:
    """Grasp the product and drive the tool at a fixed rate in ``direction`` until support is lost.

    Args:
        twin: a placed twin (its support reference is re-taken at load start).
        direction: one of :data:`DIRECTIONS`.
        grasp_point_obj: (3,) TCP on the product, object frame; default :func:`default_grasp_point`.
        rate_m_s, rate_rad_s: tool speed for translations / rotations.
        max_travel_m, max_rotation_rad: stop there if nothing gave way (termination ``"max-travel"``).
        baseline_s: stationary recording (grasped, tool still) whose median is the baseline.
        post_s: keep moving this long after loss of support, to record the collapse.
        check_every: evaluate the support state every this many timesteps.
        release: open the gripper at the end.

    Returns:
        :class:`LoadTrial`; ``trial.peaks()`` gives the Table tab:directional_limits quantities.
    """
    if direction not in DIRECTIONS:
        raise TwinSpecError("direction", direction, f"expected one of {list(DIRECTIONS)}")
    kind, axis, sign = DIRECTIONS[direction]
    rec = _Recorder(twin)
    n_ev = len(twin.events)
    early = _check_start(twin, direction, rec, n_ev)
    if early is not None:
        return early
    gp = default_grasp_point(twin) if grasp_point_obj is None else _vec("grasp_point_obj", grasp_point_obj)
    p0 = twin.point_world(gp)
    q0 = _tool_down_quat(twin)
    r0 = _rot_of(q0)
    twin.set_tool_pose(p0, q0)
    twin.grasp("object")
    t_base = twin.time
    rec.step(max(1, int(round(baseline_s / twin.timestep))))
    baseline = rec.baseline(t_base)
    twin.reset_reference()
    load_start = twin.time
    dt = twin.timestep
    limit = max_travel_m if kind == "t" else max_rotation_rad
    rate = rate_m_s if kind == "t" else rate_rad_s
    termination, lost_at, lost_state = "max-travel", None, None
    s = 0.0
    i = 0

    def move(amount):
        if kind == "t":
            p = p0.copy()
            p[axis] += sign * amount
            twin.set_tool_pose(p, q0, validate=False)
        else:
            twin.set_tool_pose(p0, _quat_of(_axis_rot(axis, sign * amount) @ r0), validate=False)

    while s < limit:
        s += rate * dt
        move(s)
        rec.step(1)
        i += 1
        if twin.grasped is None:
            termination = "gripper-detached"
            break
        if i % check_every == 0:
            st = twin.support_state()
            if st.lost:
                termination, lost_at, lost_state = "support-lost", twin.time, st
                break
    end = twin.time
    if termination == "support-lost" and post_s > 0:
        for _ in range(int(round(post_s / dt))):
            s += rate * dt
            if twin.grasped is not None:
                move(s)
            rec.step(1)
    if release:
        twin.release()
    return _finish(rec, direction, baseline, load_start, end, termination, lost_at, lost_state, n_ev)


def screw_press(twin: CellTwin, point_obj: Sequence[float], force_n: float = 18.0, torque_nm: float = 0.0,
                ramp_s: float = 0.1, hold_s: float = 0.5, baseline_s: float = 0.1,
                check_every: int = 5) -> LoadTrial:
    """Screw operation: axial push ``force_n`` along -z (world) at ``point_obj`` plus ``torque_nm``
    about +z (the screwdriver's drive torque on the product; tightening a right-hand screw is negative).

    The load ramps up over ``ramp_s``, holds ``hold_s`` and is removed. Force-controlled like the
    paper's 18 N axial push; support loss ends the trial early.
    """
    rec = _Recorder(twin)
    n_ev = len(twin.events)
    early = _check_start(twin, "screw", rec, n_ev)
    if early is not None:
        return early
    pt = _vec("point_obj", point_obj)
    t_base = twin.time
    rec.step(max(1, int(round(baseline_s / twin.timestep))))
    baseline = rec.baseline(t_base)
    twin.reset_reference()
    load_start = twin.time
    n_ramp = max(1, int(round(ramp_s / twin.timestep)))
    n_total = n_ramp + int(round(hold_s / twin.timestep))
    termination, lost_at, lost_state = "completed", None, None
    for i in range(1, n_total + 1):
        a = min(1.0, i / n_ramp)
        twin.apply_wrench_at(pt, (0.0, 0.0, -a * force_n), (0.0, 0.0, a * torque_nm))
        rec.step(1)
        if i % check_every == 0:
            st = twin.support_state()
            if st.lost:
                termination, lost_at, lost_state = "support-lost", twin.time, st
                break
    end = twin.time
    twin.clear_wrench()
    return _finish(rec, "screw", baseline, load_start, end, termination, lost_at, lost_state, n_ev)


def component_pull(twin: CellTwin, rate_m_s: float = 0.002, lift_m: float = 0.02,
                   direction: Sequence[float] = (0.0, 0.0, 1.0), baseline_s: float = 0.1,
                   post_s: float = 0.1, settle_s: float = 0.2, remove: bool = True,
                   check_every: int = 5) -> LoadTrial:
    """Component removal: grasp the component at its grasp point and pull it along ``direction``
    (world) at ``rate_m_s``; the attachment gives at its ``attach_strength_n``.

    The pull goes on for ``post_s`` after the separation (or up to ``lift_m`` of travel without one).
    With ``remove`` the separated component is then taken out of the model
    (:meth:`CellTwin.remove_component`) and the product settles ``settle_s``; the sensor then reads the
    stage without it. Termination ``"separated"``, ``"not-separated"``, ``"support-lost"`` or
    ``"gripper-detached"``.
    """
    if not twin.component_present:
        raise TwinStateError(f"stage '{twin.stage.name}' has no removable component")
    dvec = _vec("direction", direction)
    nd = float(np.linalg.norm(dvec))
    if nd < 1e-9:
        raise TwinSpecError("direction", list(direction), "must not be zero")
    dvec = dvec / nd
    rec = _Recorder(twin)
    n_ev = len(twin.events)
    early = _check_start(twin, "component", rec, n_ev)
    if early is not None:
        return early
    comp = twin.stage.component
    p0 = twin.point_world(comp.grasp_point_obj)
    q0 = _tool_down_quat(twin)
    twin.set_tool_pose(p0, q0)
    twin.grasp("component")
    t_base = twin.time
    rec.step(max(1, int(round(baseline_s / twin.timestep))))
    baseline = rec.baseline(t_base)
    twin.reset_reference()
    load_start = twin.time
    termination, lost_at, lost_state = "not-separated", None, None
    s, i = 0.0, 0
    t_sep = None
    while s < lift_m:
        s += rate_m_s * twin.timestep
        twin.set_tool_pose(p0 + s * dvec, q0, validate=False)
        rec.step(1)
        i += 1
        if twin.grasped is None:
            termination = "gripper-detached"
            break
        if i % check_every == 0:
            st = twin.support_state()
            if st.lost:
                termination, lost_at, lost_state = "support-lost", twin.time, st
                break
        if t_sep is None and not twin.component_attached:
            t_sep = twin.time
        if t_sep is not None and twin.time - t_sep >= post_s:
            break
    if termination == "not-separated" and not twin.component_attached:
        termination = "separated"
    end = twin.time
    if termination == "separated" and remove:
        twin.remove_component()
        rec.step(max(1, int(round(settle_s / twin.timestep))))
    return _finish(rec, "component", baseline, load_start, end, termination, lost_at, lost_state, n_ev)


def hold(twin: CellTwin, seconds: float = 1.0, check_every: int = 5) -> LoadTrial:
    """Gravity only (no operation): does the stage stay supported for ``seconds``?"""
    rec = _Recorder(twin)
    n_ev = len(twin.events)
    early = _check_start(twin, "hold", rec, n_ev)
    if early is not None:
        return early
    baseline = np.concatenate(twin.sensor_wrench())
    load_start = twin.time
    termination, lost_at, lost_state = "completed", None, None
    for i in range(1, int(round(seconds / twin.timestep)) + 1):
        rec.step(1)
        if i % check_every == 0:
            st = twin.support_state()
            if st.lost:
                termination, lost_at, lost_state = "support-lost", twin.time, st
                break
    return _finish(rec, "hold", baseline, load_start, twin.time, termination, lost_at, lost_state, n_ev)


def directional_suite(make_twin: Callable[[], CellTwin], directions: Iterable[str] = tuple(DIRECTIONS),
                      **kwargs) -> Dict[str, LoadTrial]:
    """Run :func:`directional_load` for each direction on a freshly placed twin (one placement per trial,
    as the paper repositions the object between trials). ``kwargs`` go to :func:`directional_load`."""
    return {d: directional_load(make_twin(), d, **kwargs) for d in directions}
