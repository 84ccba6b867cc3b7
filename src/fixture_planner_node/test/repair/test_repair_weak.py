"""repair.weak and the evaluator's capacity scale: a weak hand's F_suc and T_suc are scaled where it
stands; a new model is not weak."""
import numpy as np
import pytest

from fixture_planner_node.repair.config import WeakHands
from fixture_planner_node.repair.weak import capacity_scale, weak_mask
from fixture_planner_node.resolve import load_evaluator


def test_scale_follows_the_hand_until_its_model_changes():
    weak = weak_mask([1, 2, 3], [2])
    assert weak.tolist() == [False, True, False]
    sc = capacity_scale(weak, np.array([[False, False, False], [False, True, False]]),
                        WeakHands(suction_factor=0.4, torsion_factor=0.1))
    assert sc.shape == (2, 3, 2)
    assert sc[0, 1].tolist() == [0.4, 0.1] and sc[0, 0].tolist() == [1.0, 1.0]
    assert sc[1].tolist() == [[1.0, 1.0]] * 3          # a new balloon on hand 2


def _pull(fz, torque=0.0):
    return {"type": "component_removal", "name": "pull", "grip_point_m": [0.0, 0.0, 0.01], "force_n": [0.0, 0.0, fz],
            "torque_nm": torque}


def test_weak_suction_and_torsion_fail_the_checks_they_should(make_product, shapes):
    # three SGB30 on an equilateral triangle around the CoG: a pull of F up shares (F - m g) / 3 of
    # tension per hand; SGB30 carries F_suc / alpha_sf = 57 / 2 = 28.5 N of it
    folder = make_product([{"mass_kg": 0.5, "operations": [_pull(60.0, 0.3)]}])
    ev = load_evaluator(folder)
    pos = np.array(shapes.triangle(0.10))
    mdl = np.array([2, 2, 2])
    tension = (60.0 - 0.5 * 9.81) / 3                  # 18.4 N per hand
    assert tension < 28.5 and tension > 0.5 * 28.5
    full = ev.evaluate_stages(pos[None], mdl[None], [0])
    assert full.feasible[0, 0]
    half = ev.evaluate_stages(pos[None], mdl[None], [0], capacity_scale=[[1, 1], [0.5, 1], [1, 1]])
    assert not half.feasible[0, 0]                     # 18.4 N > 14.25 N on hand 2
    rep = ev.evaluate_layout(pos, mdl, capacity_scale=[[1, 1], [0.5, 1], [1, 1]])
    assert any("hand 2 tensile demand" in f for f in rep.stages[0].failed_checks)
    # torsion 0.3 N*m over three hands: 0.1 each <= T_suc 0.17; a weak seal at 0.5 gives 0.085
    tors = ev.evaluate_layout(pos, mdl, capacity_scale=[[1, 1], [1, 1], [1, 0.5]])
    assert any("hand 3 torsion" in f for f in tors.stages[0].failed_checks)
    with pytest.raises(Exception, match="capacity_scale"):
        ev.evaluate_stages(pos[None], mdl[None], [0], capacity_scale=[[1, 1]])


def test_evaluate_stages_equals_the_batch_on_those_stages(evaluators):
    ev = evaluators.get("shaver")
    rng = np.random.default_rng(3)
    pos = ev.sample_domain(rng, 300)
    mdl = rng.integers(0, len(ev.models), size=(300, 3))
    full = ev.evaluate_batch(pos, mdl)
    sub = ev.evaluate_stages(pos, mdl, [1, 2, 3])
    assert (sub.feasible == full.feasible[:, 1:]).all()
    assert np.allclose(sub.quality, full.quality[:, 1:]) and np.allclose(sub.violation, full.violation[:, 1:])
    allst = ev.evaluate_stages(pos, mdl, [0, 1, 2, 3])
    assert np.allclose(allst.J, full.J)


def test_with_mass_properties_changes_only_the_stage_named(evaluators):
    ev = evaluators.get("shaver")
    st = ev.stages[2]
    moved = ev.with_mass_properties({2: (st.mass * 2, st.cog + [0.0, 0.01, 0.0])})
    assert moved.stages[2].mass == pytest.approx(2 * st.mass) and moved.stages[2].cog[1] == pytest.approx(0.01)
    assert moved.stages[2].surface is st.surface and moved.stages[1] is ev.stages[1]
    assert ev.stages[2].mass == st.mass                 # the original is untouched
    # gravity-only wrench about the CoG: F_z = -m g
    assert moved.stages[2].wrench[0, 0, 2] == pytest.approx(-2 * st.mass * ev.config.physics.g0_m_s2)


def test_a_hand_with_no_suction_left_only_pushes_and_scores_finite(make_product, shapes):
    # gravity only: three hands pushing carry the plate; the weak hand's zero capacity meets no
    # tensile demand and no torsion, so the stage stays feasible with a finite quality (0 / 0 made
    # it NaN, and a NaN quality is never acceptable to the repair)
    folder = make_product([{"mass_kg": 0.5, "operations": []}, {"mass_kg": 0.5, "operations": [_pull(60.0)]}])
    ev = load_evaluator(folder)
    pos = np.array(shapes.triangle(0.10))
    mdl = np.array([2, 2, 2])
    zero = [[1, 1], [0, 0], [1, 1]]
    r = ev.evaluate_stages(pos[None], mdl[None], [0, 1], capacity_scale=zero)
    assert r.feasible[0, 0] and np.isfinite(r.quality[0, 0]) and r.quality[0, 0] > 0
    assert not r.feasible[0, 1]                        # the pull needs tension from every hand
    rep = ev.evaluate_layout(pos, mdl, capacity_scale=zero)
    assert np.isfinite(rep.stages[0].quality) and rep.stages[0].feasible
    assert any("hand 2 tensile demand" in f for f in rep.stages[1].failed_checks)
