"""Whole planning runs (loop/planner.py) with tiny budgets: layout JSON, statistics, determinism,
cancel, bad input, objects in (not names)."""
import json

import numpy as np
import pytest

from fixture_planner_node.config import load_config
from fixture_planner_node.errors import FixturePlannerError
from fixture_planner_node.layout_io import layout_from_dict
from fixture_planner_node.resolve import load_evaluator
from fixture_planner_node.search import plan


def test_plan_returns_a_verified_layout_with_statistics(evaluators, tiny_search):
    ev = evaluators.get("shaver")
    res = plan(ev, search=tiny_search, seed=2, init="ddpm", seeds=30, iterations=40)
    assert res.success and not res.cancelled and res.evaluator is ev
    lay = res.layout
    # the layout JSON is a valid layout file and re-evaluates to the reported numbers
    L = layout_from_dict(json.loads(json.dumps(lay)), "plan")
    rep = ev.evaluate_layout(L.positions, L.model_indices(ev.models.names), weights="J4")
    assert rep.all_feasible and lay["all_feasible"]
    assert rep.J == pytest.approx(lay["J"]) and rep.C == pytest.approx(lay["C"]) and rep.Q == pytest.approx(lay["Q"])
    assert [s["quality"] for s in lay["stages"]] == pytest.approx([s.quality for s in rep.stages])
    assert lay["weights"] == "J4" and lay["seed"] == 2 and lay["init"] == "ddpm"
    # x* is the best all-stage-feasible record of the whole archive (independent recomputation)
    a = res.archive
    rows = np.arange(len(a))
    ver = ev.evaluate_batch(a.positions(rows), a.models, "J4")
    assert lay["J"] == pytest.approx(ver.J[ver.all_feasible].max())
    # statistics over exactly the BO evaluations (seeds excluded)
    st = lay["statistics"]
    bo = res.bo_rows
    assert st["n"] == len(bo) == 40
    assert set(a.phase_names()[bo]) == {"bo"}
    assert st["r44_percent"] == pytest.approx(100 * ver.all_feasible[bo].mean())
    assert st["J_top"] == pytest.approx(np.sort(ver.J[bo])[::-1][:100].mean())
    assert st["n_evaluations"]["bo"] == 40
    # BO never re-evaluates a candidate
    assert len(np.unique(a.key[bo])) == len(bo)
    assert not np.isin(a.key[bo], a.key[res.seed_rows]).any()


def test_same_seed_same_layout_json(evaluators, tiny_search):
    """The same seed plans the same layout, with the same evaluator object or a freshly built one."""
    cached, fresh = evaluators.get("shaver"), load_evaluator("shaver")
    runs = [plan(ev, search=tiny_search, seed=s, init="ddpm", seeds=20, iterations=15)
            for ev, s in ((cached, 5), (fresh, 5), (cached, 6))]
    texts = [json.dumps(r.layout, sort_keys=True) for r in runs]
    assert texts[0] == texts[1]
    assert texts[0] != texts[2]


def test_random_init_and_cancel_returns_best_so_far(evaluators, tiny_search):
    calls = {"n": 0, "phases": []}

    def stop():
        calls["n"] += 1
        return calls["n"] > 12

    def progress(phase, i, total, best):
        calls["phases"].append((phase, i, total))

    res = plan(evaluators.get("shaver"), search=tiny_search, seed=1, init="random", seeds=40, iterations=500,
               progress=progress, should_stop=stop)
    assert res.cancelled
    assert 0 < res.n_evaluations["bo"] < 500
    assert res.layout is not None and res.message.startswith("cancelled")
    assert res.layout["success"] == res.success == bool(res.archive.all_feasible.any())
    assert [p for p, _, _ in calls["phases"]][0] == "init" and ("verify", 1, 1) in calls["phases"]
    assert sum(1 for p, _, _ in calls["phases"] if p == "bo") == res.n_evaluations["bo"] + 1


def test_blocked_stage_is_reported_not_hidden(blocked_product, tiny_search):
    res = plan(load_evaluator(blocked_product), search=tiny_search, seed=0, seeds=20, iterations=15)
    assert not res.success
    assert not res.layout["all_feasible"] and res.layout["success"] is False
    assert res.message.startswith("no all-stage-feasible layout: stage 1 ('shifted') failed tipping in 100 %")
    st1 = res.diagnosis["stages"][1]
    assert st1["infeasible_fraction"] == 1.0 and st1["checks"]["tipping"] == 1.0
    assert res.diagnosis["stages"][0]["infeasible_fraction"] < 1.0


def test_bad_arguments(evaluators):
    from fixture_planner_node.errors import ConfigError, FixturePlannerError, ProductError

    ev = evaluators.get("shaver")
    with pytest.raises(FixturePlannerError, match="init must be"):
        plan(ev, init="bogus")
    with pytest.raises(FixturePlannerError, match="seeds must be >= 1"):
        plan(ev, seeds=-3)
    # names are resolved at the edge, never by plan()
    with pytest.raises(TypeError, match="load_evaluator"):
        plan("shaver")
    with pytest.raises(TypeError, match="SearchConfig"):
        plan(ev, search={"bo": {"alpha_acq": 0.5}})
    with pytest.raises(ProductError):
        load_evaluator("no_such_product_xyz")
    with pytest.raises(ConfigError, match=r"^overrides: search.bo.alpha_acq: .*\(got 1.5\)"):
        load_evaluator("shaver", overrides={"search": {"bo": {"alpha_acq": 1.5}}})


def test_search_section_is_the_evaluators_unless_given(evaluators, tiny_config):
    """plan() runs the search section of the evaluator's configuration; ``search=`` replaces it."""
    tiny = load_config(tiny_config)
    res = plan(load_evaluator("shaver", tiny_config), seed=0, seeds=10, iterations=3)
    assert res.ddpm.rounds_done == tiny.search.ddpm.rounds
    assert len(res.ddpm.generated[0]) == tiny.search.ddpm.samples_per_round
    packaged = evaluators.get("shaver")
    assert packaged.config.search.ddpm.rounds != tiny.search.ddpm.rounds
    again = plan(packaged, search=tiny.search, seed=0, seeds=10, iterations=3)
    assert json.dumps(again.layout, sort_keys=True) == json.dumps(res.layout, sort_keys=True)


# ---------------------------------------------------------------------- methods and time budget
@pytest.mark.parametrize("init, seed, hands, J", [
    # recorded with the planner before the methods existed (commit 66159a7): the paper method is unchanged
    ("random", 2, [["SGB20", [0.027, 0.007, 0.0]], ["SGB10", [0.073, -0.005, 0.0]], ["SGB40", [0.139, -0.004, 0.006]]],
     0.4013826298204046),
    ("ddpm", 1, [["SGB20", [0.014, 0.015, 0.0]], ["SGB20", [0.101, 0.016, 0.0]], ["SGB20", [0.141, -0.014, 0.006]]],
     0.9355495093541344),
])
def test_paper_method_gives_the_same_layout_as_before(evaluators, tiny_search, init, seed, hands, J):
    res = plan(evaluators.get("shaver"), search=tiny_search, seed=seed, init=init, seeds=30, iterations=20,
               method="paper")
    assert [[h["model"], h["position"]] for h in res.layout["hands"]] == hands
    assert res.layout["J"] == pytest.approx(J, abs=1e-12)
    assert res.method == "paper" and res.layout["method"] == "paper" and not res.budget_spent


def test_method_selection(evaluators, tiny_search):
    ev = evaluators.get("shaver")
    with pytest.raises(FixturePlannerError, match="method must be one of evolve, paper or 'default', got 'bogus'"):
        plan(ev, search=tiny_search, method="bogus")
    # no method: the configured search.method
    evolve_cfg = tiny_search.model_copy(update={"method": "evolve"})
    res = plan(ev, search=evolve_cfg, seed=0, evaluations=3000)
    assert res.method == "evolve" and res.evolve is not None and res.bo is None and res.ddpm is None
    res = plan(ev, search=tiny_search, seed=0, seeds=10, iterations=3, method="default")
    assert res.method == "paper" and res.evolve is None and len(res.bo_rows) == 3
    with pytest.raises(FixturePlannerError, match="time_budget_s must be a finite number"):
        plan(ev, search=tiny_search, time_budget_s=-1.0)


def test_paper_method_returns_the_best_so_far_at_the_time_budget(evaluators, tiny_search):
    ev = evaluators.get("shaver")
    # 8 s of wall time: long enough for the 30 random seeds on a busy machine (at load 20, 2 s ended
    # before the first BO iteration), far short of 100000 BO iterations (milliseconds each)
    res = plan(ev, search=tiny_search, seed=0, init="random", seeds=30, iterations=100000, time_budget_s=8.0,
               method="paper")
    assert res.budget_spent and not res.cancelled and 0 < len(res.bo_rows) < 100000
    assert res.timings_s["init"] + res.timings_s["bo"] < 8.0 + 10.0
    assert res.message.startswith("time budget of 8 s spent; best so far")
    assert res.layout is not None and res.layout["time_budget_s"] == 8.0
