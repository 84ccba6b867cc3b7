"""Schema of a product folder's ``product.yaml`` (pydantic v2). The format is documented in the package
README, section "Product folders"; :mod:`.loader` turns validation errors into :class:`ProductError`
messages that name the file, the field and the value."""
from __future__ import annotations

from typing import Annotated, Any, Dict, List, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = Annotated[List[FiniteFloat], Field(min_length=3, max_length=3)]  # [x, y, z]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ModelSpec(_Strict):
    """One balloon-hand model: suction coverage radius, physical collision radius, maximum suction
    force and torsional resistance limit (paper Table tab:sgb_models)."""

    name: str = Field(min_length=1)
    r_suc_m: float = Field(gt=0, lt=1, allow_inf_nan=False)
    r_phy_m: float = Field(gt=0, lt=1, allow_inf_nan=False)
    f_suc_n: float = Field(gt=0, allow_inf_nan=False)
    t_suc_nm: float = Field(gt=0, allow_inf_nan=False)

    @model_validator(mode="after")
    def _radii(self):
        if self.r_phy_m < self.r_suc_m:
            raise ValueError(f"r_phy_m ({self.r_phy_m}) must not be smaller than r_suc_m ({self.r_suc_m})")
        return self


DEFAULT_MODELS: List[Dict[str, Any]] = [
    {"name": "SGB10", "r_suc_m": 0.0050, "r_phy_m": 0.0150, "f_suc_n": 7.5, "t_suc_nm": 0.06},
    {"name": "SGB20", "r_suc_m": 0.0100, "r_phy_m": 0.0215, "f_suc_n": 23.0, "t_suc_nm": 0.11},
    {"name": "SGB30", "r_suc_m": 0.0150, "r_phy_m": 0.0330, "f_suc_n": 57.0, "t_suc_nm": 0.17},
    {"name": "SGB40", "r_suc_m": 0.0200, "r_phy_m": 0.0375, "f_suc_n": 85.0, "t_suc_nm": 0.23},
]


class _Op(_Strict):
    name: str = Field(min_length=1)
    force_n: Vec3
    torque_nm: FiniteFloat = 0.0


class ScrewRemoval(_Op):
    """Screw removal at ``point_m``: task force ``force_n`` (e.g. [0, 0, -18]: the bit pushes down)
    and direct torque ``torque_nm`` about +z."""

    type: Literal["screw_removal"]
    point_m: Vec3


class ScrewTightening(_Op):
    """Screw tightening at ``point_m`` (e.g. torque_nm -0.5 about z with a press force)."""

    type: Literal["screw_tightening"]
    point_m: Vec3


class ComponentRemoval(_Op):
    """Component removal: the gripper pulls at ``grip_point_m`` with ``force_n`` (+z = up) and a
    direct torque ``torque_nm`` about z."""

    type: Literal["component_removal"]
    grip_point_m: Vec3
    component: str = ""


Operation = Annotated[Union[ScrewRemoval, ScrewTightening, ComponentRemoval], Field(discriminator="type")]


class StageSpec(_Strict):
    """One disassembly stage: mesh file (relative to the product folder), mass, CoG, operations."""

    name: str = Field(min_length=1)
    mesh: str = Field(min_length=1)
    mass_kg: float = Field(gt=0, allow_inf_nan=False)
    cog_m: Vec3
    operations: List[Operation] = Field(default_factory=list)

    @field_validator("mesh")
    @classmethod
    def _mesh_ext(cls, v):
        if not v.lower().endswith((".stl", ".obj", ".ply")):
            raise ValueError("mesh must be an .stl, .obj or .ply file")
        return v


class ProductSpec(_Strict):
    """A whole ``product.yaml``."""

    format_version: Literal[1]
    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    units: Literal["SI"]
    models: List[ModelSpec] = Field(default_factory=lambda: [ModelSpec(**m) for m in DEFAULT_MODELS], min_length=1)
    evaluator: Dict[str, Any] = Field(default_factory=dict)
    stages: List[StageSpec] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique(self):
        for what, names in (("models", [m.name for m in self.models]), ("stages", [s.name for s in self.stages])):
            seen = set()
            for i, n in enumerate(names):
                if n in seen:
                    raise ValueError(f"{what}[{i}].name {n!r} is used twice")
                seen.add(n)
        return self

    @field_validator("evaluator", mode="before")
    @classmethod
    def _none_is_empty(cls, v):
        return {} if v is None else v
