"""repair.plan.repair_layout: re-check from a stage on with measured properties, repair with the
cheapest change, and every bad request refused. Feasibility of a result is checked independently:
the product's stages rebuilt with the measured mass and CoG, a fresh evaluator, the written layout."""
import dataclasses
import json

import numpy as np
import pytest

from fixture_planner_node.config import load_config
from fixture_planner_node.layout_io import layout_from_dict, read_layout
from fixture_planner_node.physics.evaluator import Evaluator
from fixture_planner_node.repair import (MeasuredError, RepairRequestError, measured_from_dict, repair_layout)
from fixture_planner_node.resolve import load_evaluator
from pathlib import Path

EXAMPLES = Path(__file__).parents[2] / "examples"


def _independent(product, props, layout_dict, stages, retracted=(), weak=(), factors=(1.0, 1.0)):
    """Per stage (feasible, quality) of the written layout on a product whose stages carry ``props``
    {index: (mass, cog)}: a retracted hand touches nothing (taken off the product), a weak hand's
    capacities scaled."""
    stg = list(product.stages)
    for s, (m, c) in props.items():
        stg[s] = dataclasses.replace(stg[s], mass=float(m), cog=np.asarray(c, float))
    prod = dataclasses.replace(product, stages=stg)
    ev = Evaluator(prod, load_config(product=prod))
    lay = layout_from_dict(layout_dict)
    pos = lay.positions.copy()
    for hid in retracted:
        pos[lay.ids.index(hid), :2] = [5.0, 5.0]
    scale = np.ones((3, 2))
    for hid in weak:
        scale[lay.ids.index(hid)] = factors
    rep = ev.evaluate_layout(pos, lay.model_indices(ev.models.names), hand_ids=lay.ids, capacity_scale=scale)
    return [(rep.stages[s].feasible, rep.stages[s].quality) for s in stages]


@pytest.fixture
def shaver(evaluators):
    return evaluators.get("shaver"), read_layout(EXAMPLES / "shaver_layout.json")


def _shift(product, s, dx, dy, ratio=1.0):
    st = product.stages[s]
    return {"stages": {str(s): {"mass_kg": st.mass * ratio, "cog_m": [st.cog[0] + dx, st.cog[1] + dy, st.cog[2]]}}}


def test_no_repair_needed_returns_the_layout_unchanged(shaver):
    ev, lay = shaver
    res = repair_layout(ev, lay, 1, measured_from_dict(_shift(ev.product, 1, 0.002, 0.0, 1.2), ev.product))
    assert res.success and not res.repaired and res.moved_hands == [] and res.cost == 0.0
    assert res.layout["moved_hands"] == [] and res.layout["changed_models"] == []
    assert res.reason.startswith("no repair needed")
    assert res.layout["hands"] == lay.to_dict()["hands"]
    assert res.layout["current_stage"] == 1 and [s["index"] for s in res.layout["stages"]] == [1, 2, 3]
    assert res.evaluated == 0


def test_a_cog_shift_that_breaks_stage_2_is_repaired_with_fewer_moves_than_a_replan(shaver, tiny_search):
    ev, lay = shaver
    data = _shift(ev.product, 2, 0.0, -0.012)
    (m2, c2) = (data["stages"]["2"]["mass_kg"], np.array(data["stages"]["2"]["cog_m"]))
    # by hand: stage 3 keeps the measured excess first moment (no excess mass: the same shift of m_2 c_2)
    st2, st3 = ev.product.stages[2], ev.product.stages[3]
    c3 = (st3.mass * np.asarray(st3.cog) + m2 * c2 - st2.mass * np.asarray(st2.cog)) / st3.mass
    props = {2: (m2, c2), 3: (st3.mass, c3)}
    before = _independent(ev.product, props, lay.to_dict(), [2, 3])
    assert not before[0][0]                                          # stage 2 infeasible as it stands
    res = repair_layout(ev, lay, 2, measured_from_dict(data, ev.product))
    assert res.success and res.repaired
    assert "stage 2 (battery_removed) infeasible: tipping" in res.reason
    assert 1 <= len(res.moved_hands) < 3 and res.changed_models == [] and res.retracted_hands == []
    after = _independent(ev.product, props, res.layout, [2, 3])
    assert all(f for f, _ in after) and min(q for _, q in after) >= 0.5
    # the hands not moved stay where they were, to the digit; the moved ones sit on G_0
    for h_in, h_out in zip(lay.to_dict()["hands"], res.layout["hands"]):
        if h_in["id"] not in res.moved_hands:
            assert h_out == h_in
        else:
            d = np.hypot(*(ev.domain_points[:, :2] - h_out["position"][:2]).T).min()
            assert d < 1e-9 and h_out["position"] != h_in["position"]
    # a full re-plan on the measured product moves every hand
    from fixture_planner_node.search import plan

    stg = list(ev.product.stages)
    for s, (m, c) in props.items():
        stg[s] = dataclasses.replace(stg[s], mass=float(m), cog=np.asarray(c, float))
    prod = dataclasses.replace(ev.product, stages=stg)
    re = plan(Evaluator(prod, load_config(product=prod)), seed=0, init="random", seeds=20, iterations=10,
              search=tiny_search)
    old = {h["id"]: h["position"][:2] for h in lay.to_dict()["hands"]}
    replan_moved = [h for h in re.layout["hands"] if np.hypot(*(np.subtract(h["position"][:2], old[h["id"]]))) > 1e-3]
    assert len(res.moved_hands) < len(replan_moved)


def test_quality_below_the_threshold_triggers_a_repair_that_reaches_it(shaver):
    ev, lay = shaver
    data = _shift(ev.product, 2, -0.01, -0.01)
    ev_hi = load_evaluator(ev.product, overrides={"repair": {"min_stage_quality": 0.7}})
    res = repair_layout(ev_hi, lay, 2, measured_from_dict(data, ev.product))
    assert "quality Q = " in res.reason and "< min_stage_quality 0.7" in res.reason
    assert res.success and res.repaired
    assert all(s["feasible"] and s["quality"] >= 0.7 for s in res.layout["stages"])
    # the stage that triggered it was feasible: only its quality was short
    assert all(s["feasible"] for s in res.layout["repair"]["before"]["stages"] if s["index"] == 2)


def _plate(make_product, shapes):
    op = {"type": "screw_removal", "name": "screw", "point_m": [0.0, 0.0, 0.01], "force_n": [0, 0, -5.0],
          "torque_nm": 0.2}
    mesh = shapes.plate_mesh(0.09, 0.09)
    return make_product([{"name": "intact", "mesh": mesh, "mass_kg": 0.5},
                         {"name": "screw", "mesh": mesh, "mass_kg": 0.5, "operations": [op]}])


PLATE = {"product": "plate", "hands": [{"id": 1, "model": "SGB40", "position": [-0.06, -0.01, 0.0]},
                                       {"id": 2, "model": "SGB40", "position": [0.06, -0.01, 0.0]},
                                       {"id": 3, "model": "SGB40", "position": [0.0, 0.07, 0.0]}]}


def test_a_weak_hand_is_retracted_when_that_suffices(make_product, shapes):
    # hand 3 lost vacuum: with no torsion capacity left it fails the screw's 0.2 N*m; lowered out of
    # contact, hands 1 and 2 (CoG 10 mm off their line, inside their 20 mm suction circles) carry it
    folder = _plate(make_product, shapes)
    over = {"weak_hands": {"suction_factor": 0.5, "torsion_factor": 0.0}, "max_candidates": 20000}
    ev = load_evaluator(folder, overrides={"repair": over})
    lay = layout_from_dict(json.loads(json.dumps(PLATE)))
    weak = measured_from_dict({"stages": {}, "weak_hands": [3]}, ev.product)
    res = repair_layout(ev, lay, 1, weak)
    assert res.success and res.retracted_hands == [3] and res.moved_hands == [] and res.cost == 1.0
    assert "hand 3 torsion" in res.reason
    h3 = res.layout["hands"][2]
    assert h3["position"][:2] == PLATE["hands"][2]["position"][:2] and h3["position"][2] == pytest.approx(0.0 - 0.02)
    assert _independent(ev.product, {}, res.layout, [1], retracted=[3])[0][0]
    assert not _independent(ev.product, {}, res.layout, [1], weak=[3], factors=(0.5, 0.0))[0][0]
    # with heights dearer than models the same weak hand gets a new balloon instead: both work, the
    # cost decides
    ev2 = load_evaluator(folder, overrides={"repair": dict(over, costs={"height_per_hand": 20.0})})
    res2 = repair_layout(ev2, lay, 1, weak)
    assert res2.success and res2.retracted_hands == [] and res2.changed_models == [3] and res2.cost == 5.0
    assert _independent(ev.product, {}, res2.layout, [1])[0][0]
    # the next stage's re-check keeps hand 3 out of contact, also once the layout went through a
    # FixtureLayout message (hands only: the lowered z says it)
    hands_only = layout_from_dict({"product": "plate", "hands": res.layout["hands"]})
    again = repair_layout(ev, hands_only, 1, weak)
    assert again.success and not again.repaired and again.retracted_hands == [3]
    assert "retracted already" in again.reason and again.layout["hands"] == res.layout["hands"]
    # from stage 0 (all three hands needed) nothing may be retracted
    res0 = repair_layout(ev, lay, 0, weak)
    assert res0.retracted_hands == []


def test_no_feasible_repair_says_so_and_keeps_the_layout(make_product, shapes):
    folder = _plate(make_product, shapes)
    ev = load_evaluator(folder, overrides={"repair": {"max_candidates": 3000}})
    lay = layout_from_dict(json.loads(json.dumps(PLATE)))
    corner = {"stages": {"1": {"mass_kg": 0.5, "cog_m": [0.09, 0.09, 0.005]}}}  # on the plate's corner
    res = repair_layout(ev, lay, 1, measured_from_dict(corner, ev.product))
    assert not res.success and not res.repaired
    assert res.reason.startswith("no feasible repair") and "stage 1 (screw) infeasible: tipping" in res.reason
    assert res.layout["hands"] == PLATE["hands"] and res.layout["repair"]["feasible"] is False
    assert 0 < res.evaluated <= 3000


def test_cancel_repairs_nothing(shaver):
    ev, lay = shaver
    res = repair_layout(ev, lay, 2, measured_from_dict(_shift(ev.product, 2, 0.0, -0.012), ev.product),
                        should_stop=lambda: True)
    assert res.cancelled and not res.repaired and res.moved_hands == [] and "cancelled" in res.reason


def test_bad_requests_are_refused(shaver, evaluators):
    ev, lay = shaver
    m = measured_from_dict({"stages": {}}, ev.product)
    done = layout_from_dict(dict(lay.to_dict(), current_stage=2), "L.json")
    with pytest.raises(RepairRequestError, match=r"from_stage: 1 is a stage already done: the layout L.json is in "
                                                 r"use from stage 2 \(current_stage = 2\)"):
        repair_layout(ev, done, 1, m)
    for bad in (4, -1):
        with pytest.raises(RepairRequestError, match=rf"from_stage: {bad} is not a stage of the product 'shaver'"):
            repair_layout(ev, lay, bad, m)
    other = layout_from_dict(dict(lay.to_dict(), product="screwdriver"), "L.json")
    with pytest.raises(Exception, match=r"L.json: product: the layout is for 'screwdriver'"):
        repair_layout(ev, other, 1, m)
    with pytest.raises(MeasuredError, match=r"weak_hands.0: the layout has no hand 5"):
        measured_from_dict({"stages": {}, "weak_hands": [5]}, ev.product, lay.ids)
    with pytest.raises(Exception, match=r"L.json: retracted_hands.0: the layout has no hand 7"):
        repair_layout(ev, layout_from_dict(dict(lay.to_dict(), retracted_hands=[7]), "L.json"), 1, m)
    # a repaired layout is in use from its stage: repairing it again from an earlier one is refused
    res = repair_layout(ev, lay, 2, measured_from_dict(_shift(ev.product, 2, 0.0, -0.012), ev.product))
    with pytest.raises(RepairRequestError, match="stage already done"):
        repair_layout(ev, layout_from_dict(res.layout), 1, m)


@pytest.mark.parametrize("product", ["screwdriver", "shaver"])
def test_a_hand_that_lost_vacuum_is_not_trusted_with_the_pulls_again(evaluators, product):
    # the twin's weak hand lost vacuum under the pulls of stage 0; with the packaged weak-hand model
    # the re-check at stage 1 must stop relying on its suction (retract, re-model or move around it),
    # not call the layout holding while the same pulls come again
    ev, lay = evaluators.get(product), read_layout(EXAMPLES / f"{product}_layout.json")
    weak = measured_from_dict({"stages": {}, "weak_hands": [2]}, ev.product)
    stages = list(range(1, ev.n_stages))
    # as it stands the layout needs hand 2's suction somewhere from stage 1 on
    assert not all(f for f, _ in _independent(ev.product, {}, lay.to_dict(), stages, weak=[2], factors=(0.0, 0.0)))
    res = repair_layout(ev, lay, 1, weak)
    assert res.success and res.repaired, res.reason
    assert "weak hands [2]" in res.reason
    still_weak = [] if 2 in res.changed_models else [2]
    after = _independent(ev.product, {}, res.layout, stages, retracted=res.retracted_hands, weak=still_weak,
                         factors=(0.0, 0.0))
    assert all(f for f, _ in after) and all(np.isfinite(q) for _, q in after)
