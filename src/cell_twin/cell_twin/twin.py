"""The cell twin: a MuJoCo simulation of the product on its balloon hands.

:class:`CellTwin` owns one MuJoCo model and data. Each :meth:`CellTwin.step` advances MuJoCo one
timestep and then runs the suction logic:

- A hand with the vacuum on whose pad lies within ``seal.seal_gap_m`` of the product surface seals:
  its weld equality pad <-> object is anchored at the current relative pose and switched on.
- For every sealed hand the interface wrench (weld plus ring contacts) the pad exerts on the object is
  read from the constraint forces (``efc_J^T efc_force`` restricted to the object's DOFs) and
  expressed in the pad frame at the pad centre: ``F_n`` (+ = compression), shear, torsion, bending.
  The seal breaks (weld off, seal latched broken) when, for ``sim.break_confirm_steps`` steps in a row,

  - tension ``-F_n > F_suc``                                  (reason ``"tension"``),
  - shear ``|F_xy| > mu (F_n + F_suc)``                        (``"shear"``),
  - torsion ``|M_z| > T_suc``                                  (``"torsion"``),
  - bending ``|M_xy| > (F_n + F_suc) r_suc`` (if seal.peel)    (``"peel"``).

  A broken seal stays broken until that hand's vacuum is switched off and on again
  (:meth:`CellTwin.set_vacuum`); an unsealed hand still supports by contact and friction.
- The grasp (tool weld) detaches on pull-out along -tool z above ``grip.pull_out_force_n``, or on
  force / moment above ``grip.max_force_n`` / ``grip.max_torque_nm``; the component's attachment
  breaks when the force on it exceeds its ``attach_strength_n``.

Support loss is judged from the motion of the product relative to its pads
(:meth:`CellTwin.support_state`), never from the planner's model.

:class:`CellTwin` keeps the state (model and data, seals and latches, the grasp, the loads, the
events) and the order of things in a step. The rules it applies are plain functions in their own
modules: :mod:`cell_twin.suction` (sealing, break criteria), :mod:`cell_twin.loads` (applied
wrench, tool press, grasp limits), :mod:`cell_twin.support` (support judgement) and
:mod:`cell_twin.constraint_forces` (the wrenches read from the solver).

The twin is not thread-safe: drive it from one thread (the ROS node's simulation loop).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, List, Optional, Sequence, Tuple

import mujoco
import numpy as np

from .constraint_forces import body_wrench, hand_wrenches, pad_wrenches, weld_blocks
from .errors import TwinSpecError, TwinStateError
# the underscored names stay importable from here (cell_twin.experiments imports them)
from .frames import cross3 as _cross3, quat_of as _quat_of, rot_of as _rot_of
from .loads import Press, Wrench, grip_detach_reason, object_wrench, press_wrench
from .model_builder import BIT_PAD, BuiltModel, build_model
from .spec import CellGeometry, HandSpec, StageSpec, TwinConfig, _as_list, _vec
from .suction import SEAL_MAX_PENETRATION_M, seal_overload, seal_weld
from .support import SupportState, judge_support, pads_in_object

__all__ = ["CellTwin", "TwinEvent", "SupportState", "SEAL_MAX_PENETRATION_M"]


@dataclass
class TwinEvent:
    """Something discrete that happened in the twin.

    ``kind``: ``"seal"``, ``"unseal"``, ``"grip-detach"``, ``"attach-break"``. ``reason``: for unseal
    ``"tension" | "shear" | "torsion" | "peel" | "vacuum-off" | "stage-change"``; for seal
    ``"vacuum-on-contact"``; for the others the exceeded limit. ``wrench``: (6,) the interface wrench
    at the moment (pad frame ``[Fx, Fy, Fn, Mx, My, Mz]`` for hands, world/TCP for the grip), N and N*m.
    """

    time_s: float
    kind: str
    hand_id: Optional[int]
    reason: str
    wrench: Optional[np.ndarray] = None


class CellTwin:
    """The product stage on its balloon hands, with the DynPick under the fixture and a kinematic tool.

    Args:
        stage: the product at its current stage.
        hands: the balloon hands at their planned positions (object frame).
        geometry: cell geometry (default :class:`CellGeometry`).
        config: the twin's constants (default :meth:`TwinConfig.default`).
        place: run the placement right away (hold the product at its pose, seal the hands whose
            vacuum is on, release, settle ``sim.settle_s``, take the support reference). With
            ``False`` call :meth:`place` yourself.

    Example:
        >>> twin = CellTwin(stage, hands)                       # doctest: +SKIP
        >>> f, m = twin.sensor_wrench()                         # static: f[2] = total weight
        >>> twin.apply_wrench_at((0.0, 0.0, 0.02), (0, 0, -18.0)); twin.settle(0.2)
        >>> twin.support_state().lost
        False
    """

    def __init__(self, stage: StageSpec, hands: Sequence[HandSpec], geometry: Optional[CellGeometry] = None,
                 config: Optional[TwinConfig] = None, place: bool = True):
        if not isinstance(stage, StageSpec):
            raise TwinSpecError("stage", type(stage).__name__, "expected a StageSpec")
        self.config = config or TwinConfig.default()
        self.geometry = geometry or CellGeometry()
        self.hands: List[HandSpec] = _as_list(hands)
        self._k_of_id = {h.id: k for k, h in enumerate(self.hands)}
        n = len(self.hands)
        self._stage = stage
        self._component_present = stage.component is not None
        self._vacuum = [bool(h.vacuum_on) for h in self.hands]
        self._sealed = [False] * n
        self._latched = [False] * n
        self._over = np.zeros(n, dtype=int)
        self._grip_over = 0
        self._attach_over = 0
        self._grasp: Optional[str] = None
        self._attached = self._component_present
        self._ext: Optional[Wrench] = None
        self._press: Optional[Press] = None
        self._listeners: List[Callable[[int, bool, str], None]] = []
        self.events: List[TwinEvent] = []
        self._ref_cog = None
        self._ref_rot = None
        self._ref_pad_obj = None
        self._placed = False
        self.placement_state: Optional[SupportState] = None
        self._build(None)
        if place:
            self.place()

    # ------------------------------------------------------------------ model (re)building
    def _build(self, carry: Optional[dict]):
        pose = None if carry is None else (carry["obj_qpos"][:3], carry["obj_qpos"][3:7])
        built: BuiltModel = build_model(self._stage, self.hands, self.geometry, self.config,
                                        include_component=self._component_present, object_pose=pose)
        self.built = built
        self.model: mujoco.MjModel = built.model
        self.data: mujoco.MjData = mujoco.MjData(self.model)
        self.index = built.index
        ix = self.index
        self._od = slice(ix.object_dadr, ix.object_dadr + 6)
        self._cd = slice(ix.component_dadr, ix.component_dadr + 6) if ix.component_body >= 0 else None
        self._seal_eq = np.array([h.seal_eq for h in ix.hands], dtype=int)
        self._sensor_contig = ix.sensor_torque_adr == ix.sensor_force_adr + 3
        self._pad_bodies = np.array([h.pad_body for h in ix.hands], dtype=int)
        self._hand_par = {
            "f_suc": np.array([h.f_suc_n for h in self.hands]),
            "t_suc": np.array([h.t_suc_nm for h in self.hands]),
            "r_suc": np.array([h.r_suc_m for h in self.hands]),
            "mu": np.array([self._stage.pad_friction(h) for h in self.hands]),
        }
        self._grip = self._stage.grip(self.config)
        self._dt = float(self.model.opt.timestep)
        m, d = self.model, self.data
        if carry is not None:
            d.time = carry["time"]
            d.qpos[ix.object_qadr:ix.object_qadr + 7] = carry["obj_qpos"]
            d.qvel[self._od] = carry["obj_qvel"]
            if "pad_qpos" in carry:        # the same hands (else new ones start undeflected)
                for k, h in enumerate(ix.hands):
                    d.qpos[h.qpos_adr] = carry["pad_qpos"][k]
                    d.qvel[h.dof_adr] = carry["pad_qvel"][k]
            d.mocap_pos[ix.tool_mocap] = carry["tool_pos"]
            d.mocap_quat[ix.tool_mocap] = carry["tool_quat"]
            d.eq_active[ix.eq_place] = 0
        mujoco.mj_forward(m, d)

    def _carry(self) -> dict:
        ix, d = self.index, self.data
        return {
            "time": float(d.time),
            "obj_qpos": d.qpos[ix.object_qadr:ix.object_qadr + 7].copy(),
            "obj_qvel": d.qvel[self._od].copy(),
            "pad_qpos": [d.qpos[h.qpos_adr].copy() for h in ix.hands],
            "pad_qvel": [d.qvel[h.dof_adr].copy() for h in ix.hands],
            "tool_pos": d.mocap_pos[ix.tool_mocap].copy(),
            "tool_quat": d.mocap_quat[ix.tool_mocap].copy(),
        }

    def _rebuild(self, reason: str):
        carry = self._carry()
        was_sealed = list(self._sealed)
        grasp = self._grasp
        self._build(carry)
        self._sealed = [False] * len(self.hands)
        self._over[:] = 0
        for k, s in enumerate(was_sealed):
            if s and not self._try_seal(k, quiet=True):
                self._latched[k] = False
                self._emit(TwinEvent(self.time, "unseal", self.hands[k].id, reason))
        self._grasp = None
        if grasp == "object" or (grasp == "component" and self._component_present):
            self.grasp(grasp, max_distance_m=math.inf)
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------------ placement
    def place(self):
        """Place the product: hold it at its pose while the pads settle and the hands seal, take the
        support reference, release, settle ``sim.settle_s``; ``placement_state`` keeps the result."""
        d, ix, sim = self.data, self.index, self.config.sim
        d.eq_active[ix.eq_place] = 1
        self.step(max(1, int(round(sim.place_hold_s / self._dt))))
        self.reset_reference()
        d.eq_active[ix.eq_place] = 0
        self.settle(sim.settle_s)
        self._placed = True
        self.placement_state = self.support_state()

    def reset_reference(self):
        """Take the current product pose and pad contact points as the support reference."""
        d, ix = self.data, self.index
        self._ref_cog = d.xipos[ix.object_body].copy()
        self._ref_rot = d.xmat[ix.object_body].reshape(3, 3).copy()
        self._ref_pad_obj = pads_in_object(d, ix)

    # ------------------------------------------------------------------ stepping
    @property
    def time(self) -> float:
        """Simulated time, s."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        return self._dt

    @property
    def stage(self) -> StageSpec:
        return self._stage

    def step(self, n: int = 1):
        """Advance ``n`` timesteps, running the seal / grip / attachment logic after each."""
        m, d = self.model, self.data
        for _ in range(int(n)):
            if self._ext is not None or self._press is not None:
                self._apply_ext()
            mujoco.mj_step(m, d)
            self._post_step()

    def settle(self, seconds: float):
        """Advance ``seconds`` of simulated time."""
        self.step(max(0, int(round(float(seconds) / self._dt))))

    # ------------------------------------------------------------------ per-step logic
    # (the rules are in suction.py and loads.py, the solver read-out in constraint_forces.py; this
    # keeps the state: seals, latches, confirmation counters, the grasp, and the events)
    def _post_step(self):
        cfg = self.config
        d, ix = self.data, self.index
        confirm = cfg.sim.break_confirm_steps
        sealed = self._sealed
        eq_ids = w_obj = None
        if any(sealed) or self._grasp == "object" or self._attached:
            eq_ids, w_obj = weld_blocks(self.model, d, self._od)
        # ---- seal breaks
        if any(sealed) and eq_ids is not None:
            ks = [k for k in range(len(sealed)) if sealed[k]]
            want = self._seal_eq[ks]
            sel = np.searchsorted(eq_ids, want)          # active equalities come in id order
            sel = np.minimum(sel, len(eq_ids) - 1)
            if np.array_equal(eq_ids[sel], want):
                wrench = pad_wrenches(d, ix.object_body, self._pad_bodies[np.asarray(ks)], w_obj[sel])
                p = self._hand_par
                reasons = seal_overload(wrench, p["f_suc"][ks], p["t_suc"][ks], p["r_suc"][ks], p["mu"][ks],
                                        cfg.seal.peel)
                for j, k in enumerate(ks):
                    if reasons[j] is None:
                        self._over[k] = 0
                        continue
                    self._over[k] += 1
                    if self._over[k] >= confirm:
                        self._unseal(k, reasons[j], wrench[j], latch=True)
        # ---- seal attempts
        for k in range(len(sealed)):
            if self._vacuum[k] and not sealed[k] and not self._latched[k]:
                self._try_seal(k)
        # ---- grip
        if self._grasp is not None:
            if self._grasp == "object":
                self._check_grip(confirm, eq_ids, w_obj)
            else:
                self._check_grip(confirm, *weld_blocks(self.model, d, self._cd))
        # ---- attachment
        if self._attached and eq_ids is not None:
            hit = np.nonzero(eq_ids == ix.eq_attach)[0]
            if hit.size:
                fvec = w_obj[hit[0], :3]
                if float(np.linalg.norm(fvec)) > self._stage.component.attach_strength_n:
                    self._attach_over += 1
                    if self._attach_over >= confirm:
                        d.eq_active[ix.eq_attach] = 0
                        self._attached = False
                        self._emit(TwinEvent(self.time, "attach-break", None, "attach_strength_n",
                                             np.concatenate([fvec, np.zeros(3)])))
                else:
                    self._attach_over = 0

    def _check_grip(self, confirm: int, eq_ids, w):
        d, ix = self.data, self.index
        if self._grasp == "object":
            eq, body = ix.eq_grasp_object, ix.object_body
        else:
            eq, body = ix.eq_grasp_component, ix.component_body
        if eq_ids is None:
            return
        hit = np.nonzero(eq_ids == eq)[0]
        if hit.size == 0:
            return
        gen = w[hit[0]]
        f_w, t_o = body_wrench(d, gen, body)
        t_tcp = t_o + _cross3(d.xpos[body] - d.mocap_pos[ix.tool_mocap], f_w)
        reason = grip_detach_reason(f_w, t_tcp, d.mocap_quat[ix.tool_mocap], self._grip)
        if reason is None:
            self._grip_over = 0
            return
        self._grip_over += 1
        if self._grip_over >= confirm:
            d.eq_active[eq] = 0
            self._grasp = None
            self._grip_over = 0
            self._emit(TwinEvent(self.time, "grip-detach", None, reason, np.concatenate([f_w, t_tcp])))

    def _try_seal(self, k: int, quiet: bool = False) -> bool:
        d, ix, cfg = self.data, self.index, self.config
        hi = ix.hands[k]
        if hi.surface_z_obj is None:
            return False
        h = self.hands[k]
        weld = seal_weld(d.xpos[ix.object_body], d.xmat[ix.object_body].reshape(3, 3), d.xpos[hi.pad_body],
                         d.xmat[hi.pad_body].reshape(3, 3), hi.surface_z_obj, h, cfg.seal.seal_gap_m,
                         cfg.contact.patch_margin_m)
        if weld is None:
            return False
        anchor, relpos, relquat = weld
        e = hi.seal_eq
        self.model.eq_data[e, 0:3] = anchor
        self.model.eq_data[e, 3:6] = relpos
        self.model.eq_data[e, 6:10] = relquat
        d.eq_active[e] = 1
        self.model.geom_contype[hi.ring_geoms] = 0
        self._sealed[k] = True
        self._over[k] = 0
        if not quiet:
            self._emit(TwinEvent(self.time, "seal", h.id, "vacuum-on-contact"))
        return True

    def _unseal(self, k: int, reason: str, wrench: Optional[np.ndarray], latch: bool):
        self.data.eq_active[self.index.hands[k].seal_eq] = 0
        self.model.geom_contype[self.index.hands[k].ring_geoms] = BIT_PAD
        self._sealed[k] = False
        self._over[k] = 0
        if latch:
            self._latched[k] = True
        self._emit(TwinEvent(self.time, "unseal", self.hands[k].id, reason,
                             None if wrench is None else np.asarray(wrench).copy()))

    def _emit(self, ev: TwinEvent):
        self.events.append(ev)
        if ev.kind in ("seal", "unseal"):
            for cb in list(self._listeners):
                cb(ev.hand_id, ev.kind == "seal", ev.reason)

    # ------------------------------------------------------------------ vacuum / seals
    def _k(self, hand_id: int) -> int:
        try:
            return self._k_of_id[int(hand_id)]
        except (KeyError, TypeError, ValueError):
            raise TwinSpecError("hand_id", hand_id, f"no such hand (ids: {sorted(self._k_of_id)})") from None

    def sealed(self) -> List[bool]:
        """Seal state of each hand, in the order of ``hands``."""
        return list(self._sealed)

    def vacuum(self) -> List[bool]:
        """Commanded vacuum of each hand."""
        return list(self._vacuum)

    def set_vacuum(self, hand_id: int, on: bool):
        """Switch a hand's vacuum. Off unseals it and clears a broken-seal latch; on seals it once in reach."""
        k = self._k(hand_id)
        on = bool(on)
        if not on:
            if self._sealed[k]:
                self._unseal(k, "vacuum-off", None, latch=False)
            self._latched[k] = False
        self._vacuum[k] = on
        if on and not self._sealed[k] and not self._latched[k]:
            self._try_seal(k)

    def add_seal_listener(self, callback: Callable[[int, bool, str], None]):
        """Call ``callback(hand_id, sealed, reason)`` on every seal change (e.g. the CANopen sim's set_sealed)."""
        self._listeners.append(callback)

    # ------------------------------------------------------------------ external loads
    def apply_wrench_at(self, point_obj: Sequence[float], force: Sequence[float],
                        torque: Sequence[float] = (0.0, 0.0, 0.0), frame: str = "world"):
        """Apply a constant wrench to the product at ``point_obj`` (object frame) until cleared.

        ``force`` (N) and ``torque`` (N*m, a pure couple, e.g. a screwdriver's reaction) are in the
        world frame (``frame="world"``) or move with the product (``frame="object"``). Replaces any
        previous wrench; :meth:`clear_wrench` removes it.
        """
        if frame not in ("world", "object"):
            raise TwinSpecError("frame", frame, "expected 'world' or 'object'")
        self._ext = (_vec("point_obj", point_obj), _vec("force", force), _vec("torque", torque), frame)

    def clear_wrench(self):
        """Remove the wrench set by :meth:`apply_wrench_at`."""
        self._ext = None
        self.data.xfrc_applied[self.index.object_body] = 0.0

    def tool_press(self, point_obj: Optional[Sequence[float]], stiffness_n_per_m: float = 5000.0,
                   torque_nm: float = 0.0, max_force_n: float = 100.0):
        """Let the tool push at ``point_obj`` (object frame) through a compliant point contact.

        While the TCP is past the point along the tool's z axis (pointing into the product), the
        product receives ``stiffness_n_per_m * penetration`` (capped at ``max_force_n``) along tool z
        at the point, plus ``torque_nm`` about tool z (a screwdriver's drive torque on the screw).
        Driving the TCP 3.6 mm into a screw head at the default stiffness presses 18 N. The press adds
        to any :meth:`apply_wrench_at` wrench. ``tool_press(None)`` ends it.
        """
        if point_obj is None:
            self._press = None
            if self._ext is None:
                self.data.xfrc_applied[self.index.object_body] = 0.0
            return
        k = float(stiffness_n_per_m)
        if not k > 0:
            raise TwinSpecError("stiffness_n_per_m", stiffness_n_per_m, "must be > 0")
        self._press = (_vec("point_obj", point_obj), k, float(torque_nm), float(max_force_n))

    def press_force(self) -> float:
        """Current force of :meth:`tool_press`, N (0 when not in contact)."""
        if self._press is None:
            return 0.0
        return float(np.linalg.norm(press_wrench(self.data, self.index, self._press)[0]))

    def _apply_ext(self):
        d, ix = self.data, self.index
        f_tot, t_tot = object_wrench(d, ix, self._ext, self._press)
        d.xfrc_applied[ix.object_body, :3] = f_tot
        d.xfrc_applied[ix.object_body, 3:] = t_tot

    # ------------------------------------------------------------------ tool
    def set_tool_pose(self, pos: Sequence[float], quat: Sequence[float], validate: bool = True):
        """Move the (kinematic) tool TCP to ``pos`` (3,) m, ``quat`` (4,) w x y z, world frame.

        ``validate=False`` skips the input checks (hot loops with known-good unit quaternions).
        """
        ix = self.index
        if not validate:
            self.data.mocap_pos[ix.tool_mocap] = pos
            self.data.mocap_quat[ix.tool_mocap] = quat
            return
        q = np.asarray(quat, dtype=float)
        nq = float(np.linalg.norm(q)) if q.shape == (4,) else 0.0
        if nq < 1e-9 or not np.all(np.isfinite(q)):
            raise TwinSpecError("quat", quat, "expected a non-zero quaternion w, x, y, z")
        self.data.mocap_pos[ix.tool_mocap] = _vec("pos", pos)
        self.data.mocap_quat[ix.tool_mocap] = q / nq

    def tool_pose(self) -> Tuple[np.ndarray, np.ndarray]:
        """(pos (3,), quat (4,)) of the tool TCP, world frame."""
        ix = self.index
        return self.data.mocap_pos[ix.tool_mocap].copy(), self.data.mocap_quat[ix.tool_mocap].copy()

    @property
    def grasped(self) -> Optional[str]:
        """``"object"``, ``"component"`` or ``None``."""
        return self._grasp

    def grasp(self, target: str = "object", max_distance_m: float = 0.15):
        """Close the gripper on ``target`` (``"object"`` or ``"component"``) at the current TCP pose.

        The grasp holds the current relative pose (weld, soft per ``grip.solref``). A TCP farther than
        ``max_distance_m`` from the target's CoG is refused (TwinStateError).
        """
        ix, d = self.index, self.data
        if target == "object":
            body, eq = ix.object_body, ix.eq_grasp_object
        elif target == "component":
            if ix.component_body < 0:
                raise TwinStateError("the stage has no removable component (or it was removed)")
            body, eq = ix.component_body, ix.eq_grasp_component
        else:
            raise TwinSpecError("target", target, "expected 'object' or 'component'")
        if self._grasp is not None:
            self.release()
        tcp = d.mocap_pos[ix.tool_mocap].copy()
        rt = _rot_of(d.mocap_quat[ix.tool_mocap])
        pb = d.xpos[body]
        rb = d.xmat[body].reshape(3, 3)
        if np.linalg.norm(tcp - d.xipos[body]) > max_distance_m:
            raise TwinStateError(f"tool TCP at {np.round(tcp, 4).tolist()} is more than {max_distance_m} m "
                                 f"from the {target}'s CoG: move the tool there before grasping")
        self.model.eq_data[eq, 0:3] = rb.T @ (tcp - pb)
        self.model.eq_data[eq, 3:6] = 0.0
        self.model.eq_data[eq, 6:10] = _quat_of(rt.T @ rb)
        d.eq_active[eq] = 1
        self._grasp = target
        self._grip_over = 0

    def release(self):
        """Open the gripper."""
        ix = self.index
        self.data.eq_active[ix.eq_grasp_object] = 0
        if ix.eq_grasp_component >= 0:
            self.data.eq_active[ix.eq_grasp_component] = 0
        self._grasp = None

    # ------------------------------------------------------------------ readings
    def sensor_wrench(self) -> Tuple[np.ndarray, np.ndarray]:
        """(force (3,) N, torque (3,) N*m) of the F/T sensor under the fixture, in the sensor frame.

        Convention: the wrench the robot table exerts on the fixture through the sensor, about the
        sensor origin (a force plate's convention): a static load reads ``+Fz`` = its weight when the
        sensor's z is up; an 18 N push down adds +18 N. Negate both for the load-on-sensor convention.
        """
        ix, s = self.index, self.data.sensordata
        return (s[ix.sensor_force_adr:ix.sensor_force_adr + 3].copy(),
                s[ix.sensor_torque_adr:ix.sensor_torque_adr + 3].copy())

    def sensor_wrench6(self) -> np.ndarray:
        """(6,) ``[Fx, Fy, Fz, Mx, My, Mz]`` of :meth:`sensor_wrench` in one array."""
        ix, s = self.index, self.data.sensordata
        if self._sensor_contig:
            a = ix.sensor_force_adr
            return s[a:a + 6].copy()
        return np.concatenate(self.sensor_wrench())

    def empty_fixture_wrench(self) -> np.ndarray:
        """(6,) what :meth:`sensor_wrench6` reads at rest with no product on the hands: the weight
        of the fixture body and of every pad at its present pose, about the sensor origin, sensor
        frame. It stands for the empty-fixture baseline the cell takes with the layout applied
        before the product goes on (the pads' masses, and so the baseline, depend on the layout)."""
        m, d, ix = self.model, self.data, self.index
        g = -np.asarray(m.opt.gravity, float)                 # up, world frame, m/s^2
        site_pos = d.site_xpos[ix.sensor_site]
        force = np.zeros(3)
        torque = np.zeros(3)
        for b in range(m.nbody):
            a = b
            while a > 0 and a != ix.fixture_body:              # descendants of the fixture body
                a = int(m.body_parentid[a])
            if a != ix.fixture_body:
                continue
            f = float(m.body_mass[b]) * g
            force += f
            torque += np.cross(d.xipos[b] - site_pos, f)
        R = d.site_xmat[ix.sensor_site].reshape(3, 3)           # sensor -> world
        return np.concatenate([R.T @ force, R.T @ torque])

    def hand_heights(self) -> np.ndarray:
        """(n,) world z of each pad top, m."""
        return np.array([self.data.xpos[h.pad_body][2] for h in self.index.hands])

    def hand_deflections(self) -> np.ndarray:
        """(n, 6) pad spring deflections x, y, z (m) and rx, ry, rz (rad); z < 0 is compression."""
        return np.array([self.data.qpos[h.qpos_adr] for h in self.index.hands])

    def hand_spring_forces(self) -> np.ndarray:
        """(n,) axial spring force of each hand, N (+ = carrying load, compressed)."""
        return np.array([-h.axial_spring_n_per_m * self.data.qpos[h.qpos_adr[2]] for h in self.index.hands])

    def hand_wrenches(self) -> np.ndarray:
        """(n, 6) wrench each pad exerts on the product, pad frame at the pad centre: Fx, Fy, Fn, Mx, My, Mz."""
        ix = self.index
        return hand_wrenches(self.model, self.data, self._seal_eq, ix.geom_hand, ix.object_body,
                             self._pad_bodies, self._od)

    def object_pose(self) -> Tuple[np.ndarray, np.ndarray]:
        """(pos (3,), quat (4,) w x y z) of the object frame in the world."""
        ix = self.index
        return self.data.xpos[ix.object_body].copy(), self.data.xquat[ix.object_body].copy()

    def object_cog_world(self) -> np.ndarray:
        return self.data.xipos[self.index.object_body].copy()

    def point_world(self, point_obj: Sequence[float]) -> np.ndarray:
        """Object-frame point -> world."""
        d, ix = self.data, self.index
        return d.xpos[ix.object_body] + d.xmat[ix.object_body].reshape(3, 3) @ _vec("point_obj", point_obj)

    @property
    def component_attached(self) -> bool:
        return self._attached

    @property
    def component_present(self) -> bool:
        return self._component_present

    def total_mass_kg(self) -> float:
        """Mass the sensor carries at rest: fixture + pads + product (+ component while modelled)."""
        return self.index.total_mass_kg

    def support_state(self) -> SupportState:
        """Support of the product relative to the reference (see :class:`SupportState`)."""
        if self._ref_cog is None:
            raise TwinStateError("no support reference yet: call place() or reset_reference() first")
        d, ix = self.data, self.index
        return judge_support(d.xmat[ix.object_body].reshape(3, 3), d.xipos[ix.object_body], pads_in_object(d, ix),
                             self._ref_rot, self._ref_cog, self._ref_pad_obj,
                             [hi.surface_z_obj for hi in ix.hands], [h.id for h in self.hands], self._sealed,
                             self.config.support)

    # ------------------------------------------------------------------ stages
    def remove_component(self):
        """Take the stage's removable component out of the model (it has been carried away).

        The product body keeps its pose, the hands keep their seals; a grasp on the component ends.
        """
        if not self._component_present:
            raise TwinStateError(f"stage '{self._stage.name}' has no component left to remove")
        if self._grasp == "component":
            self.release()
        self._component_present = False
        self._attached = False
        self._rebuild("stage-change")

    def relocate_hands(self, hands: Sequence[HandSpec]):
        """Move the hands (positions, heights, models: a repaired layout) while the tool holds the
        product clear of them: the product, the tool and the grasp keep their poses; the new pads
        start undeflected, unsealed, with the vacuum as their specs say. Refused
        (TwinStateError) while a hand is sealed or nothing holds the product: a hand cannot move
        under a product resting on it."""
        if any(self._sealed):
            raise TwinStateError(f"hands {[h.id for h, s in zip(self.hands, self._sealed) if s]} still "
                                 "seal the product: vent them first")
        if self._grasp != "object":
            raise TwinStateError("the product rests on the hands: the tool must hold it before they move")
        carry = self._carry()
        del carry["pad_qpos"], carry["pad_qvel"]
        self.hands = _as_list(hands)
        self._k_of_id = {h.id: k for k, h in enumerate(self.hands)}
        n = len(self.hands)
        self._vacuum = [bool(h.vacuum_on) for h in self.hands]
        self._sealed = [False] * n
        self._latched = [False] * n
        self._over = np.zeros(n, dtype=int)
        self._grasp = None
        self._build(carry)
        self.grasp("object", max_distance_m=math.inf)
        mujoco.mj_forward(self.model, self.data)

    def set_stage(self, stage: StageSpec):
        """Continue with the next stage's body (mesh, mass, CoG, component) in the current pose.

        Hands keep their deflections and seals where the new stage's surface is still within the
        seal gap; elsewhere they unseal with reason ``"stage-change"``.
        """
        if not isinstance(stage, StageSpec):
            raise TwinSpecError("stage", type(stage).__name__, "expected a StageSpec")
        self._stage = stage
        self._component_present = stage.component is not None
        self._attached = self._component_present
        self._attach_over = 0
        if self._grasp == "component":
            self._grasp = None
        self._rebuild("stage-change")
