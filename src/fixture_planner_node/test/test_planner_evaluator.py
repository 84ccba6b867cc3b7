"""Cross-stage evaluator on synthetic plate products whose physics is derived by hand."""
import math

import numpy as np
import pytest

from fixture_planner_node.errors import LayoutError
from fixture_planner_node.physics.evaluator import Evaluator
from fixture_planner_node.resolve import load_evaluator

G0 = 9.81
SGB30 = 2  # index in the default model table
F_CAP = 57.0 / 2.0  # F_suc / alpha_sf of SGB30 with the configured alpha_sf = 2
T_CAP = 0.17


def _pull(fz, torque=0.0, point=(0.0, 0.0, 0.01), name="pull"):
    return {"type": "component_removal", "name": name, "grip_point_m": list(point), "force_n": [0.0, 0.0, fz],
            "torque_nm": torque}


def _eval(folder, pos, models=(SGB30,) * 3):
    ev = load_evaluator(folder)
    return ev, ev.evaluate_layout(np.asarray(pos, float), list(models))


def test_three_equal_hands_at_the_centroid_carry_a_third_each(make_product, shapes):
    folder = make_product([{"mass_kg": 1.2}])
    ev, rep = _eval(folder, shapes.triangle(0.10))
    st = rep.stages[0]
    assert st.feasible and st.active_hands == [1, 2, 3] and st.failed_checks == []
    f = [h.force_n for h in st.loads[0].hands]
    assert f == pytest.approx([1.2 * G0 / 3] * 3, rel=1e-9)
    # tipping margin: distance to the nearest triangle edge plus the suction radius
    assert st.tipping_margin_m == pytest.approx(shapes.edge_margin([0, 0], shapes.triangle(0.10), 0.015), abs=1e-9)
    assert np.allclose([h.mapped_position for h in st.hands], shapes.triangle(0.10), atol=1e-12)
    assert rep.all_feasible and rep.C == 1.0 and rep.J > 0.8


def test_cog_outside_the_support_region_is_infeasible(make_product, shapes):
    folder = make_product([{"cog_m": [0.085, 0.0, 0.005]}])
    ev, rep = _eval(folder, shapes.triangle(0.10))
    st = rep.stages[0]
    assert not st.feasible and st.quality == 0.0
    assert st.tipping_margin_m < 0
    assert any(c.startswith("tipping") for c in st.failed_checks)
    # CoG 85 mm from the centre, the hull reaches 58 + 15 mm on +x: margin = -(85 - 73) mm
    assert st.tipping_margin_m == pytest.approx(-(0.085 - 0.058 - 0.015), abs=1e-9)
    assert 0 < st.violation <= 1 and rep.stages[0].soft_feasibility == pytest.approx(math.exp(-3.0 * st.violation))


@pytest.mark.parametrize("margin_n, feasible", [(-0.5, True), (+0.5, False)])
def test_tensile_demand_beyond_suction_capacity_is_infeasible(make_product, margin_n, feasible, shapes):
    # pulling up at the CoG with F: each hand f = (M g - F) / 3 >= -F_suc / alpha_sf  <=>  F <= M g + 3 F_cap
    limit = 1.0 * G0 + 3 * F_CAP
    folder = make_product([{"operations": [_pull(limit + margin_n)]}])
    ev, rep = _eval(folder, shapes.triangle(0.10))
    st = rep.stages[0]
    f = [h.force_n for h in st.loads[1].hands]
    assert f == pytest.approx([(G0 - limit - margin_n) / 3] * 3, rel=1e-9)
    assert st.feasible is feasible
    assert st.loads[1].feasible is feasible and st.loads[0].feasible
    if not feasible:
        assert sum("tensile demand" in c for c in st.failed_checks) == 3
        assert st.components["r_stab"] == pytest.approx(0.5)  # gravity case passes, the pull fails


@pytest.mark.parametrize("n_active", [3, 2])
def test_torsion_is_split_equally(make_product, n_active, shapes):
    torque = 0.3
    # a second stage where hand 3 has lost its support (plate cut away around it)
    pos = shapes.triangle(0.10)
    hole = (pos[2][0] - 0.03, pos[2][0] + 0.03, pos[2][1] - 0.03, pos[2][1] + 0.03)
    stages = [{"operations": [_pull(0.0, torque)]},
              {"mesh": shapes.plate_mesh(hole=hole), "operations": [_pull(0.0, torque)], "cog_m": [0.0, 0.02, 0.005]}]
    folder = make_product(stages)
    ev, rep = _eval(folder, pos)
    st = rep.stages[0 if n_active == 3 else 1]
    assert len(st.active_hands) == n_active
    mu = [h.torsion_nm for h in st.loads[1].hands]
    expect = [-torque / n_active] * n_active + [0.0] * (3 - n_active)
    assert mu == pytest.approx(expect)


@pytest.mark.parametrize("torque, feasible", [(3 * T_CAP - 0.005, True), (3 * T_CAP + 0.005, False)])
def test_torsion_capacity(make_product, torque, feasible, shapes):
    folder = make_product([{"operations": [_pull(0.0, torque, name="twist")]}])
    ev, rep = _eval(folder, shapes.triangle(0.10))
    assert rep.stages[0].feasible is feasible
    if not feasible:
        assert all("torsion" in c for c in rep.stages[0].failed_checks)


def test_each_operation_is_evaluated_on_its_own(make_product, shapes):
    # two screw pushes of 18 N (inside and outside the hull) and two 50 N pulls at the CoG: each pull
    # alone leaves every hand at (M g - 50) / 3 = -13.4 N > -28.5 N; together they would exceed it
    ops = [{"type": "screw_removal", "name": f"s{i}", "point_m": [x, 0.0, 0.01], "force_n": [0.0, 0.0, -18.0],
            "torque_nm": 0.0} for i, x in enumerate((0.0, 0.09))]
    ops += [_pull(50.0, name="p0"), _pull(50.0, name="p1")]
    folder = make_product([{"operations": ops}])
    ev, rep = _eval(folder, shapes.triangle(0.10))
    st = rep.stages[0]
    assert [ld.name for ld in st.loads] == ["gravity only", "s0", "s1", "p0", "p1"]
    tri = np.array(shapes.triangle(0.10))
    A = np.vstack([np.ones(3), tri[:, 1], -tri[:, 0]])
    for ld, x in zip(st.loads[1:3], (0.0, 0.09)):
        w = np.array([-G0 - 18.0, 0.0, -(x * -18.0)])  # F_z, M_x, M_y with (p - C) x F
        assert [h.force_n for h in ld.hands] == pytest.approx(np.linalg.solve(A, -w))
    # the push at x = +0.09 lies outside the hull: the two far hands go tensile; at the centre none
    assert min(h.force_n for h in st.loads[2].hands) < 0 < min(h.force_n for h in st.loads[1].hands)
    for ld in st.loads[3:]:
        assert [h.force_n for h in ld.hands] == pytest.approx([(G0 - 50.0) / 3] * 3)
    assert st.feasible and st.components["r_stab"] == 1.0


def test_cog_uncertainty_enters_r_stab_not_feasibility(make_product, shapes):
    # nominal CoG inside with 10 mm margin; the +x case moves it out
    pos = shapes.triangle(0.10)
    edge = 0.058 + 0.015  # hull extent on +x (vertex at 58 mm)
    cog = [edge - 0.010, 0.0, 0.005]
    folder = make_product([{"cog_m": cog}], evaluator={"physics": {"cog_uncertainty_offsets_m": [[0.02, 0, 0]]}})
    ev, rep = _eval(folder, pos)
    st = rep.stages[0]
    assert st.feasible
    assert st.tipping_margin_m == pytest.approx(0.010, abs=1e-9)
    assert st.tipping_margin_cases_m[0] == pytest.approx(-0.010, abs=1e-9)
    assert st.components["r_stab"] == pytest.approx(0.5)
    q = ev.config.quality
    assert st.components["S_stab"] == pytest.approx((q.eps_stab + (1 - q.eps_stab) * 0.5) ** q.gamma_stab)


def test_objective_falls_with_an_infeasible_later_stage(make_product, shapes):
    pos = shapes.triangle(0.10)
    hole = (pos[2][0] - 0.03, pos[2][0] + 0.03, pos[2][1] - 0.03, pos[2][1] + 0.03)
    # stage 1 loses hand 3; with the CoG off the line of hands 1-2 it tips
    folder_bad = make_product([{}, {"mesh": shapes.plate_mesh(hole=hole), "cog_m": [0.0, 0.0, 0.005]}])
    folder_ok = make_product([{}, {"cog_m": [0.0, 0.0, 0.005]}])
    ev_bad, bad = _eval(folder_bad, pos)
    ev_ok, ok = _eval(folder_ok, pos)
    assert ok.all_feasible and not bad.all_feasible
    assert bad.stages[0].feasible and not bad.stages[1].feasible
    assert bad.stages[1].active_hands == [1, 2]
    w = ev_bad.config.objective.weights("J4")
    beta, gamma = ev_bad.config.objective.beta, ev_bad.config.objective.gamma_q
    c1 = math.exp(-beta * bad.stages[1].violation)
    C = w.w_mean_c * (1 + c1) / 2 + w.w_min_c * c1
    q0 = bad.stages[0].quality
    assert bad.C == pytest.approx(C)
    assert bad.Q_rob == pytest.approx(q0)  # the only feasible stage: worst = mean = Q_0
    assert bad.J == pytest.approx(w.w_c * C + w.w_q * C ** gamma * q0)
    assert bad.J < ok.J


def test_batch_agrees_with_the_detailed_report(make_product, shapes):
    folder = make_product([{"operations": [_pull(20.0, 0.2)]}, {"cog_m": [0.01, -0.01, 0.005]}],
                          evaluator={})  # default CoG-uncertainty cases
    ev = load_evaluator(folder)
    rng = np.random.default_rng(4)
    pos = ev.sample_domain(rng, 60)
    pos[:20] = np.array(shapes.triangle(0.10))[None] + rng.normal(scale=0.01, size=(20, 3, 3))
    mdl = rng.integers(0, len(ev.models), size=(60, 3))
    res = ev.evaluate_batch(pos, mdl, weights="J7")
    assert res.feasible[:, 0].any()
    for k in range(60):
        rep = ev.evaluate_layout(pos[k], mdl[k], weights="J7")
        assert res.J[k] == pytest.approx(rep.J)
        assert [s.feasible for s in rep.stages] == res.feasible[k].tolist()
        assert [s.quality for s in rep.stages] == pytest.approx(res.quality[k])
    assert np.all((res.proxy >= 0) & (res.proxy <= 1))
    assert np.all(res.violation[res.feasible] == 0)


def test_mapping_uses_the_stage_candidate_height_and_d_map(make_product, shapes):
    folder = make_product([{}])
    ev = load_evaluator(folder)
    pos = np.array(shapes.triangle(0.10, z=0.123))
    res = ev.evaluate_batch(pos[None], np.full((1, 3), SGB30))
    assert np.allclose(res.mapped0[0, :, 2], 0.0)  # the plate bottom, not the input z
    off = pos.copy()
    off[0, :2] = [0.25, 0.25]  # beyond the plate: no candidate within 1 mm
    res = ev.evaluate_batch(off[None], np.full((1, 3), SGB30))
    assert np.isnan(res.mapped0[0, 0]).all() and not res.valid0[0, 0] and not res.feasible[0, 0]


def test_bad_candidate_arrays(make_product):
    ev = load_evaluator(make_product([{}]))
    with pytest.raises(LayoutError, match="shape"):
        ev.evaluate_batch(np.zeros((4, 2, 3)), np.zeros((4, 2), int))
    with pytest.raises(LayoutError, match="model indices"):
        ev.evaluate_batch(np.zeros((1, 3, 3)), np.array([[0, 1, 9]]))
    with pytest.raises(LayoutError, match="non-finite"):
        ev.evaluate_batch(np.full((1, 3, 3), np.nan), np.zeros((1, 3), int))
    with pytest.raises(LayoutError, match="SGB99"):
        ev.evaluate_layout(np.zeros((3, 3)), ["SGB30", "SGB99", "SGB30"])


def test_the_evaluator_takes_objects_and_its_products_configuration(make_product):
    """Names are resolved at the edge; a configuration built without the product's evaluator: block
    would silently drop it, so it is refused."""
    from fixture_planner_node.config import load_config
    from fixture_planner_node.errors import ConfigError
    from fixture_planner_node.products import load_product

    folder = make_product([{}], evaluator={"physics": {"alpha_sf": 3.0, "cog_uncertainty_offsets_m": []}})
    with pytest.raises(TypeError, match="load_evaluator"):
        Evaluator(folder)
    prod = load_product(folder)
    with pytest.raises(ConfigError, match="built without this product's evaluator: block"):
        Evaluator(prod, load_config())
    ev = Evaluator(prod, load_config(product=prod))
    assert ev.config.physics.alpha_sf == 3.0 and ev.product is prod
    assert Evaluator(prod).config == ev.config == load_evaluator(folder).config
