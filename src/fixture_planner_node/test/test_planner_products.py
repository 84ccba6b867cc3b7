"""The planner's view of the products (cell_description's format): the stage surfaces of the
built-ins, the ``evaluator:`` overrides the planner checks, and its error type."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from cell_description import errors as description_errors
from cell_description import products as description
from fixture_planner_node.config import load_config
from fixture_planner_node.errors import FixturePlannerError, ProductError
from fixture_planner_node.products import BUILTIN_DIR, load_product
from fixture_planner_node.resolve import load_evaluator

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_candidate_regions_change_as_in_fig_rgo():
    sd = load_evaluator("screwdriver")
    cls = [st.surface.classes for st in sd.stages]
    assert np.array_equal(cls[0], cls[1]) and np.array_equal(cls[2], cls[3])
    assert not np.array_equal(cls[1], cls[2])
    assert sd.stages[2].surface.n_good < sd.stages[1].surface.n_good  # the motor cradle left a hole
    sh = load_evaluator("shaver")
    assert all(np.array_equal(sh.stages[0].surface.classes, st.surface.classes) for st in sh.stages)


@pytest.mark.parametrize("name", ["screwdriver", "shaver"])
def test_later_stages_cut_the_stage0_feasible_set_but_feasible_layouts_exist(name):
    ev = load_evaluator(name)
    rng = np.random.default_rng(0)
    pos = ev.sample_domain(rng, 4000)
    mdl = np.full((4000, 3), 2 if name == "screwdriver" else 1)
    res = ev.evaluate_batch(pos, mdl)
    assert res.feasible[:, 0].sum() > res.all_feasible.sum()
    lay = json.loads((EXAMPLES / f"{name}_layout.json").read_text())
    models = [h["model"] for h in lay["hands"]]
    rep = ev.evaluate_layout(np.array([h["position"] for h in lay["hands"]]), models)
    assert rep.all_feasible and rep.J > 0.9


@pytest.fixture
def good(tmp_path):
    """A copy of the shaver folder, to be broken by the tests."""
    dst = tmp_path / "prod"
    shutil.copytree(BUILTIN_DIR / "shaver", dst)
    return dst


def _edit(folder, fn):
    f = folder / "product.yaml"
    data = yaml.safe_load(f.read_text())
    fn(data)
    f.write_text(yaml.safe_dump(data, sort_keys=False))
    return f


@pytest.mark.parametrize("evaluator, needles", [
    ({"physics": {"alpha_sf": -1}}, ["evaluator", "physics.alpha_sf", "-1"]),
    ({"physics": {"alfa_sf": 2}}, ["evaluator", "physics.alfa_sf"]),
    ({"objective": {"default_weights": "J99"}}, ["evaluator", "J99"]),
])
def test_evaluator_overrides_must_make_a_valid_configuration(good, evaluator, needles):
    f = _edit(good, lambda d: d.update(evaluator=evaluator))
    assert description.load_product(good).evaluator_overrides == evaluator   # the description keeps it
    with pytest.raises(ProductError) as ei:
        load_product(good)
    for n in [str(f), *needles]:
        assert n in str(ei.value), str(ei.value)


def test_evaluator_overrides_are_merged_over_the_configuration(good):
    _edit(good, lambda d: d.update(evaluator={"physics": {"alpha_sf": 0.5}}))
    p = load_product(good)
    assert load_config(product=p).physics.alpha_sf == 0.5
    assert load_config(product=load_product("shaver")).physics.alpha_sf != 0.5


def test_a_description_product_is_taken_as_it_is_and_errors_are_both_kinds(good):
    loaded = description.load_product(good)
    assert load_product(loaded) is loaded
    _edit(good, lambda d: d.update(evaluator={"physics": {"alpha_sf": -1}}))
    with pytest.raises(ProductError, match="alpha_sf"):
        load_product(description.load_product(good))      # checked also when loaded elsewhere
    with pytest.raises(ProductError) as ei:
        load_product(good / "nope")
    # the planner's CLI catches FixturePlannerError; the other packages the description's error
    assert isinstance(ei.value, FixturePlannerError)
    assert isinstance(ei.value, description_errors.ProductError)
    assert "unknown product" in str(ei.value)


def test_mesh_without_a_downward_surface_fails_at_evaluation(tmp_path, make_product):
    import trimesh

    # a single upward-facing triangle: nothing supports it from below
    tri = trimesh.Trimesh(vertices=[[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]], faces=[[0, 1, 2]])
    folder = make_product([{"mesh": tri}])
    with pytest.raises(ProductError, match="downward-facing"):
        load_evaluator(folder)
