"""Types and ranges of the evaluator's sections (``surface``, ``geometry``, ``physics``, ``quality``,
``objective``) and the root :class:`PlannerConfig` (which also holds the typed ``search:`` section of
:mod:`.search`).

The YAML file is the single source of the values; the pydantic models below only declare types and
ranges (no defaults), so a value cannot hide in code. Build a configuration with
:func:`fixture_planner_node.config.load_config`, never by validating a dict here.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, List, Tuple, Union

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, field_validator, model_validator

from ..errors import ConfigError
from .search import SearchConfig


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SurfaceConfig(_Section):
    grid_pitch_m: float = Field(gt=0)
    grid_pad_m: float = Field(ge=0)
    r_xy_m: float = Field(gt=0)
    z_th_m: float = Field(gt=0)
    rho_radius_m: float = Field(gt=0)
    rho_height_tol_m: float = Field(gt=0)
    rho_cov: float = Field(ge=0, le=1)
    d_map_m: float = Field(gt=0)
    cov_min: float = Field(ge=0, le=1)
    cov_perimeter_samples: int = Field(ge=4)
    cov_height_tol_m: float = Field(gt=0)


class GeometryConfig(_Section):
    d_gap_m: float = Field(ge=0)
    min_active_hands: int = Field(ge=1, le=3)
    min_active_hands_stage0: int = Field(ge=1, le=3)
    d_edge_min_m: float = Field(ge=0)


class PhysicsConfig(_Section):
    g0_m_s2: float = Field(gt=0)
    gravity_direction: Tuple[float, float, float]
    alpha_sf: float = Field(gt=0)
    tip_margin_min_m: float = Field(ge=0)
    cog_uncertainty_offsets_m: List[Tuple[float, float, float]]
    det_tol_m2: float = Field(gt=0)
    #: slip as a capacity check of every load case (shear <= sum mu_s (f_i + F_suc/alpha_sf));
    #: off (default): J is the paper's
    slip: bool = False

    @field_validator("gravity_direction")
    @classmethod
    def _unit(cls, v):
        n = sum(c * c for c in v) ** 0.5
        if abs(n - 1.0) > 1e-6:
            raise ValueError(f"must be a unit vector (norm {n:.6g})")
        return v


class QualityConfig(_Section):
    lambda_force: float = Field(ge=0, le=1)
    lambda_red: float = Field(ge=0, le=1)
    lambda_margin: float = Field(ge=0, le=1)
    lambda_area: float = Field(ge=0, le=1)
    area_ref_fraction: float = Field(gt=0)
    eps_stab: float = Field(ge=0, le=1)
    gamma_stab: float = Field(gt=0)
    eta_q: float = Field(gt=0)
    d_norm_m: float = Field(gt=0)


class ViolationWeights(_Section):
    geometry: float = Field(ge=0)
    stability: float = Field(ge=0)
    operation: float = Field(ge=0)
    margin: float = Field(ge=0)


@dataclass(frozen=True)
class ObjectiveWeights:
    """One weight triplet of Table ``tab:jk_preset_results`` and its complements.

    ``w_c`` weighs C_k in J_k, ``w_mean_c`` the mean stage feasibility in C_k, ``w_worst_q`` the worst
    feasible-stage quality in Q_rob; the other weights are ``1 - ...`` of these.
    """

    name: str
    w_c: float
    w_mean_c: float
    w_worst_q: float

    @property
    def w_q(self) -> float:
        return 1.0 - self.w_c

    @property
    def w_min_c(self) -> float:
        return 1.0 - self.w_mean_c

    @property
    def w_mean_q(self) -> float:
        return 1.0 - self.w_worst_q


class ObjectiveConfig(_Section):
    beta: float = Field(gt=0)
    gamma_q: float = Field(gt=0)
    violation_weights: ViolationWeights
    stability_norm_m: float = Field(gt=0)
    default_weights: str
    presets: Dict[str, Tuple[float, float, float]]

    @field_validator("presets")
    @classmethod
    def _in_unit(cls, v):
        for name, trip in v.items():
            for x in trip:
                if not 0.0 <= x <= 1.0:
                    raise ValueError(f"preset {name}: weights must lie in [0, 1], got {list(trip)}")
        return v

    @model_validator(mode="after")
    def _default_known(self):
        if self.default_weights not in self.presets:
            raise ValueError(f"default_weights {self.default_weights!r} is not one of the presets {sorted(self.presets)}")
        return self

    def weights(self, spec: Union[None, str, Tuple[float, float, float], ObjectiveWeights] = None) -> ObjectiveWeights:
        """Resolve a weight selection: ``None`` (the default preset), a preset name (``"J4"``), an
        explicit ``(w_C, w_mean_C, w_worst_Q)`` triplet, or an :class:`ObjectiveWeights`."""
        if isinstance(spec, ObjectiveWeights):
            return spec
        if spec is None:
            spec = self.default_weights
        if isinstance(spec, str):
            key = spec.strip().upper()
            if key not in self.presets:
                raise ConfigError(f"unknown objective weights {spec!r}: choose one of {', '.join(self.presets)}")
            return ObjectiveWeights(key, *self.presets[key])
        trip = tuple(float(x) for x in spec)
        if len(trip) != 3 or not all(0.0 <= x <= 1.0 for x in trip):
            raise ConfigError(f"objective weights must be a preset name or 3 numbers in [0, 1], got {spec!r}")
        return ObjectiveWeights("custom", *trip)


class PlannerConfig(BaseModel):
    """The whole configuration: the evaluator's sections and the search's. Unknown top-level sections
    are kept as raw dicts in :attr:`extra_sections` so that other parts of the planner can add their
    own blocks to the file."""

    model_config = ConfigDict(extra="allow", frozen=True)

    surface: SurfaceConfig
    geometry: GeometryConfig
    physics: PhysicsConfig
    quality: QualityConfig
    objective: ObjectiveConfig
    search: SearchConfig
    _layer_sources: Tuple[str, ...] = PrivateAttr(default=())

    @property
    def layer_sources(self) -> Tuple[str, ...]:
        """The sources of the layers it was built from, in merge order (see :func:`load_config`)."""
        return self._layer_sources

    @property
    def extra_sections(self) -> Dict[str, Any]:
        return dict(self.model_extra or {})

    def as_dict(self) -> Dict[str, Any]:
        return self.model_dump(mode="python")
