"""The cell geometry (``config/cell_geometry.yaml``) and the iiwa 14 URDF: where things sit.

``cell_geometry.yaml`` holds the poses of the cell frames ("iiwa_base", "ft_sensor", "worktable",
"object", "place", ...) as a tree rooted at "world" (the robot table, z up), each relative to its
parent as ``xyz`` [m] and ``rpy`` [rad] (R = Rz(yaw) Ry(pitch) Rx(roll), fixed axes), plus the
tool TCPs relative to the ``iiwa_flange`` frame. :func:`load_cell_geometry` reads and validates
it into a :class:`CellGeometry`, whose queries return 4 x 4 homogeneous transforms (numpy, metres);
the arm bridge turns them into Pinocchio poses, the twin into its world. The file lives in the
package's ``config/`` folder (installed to ``share/cell_description/config``); another one is
named by a node's ``cell_geometry_file`` parameter or ``$IIWA_CELL_GEOMETRY``.

:data:`IIWA_URDF` is the iiwa 14 R820 model written from KUKA's published kinematic data (joint
offsets 0.36, 0.42, 0.40, 0.126 m), with the flange and the two tool TCP frames.

Bad input raises :class:`~cell_description.errors.GeometryError` naming the file, the field and
the value. No ROS, no Pinocchio here.

Example:
    >>> from cell_description.geometry import load_cell_geometry
    >>> geo = load_cell_geometry()
    >>> geo.world_T("object")[:3, 3].round(3).tolist()
    [0.55, 0.0, 0.2]
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Dict, List, Optional, Union

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .errors import GeometryError

PACKAGE = "cell_description"
ROOT_FRAME = "world"
REQUIRED_FRAMES = ("iiwa_base", "ft_sensor", "worktable", "object")
#: Environment variable naming another cell-geometry file.
GEOMETRY_ENV = "IIWA_CELL_GEOMETRY"
#: The iiwa 14 R820 URDF (frames iiwa_flange, tcp_screwdriver, tcp_gripper).
IIWA_URDF = Path(__file__).resolve().parent / "urdf" / "iiwa14.urdf"


def package_config_dir(package: str, marker: str, source_dir: Path) -> Path:
    """A package's ``share/<package>/config`` where colcon installed it (it holds ``marker``),
    else ``source_dir``, the source tree's ``config/`` (an editable install, the tests)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory(package)) / "config"
        if (share / marker).is_file():
            return share
    except Exception:  # noqa: BLE001 - not installed by colcon: fall back to the source tree
        pass
    return source_dir


def config_dir() -> Path:
    """The installed ``share/cell_description/config`` if present, else the source tree's ``config/``."""
    return package_config_dir(PACKAGE, "cell_geometry.yaml", Path(__file__).resolve().parents[1] / "config")


def default_cell_geometry_path() -> Path:
    """``$IIWA_CELL_GEOMETRY`` if set, else the package's ``config/cell_geometry.yaml``."""
    return Path(os.environ.get(GEOMETRY_ENV, config_dir() / "cell_geometry.yaml"))


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(3, 3) rotation R = Rz(yaw) Ry(pitch) Rx(roll) (fixed axes x, y, z), radians."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]]) + 0.0     # + 0.0: no negative zeros


def transform(xyz, rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(4, 4) homogeneous transform from a translation [m] and roll-pitch-yaw [rad]."""
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(*[float(a) for a in rpy])
    T[:3, 3] = np.asarray(xyz, dtype=float)
    return T


def inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid (4, 4) transform."""
    R, p = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ p
    return out


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


Vec3 = tuple[float, float, float]


class FramePose(_Strict):
    """A frame's pose relative to ``parent``: ``xyz`` [m], ``rpy`` [rad]."""

    parent: str = ROOT_FRAME
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        """``parent_T_frame`` (4, 4)."""
        return transform(self.xyz, self.rpy)


class ToolOffset(_Strict):
    """A tool's TCP frame ``frame`` relative to ``iiwa_flange``: ``xyz`` [m], ``rpy`` [rad]."""

    frame: str
    xyz: Vec3
    rpy: Vec3 = (0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        """``flange_T_tcp`` (4, 4)."""
        return transform(self.xyz, self.rpy)


class _CellGeometryFile(_Strict):
    frames: dict[str, FramePose]
    tools: dict[str, ToolOffset] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _tree(self):
        for name in REQUIRED_FRAMES:
            if name not in self.frames:
                raise ValueError(f"frame {name!r} is missing (required: {list(REQUIRED_FRAMES)})")
        if ROOT_FRAME in self.frames:
            raise ValueError(f"{ROOT_FRAME!r} is the root and cannot be defined")
        for name, frame in self.frames.items():
            seen = [name]
            parent = frame.parent
            while parent != ROOT_FRAME:
                if parent not in self.frames:
                    raise ValueError(f"frames.{name}.parent: unknown frame {parent!r}")
                if parent in seen:
                    raise ValueError(f"frames.{name}: parent cycle {' -> '.join(seen + [parent])}")
                seen.append(parent)
                parent = self.frames[parent].parent
        return self


class CellGeometry:
    """Poses of the cell frames; every query returns a fresh (4, 4) numpy transform (metres).

    ``world_T(name)`` is the pose of frame ``name`` in "world" (the robot table, z up);
    ``base_T(name)`` the same in the robot base frame "iiwa_base" (what the kinematics use);
    ``frames`` and ``tools`` are the file's entries as written.
    """

    def __init__(self, frames: Dict[str, FramePose], tools: Dict[str, ToolOffset], source: str):
        self.frames = dict(frames)
        self.tools = dict(tools)
        self.source = source
        self._world: Dict[str, np.ndarray] = {ROOT_FRAME: np.eye(4)}
        for name in self.frames:
            self._resolve(name)

    def _resolve(self, name: str) -> np.ndarray:
        if name not in self._world:
            frame = self.frames[name]
            self._world[name] = self._resolve(frame.parent) @ frame.matrix()
        return self._world[name]

    @property
    def names(self) -> List[str]:
        return list(self._world)

    def world_T(self, name: str) -> np.ndarray:
        if name not in self._world:
            raise GeometryError(f"{self.source}: no frame {name!r}; frames: {self.names}")
        return self._world[name].copy()

    def frame_T(self, frame: str, name: str) -> np.ndarray:
        """(4, 4) pose of frame ``name`` in frame ``frame``."""
        return inverse(self.world_T(frame)) @ self.world_T(name)

    def base_T(self, name: str) -> np.ndarray:
        return self.frame_T("iiwa_base", name)

    @property
    def world_T_base(self) -> np.ndarray:
        return self.world_T("iiwa_base")

    def tool_offsets(self) -> Dict[str, np.ndarray]:
        """``{tcp_frame: flange_T_tcp}`` (4, 4) per tool."""
        return {t.frame: t.matrix() for t in self.tools.values()}


def _format_validation(path: Path, exc: ValidationError) -> str:
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err.get("loc", ())) or "<root>"
        value = err.get("input")
        lines.append(f"{path}: field {loc}: {err.get('msg')} (value {value!r})")
    return "; ".join(lines)


def _read_yaml(path: Path) -> Any:
    if not path.is_file():
        raise GeometryError(f"{path}: file not found")
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise GeometryError(f"{path}: not valid YAML: {exc}") from exc


def load_cell_geometry(path: Optional[Union[str, Path]] = None) -> CellGeometry:
    """Load and validate ``cell_geometry.yaml`` (default: the package's, or ``$IIWA_CELL_GEOMETRY``).

    Raises:
        GeometryError: naming the file, the field (``frames.ft_sensor.xyz.1``) and the value.
    """
    path = Path(path) if path else default_cell_geometry_path()
    raw = _read_yaml(path)
    try:
        parsed = _CellGeometryFile.model_validate(raw)
    except ValidationError as exc:
        raise GeometryError(_format_validation(path, exc)) from None
    return CellGeometry(parsed.frames, parsed.tools, str(path))
