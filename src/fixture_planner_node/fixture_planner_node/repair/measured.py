"""Measured mass properties of a product in the cell (``M.json``) and the per-stage mass and CoG a
repair uses for the stages still to come.

Format (metres, kilograms, object frame; keys of ``stages`` are stage indices, or stage names)::

    {"stages": {"1": {"mass_kg": 0.41, "cog_m": [0.071, -0.030, 0.02]}, ...},
     "weak_hands": [2]}

``cog_m`` may give x, y only (the static wrench under the fixture does not see the CoG's height):
z is then the file's. ``weak_hands`` (optional, default none) are the ids of hands that lost vacuum.

Checks (each error names the file, the field and the value): a known stage; 0 < mass_kg <= 10 x
the file's mass of that stage; a finite CoG inside the stage mesh's bounding box (the CoG of a solid
lies in its convex hull); weak hands that the layout has, each once; no other keys.

Stages still to come that were not measured take the latest measured stage before them:
``propagate: discrepancy`` (the default in ``config/planner.yaml``) keeps its excess mass and the
first moment of that excess in the product, as a part the file does not know about would stay
(the file's later removals still happen); a deficit scales the later stages' masses by the
measured ratio instead (a lighter product throughout, not a part missing twice), with the same
first-moment offset; ``propagate: file`` uses the file's values.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..errors import FixturePlannerError, format_validation_error
from ..products import Product

#: a measured mass may be at most this many times the file's (a larger one is a unit or tare error)
MAX_MASS_RATIO = 10.0

_Num = Annotated[float, Field(allow_inf_nan=False)]


class MeasuredError(FixturePlannerError):
    """The measured properties (``M.json``) are malformed or implausible."""


class _StageModel(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    mass_kg: _Num
    cog_m: List[_Num] = Field(min_length=2, max_length=3)


class _MeasuredModel(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    stages: Dict[str, _StageModel]
    weak_hands: List[int] = Field(default_factory=list)


@dataclass
class StageProperties:
    """Mass [kg] and CoG (3,) [m] of one stage, and where they come from."""

    index: int
    mass_kg: float
    cog_m: np.ndarray
    source: str                      # "measured", "propagated from stage k", "file"
    file_mass_kg: float = 0.0
    file_cog_m: Optional[np.ndarray] = None

    def to_dict(self) -> Dict[str, Any]:
        return {"index": self.index, "mass_kg": round(float(self.mass_kg), 9),
                "cog_m": [round(float(v), 9) for v in self.cog_m], "source": self.source,
                "file_mass_kg": float(self.file_mass_kg),
                "file_cog_m": None if self.file_cog_m is None else [float(v) for v in self.file_cog_m]}


@dataclass
class Measured:
    """Validated measurements: ``stages`` index -> (mass [kg], CoG (3,) [m]), ``weak_hands`` ids."""

    stages: Dict[int, Tuple[float, np.ndarray]]
    weak_hands: List[int] = field(default_factory=list)
    source: str = "<measured>"


def _stage_index(key: str, product: Product, source: str) -> int:
    names = [s.name for s in product.stages]
    if key in names:
        return names.index(key)
    try:
        idx = int(key)
    except ValueError:
        idx = None
    if idx is None or str(idx) != key.strip() or not 0 <= idx < len(product.stages):
        raise MeasuredError(f"{source}: stages.{key}: not a stage of the product {product.name!r} "
                            f"(stage indices 0..{len(product.stages) - 1} or names {', '.join(names)})")
    return idx


def measured_from_dict(data: Any, product: Product, hand_ids: Sequence[int] = (1, 2, 3),
                       source: str = "<measured>") -> Measured:
    """Validate a measured-properties mapping against the product (and the layout's hand ids).

    Raises:
        MeasuredError: naming ``source``, the field and the value.
    """
    if not isinstance(data, dict):
        raise MeasuredError(f"{source}: must be a JSON object with 'stages' (and 'weak_hands'), "
                            f"got {type(data).__name__}")
    try:
        mm = _MeasuredModel.model_validate(data)
    except ValidationError as exc:
        raise MeasuredError(format_validation_error(source, exc)) from None
    stages: Dict[int, Tuple[float, np.ndarray]] = {}
    for key, st in mm.stages.items():
        s = _stage_index(key, product, source)
        if s in stages:
            raise MeasuredError(f"{source}: stages.{key}: stage {s} is given twice")
        fst = product.stages[s]
        if not st.mass_kg > 0:
            raise MeasuredError(f"{source}: stages.{key}.mass_kg: must be > 0 kg (got {st.mass_kg!r})")
        if st.mass_kg > MAX_MASS_RATIO * fst.mass:
            raise MeasuredError(f"{source}: stages.{key}.mass_kg: {st.mass_kg:.6g} kg is more than {MAX_MASS_RATIO:g} "
                                f"times the file's {fst.mass:g} kg for stage {s} ({fst.name}): a unit or tare error?")
        cog = np.array(list(st.cog_m) + ([float(fst.cog[2])] if len(st.cog_m) == 2 else []), float)
        lo, hi = fst.vertices.min(axis=0), fst.vertices.max(axis=0)
        if (cog < lo - 1e-9).any() or (cog > hi + 1e-9).any():
            raise MeasuredError(f"{source}: stages.{key}.cog_m: {[float(v) for v in st.cog_m]} m lies outside the "
                                f"bounding box of stage {s} ({fst.name}) [{', '.join(f'{v:.4f}' for v in lo)}] .. "
                                f"[{', '.join(f'{v:.4f}' for v in hi)}] m: metres, object frame?")
        stages[s] = (float(st.mass_kg), cog)
    ids = [int(i) for i in hand_ids]
    seen = set()
    for k, hid in enumerate(mm.weak_hands):
        if hid not in ids:
            raise MeasuredError(f"{source}: weak_hands.{k}: the layout has no hand {hid} (its hands are "
                                f"{', '.join(map(str, ids))})")
        if hid in seen:
            raise MeasuredError(f"{source}: weak_hands.{k}: hand {hid} is given twice")
        seen.add(hid)
    return Measured(stages, list(mm.weak_hands), source)


def read_measured(path: Union[str, Path], product: Product, hand_ids: Sequence[int] = (1, 2, 3)) -> Measured:
    """Read and validate ``M.json`` (see :func:`measured_from_dict`)."""
    p = Path(path)
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise MeasuredError(f"{p}: cannot read the measured properties ({exc})") from None
    return measured_from_text(text, product, hand_ids, str(p))


def measured_from_text(text: str, product: Product, hand_ids: Sequence[int] = (1, 2, 3),
                       source: str = "<measured>") -> Measured:
    """Parse and validate measured properties given as JSON text (the action's ``measured_json``)."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MeasuredError(f"{source}: not valid JSON: {exc}") from None
    return measured_from_dict(data, product, hand_ids, source)


def stage_properties(product: Product, measured: Measured, from_stage: int,
                     propagate: str = "discrepancy") -> List[StageProperties]:
    """Mass and CoG of every stage from ``from_stage`` on: measured where measured, else the latest
    measured stage before it carried forward (see the module doc), else the file's."""
    out = []
    for s in range(from_stage, len(product.stages)):
        fst = product.stages[s]
        fm, fc = float(fst.mass), np.asarray(fst.cog, float)
        if s in measured.stages:
            m, c = measured.stages[s]
            out.append(StageProperties(s, m, c.copy(), "measured", fm, fc.copy()))
            continue
        before = [t for t in measured.stages if t < s]
        if not before or propagate == "file":
            out.append(StageProperties(s, fm, fc.copy(), "file", fm, fc.copy()))
            continue
        t = max(before)
        mt, ct = measured.stages[t]
        ft = product.stages[t]
        dm = mt - float(ft.mass)
        dmc = mt * ct - float(ft.mass) * np.asarray(ft.cog, float)
        if dm >= 0:
            m = fm + dm
            c = (fm * fc + dmc) / m
            how = f"propagated from stage {t} (excess {dm:+.3f} kg kept)"
        else:
            # A deficit is not a part that stays: subtracting it from stages that the file makes
            # lighter still counts the missing mass twice (-40 % at stage 0 left the screwdriver's
            # stage 3 at 0.057 kg with its CoG outside the part). The product is taken as lighter
            # throughout, by the measured ratio, with the measured first-moment offset
            # mt (ct - cog_t) scaled with it: the same CoG as the excess rule at dm = 0.
            ratio = mt / float(ft.mass)
            m = fm * ratio
            c = fc + float(ft.mass) / fm * (ct - np.asarray(ft.cog, float))
            how = f"propagated from stage {t} (mass scaled by {ratio:.3f}, CoG offset kept)"
        lo, hi = fst.vertices.min(axis=0), fst.vertices.max(axis=0)
        c = np.clip(c, lo, hi)        # a carried-forward CoG stays inside this stage's solid's box
        out.append(StageProperties(s, float(m), c, how, fm, fc.copy()))
    return out
