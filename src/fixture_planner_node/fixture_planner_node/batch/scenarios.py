"""Mass and CoG scenarios of a product: the variants a robustness sweep plans for.

A :class:`Scenario` scales each stage's mass and shifts each stage's CoG (object frame, metres).
Either value is given once for every stage or as one value per stage. :func:`apply_scenario`
returns a new :class:`~fixture_planner_node.products.Product` and leaves the one it was given
unchanged. Meshes, operations and the ``evaluator:`` block stay the same. So do the product's
``name`` and ``source``: a layout planned for a variant still fits the product
(``fixture-planner evaluate --product``), and the scenario goes into the layout JSON beside it.

Example:
    >>> from fixture_planner_node.products import load_product
    >>> heavy = Scenario("heavy", mass_scale=1.2, cog_offset_m=(0.005, 0.0, 0.0))
    >>> p = apply_scenario(load_product("shaver"), heavy)          # doctest: +SKIP
"""
from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from typing import Any, Dict, List, Sequence, Tuple, Union

import numpy as np

from ..errors import CatalogueError
from ..products import Product

Vec3 = Tuple[float, float, float]
#: one value for every stage, or one per stage
MassScale = Union[float, Tuple[float, ...]]
CogOffset = Union[Vec3, Tuple[Vec3, ...]]


@dataclass(frozen=True)
class Scenario:
    """One mass/CoG variant: ``mass_scale`` multiplies the stage mass (> 0), ``cog_offset_m`` is
    added to the stage CoG [m]. Each is one value for every stage or a tuple with one per stage."""

    name: str = "nominal"
    mass_scale: MassScale = 1.0
    cog_offset_m: CogOffset = (0.0, 0.0, 0.0)

    def per_stage(self, n_stages: int, where: str = "scenario") -> Tuple[np.ndarray, np.ndarray]:
        """``(scales (n,), offsets (n, 3) [m])`` for a product of ``n_stages`` stages.

        Raises:
            CatalogueError: a per-stage list whose length is not ``n_stages`` (``where`` names it).
        """
        if isinstance(self.mass_scale, tuple):
            if len(self.mass_scale) != n_stages:
                raise CatalogueError(f"{where}.mass_scale: {list(self.mass_scale)} has {len(self.mass_scale)} values; "
                                     f"the product has {n_stages} stages (give one value, or one per stage)")
            scales = np.array(self.mass_scale, float)
        else:
            scales = np.full(n_stages, float(self.mass_scale))
        off = np.asarray(self.cog_offset_m, float)
        if off.ndim == 2:
            if len(off) != n_stages:
                raise CatalogueError(f"{where}.cog_offset_m: {off.tolist()} has {len(off)} offsets; "
                                     f"the product has {n_stages} stages (give one [x, y, z], or one per stage)")
        else:
            off = np.tile(off, (n_stages, 1))
        return scales, off

    def is_nominal(self) -> bool:
        return not np.any(np.asarray(self.mass_scale, float) != 1.0) and not np.any(np.asarray(self.cog_offset_m, float))

    def to_dict(self) -> Dict[str, Any]:
        """JSON form (the layout's ``scenario`` key)."""
        def plain(v):
            return [plain(x) for x in v] if isinstance(v, (tuple, list)) else float(v)

        return {"name": self.name, "mass_scale": plain(self.mass_scale), "cog_offset_m": plain(self.cog_offset_m)}


def apply_scenario(product: Product, scenario: Scenario, where: str = "scenario") -> Product:
    """A copy of ``product`` with each stage's mass scaled and CoG shifted as ``scenario`` says.

    Raises:
        CatalogueError: a per-stage list does not match the product's stages.
    """
    scales, offsets = scenario.per_stage(product.n_stages, where)
    stages = [dataclasses.replace(st, mass=float(st.mass * k), cog=np.asarray(st.cog, float) + d)
              for st, k, d in zip(product.stages, scales, offsets)]
    return dataclasses.replace(product, stages=stages)


def sweep_name(mass_scale: float, cog_offset_m: Sequence[float]) -> str:
    """The name of a swept scenario: ``m1.1_cog+5+0+0mm`` (offset in whole or fractional mm)."""
    mm = "".join(f"{v * 1e3:+.3g}" for v in cog_offset_m)
    return f"m{mass_scale:g}_cog{mm}mm"


def sweep(mass_scales: Sequence[float], cog_offsets_m: Sequence[Sequence[float]]) -> List[Scenario]:
    """Every combination of one mass scale (all stages) and one CoG offset (all stages), in order
    (mass scale outer)."""
    return [Scenario(sweep_name(k, d), float(k), tuple(float(v) for v in d))
            for k, d in itertools.product(mass_scales, cog_offsets_m)]
