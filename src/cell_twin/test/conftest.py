"""Fixtures of the cell_twin tests (helpers live in twin_test_products.py)."""
import os
import sys

import pytest
import trimesh

_HERE = os.path.dirname(os.path.abspath(__file__))
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)

from cell_twin import CellGeometry, CellTwin, HandSpec, StageSpec  # noqa: E402
from twin_test_products import BOX, triangle  # noqa: E402


@pytest.fixture
def make_twin():
    """make_twin(model="SGB30", mass=1.0, cog=(0,0,0), radius=0.05, positions=None, **kw) -> CellTwin."""

    def _make(model="SGB30", mass=1.0, cog=(0.0, 0.0, 0.0), radius=0.05, positions=None, geometry=None,
              vacuum_on=True, mesh=None, component=None, place=True, **surface):
        # surface: StageSpec's surface_friction / grip_twist_torque_nm (the product's assumptions)
        stage = StageSpec("box", mesh if mesh is not None else trimesh.creation.box(BOX), mass, cog,
                          component=component, **surface)
        pos = positions if positions is not None else triangle(radius)
        models = model if isinstance(model, (list, tuple)) else [model] * len(pos)
        hands = [HandSpec.from_model(i, m, p, vacuum_on=vacuum_on) for i, (m, p) in enumerate(zip(models, pos))]
        return CellTwin(stage, hands, geometry or CellGeometry(), place=place)

    return _make
