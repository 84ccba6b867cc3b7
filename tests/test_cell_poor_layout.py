"""A layout the evaluator calls infeasible at a stage loses support in the twin during that stage,
and the planned kind of layout does not. The twin knows nothing of the evaluator: it simulates.
The evaluator is asked through its public face, ``fixture-planner evaluate --json``."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from cell_description.geometry import load_cell_geometry
from cell_description.products import load_product
from cell_twin import CellTwin, hands_from_layout
from cell_twin.experiments import screw_press
from cell_twin.simulated_cell import stage_specs, twin_geometry

ROOT = Path(__file__).resolve().parents[1]
# Three small SGB10 hands, spread so the geometry passes but one hand sits far from screw 1:
# pushing screw 1 asks that hand for more tension than its suction can give.
POOR = {"hands": [{"id": 1, "model": "SGB10", "position": [0.064, -0.011, 0.0]},
                  {"id": 2, "model": "SGB10", "position": [0.025, -0.118, 0.003]},
                  {"id": 3, "model": "SGB10", "position": [0.177, 0.003, 0.012]}]}
GOOD = json.loads((ROOT / "src/fixture_planner_node/examples/screwdriver_layout.json").read_text())


@pytest.fixture(scope="module")
def product():
    return load_product("screwdriver")


def _evaluate(layout, tmp_path):
    (tmp_path / "layout.json").write_text(json.dumps(layout))
    subprocess.run([sys.executable, "-m", "fixture_planner_node.cli", "evaluate", "--product", "screwdriver",
                    "--layout", str(tmp_path / "layout.json"), "--json", str(tmp_path / "report.json")],
                   check=True, capture_output=True, timeout=120)
    return json.loads((tmp_path / "report.json").read_text())


def _press(product, layout, op_name):
    op = next(o for o in product.stages[0].operations if o.name == op_name)
    twin = CellTwin(stage_specs(product)[0], hands_from_layout(layout), twin_geometry(load_cell_geometry()))
    assert not twin.placement_state.lost, "the layout must hold the product before the push"
    return screw_press(twin, op.point, force_n=18.0)


def test_evaluator_calls_the_poor_layout_infeasible_at_stage_0_for_screw_1(tmp_path):
    stage0 = _evaluate(POOR, tmp_path)["stages"][0]
    assert not stage0["feasible"]
    assert any("screw-1 removal" in f and "tensile" in f for f in stage0["failed_checks"])
    assert _evaluate(GOOD, tmp_path)["stages"][0]["feasible"]


def test_poor_layout_loses_support_in_the_twin_during_screw_1(product):
    trial = _press(product, POOR, "screw-1 removal")
    assert trial.termination == "support-lost", trial.termination
    assert trial.reason in ("tipping", "lift-off", "slip")


def test_planned_layout_holds_the_same_push(product):
    trial = _press(product, GOOD, "screw-1 removal")
    assert trial.termination != "support-lost", (trial.termination, trial.reason)
