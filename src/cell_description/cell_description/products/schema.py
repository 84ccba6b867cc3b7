"""Schema of a product folder's ``product.yaml`` (pydantic v2). The format is documented in the package
README, section "Product folders"; :mod:`.loader` turns validation errors into :class:`ProductError`
messages that name the file, the field and the value.

``models:`` is optional: left out, the product uses the whole hand catalogue
(:mod:`cell_description.hands`, in catalogue order). Each entry is either a catalogue model's name
(``SGB30``) or a full row ``{name, r_suc_m, r_phy_m, f_suc_n, t_suc_nm}`` (a product's own or
overriding values, as before the catalogue existed)."""
from __future__ import annotations

from typing import Annotated, Any, Dict, List, Literal, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..hands import HandModel, hand_catalogue
from ..vocabulary import COMPONENT_REMOVAL, SCREW_REMOVAL, SCREW_TIGHTENING

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = Annotated[List[FiniteFloat], Field(min_length=3, max_length=3)]  # [x, y, z]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


#: One balloon-hand model row (the catalogue's own row type).
ModelSpec = HandModel


def _catalogue_rows() -> List[ModelSpec]:
    return list(hand_catalogue().models)


class _Op(_Strict):
    name: str = Field(min_length=1)
    force_n: Vec3
    torque_nm: FiniteFloat = 0.0


class ScrewRemoval(_Op):
    """Screw removal at ``point_m``: task force ``force_n`` (e.g. [0, 0, -18]: the bit pushes down)
    and direct torque ``torque_nm`` about +z."""

    type: Literal[SCREW_REMOVAL]
    point_m: Vec3


class ScrewTightening(_Op):
    """Screw tightening at ``point_m`` (e.g. torque_nm -0.5 about z with a press force)."""

    type: Literal[SCREW_TIGHTENING]
    point_m: Vec3


class ComponentRemoval(_Op):
    """Component removal: the gripper pulls at ``grip_point_m`` with ``force_n`` (+z = up) and a
    direct torque ``torque_nm`` about z."""

    type: Literal[COMPONENT_REMOVAL]
    grip_point_m: Vec3
    component: str = ""


Operation = Annotated[Union[ScrewRemoval, ScrewTightening, ComponentRemoval], Field(discriminator="type")]


class StageSpec(_Strict):
    """One disassembly stage: mesh file (relative to the product folder), mass, CoG, operations."""

    name: str = Field(min_length=1)
    mesh: str = Field(min_length=1)
    mass_kg: Optional[float] = Field(default=None, gt=0, allow_inf_nan=False)
    #: instead of ``mass_kg``: a uniform density [kg/m^3] of the closed stage mesh (mass = density x volume)
    density_kg_m3: Optional[float] = Field(default=None, gt=0, allow_inf_nan=False)
    #: left out: the centroid of the closed stage mesh (uniform density), reported as computed
    cog_m: Optional[Vec3] = None
    operations: List[Operation] = Field(default_factory=list)

    @model_validator(mode="after")
    def _one_mass(self):
        if (self.mass_kg is None) == (self.density_kg_m3 is None):
            raise ValueError("give exactly one of mass_kg (the stage's total mass) and density_kg_m3 "
                             f"(computed from the closed mesh), got mass_kg={self.mass_kg}, "
                             f"density_kg_m3={self.density_kg_m3}")
        return self

    @field_validator("mesh")
    @classmethod
    def _mesh_ext(cls, v):
        if not v.lower().endswith((".stl", ".obj", ".ply", ".step", ".stp")):
            raise ValueError("mesh must be an .stl, .obj, .ply or .step/.stp file")
        return v


class SurfaceSpec(_Strict):
    """Optional ``surface:`` block: what this product's surface does in contact, an ASSUMPTION with
    its ``source`` (not a datasheet value).

    ``friction``: pad <-> product Coulomb friction; replaces every hand model's ``mu_s`` (friction
    belongs to the pair, and what changes between products is the product's surface), in the
    planner's slip check and in the twin's pads. ``grip_twist_torque_nm`` (optional): the moment
    about the gripper's axis at which its fingers turn on this product (the twin's
    ``grip.twist_torque_nm``, which applies where this is left out)."""

    # strict: a quoted "0.3" or a boolean is a mistake in the file, not a number
    friction: float = Field(gt=0, le=2, allow_inf_nan=False, strict=True)
    grip_twist_torque_nm: Optional[float] = Field(default=None, gt=0, allow_inf_nan=False, strict=True)
    source: str = Field(min_length=1)

    @field_validator("source")
    @classmethod
    def _source_text(cls, v):
        if not v.strip():
            raise ValueError("source must say where the value comes from (a measurement, a fit, a handbook)")
        return v


class ProductSpec(_Strict):
    """A whole ``product.yaml``."""

    format_version: Literal[1]
    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    units: Literal["SI"]
    models: List[ModelSpec] = Field(default_factory=_catalogue_rows, min_length=1)
    evaluator: Dict[str, Any] = Field(default_factory=dict)
    #: left out: each hand model's catalogue ``mu_s`` and the twin's grip defaults
    surface: Optional[SurfaceSpec] = None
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

    @field_validator("models", mode="before")
    @classmethod
    def _catalogue_names(cls, v):
        """A model given by name is the catalogue's row of that name."""
        if not isinstance(v, list):
            return v
        catalogue = hand_catalogue()
        out = []
        for item in v:
            if isinstance(item, str):
                if item not in catalogue:
                    raise ValueError(f"{item!r} is not a model of the hand catalogue "
                                     f"({', '.join(catalogue.names)}); give its full row instead")
                item = catalogue[item]
            out.append(item)
        return out

    @field_validator("evaluator", mode="before")
    @classmethod
    def _none_is_empty(cls, v):
        return {} if v is None else v
