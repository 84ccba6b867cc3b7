"""Configuration of the bridge: its limits and motion settings, and its view of the cell geometry.

- ``iiwa_bridge.yaml`` (the package's ``config/`` folder, installed to ``share/iiwa_bridge/config``):
  limits (force, torque, workspace box, F/T timeout), control period, motion speeds and the
  parameters of each operation. Loaded by :func:`load_bridge_config` into a :class:`BridgeConfig`;
  the node exposes every leaf as a ROS parameter with a dotted name (``limits.max_force_n``) whose
  default is the file's value.
- The cell geometry (frames "iiwa_base", "ft_sensor", "worktable", "object", "place", tool TCPs)
  is the cell's description, ``cell_description/config/cell_geometry.yaml``, read by
  :func:`cell_description.geometry.load_cell_geometry`; :func:`load_cell_geometry` here gives the
  same geometry as ``pinocchio.SE3`` poses (:class:`CellGeometry`), what the kinematics use.

Bad input raises :class:`~iiwa_bridge.errors.ConfigError` naming the file, the field and the value.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import pinocchio as pin
import yaml
from cell_description import geometry as description
from cell_description.errors import GeometryError
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .errors import ConfigError

PACKAGE = "iiwa_bridge"
ROOT_FRAME = description.ROOT_FRAME
REQUIRED_FRAMES = description.REQUIRED_FRAMES


def config_dir() -> Path:
    """The installed ``share/iiwa_bridge/config`` if present, else the source tree's ``config/``."""
    return description.package_config_dir(PACKAGE, "iiwa_bridge.yaml", Path(__file__).resolve().parents[1] / "config")


def default_cell_geometry_path() -> Path:
    return description.default_cell_geometry_path()


def default_bridge_config_path() -> Path:
    return config_dir() / "iiwa_bridge.yaml"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


Vec3 = tuple[float, float, float]


class CellGeometry:
    """The cell description's geometry as ``pinocchio.SE3`` poses (metres, radians).

    ``world_T(name)`` is the pose of frame ``name`` in "world" (the robot table, z up);
    ``base_T(name)`` the same in the robot base frame "iiwa_base" (what the kinematics use).
    ``description`` is the :class:`cell_description.geometry.CellGeometry` it wraps.
    """

    def __init__(self, geometry: description.CellGeometry):
        self.description = geometry
        self.frames = geometry.frames
        self.tools = geometry.tools
        self.source = geometry.source

    @property
    def names(self) -> list[str]:
        return self.description.names

    def world_T(self, name: str) -> pin.SE3:
        try:
            return pin.SE3(self.description.world_T(name))
        except GeometryError as exc:
            raise ConfigError(str(exc)) from None

    def base_T(self, name: str) -> pin.SE3:
        return self.world_T("iiwa_base").actInv(self.world_T(name))

    @property
    def world_T_base(self) -> pin.SE3:
        return self.world_T("iiwa_base")

    def tool_offsets(self) -> dict[str, pin.SE3]:
        """``{tcp_frame: flange_T_tcp}`` for :class:`~iiwa_bridge.kinematics.IiwaKinematics`."""
        return {frame: pin.SE3(T) for frame, T in self.description.tool_offsets().items()}


def _format_validation(path: Path, exc: ValidationError) -> str:
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err.get("loc", ())) or "<root>"
        value = err.get("input")
        lines.append(f"{path}: field {loc}: {err.get('msg')} (value {value!r})")
    return "; ".join(lines)


def _read_yaml(path: Path) -> Any:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: file not found")
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from exc


def load_cell_geometry(path: str | Path | None = None) -> CellGeometry:
    """The cell geometry (default: cell_description's, or $IIWA_CELL_GEOMETRY) as SE3 poses; a bad
    file raises :class:`ConfigError` with the description's message (file, field, value)."""
    try:
        return CellGeometry(description.load_cell_geometry(path))
    except GeometryError as exc:
        raise ConfigError(str(exc)) from None


# ---------------------------------------------------------------------------- bridge config
class ControlConfig(_Strict):
    period_s: float = Field(0.01, gt=0.0009, le=0.05)        # control loop and joint_states period
    command_lookahead_s: float = Field(0.02, gt=0.0)          # time_from_start of streamed points
    stall_s: float = Field(0.1, gt=0.0)        # a cycle this late: the loop itself was not running ...
    stall_settle_s: float = Field(0.1, ge=0.0)  # ... so it commands nothing this long (inputs catch up)

    @model_validator(mode="after")
    def _stall_above_period(self):
        if self.stall_s <= 2 * self.period_s:
            raise ValueError(f"stall_s {self.stall_s} must exceed two control periods ({2 * self.period_s} s)")
        return self


class LimitsConfig(_Strict):
    max_force_n: float = Field(120.0, gt=0)            # |F| of the fixture wrench minus baseline
    max_torque_nm: float = Field(12.0, gt=0)           # |M| of the fixture wrench minus baseline
    max_external_force_n: float = Field(60.0, gt=0)    # arm's own external-wrench estimate (real)
    max_external_torque_nm: float = Field(15.0, gt=0)
    ft_timeout_s: float = Field(0.25, gt=0)            # newest F/T sample this old stops motion
    fixture_state_timeout_s: float = Field(0.3, gt=0)  # no /fixture/state for this long stops motion
    # the newest F/T sample or fixture state this old: the arm rests until fresh ones come
    # (3 F/T periods at 50 Hz, 3 fixture-state periods at 20 Hz; below both timeouts)
    input_hold_s: float = Field(0.15, gt=0)
    workspace_min_m: Vec3 = (0.15, -0.5, 0.02)          # TCP box, world frame
    workspace_max_m: Vec3 = (0.9, 0.5, 0.9)

    @model_validator(mode="after")
    def _hold_below_timeouts(self):
        if self.input_hold_s >= min(self.ft_timeout_s, self.fixture_state_timeout_s):
            raise ValueError(f"input_hold_s {self.input_hold_s} must be below ft_timeout_s "
                             f"{self.ft_timeout_s} and fixture_state_timeout_s {self.fixture_state_timeout_s}")
        return self

    @model_validator(mode="after")
    def _box(self):
        if any(lo >= hi for lo, hi in zip(self.workspace_min_m, self.workspace_max_m)):
            raise ValueError(f"workspace_min_m {self.workspace_min_m} must be below "
                             f"workspace_max_m {self.workspace_max_m} on every axis")
        return self


class IkConfig(_Strict):
    max_iterations: int = Field(200, ge=1)
    tolerance_m: float = Field(1e-5, gt=0)
    tolerance_rad: float = Field(1e-4, gt=0)
    damping: float = Field(1e-3, ge=0)
    limit_margin_rad: float = Field(0.02, ge=0)
    limit_zone_rad: float = Field(0.25, gt=0)
    posture_gain: float = Field(0.05, ge=0)
    max_step_rad: float = Field(0.25, gt=0)


class MotionConfig(_Strict):
    max_linear_speed_m_s: float = Field(0.10, gt=0)
    max_linear_acc_m_s2: float = Field(0.5, gt=0)
    max_angular_speed_rad_s: float = Field(0.5, gt=0)
    max_angular_acc_rad_s2: float = Field(2.0, gt=0)
    joint_velocity_scale: float = Field(0.5, gt=0, le=1.0)   # of KUKA's axis speeds (URDF)
    joint_acceleration_limits_rad_s2: tuple[float, ...] = (2.0, 2.0, 2.5, 2.5, 3.0, 3.0, 3.0)
    path_step_m: float = Field(0.002, gt=0)        # IK waypoint spacing along a line
    path_step_rad: float = Field(0.02, gt=0)       # IK waypoint spacing of a rotation
    home_joint_positions_rad: tuple[float, ...] = (0.0, 0.40, 0.0, -1.45, 0.0, 1.29, 0.0)
    ik: IkConfig = IkConfig()

    @field_validator("joint_acceleration_limits_rad_s2", "home_joint_positions_rad")
    @classmethod
    def _seven(cls, v):
        if len(v) != 7:
            raise ValueError(f"needs 7 values, got {len(v)}")
        return v


class ScrewConfig(_Strict):
    approach_height_m: float = Field(0.03, gt=0)   # TCP above the screw head before descending
    standoff_m: float = Field(0.002, ge=0)         # bit tip above the screw head while the shank works
    descend_speed_m_s: float = Field(0.02, gt=0)
    screw_length_m: float = Field(0.008, ge=0, le=0.035)
    default_force_n: float = Field(18.0, ge=18, le=30)    # OnRobot Screwdriver range 18..30 N
    default_torque_nm: float = Field(0.5, ge=0, le=5)
    press_confirm_fraction: float = Field(0.5, gt=0, le=1)  # of the force, seen at the fixture
    press_timeout_s: float = Field(1.0, gt=0)
    axial_force_tolerance: float = Field(0.5, ge=0)   # abort above force * (1 + this)
    torque_tolerance: float = Field(0.1, ge=0, lt=1)  # achieved >= target * (1 - this)
    tool_timeout_s: float = Field(30.0, gt=0)


class ComponentConfig(_Strict):
    approach_height_m: float = Field(0.05, gt=0)
    descend_speed_m_s: float = Field(0.05, gt=0)          # last approach_height_m to a grasp
    grasp_force_n: float = Field(60.0, ge=20, le=185)     # Hand-E range 20..185 N
    grasp_speed_m_s: float = Field(0.05, ge=0.02, le=0.15)  # Hand-E range 20..150 mm/s
    open_width_m: float = Field(0.05, ge=0, le=0.05)
    pull_speed_m_s: float = Field(0.005, gt=0)
    max_pull_distance_m: float = Field(0.03, gt=0)
    default_pull_force_limit_n: float = Field(40.0, gt=0)
    lift_height_m: float = Field(0.05, ge=0)
    tool_timeout_s: float = Field(10.0, gt=0)


class HandlingConfig(_Strict):
    """The arm's part of a layout repair (``product_hold`` .. ``product_release``): it holds the
    product while the fixture reconfigures under it."""

    grasp_force_n: float = Field(100.0, ge=20, le=185)     # Hand-E range 20..185 N
    lift_speed_m_s: float = Field(0.01, gt=0)              # lifting the product off the pads and back
    max_lift_m: float = Field(0.05, gt=0)                  # the largest product_lift a goal may ask
    place_speed_m_s: float = Field(0.004, gt=0)            # the guarded descent onto the pads
    place_contact_force_n: float = Field(1.0, gt=0)        # |dFz| at the fixture: the pads took it
    default_place_travel_m: float = Field(0.03, gt=0)      # descent without landing: the place fails


class DirectionalConfig(_Strict):
    approach_height_m: float = Field(0.05, gt=0)
    settle_s: float = Field(0.5, ge=0)         # hold after the grasp, then re-take the baseline
    grasp_force_n: float = Field(100.0, ge=20, le=185)
    default_translation_rate_m_s: float = Field(0.002, gt=0)
    default_rotation_rate_rad_s: float = Field(0.02, gt=0)
    default_max_translation_m: float = Field(0.03, gt=0)
    default_max_rotation_rad: float = Field(0.35, gt=0)
    back_off_m: float = Field(0.005, ge=0)
    back_off_rad: float = Field(0.05, ge=0)
    max_translation_bound_m: float = Field(0.10, gt=0)   # the largest max_displacement a goal may ask
    max_rotation_bound_rad: float = Field(1.0, gt=0, le=3.14)  # (log3 is unique below pi)

    @model_validator(mode="after")
    def _defaults_within_bounds(self):
        if self.default_max_translation_m > self.max_translation_bound_m:
            raise ValueError(f"default_max_translation_m {self.default_max_translation_m} exceeds "
                             f"max_translation_bound_m {self.max_translation_bound_m}")
        if self.default_max_rotation_rad > self.max_rotation_bound_rad:
            raise ValueError(f"default_max_rotation_rad {self.default_max_rotation_rad} exceeds "
                             f"max_rotation_bound_rad {self.max_rotation_bound_rad}")
        return self


class SupportLossConfig(_Strict):
    """Thresholds of :class:`~iiwa_bridge.support_loss.SupportLossDetector` (see there)."""

    smoothing_window_s: float = Field(0.1, gt=0)
    min_rise_force_n: float = Field(2.0, gt=0)
    min_rise_moment_nm: float = Field(0.2, gt=0)
    collapse_fraction: float = Field(0.5, gt=0, lt=1)
    confirm_samples: int = Field(3, ge=1)


class BaselineConfig(_Strict):
    samples: int = Field(25, ge=1)         # median of the last this many F/T samples (0.5 s at 50 Hz)
    min_samples: int = Field(5, ge=1)      # refuse to start with fewer (the newest must be fresh)


class BridgeConfig(_Strict):
    control: ControlConfig = ControlConfig()
    limits: LimitsConfig = LimitsConfig()
    motion: MotionConfig = MotionConfig()
    screw: ScrewConfig = ScrewConfig()
    component: ComponentConfig = ComponentConfig()
    directional: DirectionalConfig = DirectionalConfig()
    handling: HandlingConfig = HandlingConfig()
    support_loss: SupportLossConfig = SupportLossConfig()
    baseline: BaselineConfig = BaselineConfig()

    def flat(self) -> dict[str, Any]:
        """Leaves as ``{"limits.max_force_n": 120.0, ...}`` (tuples become lists)."""
        out: dict[str, Any] = {}

        def walk(prefix: str, value: Any) -> None:
            if isinstance(value, BaseModel):
                for key in type(value).model_fields:
                    walk(f"{prefix}{key}.", getattr(value, key))
            else:
                out[prefix[:-1]] = list(value) if isinstance(value, tuple) else value

        walk("", self)
        return out

    @classmethod
    def from_flat(cls, values: dict[str, Any], source: str = "<parameters>") -> "BridgeConfig":
        nested: dict[str, Any] = {}
        for key, value in values.items():
            node = nested
            parts = key.split(".")
            for part in parts[:-1]:
                node = node.setdefault(part, {})
            node[parts[-1]] = value
        return validate_bridge_config(nested, source)


def validate_bridge_config(raw: Any, source: str) -> BridgeConfig:
    try:
        return BridgeConfig.model_validate(raw or {})
    except ValidationError as exc:
        raise ConfigError(_format_validation(Path(source), exc)) from None


def load_bridge_config(path: str | Path | None = None) -> BridgeConfig:
    """Load and validate ``iiwa_bridge.yaml`` (default: the package's)."""
    path = Path(path) if path else default_bridge_config_path()
    return validate_bridge_config(_read_yaml(path), str(path))
