"""The ``plan-batch`` catalogue: a YAML file listing what to plan, read and validated at once.

Format (documented field by field in the planner README, example in ``examples/``)::

    format_version: 1
    defaults:                  # optional; any entry may set these too (the entry wins)
      config: null             # planner configuration YAML, relative to this file (default: packaged)
      seed: 0                  # random seed of each plan
      time_budget_s: 60        # wall-time budget of each plan [s]
      init: ddpm               # ddpm | random
      seeds: 500               # BO seeds
      iterations: 1000         # BO iterations
      weights: J4              # objective preset
      method: null             # plan(method=) where the planner has it (default: its default)
      search: {}               # nested overrides of the configuration's search: section
    entries:
      - product: screwdriver   # built-in name, or a product folder/file relative to this file
        name: screwdriver      # optional label (default: the product's folder or name); unique
        scenarios:             # optional list of mass/CoG variants (default: nominal only)
          - {name: heavy, mass_scale: 1.2, cog_offset_m: [0.005, 0, 0]}
        sweep:                 # optional: every mass_scale x every cog_offset_m
          mass_scale: [0.9, 1.1]
          cog_offset_m: [[0, 0, 0], [0.005, 0, 0]]

Everything that can be checked without loading a product is checked here. The error names the
file, the field (``entries.1.scenarios.0.mass_scale``) and the value. A product that does not
exist or does not load is not a catalogue error: its row in the summary table says why.

Example:
    >>> cat = load_catalogue("src/fixture_planner_node/examples/robustness_sweep.yaml")  # doctest: +SKIP
    >>> [j.label for j in cat.jobs]                                                      # doctest: +SKIP
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Dict, List, Literal, Optional, Tuple, Union

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..config import ConfigLayer, build_config, file_layer, merge_overrides
from ..errors import CatalogueError, ConfigError, FixturePlannerError, format_validation_error
from .job import Job, plan_keywords
from .scenarios import Scenario, sweep

#: a CoG offset above this is almost surely millimetres written as metres
MAX_COG_OFFSET_M = 0.5

Finite = Annotated[float, Field(allow_inf_nan=False)]
Scale = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Vec3 = Annotated[List[Finite], Field(min_length=3, max_length=3)]
Name = Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z0-9_.+-]+$")]


class _Strict(BaseModel):
    # strict: YAML's "1.2" is not a number and true is not a seed
    model_config = ConfigDict(extra="forbid", strict=True)


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _check_offsets(v):
    vecs = v if v and isinstance(v[0], list) else [v]
    for d in vecs:
        if max(abs(x) for x in d) > MAX_COG_OFFSET_M:
            raise ValueError(f"offset {d} is more than {MAX_COG_OFFSET_M} m: offsets are in metres")
    return v


class ScenarioSpec(_Strict):
    name: Optional[Name] = None
    mass_scale: Union[Scale, Annotated[List[Scale], Field(min_length=1)]] = 1.0
    cog_offset_m: Union[Vec3, Annotated[List[Vec3], Field(min_length=1)]] = [0.0, 0.0, 0.0]

    _offsets = field_validator("cog_offset_m")(_check_offsets)

    # one plain message for "a value or a list" instead of pydantic's one line per union member
    @field_validator("mass_scale", mode="before")
    @classmethod
    def _scale_shape(cls, v):
        vals = v if isinstance(v, list) else [v]
        if not vals or not all(_number(x) and x > 0 for x in vals):
            raise ValueError("give a factor > 0 for every stage, or a list of them, one per stage")
        return v

    @field_validator("cog_offset_m", mode="before")
    @classmethod
    def _offset_shape(cls, v):
        def vec(d):
            return isinstance(d, list) and len(d) == 3 and all(_number(x) for x in d)

        if not (vec(v) or (isinstance(v, list) and v and all(vec(d) for d in v))):
            raise ValueError("give one [x, y, z] in metres for every stage, or a list of them, one per stage")
        return v


class SweepSpec(_Strict):
    mass_scale: Annotated[List[Scale], Field(min_length=1)] = [1.0]
    cog_offset_m: Annotated[List[Vec3], Field(min_length=1)] = [[0.0, 0.0, 0.0]]

    @field_validator("cog_offset_m")
    @classmethod
    def _offsets(cls, v):
        return _check_offsets(v)


class Settings(_Strict):
    config: Optional[str] = None
    seed: Optional[Annotated[int, Field(ge=0)]] = None
    time_budget_s: Optional[Annotated[float, Field(gt=0, allow_inf_nan=False)]] = None
    init: Optional[Literal["ddpm", "random"]] = None
    seeds: Optional[Annotated[int, Field(ge=1)]] = None
    iterations: Optional[Annotated[int, Field(ge=0)]] = None
    weights: Optional[str] = None
    method: Optional[Annotated[str, Field(min_length=1)]] = None
    search: Optional[Dict[str, Any]] = None


class EntrySpec(Settings):
    product: Annotated[str, Field(min_length=1)]
    name: Optional[Name] = None
    scenarios: Optional[Annotated[List[ScenarioSpec], Field(min_length=1)]] = None
    sweep: Optional[SweepSpec] = None


class CatalogueSpec(_Strict):
    format_version: Literal[1] = 1
    defaults: Settings = Settings()
    entries: Annotated[List[EntrySpec], Field(min_length=1)]

    @model_validator(mode="before")
    @classmethod
    def _mapping(cls, v):
        if not isinstance(v, dict):
            raise ValueError(f"a catalogue is a mapping with an 'entries' list, got {type(v).__name__}")
        return v


@dataclass
class Catalogue:
    """A validated catalogue: its file and the jobs it expands to, in catalogue order (entries,
    then their scenarios)."""

    source: Path
    jobs: List[Job]


def _entry_name(spec: EntrySpec) -> str:
    return spec.name or re.sub(r"[^A-Za-z0-9_.+-]+", "_", Path(spec.product).stem if "/" in spec.product
                               or spec.product.endswith((".yaml", ".yml", ".json")) else spec.product)


def _product_ref(ref: str, folder: Path) -> str:
    """A built-in name as it is; anything else a path relative to the catalogue's folder."""
    from ..products import builtin_products

    if ref in builtin_products():
        return ref
    p = Path(ref).expanduser()
    return str((p if p.is_absolute() else folder / p).resolve())


def _scenarios(spec: EntrySpec, where: str) -> List[Scenario]:
    out: List[Scenario] = []
    for i, sc in enumerate(spec.scenarios or []):
        k = tuple(sc.mass_scale) if isinstance(sc.mass_scale, list) else float(sc.mass_scale)
        d = sc.cog_offset_m
        off = tuple(tuple(v) for v in d) if isinstance(d[0], list) else tuple(d)
        probe = Scenario("", k, off)
        out.append(Scenario(sc.name or ("nominal" if probe.is_nominal() else f"scenario{i}"), k, off))
    if spec.sweep is not None:
        out += sweep(spec.sweep.mass_scale, spec.sweep.cog_offset_m)
    if not out:
        out = [Scenario()]
    seen: Dict[str, int] = {}
    for i, sc in enumerate(out):
        if sc.name in seen:
            raise CatalogueError(f"{where}: scenario name {sc.name!r} appears twice (scenarios and sweep of one "
                                 "entry need distinct names)")
        seen[sc.name] = i
    return out


def catalogue_from_dict(data: Any, source: Union[str, Path], *, seed: Optional[int] = None,
                        time_budget_s: Optional[float] = None) -> Catalogue:
    """Validate a catalogue mapping read from ``source`` and expand it into jobs.

    Args:
        data: the parsed YAML.
        source: the catalogue file (relative product and config paths are taken from its folder).
        seed, time_budget_s: the command line's values; they replace ``defaults:`` and an entry's
            own value replaces them.

    Raises:
        CatalogueError: naming ``source``, the field and the value.
    """
    source = Path(source)
    folder = source.parent
    try:
        spec = CatalogueSpec.model_validate(data)
    except ValidationError as exc:
        raise CatalogueError(format_validation_error(str(source), exc)) from None
    d = spec.defaults
    cli = {"seed": seed, "time_budget_s": time_budget_s}
    names: Dict[str, int] = {}
    jobs: List[Job] = []
    cache: Dict[Optional[str], Any] = {}

    def pick(entry: EntrySpec, key: str):
        v = getattr(entry, key)
        if v is not None:
            return v
        return cli[key] if cli.get(key) is not None else getattr(d, key)

    for i, e in enumerate(spec.entries):
        where = f"entries.{i}"
        name = _entry_name(e)
        if name in names:
            raise CatalogueError(f"{source}: {where}.name: {name!r} is already the name of entries.{names[name]} "
                                 "(give each entry its own name)")
        names[name] = i
        cfg_raw = e.config if e.config is not None else d.config
        cfg_field = f"{where}.config" if e.config is not None else "defaults.config"
        config = None
        if cfg_raw is not None:
            p = Path(cfg_raw).expanduser()
            p = (p if p.is_absolute() else folder / p).resolve()
            if not p.is_file():
                raise CatalogueError(f"{source}: {cfg_field}: {cfg_raw!r}: no such configuration file ({p})")
            config = str(p)
        search = merge_overrides(d.search or {}, e.search or {})
        weights = e.weights if e.weights is not None else d.weights
        _validate(source, config, [("defaults", d.search), (where, e.search)],
                  (f"{where}.weights" if e.weights is not None else "defaults.weights", weights), cache)
        method = e.method if e.method is not None else d.method
        if method is not None and "method" not in plan_keywords():
            field = f"{where}.method" if e.method is not None else "defaults.method"
            raise CatalogueError(f"{source}: {field}: {method!r}: this version of the planner has one method "
                                 "(plan() takes no method=); leave method out")
        for sc in _scenarios(e, f"{source}: {where}"):
            jobs.append(Job(index=len(jobs), entry=name, product=_product_ref(e.product, folder), scenario=sc,
                            seed=int(pick(e, "seed") or 0), where=f"{source}: {where}", config=config,
                            search=search, init=pick(e, "init"), seeds=pick(e, "seeds"),
                            iterations=pick(e, "iterations"), weights=weights, method=method,
                            time_budget_s=pick(e, "time_budget_s")))
    return Catalogue(source, jobs)


def _validate(source: Path, config: Optional[str], searches: List[Tuple[str, Optional[Dict[str, Any]]]],
              weights: Tuple[str, Optional[str]], cache: Dict[Optional[str], Any]) -> None:
    """The entry's configuration file, ``search:`` overrides (``(field, overrides)`` in merge order)
    and weight preset form a valid configuration; errors name the catalogue, the field and the value."""
    try:
        if config not in cache:
            cache[config] = file_layer(config)
        layers = [cache[config]] + [ConfigLayer(str(source), {"search": s}, prefix) for prefix, s in searches if s]
        cfg = build_config(layers)
    except ConfigError as exc:
        raise CatalogueError(str(exc)) from None
    field, name = weights
    if name is not None:
        try:
            cfg.objective.weights(name)
        except FixturePlannerError as exc:
            raise CatalogueError(f"{source}: {field}: {exc}") from None


def load_catalogue(path: Union[str, Path], *, seed: Optional[int] = None,
                   time_budget_s: Optional[float] = None) -> Catalogue:
    """Read and validate a catalogue file (see :func:`catalogue_from_dict`).

    Raises:
        CatalogueError: the file cannot be read, is not YAML, or a field is invalid.
    """
    p = Path(path)
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise CatalogueError(f"{p}: cannot read catalogue ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise CatalogueError(f"{p}: not valid YAML: {exc}") from None
    return catalogue_from_dict(data, p, seed=seed, time_budget_s=time_budget_s)
