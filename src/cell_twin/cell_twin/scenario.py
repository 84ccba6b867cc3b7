"""Discrepancy scenarios: the twin's truth when the product is not what its file says.

A scenario is a YAML file that overrides the *physical truth* of the simulated cell, and nothing
else: the planner, the sequencer and every other node keep reading the product file. Only the
``cell_twin`` node loads it (parameter ``scenario_file``); the twin then weighs, tips and slips
the way the real product would, and whatever the cell measures (the F/T under the fixture, a
vacuum lost) is the only way the rest of the cell can find out.

Format (every field optional except ``product``; SI units)::

    format_version: 1                 # 1, the only version
    name: heavy_motor                 # a label for reports; default: the file's stem
    product: screwdriver              # the product it is for (its name, or the folder given)
    description: the motor is 40 % heavier than its file says
    components:                       # a component heavier (or lighter) than stated
      motor: {mass_scale: 1.4}        # key: the component's name or its removal's name (dis-2);
                                      # mass_scale (> 0) or mass_offset_kg, not both
    stages:                           # per-stage truth of the whole stage, keyed by stage index
      0: {mass_scale: 1.2, cog_offset_m: [0.010, -0.005, 0.0]}
      2: {mass_offset_kg: 0.05}       # mass_scale or mass_offset_kg (not both), cog_offset_m [m]
    hands:                            # weaker seals, keyed by the layout's hand id
      2: {force_factor: 0.5, torque_factor: 0.5}   # F_suc and T_suc times these, in (0, 1]

How the truth is made, in this order:

1. **Components.** A component's extra mass ``dm`` (``m_c (scale - 1)`` or the offset) sits at
   the component's CoG (the file's, from the mass balance of the stage that removes it and the
   next one) and is added to every stage that still holds it (stage 0 up to the stage whose
   removal takes it away): their mass grows by ``dm`` and their CoG moves towards the component.
2. **Removable components** are taken from those stages as the twin always does
   (:func:`cell_twin.simulated_cell.stage_specs`): the part a stage's removal takes away.
3. **Stages.** A stage's mass becomes ``m * mass_scale`` or ``m + mass_offset_kg`` and its CoG
   ``cog + cog_offset_m`` (object frame); the stage's removable component keeps its mass and
   CoG, so the rest of the body carries the change (what is left on the hands after the removal
   then differs from the next stage's file by as much).
4. **Hands.** A hand's ``f_suc_n`` and ``t_suc_nm`` are multiplied by its factors when the twin
   places the product on the layout's hands (:func:`weaken_hands`).

:func:`load_scenario` validates the file (unknown keys, types, ranges) and :func:`check_for_product`
validates it against the product (name, stage indices, component names, masses that stay
positive and above the component's); every error names the file, the field and the value
(:class:`cell_twin.errors.TwinSpecError`). Hand ids are checked against the fixture's hands by the
node at start-up and against the layout when the product is placed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

import numpy as np
import yaml

from .errors import TwinSpecError

__all__ = ["ComponentOverride", "HandOverride", "Scenario", "StageOverride", "StageTruth",
           "load_scenario", "scenario_from_dict", "check_for_product", "component_adjusted", "true_stage_values",
           "weaken_hands", "check_hand_ids", "truth_table"]

FORMAT_VERSION = 1
#: largest CoG offset a scenario may ask for [m]: beyond it the product would not be on the hands
MAX_COG_OFFSET_M = 0.1
#: largest mass scale (the repair planner refuses a measured mass above ten times the file's)
MAX_MASS_SCALE = 10.0


@dataclass(frozen=True)
class StageOverride:
    """The truth of one whole stage: ``mass_scale`` or ``mass_offset_kg`` (one of them, or
    neither) and ``cog_offset_m`` (3,) [m], object frame."""

    mass_scale: Optional[float] = None
    mass_offset_kg: Optional[float] = None
    cog_offset_m: Tuple[float, float, float] = (0.0, 0.0, 0.0)

    def mass(self, m: float) -> float:
        if self.mass_scale is not None:
            return m * self.mass_scale
        return m + (self.mass_offset_kg or 0.0)


@dataclass(frozen=True)
class ComponentOverride:
    """A removed component's true mass: ``mass_scale`` or ``mass_offset_kg``."""

    mass_scale: Optional[float] = None
    mass_offset_kg: Optional[float] = None

    def extra_kg(self, m: float) -> float:
        if self.mass_scale is not None:
            return m * (self.mass_scale - 1.0)
        return self.mass_offset_kg or 0.0


@dataclass(frozen=True)
class HandOverride:
    """A weaker seal: ``F_suc`` times ``force_factor``, ``T_suc`` times ``torque_factor``."""

    force_factor: float = 1.0
    torque_factor: float = 1.0


@dataclass(frozen=True)
class Scenario:
    """A validated scenario file (see the module docstring for the format)."""

    name: str
    product: str
    description: str = ""
    stages: Mapping[int, StageOverride] = field(default_factory=dict)
    components: Mapping[str, ComponentOverride] = field(default_factory=dict)
    hands: Mapping[int, HandOverride] = field(default_factory=dict)
    source: Optional[str] = None

    @property
    def weak_hands(self) -> List[int]:
        return sorted(self.hands)


# --------------------------------------------------------------------------------------------------
# reading and validating
# --------------------------------------------------------------------------------------------------
def load_scenario(path) -> Scenario:
    """Read and validate a scenario YAML file (not yet against a product: :func:`check_for_product`)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise TwinSpecError("<file>", str(path), f"cannot read the scenario file: {exc.strerror or exc}",
                            str(path)) from None
    except yaml.YAMLError as exc:
        raise TwinSpecError("<file>", str(path), f"not valid YAML: {exc}", str(path)) from None
    return scenario_from_dict(data, source=str(path), default_name=path.stem)


def _keys(data, where: str, known: Iterable[str], source, required: Iterable[str] = ()):
    if not isinstance(data, Mapping):
        raise TwinSpecError(where or "<root>", data, "expected a mapping", source)
    known = list(known)
    for k, v in data.items():
        if k not in known:
            raise TwinSpecError(f"{where}.{k}" if where else str(k), v, f"unknown key (known: {known})", source)
    for k in required:
        if k not in data:
            raise TwinSpecError(f"{where}.{k}" if where else k, None, "missing (required)", source)


def _number(where: str, value, source, *, lo=None, hi=None, lo_open=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TwinSpecError(where, value, "expected a number", source)
    x = float(value)
    if not math.isfinite(x):
        raise TwinSpecError(where, value, "must be finite", source)
    if lo is not None and (x <= lo if lo_open else x < lo):
        raise TwinSpecError(where, value, f"must be {'>' if lo_open else '>='} {lo:g}", source)
    if hi is not None and x > hi:
        raise TwinSpecError(where, value, f"must be <= {hi:g}", source)
    return x


def _mass_fields(where: str, data: Mapping, source) -> Tuple[Optional[float], Optional[float]]:
    scale = offset = None
    if "mass_scale" in data and "mass_offset_kg" in data:
        raise TwinSpecError(f"{where}.mass_offset_kg", data["mass_offset_kg"],
                            "give mass_scale or mass_offset_kg, not both", source)
    if "mass_scale" in data:
        scale = _number(f"{where}.mass_scale", data["mass_scale"], source, lo=0.0, lo_open=True,
                        hi=MAX_MASS_SCALE)
    if "mass_offset_kg" in data:
        offset = _number(f"{where}.mass_offset_kg", data["mass_offset_kg"], source)
    return scale, offset


def _index_key(where: str, key, source) -> int:
    if isinstance(key, bool):
        raise TwinSpecError(where, key, "expected an integer", source)
    if isinstance(key, int):
        return key
    if isinstance(key, str) and key.strip().lstrip("-").isdigit():
        return int(key)
    raise TwinSpecError(where, key, "expected an integer", source)


def scenario_from_dict(data, source: Optional[str] = None, default_name: str = "scenario") -> Scenario:
    """Validate a scenario mapping (the YAML's content); ``source`` names the file in errors."""
    _keys(data, "", ("format_version", "name", "product", "description", "stages", "components", "hands"),
          source, required=("product",))
    version = data.get("format_version", FORMAT_VERSION)
    if version != FORMAT_VERSION or isinstance(version, bool):
        raise TwinSpecError("format_version", version, f"expected {FORMAT_VERSION}", source)
    for k in ("name", "product", "description"):
        if k in data and not isinstance(data[k], str):
            raise TwinSpecError(k, data[k], "expected a string", source)
    if not data["product"].strip():
        raise TwinSpecError("product", data["product"], "must not be empty", source)

    stages: Dict[int, StageOverride] = {}
    raw = data.get("stages") or {}
    if not isinstance(raw, Mapping):
        raise TwinSpecError("stages", raw, "expected a mapping of stage index to overrides", source)
    for key, val in raw.items():
        i = _index_key(f"stages.{key}", key, source)
        if i < 0:
            raise TwinSpecError(f"stages.{key}", key, "a stage index is >= 0", source)
        where = f"stages.{i}"
        _keys(val, where, ("mass_scale", "mass_offset_kg", "cog_offset_m"), source)
        scale, offset = _mass_fields(where, val, source)
        cog = (0.0, 0.0, 0.0)
        if "cog_offset_m" in val:
            v = val["cog_offset_m"]
            if not isinstance(v, (list, tuple)) or len(v) != 3:
                raise TwinSpecError(f"{where}.cog_offset_m", v, "expected [dx, dy, dz] in metres", source)
            cog = tuple(_number(f"{where}.cog_offset_m[{j}]", x, source) for j, x in enumerate(v))
            if float(np.linalg.norm(cog)) > MAX_COG_OFFSET_M:
                raise TwinSpecError(f"{where}.cog_offset_m", v, f"longer than {MAX_COG_OFFSET_M} m "
                                    "(metres, not millimetres?)", source)
        stages[i] = StageOverride(scale, offset, cog)

    components: Dict[str, ComponentOverride] = {}
    raw = data.get("components") or {}
    if not isinstance(raw, Mapping):
        raise TwinSpecError("components", raw, "expected a mapping of component name to overrides", source)
    for key, val in raw.items():
        where = f"components.{key}"
        _keys(val, where, ("mass_scale", "mass_offset_kg"), source)
        scale, offset = _mass_fields(where, val, source)
        components[str(key)] = ComponentOverride(scale, offset)

    hands: Dict[int, HandOverride] = {}
    raw = data.get("hands") or {}
    if not isinstance(raw, Mapping):
        raise TwinSpecError("hands", raw, "expected a mapping of hand id to seal factors", source)
    for key, val in raw.items():
        hid = _index_key(f"hands.{key}", key, source)
        where = f"hands.{hid}"
        _keys(val, where, ("force_factor", "torque_factor"), source)
        ff = _number(f"{where}.force_factor", val.get("force_factor", 1.0), source, lo=0.0, lo_open=True, hi=1.0)
        tf = _number(f"{where}.torque_factor", val.get("torque_factor", 1.0), source, lo=0.0, lo_open=True, hi=1.0)
        hands[hid] = HandOverride(ff, tf)

    return Scenario(name=data.get("name") or default_name, product=data["product"].strip(),
                    description=data.get("description", ""), stages=stages, components=components,
                    hands=hands, source=source)


# --------------------------------------------------------------------------------------------------
# against the product
# --------------------------------------------------------------------------------------------------
def _removals(product) -> List[Tuple[int, Any]]:
    """(stage index, operation) of every component removal of the product."""
    from cell_description.vocabulary import COMPONENT_REMOVAL
    return [(i, op) for i, st in enumerate(product.stages) for op in st.operations
            if op.kind == COMPONENT_REMOVAL]


@dataclass(frozen=True)
class StageTruth:
    """One stage as the product file has it and as the scenario makes it (kg, m, object frame)."""

    index: int
    name: str
    file_mass_kg: float
    file_cog_m: np.ndarray
    mass_kg: float
    cog_m: np.ndarray

    def to_dict(self) -> dict:
        return {"stage": self.index, "name": self.name, "file_mass_kg": self.file_mass_kg,
                "file_cog_m": [float(v) for v in self.file_cog_m], "mass_kg": self.mass_kg,
                "cog_m": [float(v) for v in self.cog_m]}


def check_for_product(scenario: Scenario, product) -> None:
    """Raise :class:`TwinSpecError` where ``scenario`` does not fit the loaded ``product``
    (:class:`cell_description.products.Product`): another product, a stage it lacks, a component
    it does not remove, a mass that is not positive or not above its component's."""
    src = scenario.source
    if not product.refers_to(scenario.product):
        raise TwinSpecError("product", scenario.product, f"this scenario is not for {product.name!r}", src)
    n = product.n_stages
    for i in scenario.stages:
        if not 0 <= i < n:
            raise TwinSpecError(f"stages.{i}", i, f"{product.name!r} has stages 0..{n - 1}", src)
    names = {}
    for s, op in _removals(product):
        for key in (op.component, op.name):
            if key:
                names[key] = (s, op)
    for key in scenario.components:
        if key not in names:
            raise TwinSpecError(f"components.{key}", key, f"{product.name!r} removes no such component "
                                f"(known: {sorted(names)})", src)
    true_stage_values(scenario, product)     # masses positive, above their components


def _component_table(product) -> Dict[str, Tuple[int, float, np.ndarray]]:
    """component key -> (stage whose removal takes it, file mass [kg], file CoG (3,) [m])."""
    out = {}
    stages = product.stages
    for s, op in _removals(product):
        if s + 1 >= len(stages):
            continue
        m = stages[s].mass - stages[s + 1].mass
        if m <= 0:
            continue
        cog = (stages[s].mass * np.asarray(stages[s].cog, float)
               - stages[s + 1].mass * np.asarray(stages[s + 1].cog, float)) / m
        for key in (op.component, op.name):
            if key:
                out[key] = (s, m, cog)
    return out


def component_adjusted(scenario: Optional[Scenario], product) -> Tuple[List[float], List[np.ndarray]]:
    """Every stage's mass [kg] and CoG (3,) [m] after step 1 of the module docstring (the
    components' true masses), before the stages' own overrides."""
    src = None if scenario is None else scenario.source
    m = [float(st.mass) for st in product.stages]
    c = [np.asarray(st.cog, float).copy() for st in product.stages]
    if scenario is not None:
        table = _component_table(product)
        for key, ov in scenario.components.items():
            if key not in table:
                continue
            s, mc, cc = table[key]
            dm = ov.extra_kg(mc)
            if mc + dm <= 0:
                raise TwinSpecError(f"components.{key}", round(mc + dm, 6), f"the component's true mass "
                                    f"(file {mc:.4g} kg) must stay > 0", src)
            for j in range(s + 1):
                c[j] = (m[j] * c[j] + dm * cc) / (m[j] + dm)
                m[j] += dm
    return m, c


def true_stage_values(scenario: Optional[Scenario], product) -> List[StageTruth]:
    """Every stage's mass and CoG as the file has them and as the twin makes them (steps 1 to 3
    of the module docstring)."""
    src = None if scenario is None else scenario.source
    m, c = component_adjusted(scenario, product)
    removes = {s for s, _ in _removals(product)}
    out = []
    for i, st in enumerate(product.stages):
        mi, ci = m[i], c[i]
        ov = None if scenario is None else scenario.stages.get(i)
        if ov is not None:
            mi = ov.mass(mi)
            ci = ci + np.asarray(ov.cog_offset_m, float)
            # the removable component (step 2) keeps its mass: the stage must stay heavier
            floor = m[i] - m[i + 1] if (i in removes and i + 1 < len(m) and m[i] > m[i + 1]) else 0.0
            if mi <= floor:
                why = f"above its component's {floor:.4g} kg" if floor > 0 else "> 0"
                raise TwinSpecError(f"stages.{i}", round(mi, 6), f"the stage's true mass (file "
                                    f"{float(st.mass):.4g} kg) must be {why}", src)
        out.append(StageTruth(i, st.name, float(st.mass), np.asarray(st.cog, float), float(mi), ci))
    return out


def weaken_hands(hands, scenario: Optional[Scenario], source_of_ids: str = "the layout"):
    """The twin's hands (:class:`cell_twin.spec.HandSpec`) with the scenario's weaker seals;
    a hand id the scenario names that ``hands`` lacks is an error."""
    if scenario is None or not scenario.hands:
        return list(hands)
    check_hand_ids(scenario, [h.id for h in hands], source_of_ids)
    out = []
    for h in hands:
        ov = scenario.hands.get(h.id)
        if ov is not None:
            h = replace(h, f_suc_n=h.f_suc_n * ov.force_factor, t_suc_nm=h.t_suc_nm * ov.torque_factor)
        out.append(h)
    return out


def check_hand_ids(scenario: Scenario, ids: Iterable[int], what: str = "the fixture") -> None:
    ids = sorted(int(i) for i in ids)
    for hid in scenario.hands:
        if hid not in ids:
            raise TwinSpecError(f"hands.{hid}", hid, f"{what} has no such hand (hands {ids})", scenario.source)


def truth_table(scenario: Optional[Scenario], product) -> dict:
    """What the scenario makes true, beside the file, as plain data for reports: per stage the
    file's and the true mass and CoG, and the weakened hands with their factors."""
    rows = [t.to_dict() for t in true_stage_values(scenario, product)]
    for r in rows:
        r["mass_change"] = r["mass_kg"] / r["file_mass_kg"] - 1.0
        r["cog_offset_m"] = [a - b for a, b in zip(r["cog_m"], r["file_cog_m"])]
    return {"name": None if scenario is None else scenario.name,
            "source": None if scenario is None else scenario.source,
            "description": "" if scenario is None else scenario.description,
            "stages": rows,
            "weak_hands": {} if scenario is None else
            {int(k): {"force_factor": v.force_factor, "torque_factor": v.torque_factor}
             for k, v in scenario.hands.items()}}
