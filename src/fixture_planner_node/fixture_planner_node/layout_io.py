"""Layout JSON: ``{"hands": [{"id": 1, "model": "SGB30", "position": [x, y, z]}, ...]}``.

Positions are suction-centre positions in metres in the product's object frame; ids 1, 2, 3 label
the three physical modules (hand index i = id - 1 in the planner's arrays). Other top-level keys
(e.g. ``product``, ``J``) are allowed and kept in :attr:`Layout.extra`.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Dict, List, Optional, Sequence, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .errors import LayoutError, format_validation_error


class _HandModel(BaseModel):
    # strict: JSON's true and "0.143" are not coordinates, nor "1" an id (an integer is a float)
    model_config = ConfigDict(extra="forbid", strict=True)
    id: int = Field(ge=1, le=3)
    model: str = Field(min_length=1)
    position: List[Annotated[float, Field(allow_inf_nan=False)]] = Field(min_length=3, max_length=3)

    @model_validator(mode="after")
    def _finite(self):
        if not all(np.isfinite(self.position)):
            raise ValueError(f"position must be finite, got {list(self.position)}")
        if max(abs(v) for v in self.position) > 5.0:
            raise ValueError(f"position {list(self.position)} is more than 5 m from the origin: positions are in metres")
        return self


class _LayoutModel(BaseModel):
    model_config = ConfigDict(extra="allow")
    hands: List[_HandModel] = Field(min_length=3, max_length=3)

    @model_validator(mode="after")
    def _ids(self):
        ids = sorted(h.id for h in self.hands)
        if ids != [1, 2, 3]:
            raise ValueError(f"hand ids must be 1, 2 and 3, each once; got {[h.id for h in self.hands]}")
        return self


@dataclass
class Layout:
    """A validated layout: hands ordered by id."""

    ids: List[int]
    models: List[str]
    positions: np.ndarray  # (3, 3) [m]
    source: str = "<layout>"
    extra: Dict[str, Any] = field(default_factory=dict)

    def model_indices(self, model_names: Sequence[str]) -> np.ndarray:
        """(3,) indices into a product's model table; raises LayoutError naming the field and value."""
        low = [n.lower() for n in model_names]
        out = []
        for i, m in enumerate(self.models):
            if m.lower() not in low:
                raise LayoutError(f"{self.source}: hands.{i}.model: unknown balloon-hand model {m!r} "
                                  f"(the product has {', '.join(model_names)})")
            out.append(low.index(m.lower()))
        return np.array(out, dtype=np.int64)

    def to_dict(self) -> Dict[str, Any]:
        return layout_to_dict(self.positions, self.models, self.ids, self.extra)


def layout_from_dict(data: Any, source: str = "<layout>") -> Layout:
    """Validate a layout mapping; errors name ``source``, the field and the value."""
    if not isinstance(data, dict):
        raise LayoutError(f"{source}: a layout must be a JSON object with a 'hands' list, got {type(data).__name__}")
    try:
        lm = _LayoutModel.model_validate(data)
    except ValidationError as exc:
        raise LayoutError(format_validation_error(source, exc)) from None
    hands = sorted(lm.hands, key=lambda h: h.id)
    return Layout([h.id for h in hands], [h.model for h in hands], np.array([h.position for h in hands], float),
                  source, dict(lm.model_extra or {}))


def read_layout(path: Union[str, Path]) -> Layout:
    """Read and validate a layout JSON file."""
    p = Path(path)
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise LayoutError(f"{p}: cannot read layout file ({exc})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise LayoutError(f"{p}: not valid JSON: {exc}") from None
    return layout_from_dict(data, str(p))


def layout_to_dict(positions: np.ndarray, models: Sequence[str], ids: Sequence[int] = (1, 2, 3),
                   extra: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
    """The layout JSON object for (3, 3) positions [m] and 3 model names (extra keys first)."""
    positions = np.asarray(positions, float).reshape(3, 3)
    d = dict(extra or {})
    d["hands"] = [{"id": int(i), "model": str(m), "position": [float(v) for v in p]}
                  for i, m, p in zip(ids, models, positions)]
    return d


def write_layout(path: Union[str, Path], positions: np.ndarray, models: Sequence[str], ids: Sequence[int] = (1, 2, 3),
                 extra: Optional[Dict[str, Any]] = None) -> None:
    """Write a layout JSON file (validated on the way out)."""
    d = layout_to_dict(positions, models, ids, extra)
    layout_from_dict(d, str(path))
    Path(path).write_text(json.dumps(d, indent=2) + "\n")
