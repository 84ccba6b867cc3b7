"""The planner configuration: every constant the paper leaves open, loaded from ``config/planner.yaml``.

The YAML file is the single source of the values; the pydantic models only declare types and
ranges (no defaults), so a value cannot hide in code. :func:`load_config` is the one place where
the file, a product's ``evaluator:`` block and overrides are merged (:mod:`.loading`); the result,
a frozen :class:`PlannerConfig`, is handed to the evaluator and the search as it is.

Modules: :mod:`.schema` (the evaluator's sections and the root model), :mod:`.search` (the
``search:`` section), :mod:`.loading` (file lookup, layers, merge, validation).

Example:
    >>> from fixture_planner_node.config import load_config
    >>> cfg = load_config()
    >>> cfg.surface.d_map_m
    0.001
    >>> cfg.objective.weights("J4").w_c
    0.8
    >>> cfg.search.bo.alpha_acq
    0.7
"""
from ..errors import ConfigError
from .loading import (CONFIG_ENV, PACKAGE, ConfigLayer, build_config, config_from_dict, default_config_path,
                      file_layer, load_config, load_config_dict, merge_overrides, product_layer)
from .schema import (GeometryConfig, ObjectiveConfig, ObjectiveWeights, PhysicsConfig, PlannerConfig, QualityConfig,
                     SurfaceConfig, ViolationWeights)
from .search import BOConfig, DDPMConfig, DiagnosisConfig, GPConfig, SearchConfig, StatisticsConfig

__all__ = [
    "CONFIG_ENV", "PACKAGE", "BOConfig", "ConfigError", "ConfigLayer", "DDPMConfig", "DiagnosisConfig", "GPConfig",
    "GeometryConfig", "ObjectiveConfig", "ObjectiveWeights", "PhysicsConfig", "PlannerConfig", "QualityConfig",
    "SearchConfig", "StatisticsConfig", "SurfaceConfig", "ViolationWeights", "build_config", "config_from_dict",
    "default_config_path", "file_layer", "load_config", "load_config_dict", "merge_overrides", "product_layer",
]
