"""iiwa 14 R820 kinematics on Pinocchio: model loading, forward kinematics, Jacobians and a
joint-limit-aware damped-least-squares inverse kinematics.

Frames and units: every pose is a ``pinocchio.SE3`` of the frame in the robot base frame
(``iiwa_link_0`` = cell frame "iiwa_base"), metres and radians. Joint vectors are ``(7,)`` arrays in
the URDF joint order ``iiwa_A1 .. iiwa_A7``.

Which frame to use: ``FLANGE_FRAME`` for the media flange, ``TOOL_FRAMES[tool]`` for a tool's TCP
(``"screwdriver"`` -> ``tcp_screwdriver``, ``"gripper"`` -> ``tcp_gripper``).

An ``IiwaKinematics`` owns one ``pinocchio.Data``: it is not thread-safe; give each thread its own
instance (they are cheap: about 1 ms to build).

Example:
    >>> kin = IiwaKinematics()
    >>> pose = kin.fk(kin.neutral(), "tcp_gripper")
    >>> result = kin.ik(pose, kin.neutral() + 0.1, "tcp_gripper")
    >>> result.success
    True
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np
import pinocchio as pin
from cell_description.geometry import IIWA_URDF

from .errors import IkError, KinematicsError

DEFAULT_URDF = IIWA_URDF
FLANGE_FRAME = "iiwa_flange"
BASE_FRAME = "iiwa_link_0"
TOOL_FRAMES = {"screwdriver": "tcp_screwdriver", "gripper": "tcp_gripper"}
JOINT_NAMES = tuple(f"iiwa_A{i}" for i in range(1, 8))


@dataclass(frozen=True)
class IkOptions:
    """Tuning of :meth:`IiwaKinematics.ik` (units in the names).

    ``damping``: DLS damping lambda (dimensionless, on a twist in m and rad);
    ``limit_margin_rad``: the solution stays this far inside every joint range;
    ``limit_zone_rad``: within this distance of a limit a joint moving towards it is slowed by
    weighting; ``posture_gain``: null-space pull towards the posture (1/iteration);
    ``max_step_rad``: largest joint change per iteration.
    """

    max_iterations: int = 200
    tolerance_m: float = 1e-5
    tolerance_rad: float = 1e-4
    damping: float = 1e-3
    limit_margin_rad: float = 0.02
    limit_zone_rad: float = 0.25
    posture_gain: float = 0.05
    max_step_rad: float = 0.25


@dataclass
class IkResult:
    """Outcome of an IK solve; ``q`` is always within the joint limits (minus margin)."""

    q: np.ndarray
    success: bool
    iterations: int
    position_error_m: float
    rotation_error_rad: float

    def raise_if_failed(self, what: str = "target") -> np.ndarray:
        if not self.success:
            raise IkError(
                f"IK did not reach {what}: residual {self.position_error_m * 1e3:.2f} mm, "
                f"{np.degrees(self.rotation_error_rad):.2f} deg after {self.iterations} iterations",
                self.position_error_m, self.rotation_error_rad)
        return self.q


def se3(xyz, rpy=(0.0, 0.0, 0.0)) -> pin.SE3:
    """Pose from a translation [m] and roll-pitch-yaw [rad] (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    return pin.SE3(pin.rpy.rpyToMatrix(*[float(a) for a in rpy]), np.asarray(xyz, dtype=float))


class IiwaKinematics:
    """Pinocchio model of the iiwa 14 with its flange and tool TCP frames.

    Args:
        urdf_path: the URDF to load; default cell_description's ``urdf/iiwa14.urdf``.
        tool_offsets: optional ``{tcp_frame_name: flange_T_tcp}`` replacing the URDF's nominal
            tool frame placements (from ``cell_geometry.yaml`` ``tools:``; 4 x 4 transforms work too).
    """

    def __init__(self, urdf_path: str | Path | None = None,
                 tool_offsets: Mapping[str, pin.SE3 | np.ndarray] | None = None):
        path = Path(urdf_path) if urdf_path else DEFAULT_URDF
        if not path.is_file():
            raise KinematicsError(f"URDF not found: {path}")
        try:
            self.model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            raise KinematicsError(f"{path}: cannot be parsed by Pinocchio: {exc}") from exc
        if self.model.nq != 7:
            raise KinematicsError(f"{path}: expected 7 joints, found {self.model.nq}")
        self.urdf_path = path
        self.joint_names = [self.model.names[i] for i in range(1, self.model.njoints)]
        flange = self.frame_id(FLANGE_FRAME)
        for name, offset in (tool_offsets or {}).items():
            if not isinstance(offset, pin.SE3):
                offset = pin.SE3(np.asarray(offset, dtype=float))
            self._set_tool_offset(name, offset, flange)
        self.data = self.model.createData()
        self.lower = self.model.lowerPositionLimit.copy()
        self.upper = self.model.upperPositionLimit.copy()
        self.velocity_limits = self.model.velocityLimit.copy()
        self.effort_limits = self.model.effortLimit.copy()

    def _set_tool_offset(self, name: str, offset: pin.SE3, flange: int) -> None:
        """Place TCP frame ``name`` (and its fixed-joint frame) at ``flange_T_tcp = offset``."""
        fid = self.frame_id(name)
        chain = [fid]
        parent = self.model.frames[fid].parentFrame
        while parent != flange:
            if parent == 0 or len(chain) > 3:
                raise KinematicsError(f"tool frame {name!r} is not attached to {FLANGE_FRAME}")
            chain.append(parent)
            parent = self.model.frames[parent].parentFrame
        placement = self.model.frames[flange].placement * offset
        for idx in chain:
            frame = self.model.frames[idx]
            frame.placement = placement
            self.model.frames[idx] = frame

    # ------------------------------------------------------------------ basics
    def frame_id(self, name: str) -> int:
        if not self.model.existFrame(name):
            names = [f.name for f in self.model.frames]
            raise KinematicsError(f"frame {name!r} not in the model; frames: {names}")
        return self.model.getFrameId(name)

    def neutral(self) -> np.ndarray:
        return pin.neutral(self.model)

    def check_q(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape != (7,):
            raise KinematicsError(f"joint vector must have 7 entries, got shape {q.shape}")
        if not np.all(np.isfinite(q)):
            raise KinematicsError(f"joint vector contains non-finite values: {q}")
        return q

    def within_limits(self, q, margin_rad: float = 0.0) -> bool:
        q = self.check_q(q)
        return bool(np.all(q >= self.lower + margin_rad - 1e-12)
                    and np.all(q <= self.upper - margin_rad + 1e-12))

    def clamp(self, q, margin_rad: float = 0.0) -> np.ndarray:
        return np.clip(self.check_q(q), self.lower + margin_rad, self.upper - margin_rad)

    # ------------------------------------------------------------------ FK / Jacobian
    def fk(self, q, frame: str = FLANGE_FRAME) -> pin.SE3:
        """Pose of ``frame`` in the base frame at joint positions ``q`` (7,)."""
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, self.check_q(q))
        return pin.updateFramePlacement(self.model, self.data, fid).copy()

    def fk_all(self, q) -> dict[str, pin.SE3]:
        """Every frame's pose in the base frame (for the twin: link poses from joint states)."""
        pin.framesForwardKinematics(self.model, self.data, self.check_q(q))
        return {f.name: self.data.oMf[i].copy() for i, f in enumerate(self.model.frames)}

    def jacobian(self, q, frame: str = FLANGE_FRAME,
                 reference: pin.ReferenceFrame = pin.LOCAL_WORLD_ALIGNED) -> np.ndarray:
        """Geometric Jacobian ``6 x 7`` (rows: linear m/s then angular rad/s).

        ``LOCAL_WORLD_ALIGNED``: velocity of the frame origin in base-frame axes (default);
        ``LOCAL``: in the frame's own axes; ``WORLD``: spatial velocity at the base origin.
        """
        fid = self.frame_id(frame)
        return pin.computeFrameJacobian(self.model, self.data, self.check_q(q), fid, reference).copy()

    def gravity_torques(self, q) -> np.ndarray:
        """Joint torques [N·m] holding the arm (no tool) against gravity (base z up)."""
        return pin.computeGeneralizedGravity(self.model, self.data, self.check_q(q)).copy()

    # ------------------------------------------------------------------ IK
    def ik(self, target: pin.SE3, q0, frame: str = FLANGE_FRAME, *,
           q_posture=None, options: IkOptions | None = None) -> IkResult:
        """Damped-least-squares IK of ``frame`` to ``target`` (base frame), seeded at ``q0``.

        Joint-limit awareness: every iterate is clamped ``options.limit_margin_rad`` inside the
        ranges, and joints inside ``limit_zone_rad`` of a limit that the step drives towards get a
        smaller weight (weighted least norm), so the redundancy is used to move other joints. The
        null-space of the task pulls towards ``q_posture`` (default ``q0``), which keeps the elbow
        where the seed had it.
        """
        opt = options or IkOptions()
        fid = self.frame_id(frame)
        q = self.clamp(q0, opt.limit_margin_rad)
        posture = self.clamp(q_posture if q_posture is not None else q0, opt.limit_margin_rad)
        model, data = self.model, self.data
        lam2 = opt.damping ** 2
        eye6 = np.eye(6)
        pos_err = rot_err = float("inf")
        for it in range(1, opt.max_iterations + 1):
            pin.forwardKinematics(model, data, q)
            current = pin.updateFramePlacement(model, data, fid)
            i_T_d = current.actInv(target)
            err = pin.log6(i_T_d).vector        # twist taking current to target, local frame
            pos_err = float(np.linalg.norm(i_T_d.translation))
            rot_err = float(np.linalg.norm(err[3:]))
            if pos_err < opt.tolerance_m and rot_err < opt.tolerance_rad:
                return IkResult(q, True, it - 1, pos_err, rot_err)
            jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
            jac = pin.Jlog6(i_T_d.inverse()) @ jac     # d(err)/dq = -this; we step along +
            weights = np.ones(7)
            dq = self._weighted_dls(jac, err, weights, lam2, eye6)
            weights = self._limit_weights(q, dq, opt)
            if np.any(weights < 1.0):
                dq = self._weighted_dls(jac, err, weights, lam2, eye6)
            # null-space posture term, weighted like the task so joints at a limit stay put
            jw = jac * weights
            gain = np.linalg.solve(jw @ jac.T + lam2 * eye6, jac)       # (J W J^T + l^2)^-1 J
            projector = np.eye(7) - (weights[:, None] * jac.T) @ gain
            dq = dq + projector @ (weights * opt.posture_gain * (posture - q))
            step = np.max(np.abs(dq))
            if step > opt.max_step_rad:
                dq *= opt.max_step_rad / step
            q = np.clip(q + dq, self.lower + opt.limit_margin_rad, self.upper - opt.limit_margin_rad)
        return IkResult(q, False, opt.max_iterations, pos_err, rot_err)

    @staticmethod
    def _weighted_dls(jac, err, weights, lam2, eye6) -> np.ndarray:
        """``W J^T (J W J^T + lambda^2 I)^-1 err`` with ``W = diag(weights)``."""
        jw = jac * weights
        return weights * (jac.T @ np.linalg.solve(jw @ jac.T + lam2 * eye6, err))

    def _limit_weights(self, q, dq, opt: IkOptions) -> np.ndarray:
        to_upper = self.upper - opt.limit_margin_rad - q
        to_lower = q - (self.lower + opt.limit_margin_rad)
        dist = np.where(dq > 0, to_upper, to_lower)
        return np.clip(dist / opt.limit_zone_rad, 0.0, 1.0)
