"""The ``repair:`` section of ``config/planner.yaml``: types and ranges (the values live in the YAML).

The section is one of the configuration's extra sections (:attr:`PlannerConfig.extra_sections`),
validated here when a repair runs, so that the evaluator and the search never depend on it. Errors
name the configuration's files (the layers it was built from), the key and the value.
"""
from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..config import PlannerConfig
from ..errors import ConfigError, format_validation_error


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RepairCosts(_Section):
    height_per_hand: float = Field(ge=0)
    move_per_hand: float = Field(ge=0)
    model_per_hand: float = Field(ge=0)


class WeakHands(_Section):
    suction_factor: float = Field(ge=0, le=1)
    torsion_factor: float = Field(ge=0, le=1)


class RepairConfig(_Section):
    min_stage_quality: float = Field(ge=0, le=1)
    costs: RepairCosts
    max_cost: float = Field(gt=0)
    max_moved_hands: int = Field(ge=0, le=3)
    retract_drop_m: float = Field(gt=0, le=0.5)
    weak_hands: WeakHands
    propagate: Literal["discrepancy", "file"]
    move_two_pitch_m: float = Field(gt=0)
    refine_radius_m: float = Field(ge=0)
    refine_top: int = Field(ge=0)
    batch: int = Field(ge=1)
    max_candidates: int = Field(ge=1)


def repair_config(config: PlannerConfig) -> RepairConfig:
    """The validated ``repair:`` section of ``config``.

    Raises:
        ConfigError: the section is missing or a value is out of range (file, key, value).
    """
    where = ", ".join(config.layer_sources) or "the planner configuration"
    raw = config.extra_sections.get("repair")
    if raw is None:
        raise ConfigError(f"{where}: repair: section missing (see the packaged config/planner.yaml)")
    try:
        return RepairConfig.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(f"{where}: repair", exc)) from None
