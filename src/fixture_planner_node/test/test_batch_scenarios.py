"""Mass/CoG scenarios applied to a product, and one job run without Ray."""
import numpy as np
import pytest
import yaml

from fixture_planner_node.batch import FAILED, FEASIBLE, INFEASIBLE, Job, Scenario, apply_scenario, run_job, sweep
from fixture_planner_node.errors import CatalogueError
from fixture_planner_node.products import load_product
from fixture_planner_node.resolve import load_evaluator

SMALL = dict(init="random", seeds=20, iterations=8)


def test_a_scenario_scales_each_stage_mass_and_shifts_its_cog_leaving_the_product_unchanged(make_product):
    folder = make_product([{"mass_kg": 1.0, "cog_m": [0.0, 0.0, 0.005]}, {"mass_kg": 0.8, "cog_m": [0.01, 0.0, 0.005]}])
    prod = load_product(folder)
    sc = Scenario("x", mass_scale=(1.5, 2.0), cog_offset_m=((0.002, 0.0, 0.0), (0.0, -0.003, 0.001)))
    var = apply_scenario(prod, sc)
    assert [s.mass for s in var.stages] == pytest.approx([1.5, 1.6])
    np.testing.assert_allclose(var.stages[0].cog, [0.002, 0.0, 0.005])
    np.testing.assert_allclose(var.stages[1].cog, [0.01, -0.003, 0.006])
    assert [s.mass for s in prod.stages] == [1.0, 0.8]  # the original is untouched
    np.testing.assert_allclose(prod.stages[1].cog, [0.01, 0.0, 0.005])
    ev = load_evaluator(var)  # the evaluator plans with the variant's mass and CoG
    assert [s.mass for s in ev.stages] == pytest.approx([1.5, 1.6])
    np.testing.assert_allclose(ev.stages[1].cog, [0.01, -0.003, 0.006])
    one = apply_scenario(prod, Scenario("y", 0.5, (0.0, 0.001, 0.0)))
    assert [s.mass for s in one.stages] == pytest.approx([0.5, 0.4])
    np.testing.assert_allclose([s.cog[1] for s in one.stages], [0.001, 0.001])


def test_a_per_stage_list_must_match_the_stages(make_product):
    prod = load_product(make_product([{}, {}, {}]))
    with pytest.raises(CatalogueError, match=r"cat.yaml: entries.0.mass_scale: \[1.0, 2.0\] has 2 values; the "
                                             r"product has 3 stages"):
        apply_scenario(prod, Scenario("a", (1.0, 2.0)), "cat.yaml: entries.0")
    with pytest.raises(CatalogueError, match="cog_offset_m: .* has 2 offsets; the product has 3 stages"):
        apply_scenario(prod, Scenario("a", 1.0, ((0, 0, 0), (0, 0, 0))))


def test_sweep_is_every_mass_scale_with_every_offset_with_distinct_names():
    s = sweep([0.9, 1.1], [[0, 0, 0], [0.005, 0, 0], [0, -0.0025, 0]])
    assert [(x.mass_scale, x.cog_offset_m) for x in s] == [
        (k, tuple(d)) for k in (0.9, 1.1) for d in ([0, 0, 0], [0.005, 0, 0], [0, -0.0025, 0])]
    assert len({x.name for x in s}) == 6 and s[1].name == "m0.9_cog+5+0+0mm" and s[5].name == "m1.1_cog+0-2.5+0mm"


def test_run_job_reports_a_broken_product_and_an_infeasible_one_and_plans_a_good_one(
        make_product, blocked_product, tiny_search_overrides):
    good = make_product([{}, {}])
    broken = make_product([{}])
    data = yaml.safe_load((broken / "product.yaml").read_text())
    data["stages"][0]["mass_kg"] = -2.0
    (broken / "product.yaml").write_text(yaml.safe_dump(data))
    base = dict(seed=0, where="cat.yaml: entries.0", search=tiny_search_overrides, **SMALL)
    r = run_job(Job(0, "broken", str(broken), Scenario(), **base))
    assert r.status == FAILED and r.layout is None
    assert "product.yaml: stages.0.mass_kg" in r.reason and "-2.0" in r.reason
    r = run_job(Job(1, "blocked", str(blocked_product), Scenario(), **base))
    assert r.status == INFEASIBLE and r.layout is None and "stage 1 ('shifted') failed tipping" in r.reason
    r = run_job(Job(2, "good", str(good), Scenario("heavy", 1.5, (0.004, 0.0, 0.0)), **base))
    assert r.status == FEASIBLE and r.reason == ""
    assert r.layout["scenario"] == {"name": "heavy", "mass_scale": 1.5, "cog_offset_m": [0.004, 0.0, 0.0]}
    assert r.layout["success"] and r.layout["all_feasible"] and r.J == r.layout["J"]
    # the layout is scored under the variant: re-evaluating it there gives its J
    ev = load_evaluator(apply_scenario(load_product(good), Scenario("heavy", 1.5, (0.004, 0.0, 0.0))),
                        overrides={"search": tiny_search_overrides})
    from fixture_planner_node.layout_io import layout_from_dict

    lay = layout_from_dict(r.layout)
    rep = ev.evaluate_layout(lay.positions, lay.model_indices(ev.models.names))
    assert rep.all_feasible and rep.J == pytest.approx(r.J, abs=1e-9)
    assert [s.mass_kg for s in rep.stages] == pytest.approx([1.5, 1.5])


def test_a_time_budget_ends_a_full_size_plan_early_with_its_best_so_far(make_product):
    # the packaged search (the default method's 120,000 evaluations) under a 2 s budget
    from fixture_planner_node.config import load_config

    r = run_job(Job(0, "plate", str(make_product([{}, {}])), Scenario(), 0, "x", time_budget_s=2.0))
    assert r.status in (FEASIBLE, INFEASIBLE), r.reason
    assert r.details["stopped_at_budget"]
    if r.status == FEASIBLE:
        assert r.reason == "stopped at the time budget"
    # the configured evaluations were not all spent (init + bo is the search's count: the other keys
    # split the same evaluations by evolve phase, and verify re-evaluates the best)
    n = r.details["n_evaluations"]
    assert n["init"] + n["bo"] == sum(n[k] for k in ("screen", "cma", "polish", "expand"))
    assert n["init"] + n["bo"] < load_config().search.evolve.evaluations
