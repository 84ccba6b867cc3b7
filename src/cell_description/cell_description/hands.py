"""The balloon-hand catalogue: the SGB models' datasheet values, written once (``data/hands.yaml``).

Products refer to the catalogue by model name (a ``product.yaml`` without ``models:`` takes every
model, in catalogue order; a product may still list its own rows or add models); the twin takes the
same rows and adds its assumed compliance (``cell_twin/data/twin.yaml``). Values are SI: radii in
m, force in N, torque in N*m.

Example:
    >>> from cell_description.hands import hand_catalogue
    >>> cat = hand_catalogue()
    >>> cat.names
    ('SGB10', 'SGB20', 'SGB30', 'SGB40')
    >>> cat["SGB30"].f_suc_n
    57.0
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional, Tuple, Union

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .errors import HandCatalogueError, format_validation_error

#: The packaged catalogue.
CATALOGUE_FILE = Path(__file__).resolve().parent / "data" / "hands.yaml"

#: Pad <-> product Coulomb friction of a model whose row has no ``mu_s`` (an ASSUMPTION, not a
#: datasheet value: the twin's ``hand_defaults.friction`` in ``cell_twin/data/twin.yaml``).
DEFAULT_FRICTION = 0.2

#: The optional compliance fields of a row, in the order :attr:`HandModel.compliance` gives them.
COMPLIANCE_FIELDS = ("axial_stiffness_n_per_m", "lateral_stiffness_n_per_m", "bending_stiffness_nm_per_rad",
                     "torsional_stiffness_nm_per_rad")


class HandModel(BaseModel):
    """One balloon-hand model: suction coverage radius ``r_suc_m``, physical collision radius
    ``r_phy_m`` (not smaller than ``r_suc_m``), maximum suction force ``f_suc_n`` and torsional
    resistance limit ``t_suc_nm`` (paper Table tab:sgb_models)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(min_length=1)
    r_suc_m: float = Field(gt=0, lt=1, allow_inf_nan=False)
    r_phy_m: float = Field(gt=0, lt=1, allow_inf_nan=False)
    f_suc_n: float = Field(gt=0, allow_inf_nan=False)
    t_suc_nm: float = Field(gt=0, allow_inf_nan=False)
    #: optional: pad <-> product Coulomb friction (assumed; :data:`DEFAULT_FRICTION` when absent).
    #: The shear a hand carries before it slips is ``mu_s (f_i + F_suc / alpha_sf)``.
    mu_s: Optional[float] = Field(default=None, gt=0, le=2, allow_inf_nan=False)
    #: optional, ASSUMED: the compliance of balloon + height module (axial and lateral [N/m],
    #: bending and torsional [N*m/rad]). The twin's pad joints use it; the planner's
    #: directional limits use it to turn a rotation about the TCP into the wrench the hands feel.
    axial_stiffness_n_per_m: Optional[float] = Field(default=None, gt=0, allow_inf_nan=False)
    lateral_stiffness_n_per_m: Optional[float] = Field(default=None, gt=0, allow_inf_nan=False)
    bending_stiffness_nm_per_rad: Optional[float] = Field(default=None, gt=0, allow_inf_nan=False)
    torsional_stiffness_nm_per_rad: Optional[float] = Field(default=None, gt=0, allow_inf_nan=False)

    @property
    def friction(self) -> float:
        """``mu_s``, or :data:`DEFAULT_FRICTION` where the row does not give one."""
        return DEFAULT_FRICTION if self.mu_s is None else float(self.mu_s)

    @model_validator(mode="after")
    def _radii(self):
        if self.r_phy_m < self.r_suc_m:
            raise ValueError(f"r_phy_m ({self.r_phy_m}) must not be smaller than r_suc_m ({self.r_suc_m})")
        return self

    @property
    def compliance(self) -> Optional[Tuple[float, float, float, float]]:
        """``(axial, lateral, bending, torsional)`` stiffness, or ``None`` unless the row gives all four."""
        k = tuple(getattr(self, f) for f in COMPLIANCE_FIELDS)
        return None if any(v is None for v in k) else tuple(float(v) for v in k)

    def values(self) -> Dict[str, float]:
        """``{r_suc_m, r_phy_m, f_suc_n, t_suc_nm}`` and the compliance fields the row gives (the
        row without its name and friction)."""
        out = {"r_suc_m": self.r_suc_m, "r_phy_m": self.r_phy_m, "f_suc_n": self.f_suc_n,
               "t_suc_nm": self.t_suc_nm}
        out.update({f: getattr(self, f) for f in COMPLIANCE_FIELDS if getattr(self, f) is not None})
        return out


class _CatalogueFile(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    models: List[HandModel] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique(self):
        seen = set()
        for i, m in enumerate(self.models):
            if m.name in seen:
                raise ValueError(f"models[{i}].name {m.name!r} is used twice")
            seen.add(m.name)
        return self


@dataclass(frozen=True)
class HandCatalogue:
    """The catalogue's models in file order; look one up with ``catalogue["SGB30"]``."""

    models: Tuple[HandModel, ...]
    source: str

    @property
    def names(self) -> Tuple[str, ...]:
        return tuple(m.name for m in self.models)

    def __len__(self) -> int:
        return len(self.models)

    def __iter__(self) -> Iterator[HandModel]:
        return iter(self.models)

    def __contains__(self, name: object) -> bool:
        return any(m.name == name for m in self.models)

    def __getitem__(self, name: str) -> HandModel:
        for m in self.models:
            if m.name == name:
                return m
        raise HandCatalogueError(f"{self.source}: unknown balloon-hand model {name!r} "
                                 f"(the catalogue has {', '.join(self.names)})")

    def rows(self) -> List[Dict[str, Any]]:
        """The models as plain mappings (``name``, the four values, and ``mu_s`` and the
        stiffnesses where given), in catalogue order."""
        return [m.model_dump(exclude_none=True) for m in self.models]

    def friction(self, name: str) -> float:
        """The friction of model ``name``; :data:`DEFAULT_FRICTION` for a model not in the
        catalogue (a product's own row) or a row without ``mu_s``."""
        return self[name].friction if name in self else DEFAULT_FRICTION

    def compliance(self, name: str) -> Optional[Tuple[float, float, float, float]]:
        """:attr:`HandModel.compliance` of model ``name``; ``None`` for a model not in the
        catalogue or a row without all four stiffnesses."""
        return self[name].compliance if name in self else None


def load_hand_catalogue(path: Union[None, str, Path] = None) -> HandCatalogue:
    """Read and validate a catalogue file (default: the packaged ``data/hands.yaml``).

    Raises:
        HandCatalogueError: naming the file, the field (``models.1.r_phy_m``) and the value.
    """
    path = Path(path) if path else CATALOGUE_FILE
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise HandCatalogueError(f"{path}: cannot read the hand catalogue ({exc})") from None
    except yaml.YAMLError as exc:
        raise HandCatalogueError(f"{path}: not valid YAML: {exc}") from None
    try:
        parsed = _CatalogueFile.model_validate(data)
    except ValidationError as exc:
        raise HandCatalogueError(format_validation_error(str(path), exc)) from None
    return HandCatalogue(tuple(parsed.models), str(path))


_PACKAGED: Optional[HandCatalogue] = None


def hand_catalogue() -> HandCatalogue:
    """The packaged catalogue (read once; it is part of the installed package, not a user file)."""
    global _PACKAGED
    if _PACKAGED is None:
        _PACKAGED = load_hand_catalogue()
    return _PACKAGED
