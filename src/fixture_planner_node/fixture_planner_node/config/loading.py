"""Building the one validated configuration: layers merged once, then validated once.

A configuration is built from ordered :class:`ConfigLayer` s, later layers overriding earlier ones
key by key (nested mappings merge, any other value replaces):

1. the configuration file: ``path``, else ``$FIXTURE_PLANNER_CONFIG``, else the packaged
   ``config/planner.yaml``. It is the defaults and must be complete (it replaces the packaged file,
   it is not merged over it);
2. the product's ``evaluator:`` block (``product.yaml``), when a product is given;
3. the caller's overrides (tests, benchmarks), when given.

:func:`build_config` merges the layers and validates the result once; every error line names the
layer that set the offending key (its file and, for a product, the ``evaluator.`` prefix), the key
path and the value: ``/x/product.yaml: evaluator.physics.alpha_sf: Input should be greater than 0
(got -1)``. :func:`load_config` is the entry point.
"""
from __future__ import annotations

import copy
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import yaml
from pydantic import ValidationError

from ..errors import ConfigError
from .schema import PlannerConfig

#: Environment variable that names a configuration file to use instead of the packaged one.
CONFIG_ENV = "FIXTURE_PLANNER_CONFIG"
PACKAGE = "fixture_planner_node"


@dataclass(frozen=True)
class ConfigLayer:
    """One source of configuration values.

    Args:
        source: what error messages name (a file path, or e.g. ``"overrides"``).
        data: nested mapping in the layout of ``config/planner.yaml``.
        key_prefix: where ``data`` sits inside ``source`` (``"evaluator"`` for a product file), so
            that messages give the key path as it is written there.
    """

    source: str
    data: Mapping[str, Any]
    key_prefix: str = ""


def _candidate_paths() -> List[Path]:
    here = Path(__file__).resolve()
    paths = [here.parents[2] / "config" / "planner.yaml"]  # source tree / editable install
    try:  # colcon / apt install: share/<pkg>/config
        from ament_index_python.packages import get_package_share_directory

        paths.append(Path(get_package_share_directory(PACKAGE)) / "config" / "planner.yaml")
    except Exception:  # noqa: BLE001 - ament index absent or package not registered
        pass
    paths.append(Path(sys.prefix) / "share" / PACKAGE / "config" / "planner.yaml")
    # install/<pkg>/lib/python3.x/site-packages/<pkg>/config/loading.py -> install/<pkg>/share/<pkg>/config
    for up in here.parents[:7]:
        paths.append(up / "share" / PACKAGE / "config" / "planner.yaml")
    return paths


def default_config_path() -> Path:
    """The configuration file used when none is given: ``$FIXTURE_PLANNER_CONFIG`` or the packaged
    ``config/planner.yaml``."""
    env = os.environ.get(CONFIG_ENV)
    if env:
        return Path(env)
    for p in _candidate_paths():
        if p.is_file():
            return p
    raise ConfigError("cannot find config/planner.yaml of fixture_planner_node; set " + CONFIG_ENV)


def merge_overrides(base: Dict[str, Any], overrides: Optional[Dict[str, Any]]) -> Dict[str, Any]:
    """Deep-merge ``overrides`` into a copy of ``base`` (dicts merge key by key, other values replace)."""
    out = copy.deepcopy(base)
    for k, v in (overrides or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge_overrides(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load_config_dict(path: Union[None, str, Path] = None) -> Dict[str, Any]:
    """Read the raw configuration mapping from ``path`` (default: :func:`default_config_path`).

    The file is read on every call (no cache: a configuration is built once, at the edge)."""
    p = Path(path) if path is not None else default_config_path()
    try:
        text = p.read_text()
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read configuration ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: the configuration must be a mapping")
    return data


def file_layer(path: Union[None, str, Path] = None) -> ConfigLayer:
    """The configuration file as the first layer (``path``, ``$FIXTURE_PLANNER_CONFIG`` or the packaged one)."""
    p = Path(path) if path is not None else default_config_path()
    return ConfigLayer(str(p), load_config_dict(p))


def product_layer(product) -> ConfigLayer:
    """A product's ``evaluator:`` block as a layer (``product.evaluator_overrides`` from ``product.source``)."""
    return ConfigLayer(str(product.source), dict(product.evaluator_overrides or {}), "evaluator")


def _merge_layer(dst: Dict[str, Any], src: Mapping[str, Any], path: Tuple, layer: ConfigLayer,
                 origin: Dict[Tuple, ConfigLayer]) -> None:
    for k, v in src.items():
        p = path + (k,)
        if isinstance(v, Mapping) and isinstance(dst.get(k), dict):
            _merge_layer(dst[k], v, p, layer, origin)
            continue
        dst[k] = copy.deepcopy(dict(v) if isinstance(v, Mapping) else v)
        for q in [q for q in origin if q[:len(p)] == p]:
            del origin[q]  # the value below p is now wholly this layer's
        origin[p] = layer


def _where(loc: Tuple, origin: Dict[Tuple, ConfigLayer], default: ConfigLayer) -> ConfigLayer:
    for n in range(len(loc), 0, -1):
        hit = origin.get(tuple(loc[:n]))
        if hit is not None:
            return hit
    return default


def _format(exc: ValidationError, origin: Dict[Tuple, ConfigLayer], default: ConfigLayer) -> str:
    lines = []
    for err in exc.errors():
        loc = tuple(err.get("loc", ()))
        layer = _where(loc, origin, default)
        key = ".".join(str(p) for p in ((layer.key_prefix,) if layer.key_prefix else ()) + loc) or "<root>"
        msg = err.get("msg", "invalid")
        if "input" in err and err.get("type") != "missing" and loc:
            value = repr(err["input"])
            if len(value) > 80:
                value = value[:77] + "..."
            lines.append(f"{layer.source}: {key}: {msg} (got {value})")
        else:
            lines.append(f"{layer.source}: {key}: {msg}")
    return "\n".join(lines)


def build_config(layers: Sequence[ConfigLayer]) -> PlannerConfig:
    """Merge ``layers`` in order and validate the result once.

    Raises:
        ConfigError: a layer is not a mapping, or a merged value is missing or invalid; one line per
            problem, naming the layer's source that set the key, the key path and the value.
    """
    layers = [la for la in layers if la is not None]
    if not layers:
        raise ConfigError("no configuration given")
    data: Dict[str, Any] = {}
    origin: Dict[Tuple, ConfigLayer] = {}
    for layer in layers:
        if not isinstance(layer.data, Mapping):
            where = f"{layer.source}: {layer.key_prefix}" if layer.key_prefix else layer.source
            raise ConfigError(f"{where}: the configuration must be a mapping, got {type(layer.data).__name__}")
        _merge_layer(data, layer.data, (), layer, origin)
    try:
        cfg = PlannerConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(_format(exc, origin, layers[0])) from None
    cfg._layer_sources = tuple(la.source for la in layers)
    return cfg


def load_config(path: Union[None, str, Path] = None, overrides: Optional[Dict[str, Any]] = None,
                product=None, overrides_source: str = "overrides") -> PlannerConfig:
    """The planner configuration: file, then the product's ``evaluator:`` block, then ``overrides``.

    This is the one place where configuration is merged; the evaluator and the search take the
    object it returns as it is.

    Args:
        path: a complete YAML file; default ``$FIXTURE_PLANNER_CONFIG`` or the packaged ``config/planner.yaml``.
        overrides: nested dict merged last (same layout), e.g. ``{"physics": {"alpha_sf": 3}}`` or
            ``{"search": {"bo": {"pool_size": 64}}}``.
        product: a loaded product whose ``evaluator:`` block is merged over the file.
        overrides_source: how error messages name ``overrides``.

    Returns:
        The validated, frozen :class:`PlannerConfig` (``cfg.search`` is the search configuration).

    Raises:
        ConfigError: the file is missing, not YAML, or a value is out of range (the message names
            the file, the key and the value).

    Example:
        >>> from fixture_planner_node.config import load_config
        >>> load_config(overrides={"physics": {"alpha_sf": 3.0}}).physics.alpha_sf
        3.0
    """
    layers = [file_layer(path)]
    if product is not None:
        layers.append(product_layer(product))
    if overrides:
        layers.append(ConfigLayer(overrides_source, overrides))
    return build_config(layers)


def config_from_dict(data: Dict[str, Any], source: str = "<config>") -> PlannerConfig:
    """Validate one complete configuration mapping; errors name ``source``, the key and the value."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: the configuration must be a mapping, got {type(data).__name__}")
    return build_config([ConfigLayer(source, data)])
