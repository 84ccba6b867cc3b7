"""The ``search:`` section of ``config/planner.yaml``: types and ranges only (values live in the YAML).

It is part of the one validated :class:`~fixture_planner_node.config.PlannerConfig` (``cfg.search``).

Example:
    >>> from fixture_planner_node.config import load_config
    >>> load_config().search.bo.alpha_acq
    0.7
"""
from __future__ import annotations

from typing import Literal, Tuple

from pydantic import BaseModel, ConfigDict, Field, model_validator


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _ordered(pair: Tuple[float, float], name: str) -> None:
    if not 0 < pair[0] <= pair[1]:
        raise ValueError(f"{name} must be 0 < low <= high, got {list(pair)}")


class DDPMConfig(_Section):
    rounds: int = Field(ge=1, le=20)
    random_samples: int = Field(ge=16)
    samples_per_round: int = Field(ge=8)
    train_top: int = Field(ge=8)
    diffusion_steps: int = Field(ge=2, le=2000)
    beta_start: float = Field(gt=0, lt=1)
    beta_end: float = Field(gt=0, lt=1)
    hidden: int = Field(ge=4, le=4096)
    layers: int = Field(ge=1, le=16)
    time_embedding: int = Field(ge=2, le=1024)
    lr: float = Field(gt=0)
    batch_size: int = Field(ge=1)
    train_steps_first: int = Field(ge=0)
    train_steps_refine: int = Field(ge=0)
    lambda_j: float = Field(ge=0)
    w_eps: Tuple[float, float]
    w_j: Tuple[float, float]
    guidance_scale: float = Field(ge=0)
    guidance_rounds_from: int = Field(ge=0)
    clip: float = Field(gt=0)
    assign_max_combos: int = Field(ge=1)

    @model_validator(mode="after")
    def _check(self):
        if self.beta_end < self.beta_start:
            raise ValueError(f"beta_end ({self.beta_end}) must be >= beta_start ({self.beta_start})")
        if self.time_embedding % 2:
            raise ValueError(f"time_embedding must be even, got {self.time_embedding}")
        return self


class BOConfig(_Section):
    alpha_acq: float = Field(ge=0, le=1)
    ei_xi: float = Field(ge=0)
    gate_floor: float = Field(ge=0, le=1)
    explore_prob: float = Field(ge=0, le=1)
    explore_top: int = Field(ge=1)
    explore_top_prob: float = Field(ge=0, le=1)
    pool_size: int = Field(ge=8)
    pool_fresh_fraction: float = Field(ge=0, le=1)
    pool_refill_every: int = Field(ge=1)
    pool_refill: int = Field(ge=0)
    parents_top: int = Field(ge=1)
    perturb_sigma_m: Tuple[float, ...] = Field(min_length=1)
    perturb_one_hand_prob: float = Field(ge=0, le=1)
    model_change_prob: float = Field(ge=0, le=1)


class GPConfig(_Section):
    tau_m_m: float = Field(gt=0)
    refit_every: int = Field(ge=1)
    fit_max_points: int = Field(ge=4)
    length_p_bounds: Tuple[float, float]
    length_d_bounds: Tuple[float, float]
    signal_var_bounds: Tuple[float, float]
    noise_var_bounds: Tuple[float, float]
    init: Tuple[float, float, float, float]
    max_fit_iterations: int = Field(ge=0)
    jitter: float = Field(ge=0)
    context_records: int = Field(ge=0)
    prior_mean: Literal["random_records", "training_mean"]

    @model_validator(mode="after")
    def _check(self):
        bounds = (self.length_p_bounds, self.length_d_bounds, self.signal_var_bounds, self.noise_var_bounds)
        for name, b in zip(("length_p_bounds", "length_d_bounds", "signal_var_bounds", "noise_var_bounds"), bounds):
            _ordered(b, name)
        for name, v, b in zip(("L_p", "L_d", "signal variance", "noise variance"), self.init, bounds):
            if not b[0] <= v <= b[1]:
                raise ValueError(f"init {name} = {v} lies outside its bounds {list(b)}")
        return self


class StatisticsConfig(_Section):
    trim_fraction: float = Field(ge=0, lt=0.5)
    top_n: int = Field(ge=1)


class DiagnosisConfig(_Section):
    top_reports: int = Field(ge=1)


class EvolveConfig(_Section):
    """The ``evolve`` method (:mod:`fixture_planner_node.search.loop.evolve`)."""

    evaluations: int = Field(ge=100)
    screen_fraction: float = Field(gt=0, lt=1)
    screen_max_fraction: float = Field(gt=0, lt=1)
    screen_min_feasible: int = Field(ge=0)
    cycle_fraction: float = Field(gt=0, le=1)
    polish_fraction: float = Field(gt=0, le=1)
    expand_fraction: float = Field(ge=0, lt=1)
    expand_best: int = Field(ge=0)
    batch: int = Field(ge=16)
    instances: int = Field(ge=1, le=256)
    popsize: int = Field(ge=4, le=512)
    sigma0: float = Field(gt=0, le=1)
    stall_generations: int = Field(ge=1)
    polish_parents: int = Field(ge=1)
    polish_radius_m: float = Field(gt=0)
    polish_pair_radius_m: float = Field(ge=0)

    @model_validator(mode="after")
    def _check(self):
        if self.screen_max_fraction < self.screen_fraction:
            raise ValueError(f"screen_max_fraction must be >= screen_fraction, got {self.screen_max_fraction} "
                             f"< {self.screen_fraction}")
        if self.screen_max_fraction + self.expand_fraction >= 1:
            raise ValueError(f"screen_max_fraction + expand_fraction must be < 1 (the rest is the CMA-ES and "
                             f"polish cycles), got {self.screen_max_fraction} + {self.expand_fraction}")
        return self


class SearchConfig(_Section):
    method: Literal["evolve", "paper"]
    seeds: int = Field(ge=1)
    iterations: int = Field(ge=0)
    init: Literal["ddpm", "random"]
    canonical_hand_order: bool
    torch_threads: int = Field(ge=1)
    ddpm: DDPMConfig
    bo: BOConfig
    gp: GPConfig
    evolve: EvolveConfig
    statistics: StatisticsConfig
    diagnosis: DiagnosisConfig
