"""Plain-data inputs of the twin: hands, product stage, cell geometry and the twin's own constants.

All values are SI (m, kg, N, N*m, rad, s). The object frame is the product's frame with z up; hand
positions are given in it. Nothing here imports MuJoCo; :mod:`cell_twin.model_builder` turns these
specs into a model.

Example:
    >>> import trimesh
    >>> from cell_twin.spec import HandSpec, StageSpec
    >>> stage = StageSpec("box", trimesh.creation.box((0.2, 0.1, 0.04)), 0.8, (0.0, 0.0, 0.0))
    >>> hands = [HandSpec.from_model(i, "SGB30", p) for i, p in
    ...          enumerate([(0.06, 0.0, -0.02), (-0.03, 0.03, -0.02), (-0.03, -0.03, -0.02)])]
"""
from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import trimesh
import yaml
from cell_description.hands import hand_catalogue

from .errors import TwinSpecError

MeshLike = Union[str, Path, trimesh.Trimesh]


# --------------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------------
def _vec(field_name: str, value: Any, n: int = 3, source: Optional[str] = None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise TwinSpecError(field_name, value, f"expected {n} numbers", source) from None
    if arr.shape != (n,):
        raise TwinSpecError(field_name, value, f"expected {n} numbers, got {arr.size}", source)
    if not np.all(np.isfinite(arr)):
        raise TwinSpecError(field_name, value, "must be finite", source)
    return arr


def _num(field_name: str, value: Any, *, positive: bool = False, nonneg: bool = False,
         source: Optional[str] = None) -> float:
    if isinstance(value, bool):
        raise TwinSpecError(field_name, value, "expected a number, got a boolean", source)
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise TwinSpecError(field_name, value, "expected a number", source) from None
    if not math.isfinite(x):
        raise TwinSpecError(field_name, value, "must be finite", source)
    if positive and x <= 0.0:
        raise TwinSpecError(field_name, value, "must be > 0", source)
    if nonneg and x < 0.0:
        raise TwinSpecError(field_name, value, "must be >= 0", source)
    return x


def _unit_quat(field_name: str, value: Any, source: Optional[str] = None) -> np.ndarray:
    q = _vec(field_name, value, 4, source)
    n = float(np.linalg.norm(q))
    if n < 1e-9:
        raise TwinSpecError(field_name, value, "quaternion (w, x, y, z) must not be zero", source)
    return q / n


# --------------------------------------------------------------------------------------------------
# twin configuration (data/twin.yaml)
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SgbModel:
    """One balloon-hand model: the paper's Table tab:sgb_models plus the twin's assumed compliance."""

    name: str
    r_suc_m: float
    r_phy_m: float
    f_suc_n: float
    t_suc_nm: float
    axial_stiffness_n_per_m: float
    lateral_stiffness_n_per_m: float
    torsional_stiffness_nm_per_rad: float
    bending_stiffness_nm_per_rad: float
    pad_mass_kg: float
    damping_ratio: float
    friction: float


@dataclass(frozen=True)
class SimConfig:
    timestep_s: float = 0.001
    gravity_m_s2: float = 9.81
    place_hold_s: float = 0.05
    settle_s: float = 0.3
    break_confirm_steps: int = 3


@dataclass(frozen=True)
class ContactConfig:
    solref: Tuple[float, ...] = (0.004, 1.0)
    solimp: Tuple[float, ...] = (0.95, 0.99, 0.001, 0.5, 2.0)
    ring_spheres: int = 6
    patch_margin_m: float = 0.010
    worktable_friction: float = 0.5


@dataclass(frozen=True)
class SealConfig:
    solref: Tuple[float, ...] = (0.004, 1.0)
    solimp: Tuple[float, ...] = (0.95, 0.99, 0.001, 0.5, 2.0)
    seal_gap_m: float = 0.001
    peel: bool = True


@dataclass(frozen=True)
class GripConfig:
    solref: Tuple[float, ...] = (0.004, 1.0)
    solimp: Tuple[float, ...] = (0.95, 0.99, 0.001, 0.5, 2.0)
    pull_out_force_n: float = 30.0
    max_force_n: float = 200.0
    max_torque_nm: float = 10.0
    twist_torque_nm: float = 10.0
    torquescale: float = 1.0


@dataclass(frozen=True)
class AttachConfig:
    solref: Tuple[float, ...] = (0.004, 1.0)
    solimp: Tuple[float, ...] = (0.95, 0.99, 0.001, 0.5, 2.0)


@dataclass(frozen=True)
class SupportThresholds:
    """Thresholds of :meth:`cell_twin.twin.CellTwin.support_state` (see README, "Support state")."""

    liftoff_m: float = 0.002
    slip_m: float = 0.002
    tilt_rad: float = 0.035


@dataclass(frozen=True)
class HandDefaults:
    damping_ratio: float = 0.7
    friction: float = 0.6
    stroke_down_m: float = 0.015
    stroke_up_m: float = 0.010
    lateral_travel_m: float = 0.015
    tilt_travel_rad: float = 0.5


_SECTIONS = {
    "sim": SimConfig,
    "contact": ContactConfig,
    "seal": SealConfig,
    "grip": GripConfig,
    "attach": AttachConfig,
    "support": SupportThresholds,
    "hand_defaults": HandDefaults,
}


def _build_section(cls, data: Mapping[str, Any], prefix: str, source: Optional[str]):
    if not isinstance(data, Mapping):
        raise TwinSpecError(prefix, data, "expected a mapping", source)
    names = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, val in data.items():
        if key not in names:
            raise TwinSpecError(f"{prefix}.{key}", val, f"unknown key (known: {sorted(names)})", source)
        default = names[key].default
        fname = f"{prefix}.{key}"
        if isinstance(default, bool):
            if not isinstance(val, bool):
                raise TwinSpecError(fname, val, "expected true or false", source)
            kwargs[key] = val
        elif isinstance(default, int):
            if isinstance(val, bool) or int(_num(fname, val)) != _num(fname, val) or val < 1:
                raise TwinSpecError(fname, val, "expected an integer >= 1", source)
            kwargs[key] = int(val)
        elif isinstance(default, tuple):
            if not isinstance(val, (list, tuple)) or len(val) != len(default):
                raise TwinSpecError(fname, val, f"expected a list of {len(default)} numbers", source)
            kwargs[key] = tuple(_num(f"{fname}[{i}]", v, source=source) for i, v in enumerate(val))
        else:
            kwargs[key] = _num(fname, val, nonneg=True, source=source)
    return cls(**kwargs)


_MODEL_KEYS = ("r_suc_m", "r_phy_m", "f_suc_n", "t_suc_nm", "axial_stiffness_n_per_m",
               "lateral_stiffness_n_per_m", "torsional_stiffness_nm_per_rad",
               "bending_stiffness_nm_per_rad", "pad_mass_kg")


@dataclass(frozen=True)
class TwinConfig:
    """The twin's constants; :meth:`default` reads the packaged ``data/twin.yaml`` (its model rows
    completed by the hand catalogue, :mod:`cell_description.hands`)."""

    sim: SimConfig = field(default_factory=SimConfig)
    contact: ContactConfig = field(default_factory=ContactConfig)
    seal: SealConfig = field(default_factory=SealConfig)
    grip: GripConfig = field(default_factory=GripConfig)
    attach: AttachConfig = field(default_factory=AttachConfig)
    support: SupportThresholds = field(default_factory=SupportThresholds)
    hand_defaults: HandDefaults = field(default_factory=HandDefaults)
    models: Mapping[str, SgbModel] = field(default_factory=dict)

    _default_cache = None

    @classmethod
    def _packaged_dict(cls) -> Dict[str, Any]:
        """``data/twin.yaml``, each model row over its hand-catalogue row (the datasheet values)."""
        text = resources.files("cell_twin").joinpath("data/twin.yaml").read_text()
        data = yaml.safe_load(text)
        catalogue = hand_catalogue()
        data["models"] = {name: {**(catalogue[name].values() if name in catalogue else {}), **row}
                          for name, row in (data.get("models") or {}).items()}
        return data

    @classmethod
    def default(cls) -> "TwinConfig":
        """The packaged defaults (cached)."""
        if cls._default_cache is None:
            cls._default_cache = cls.from_dict({})
        return cls._default_cache

    @classmethod
    def load(cls, path: Union[str, Path]) -> "TwinConfig":
        """Read a YAML file shaped like ``data/twin.yaml``; missing keys keep the packaged defaults."""
        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text()) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise TwinSpecError("<file>", str(path), f"cannot read YAML: {exc}", str(path)) from None
        return cls.from_dict(data, source=str(path))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: Optional[str] = None) -> "TwinConfig":
        """Deep-merge ``data`` over the packaged defaults and validate."""
        if not isinstance(data, Mapping):
            raise TwinSpecError("<root>", data, "expected a mapping", source)
        merged = copy.deepcopy(cls._packaged_dict())
        for key, val in data.items():
            if key not in _SECTIONS and key != "models":
                raise TwinSpecError(key, val, f"unknown section (known: {sorted(_SECTIONS) + ['models']})",
                                    source)
            if isinstance(val, Mapping) and isinstance(merged.get(key), Mapping):
                if key == "models":
                    for mname, mval in val.items():
                        if isinstance(mval, Mapping) and mname in merged["models"]:
                            merged["models"][mname] = {**merged["models"][mname], **mval}
                        else:
                            merged["models"][mname] = mval
                else:
                    merged[key] = {**merged[key], **val}
            else:
                merged[key] = val
        sections = {name: _build_section(sec_cls, merged.get(name, {}), name, source)
                    for name, sec_cls in _SECTIONS.items()}
        hd: HandDefaults = sections["hand_defaults"]
        models = {}
        raw_models = merged.get("models", {})
        if not isinstance(raw_models, Mapping):
            raise TwinSpecError("models", raw_models, "expected a mapping of model name to parameters",
                                source)
        for mname, mval in raw_models.items():
            prefix = f"models.{mname}"
            if not isinstance(mval, Mapping):
                raise TwinSpecError(prefix, mval, "expected a mapping", source)
            unknown = set(mval) - set(_MODEL_KEYS) - {"damping_ratio", "friction"}
            if unknown:
                k = sorted(unknown)[0]
                raise TwinSpecError(f"{prefix}.{k}", mval[k], f"unknown key (known: {list(_MODEL_KEYS)})",
                                    source)
            vals = {}
            for k in _MODEL_KEYS:
                if k not in mval:
                    raise TwinSpecError(f"{prefix}.{k}", None, "missing", source)
                vals[k] = _num(f"{prefix}.{k}", mval[k], positive=True, source=source)
            vals["damping_ratio"] = _num(f"{prefix}.damping_ratio", mval.get("damping_ratio", hd.damping_ratio),
                                         nonneg=True, source=source)
            vals["friction"] = _num(f"{prefix}.friction", mval.get("friction", hd.friction), positive=True,
                                    source=source)
            if vals["r_suc_m"] > vals["r_phy_m"]:
                raise TwinSpecError(f"{prefix}.r_suc_m", vals["r_suc_m"], "must not exceed r_phy_m", source)
            models[mname] = SgbModel(name=mname, **vals)
        sim: SimConfig = sections["sim"]
        if sim.timestep_s <= 0 or sim.timestep_s > 0.005:
            raise TwinSpecError("sim.timestep_s", sim.timestep_s, "must be in (0, 0.005] s", source)
        for name in ("contact", "seal", "grip", "attach"):
            tc = sections[name].solref[0]
            if tc < 2.0 * sim.timestep_s:
                raise TwinSpecError(f"{name}.solref[0]", tc, f"time constant must be >= 2 timesteps "
                                    f"({2 * sim.timestep_s} s) for a stable soft constraint", source)
        return cls(models=models, **sections)

    def model(self, name: str) -> SgbModel:
        """Look up a balloon-hand model by name (``SGB10`` .. ``SGB40``)."""
        try:
            return self.models[name]
        except KeyError:
            raise TwinSpecError("model", name, f"unknown balloon-hand model (known: {sorted(self.models)})") \
                from None


# --------------------------------------------------------------------------------------------------
# hands
# --------------------------------------------------------------------------------------------------
@dataclass
class HandSpec:
    """One balloon hand at its planned position.

    ``position_obj`` is the centre of the hand's suction pad at its planned height, in the object
    frame (the planner's ``position: [x, y, z]``); the pad's top is placed there and its axis is the
    object's +z. Fields left ``None`` are filled from the model's row of the twin configuration.

    Args:
        id: the hand's label (0, 1, 2 in the cell; any distinct ints work).
        model: ``SGB10`` .. ``SGB40`` (or a model added to the configuration).
        position_obj: (3,) m, object frame.
        r_suc_m, r_phy_m: suction and physical radius, m.
        f_suc_n: maximum suction (tensile) force, N. t_suc_nm: torsional limit, N*m.
        axial_stiffness_n_per_m: vertical compliance of balloon + height module.
        lateral_stiffness_n_per_m, torsional_stiffness_nm_per_rad, bending_stiffness_nm_per_rad:
            the balloon's shear, twist and tilt compliance.
        pad_mass_kg: moving mass of the pad. friction: pad <-> product Coulomb coefficient.
        damping_ratio: damping of each pad spring against its share of the object.
        vacuum_on: vacuum commanded at start.
    """

    id: int
    model: str
    position_obj: Any
    r_suc_m: Optional[float] = None
    r_phy_m: Optional[float] = None
    f_suc_n: Optional[float] = None
    t_suc_nm: Optional[float] = None
    axial_stiffness_n_per_m: Optional[float] = None
    lateral_stiffness_n_per_m: Optional[float] = None
    torsional_stiffness_nm_per_rad: Optional[float] = None
    bending_stiffness_nm_per_rad: Optional[float] = None
    pad_mass_kg: Optional[float] = None
    friction: Optional[float] = None
    damping_ratio: Optional[float] = None
    vacuum_on: bool = True
    config: Optional[TwinConfig] = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        fname = f"hands[{self.id}]"
        if isinstance(self.id, bool) or not isinstance(self.id, (int, np.integer)):
            raise TwinSpecError(f"hands.id", self.id, "expected an integer")
        self.id = int(self.id)
        self.position_obj = _vec(f"{fname}.position_obj", self.position_obj)
        cfg = self.config or TwinConfig.default()
        self.config = None
        known = cfg.models.get(self.model)
        for k in _MODEL_KEYS + ("damping_ratio", "friction"):
            v = getattr(self, k)
            if v is None:
                if known is None:
                    raise TwinSpecError(f"{fname}.model", self.model,
                                        f"unknown model and {k} not given (known: {sorted(cfg.models)})")
                v = getattr(known, k)
            setattr(self, k, _num(f"{fname}.{k}", v, nonneg=(k == "damping_ratio"),
                                  positive=(k != "damping_ratio")))
        if self.r_suc_m > self.r_phy_m:
            raise TwinSpecError(f"{fname}.r_suc_m", self.r_suc_m, "must not exceed r_phy_m")

    @classmethod
    def from_model(cls, id: int, model: str, position_obj: Sequence[float],
                   config: Optional[TwinConfig] = None, **overrides) -> "HandSpec":
        """A hand of a catalogue model, optionally overriding single fields (``f_suc_n=...``)."""
        return cls(id=id, model=model, position_obj=position_obj, config=config, **overrides)


def hands_from_layout(layout: Union[Mapping[str, Any], Sequence[Mapping[str, Any]]],
                      config: Optional[TwinConfig] = None) -> List[HandSpec]:
    """Hands from the planner's layout JSON (``{"hands": [{id, model, position: [x, y, z]}]}``, m)."""
    items = layout.get("hands") if isinstance(layout, Mapping) else layout
    if not isinstance(items, (list, tuple)) or not items:
        raise TwinSpecError("hands", items, "expected a non-empty list of {id, model, position}")
    hands = []
    for i, h in enumerate(items):
        if not isinstance(h, Mapping):
            raise TwinSpecError(f"hands[{i}]", h, "expected a mapping with id, model, position")
        for k in ("model", "position"):
            if k not in h:
                raise TwinSpecError(f"hands[{i}].{k}", None, "missing")
        hands.append(HandSpec.from_model(h.get("id", i), str(h["model"]), h["position"], config=config))
    return hands


# --------------------------------------------------------------------------------------------------
# product stage
# --------------------------------------------------------------------------------------------------
def load_mesh(mesh: MeshLike, field_name: str = "mesh", scale: float = 1.0) -> trimesh.Trimesh:
    """A :class:`trimesh.Trimesh` from a mesh or a file path (STL/OBJ/PLY...), scaled to metres."""
    if isinstance(mesh, trimesh.Trimesh):
        out = mesh.copy()
    elif isinstance(mesh, (str, Path)):
        path = Path(mesh)
        if not path.is_file():
            raise TwinSpecError(field_name, str(path), "mesh file does not exist")
        try:
            out = trimesh.load(str(path), force="mesh")
        except Exception as exc:  # trimesh raises many types
            raise TwinSpecError(field_name, str(path), f"cannot load mesh: {exc}") from None
        if not isinstance(out, trimesh.Trimesh):
            raise TwinSpecError(field_name, str(path), "file holds no triangle mesh")
    else:
        raise TwinSpecError(field_name, type(mesh).__name__, "expected a trimesh.Trimesh or a file path")
    if len(out.faces) == 0:
        raise TwinSpecError(field_name, str(mesh) if not isinstance(mesh, trimesh.Trimesh) else "<mesh>",
                            "mesh has no faces")
    if scale != 1.0:
        out.apply_scale(scale)
    return out


@dataclass
class RemovableComponent:
    """The part removed at a component-removal stage (its mass is part of the stage's mass).

    Args:
        name: label (``dis-1``).
        mass_kg: component mass. cog_obj: (3,) its CoG, object frame.
        grasp_point_obj: (3,) where the gripper takes it, object frame.
        attach_strength_n: force on the component (any direction) that separates it from the body.
        mesh: optional component mesh (object frame) for its inertia; otherwise a 10 mm sphere.
    """

    name: str
    mass_kg: float
    cog_obj: Any
    grasp_point_obj: Any
    attach_strength_n: float
    mesh: Optional[MeshLike] = None

    def __post_init__(self):
        f = f"component[{self.name}]"
        self.mass_kg = _num(f"{f}.mass_kg", self.mass_kg, positive=True)
        self.cog_obj = _vec(f"{f}.cog_obj", self.cog_obj)
        self.grasp_point_obj = _vec(f"{f}.grasp_point_obj", self.grasp_point_obj)
        self.attach_strength_n = _num(f"{f}.attach_strength_n", self.attach_strength_n, positive=True)
        if self.mesh is not None:
            self.mesh = load_mesh(self.mesh, f"{f}.mesh")

    @classmethod
    def from_stages(cls, before: "StageSpec", after: "StageSpec", grasp_point_obj: Sequence[float],
                    attach_strength_n: float, name: Optional[str] = None,
                    mesh: Optional[MeshLike] = None) -> "RemovableComponent":
        """The component as the mass/CoG difference of two consecutive stages."""
        m = before.mass_kg - after.mass_kg
        if m <= 0:
            raise TwinSpecError(f"stages[{after.name}].mass_kg", after.mass_kg,
                                f"must be below the previous stage's {before.mass_kg} kg for a removal")
        cog = (before.mass_kg * before.cog_obj - after.mass_kg * after.cog_obj) / m
        return cls(name or f"{before.name}->{after.name}", m, cog, grasp_point_obj, attach_strength_n, mesh)


@dataclass
class StageSpec:
    """The product at one disassembly stage.

    Args:
        name: stage label.
        mesh: the stage mesh (object frame, z up) or a path to it; ``mesh_scale`` converts its units.
        mass_kg: total mass at this stage (including ``component`` if any).
        cog_obj: (3,) CoG of the whole stage, object frame.
        component: the part removed during this stage, or ``None``.
        surface_friction: the pad <-> product Coulomb friction of this product's surface (the
            product's ``surface.friction``); when given it replaces every hand's ``friction``
            (friction belongs to the pair, and the product's surface is what changes between
            products). ``None``: each hand's own ``friction`` (twin.yaml).
        grip_twist_torque_nm: the moment about the tool axis at which the gripper's fingers turn
            on this product (the product's ``surface.grip_twist_torque_nm``); ``None``: the
            twin's ``grip.twist_torque_nm``.
    """

    name: str
    mesh: MeshLike
    mass_kg: float
    cog_obj: Any
    component: Optional[RemovableComponent] = None
    mesh_scale: float = 1.0
    surface_friction: Optional[float] = None
    grip_twist_torque_nm: Optional[float] = None

    def __post_init__(self):
        f = f"stage[{self.name}]"
        self.mesh_scale = _num(f"{f}.mesh_scale", self.mesh_scale, positive=True)
        self.mesh = load_mesh(self.mesh, f"{f}.mesh", self.mesh_scale)
        self.mesh_scale = 1.0
        self.mass_kg = _num(f"{f}.mass_kg", self.mass_kg, positive=True)
        self.cog_obj = _vec(f"{f}.cog_obj", self.cog_obj)
        if self.surface_friction is not None:
            self.surface_friction = _num(f"{f}.surface_friction", self.surface_friction, positive=True)
            if self.surface_friction > 2.0:
                raise TwinSpecError(f"{f}.surface_friction", self.surface_friction, "must be <= 2")
        if self.grip_twist_torque_nm is not None:
            self.grip_twist_torque_nm = _num(f"{f}.grip_twist_torque_nm", self.grip_twist_torque_nm, positive=True)
        if self.component is not None:
            if not isinstance(self.component, RemovableComponent):
                raise TwinSpecError(f"{f}.component", type(self.component).__name__,
                                    "expected a RemovableComponent")
            if self.component.mass_kg >= self.mass_kg:
                raise TwinSpecError(f"{f}.component.mass_kg", self.component.mass_kg,
                                    f"must be below the stage mass {self.mass_kg} kg")

    def pad_friction(self, hand: "HandSpec") -> float:
        """The Coulomb friction between ``hand``'s pad and this stage: ``surface_friction`` if the
        product gives one, else the hand's own ``friction``."""
        return float(hand.friction if self.surface_friction is None else self.surface_friction)

    def grip(self, config: "TwinConfig") -> "GripConfig":
        """The grasp limits on this stage: ``config.grip`` with this product's twist torque."""
        if self.grip_twist_torque_nm is None:
            return config.grip
        return dataclasses.replace(config.grip, twist_torque_nm=float(self.grip_twist_torque_nm))

    def rest_mass_and_cog(self) -> Tuple[float, np.ndarray]:
        """Mass and CoG of the body without the removable component (the whole stage if none)."""
        if self.component is None:
            return self.mass_kg, self.cog_obj.copy()
        c = self.component
        m = self.mass_kg - c.mass_kg
        return m, (self.mass_kg * self.cog_obj - c.mass_kg * c.cog_obj) / m


# --------------------------------------------------------------------------------------------------
# cell geometry
# --------------------------------------------------------------------------------------------------
@dataclass
class CellGeometry:
    """Where things sit in the world frame (robot table, z up).

    The DynPick sits under the fixture: robot table -> sensor -> worktable assembly -> height modules
    -> balloon hands -> product (DESIGN.md, "Cell geometry"). The default puts the object frame
    origin 0.13 m (horizontally) from the sensor axis, the lever the paper's 2.3 N*m for an 18 N screw
    push implies.

    Args:
        sensor_pos_world: (3,) origin of the sensor's measuring frame.
        sensor_quat_world: (4,) w, x, y, z orientation of the sensor frame.
        worktable_top_z_m: height of the magnetic worktable's top face.
        worktable_size_m: (3,) x, y size and thickness of the worktable plate.
        fixture_mass_kg: mass of everything above the sensor except pads and product (worktable,
            height modules), lumped at the worktable's centre.
        object_xy_world: (2,) horizontal position of the object frame origin.
        object_yaw_rad: rotation of the object frame about world z.
        object_z_world: height of the object frame origin; ``None`` puts the lowest planned pad
            ``module_height_m`` above the worktable top.
        module_height_m: see ``object_z_world``.
        tool_park_height_m: the tool waits this far above the object origin when not in use.
    """

    sensor_pos_world: Any = (0.0, 0.0, 0.02)
    sensor_quat_world: Any = (1.0, 0.0, 0.0, 0.0)
    worktable_top_z_m: float = 0.08
    worktable_size_m: Any = (0.40, 0.40, 0.02)
    fixture_mass_kg: float = 2.0
    object_xy_world: Any = (0.13, 0.0)
    object_yaw_rad: float = 0.0
    object_z_world: Optional[float] = None
    module_height_m: float = 0.08
    tool_park_height_m: float = 0.3

    def __post_init__(self):
        self.sensor_pos_world = _vec("geometry.sensor_pos_world", self.sensor_pos_world)
        self.sensor_quat_world = _unit_quat("geometry.sensor_quat_world", self.sensor_quat_world)
        self.worktable_top_z_m = _num("geometry.worktable_top_z_m", self.worktable_top_z_m)
        self.worktable_size_m = _vec("geometry.worktable_size_m", self.worktable_size_m)
        if np.any(self.worktable_size_m <= 0):
            raise TwinSpecError("geometry.worktable_size_m", self.worktable_size_m.tolist(), "must be > 0")
        self.fixture_mass_kg = _num("geometry.fixture_mass_kg", self.fixture_mass_kg, positive=True)
        self.object_xy_world = _vec("geometry.object_xy_world", self.object_xy_world, 2)
        self.object_yaw_rad = _num("geometry.object_yaw_rad", self.object_yaw_rad)
        if self.object_z_world is not None:
            self.object_z_world = _num("geometry.object_z_world", self.object_z_world)
        self.module_height_m = _num("geometry.module_height_m", self.module_height_m, positive=True)
        self.tool_park_height_m = _num("geometry.tool_park_height_m", self.tool_park_height_m, positive=True)
        if self.worktable_top_z_m - self.worktable_size_m[2] < self.sensor_pos_world[2] - 1e-9:
            raise TwinSpecError("geometry.worktable_top_z_m", self.worktable_top_z_m,
                                f"the worktable plate (thickness {self.worktable_size_m[2]} m) must sit above "
                                f"the sensor at z = {self.sensor_pos_world[2]} m")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: Optional[str] = None) -> "CellGeometry":
        """Build from a mapping with the field names above (e.g. a section of cell_geometry.yaml)."""
        if not isinstance(data, Mapping):
            raise TwinSpecError("geometry", data, "expected a mapping", source)
        names = {f.name for f in dataclasses.fields(cls)}
        for k, v in data.items():
            if k not in names:
                raise TwinSpecError(f"geometry.{k}", v, f"unknown key (known: {sorted(names)})", source)
        try:
            return cls(**dict(data))
        except TwinSpecError as exc:
            if source and exc.source is None:
                raise TwinSpecError(exc.field, exc.value, exc.reason, source) from None
            raise

    def object_quat_world(self) -> np.ndarray:
        """(4,) w, x, y, z of the object frame (yaw about world z)."""
        h = 0.5 * self.object_yaw_rad
        return np.array([math.cos(h), 0.0, 0.0, math.sin(h)])


def _as_list(hands: Iterable[HandSpec]) -> List[HandSpec]:
    out = list(hands)
    if not out:
        raise TwinSpecError("hands", out, "at least one hand is needed")
    ids = [h.id for h in out]
    if len(set(ids)) != len(ids):
        raise TwinSpecError("hands.id", ids, "hand ids must be distinct")
    for h in out:
        if not isinstance(h, HandSpec):
            raise TwinSpecError("hands", type(h).__name__, "expected HandSpec items")
    return out
