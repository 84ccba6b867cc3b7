"""Supports the point forces alone cannot describe (hands on one line), thresholds met exactly, and
the violation degree's operation term: plate products whose physics is derived by hand."""
import numpy as np
import pytest

from fixture_planner_node.physics import allocation
from fixture_planner_node.physics.thresholds import at_least, compare
from fixture_planner_node.resolve import load_evaluator

G0 = 9.81
SGB30 = 2              # index in the default model table
R_SUC = 0.015          # SGB30 suction radius [m]
F_CAP = 57.0 / 2.0     # F_suc / alpha_sf of SGB30 [N]
COG_OFF_LINE = 0.008   # the CoG 8 mm off the hands' line (the case the reviewer found)


def _press(fz, point, name="press"):
    return {"type": "screw_removal", "name": name, "point_m": list(point), "force_n": [0.0, 0.0, fz],
            "torque_nm": 0.0}


def _line_hands(middle_y=0.0, half_span=0.08):
    return [[-half_span, 0.0, 0.0], [0.0, middle_y, 0.0], [half_span, 0.0, 0.0]]


def _stage(folder, positions):
    ev = load_evaluator(folder)
    return ev.evaluate_layout(np.asarray(positions, float), [SGB30] * 3).stages[0]


def test_the_verdict_does_not_jump_when_the_middle_hand_crosses_the_line(make_product):
    """1 kg with its CoG 8 mm off the line of the outer hands; the middle hand moves across that
    line in 1 mm steps. The paper's point forces alone: feasible on the line (the moment left in
    the residual), infeasible 1 mm off it (about -37 N of tension on the outer hands), feasible
    2 mm off. The discs carry the 0.08 N*m easily ((3.3 + 28.5) N x 15 mm = 0.48 N*m each)."""
    folder = make_product([{"mass_kg": 1.0, "cog_m": [0.0, COG_OFF_LINE, 0.005]}])
    verdicts = {}
    for mm in range(-3, 4):
        st = _stage(folder, _line_hands(mm * 1e-3))
        assert st.active_hands == [1, 2, 3]
        verdicts[mm] = st.feasible
        gravity = st.loads[0]
        assert gravity.feasible, (mm, st.failed_checks)
        assert gravity.residual < 1e-6, (mm, gravity.residual)     # nothing balanced by fiat
    assert all(verdicts.values()), verdicts
    on_line = _stage(folder, _line_hands(0.0)).loads[0]
    assert on_line.allocation == "point forces + disc bending"
    # the discs carry the weight's moment about the hands' line, shared as R^2 (equal here)
    bending = [h.bending_nm for h in on_line.hands]
    assert sum(bending) == pytest.approx(1.0 * G0 * COG_OFF_LINE, rel=1e-6)
    assert bending == pytest.approx([bending[0]] * 3, rel=1e-9)
    assert sum(h.force_n for h in on_line.hands) == pytest.approx(1.0 * G0, rel=1e-9)


def test_a_press_far_off_the_line_of_three_collinear_hands_is_infeasible_by_name(make_product):
    """30 N pressed 90 mm off the hands' line: 2.7 N*m about it, while the discs hold at most
    3 x (13.3 + 28.5) N x 15 mm = 1.9 N*m. The paper's reading passed this with the moment in
    the residual."""
    folder = make_product([{"operations": [_press(-30.0, (0.0, 0.09, 0.01))]}])
    st = _stage(folder, _line_hands(0.0))
    press = st.loads[1]
    assert st.loads[0].feasible and not press.feasible and not st.feasible
    assert press.allocation == "point forces + disc bending"
    named = [c for c in st.failed_checks if c.startswith("press: ") and "bending" in c]
    assert len(named) == 3 and all("(f + F_suc/alpha_sf) R_suc" in c for c in named)
    moment = 30.0 * 0.09
    assert sum(h.bending_nm for h in press.hands) == pytest.approx(moment, rel=1e-6)


def test_two_hands_carry_an_operation_moment_about_their_line_only_within_the_discs(make_product, shapes):
    """Hand 3's support is cut away: two hands, and a press 40 mm off their line. 5 N is
    held (0.2 N*m), 60 N is not (2.4 N*m against about 2 x 58 N x 15 mm = 1.7 N*m)."""
    hole = (0.05, 0.11, 0.05, 0.11)
    positions = [[-0.06, 0.0, 0.0], [0.06, 0.0, 0.0], [0.08, 0.08, 0.0]]
    for force, feasible in ((-5.0, True), (-60.0, False)):
        folder = make_product([{"mesh": shapes.plate_mesh(hole=hole),
                                "operations": [_press(force, (0.0, 0.04, 0.01))]}],
                              evaluator={"physics": {"cog_uncertainty_offsets_m": []},
                                         "geometry": {"min_active_hands_stage0": 2}})
        st = _stage(folder, positions)
        assert st.active_hands == [1, 2]
        assert st.loads[1].feasible is feasible, st.failed_checks
        assert sum(h.bending_nm for h in st.loads[1].hands) == pytest.approx(abs(force) * 0.04, rel=1e-6)


def test_disc_allocation_balances_exactly_and_is_smooth_through_collinearity():
    w = np.array([[[-G0, -G0 * COG_OFF_LINE, 0.0]]])              # (Cc=1, L=1, 3): F_z, M_x, M_y
    forces = []
    for dy_mid in np.linspace(-0.002, 0.002, 41):
        dx = np.array([[[-0.08, 0.0, 0.08]]])
        dy = np.array([[[0.0, dy_mid, 0.0]]]) - COG_OFF_LINE
        active = np.ones((1, 1, 3), bool)
        f, m = allocation.disc_allocation(dx, dy, active, np.full((1, 1, 3), R_SUC), w)
        a = allocation.reduced_matrix(dx, dy, active)
        total = np.einsum("...in,...ln->...li", a, f) + np.concatenate([np.zeros(m.shape[:-2] + (1,)),
                                                                        m.sum(axis=-2)], axis=-1)
        assert np.allclose(total + w, 0.0, atol=1e-9)
        forces.append(f[0, 0, 0])
    steps = np.abs(np.diff(np.array(forces), axis=0)).max()
    assert steps < 0.5                                             # newtons per 0.1 mm: no jump


def test_a_cog_exactly_at_the_tipping_minimum_is_feasible(make_product):
    """Hands at (58, 0) and (-33, +-50) mm: the hull's edge at x = -48 mm, so a CoG at -44 mm sits
    exactly on the configured 4 mm minimum; in floating point its margin is 3.99999999999999 mm,
    which the old strict comparison called "infeasible: 4.0 mm < 4.0 mm"."""
    cog_x = -0.033 - R_SUC + 0.004
    folder = make_product([{"cog_m": [cog_x, 0.0, 0.005]}])
    st = _stage(folder, [[0.058, 0.0, 0.0], [-0.033, 0.05, 0.0], [-0.033, -0.05, 0.0]])
    assert st.tipping_margin_m == pytest.approx(0.004, abs=1e-12)
    assert st.feasible, st.failed_checks


def test_a_failed_threshold_shows_the_digits_that_differ():
    assert compare(0.0039999, 0.004, 1e3, "mm") == "3.9999 mm < 4 mm"
    assert compare(0.89999999, 0.9) == "0.89999999 < 0.9"
    assert compare(25.0, 20.0, 1.0, "N", ">") == "25 N > 20 N"
    assert at_least(0.004 - 1e-18, 0.004) and not at_least(0.004 - 1e-6, 0.004)


def test_the_operation_term_of_the_violation_counts_operations_only(make_product, shapes):
    """One operation that fails (a pull beyond the suction) on a stage whose gravity case holds: the
    fraction of failed operation-load cases is 1 (not 1/2 with the gravity case counted), so v
    is its weight, 0.8."""
    limit = 1.0 * G0 + 3 * F_CAP
    pull = {"type": "component_removal", "name": "pull", "grip_point_m": [0.0, 0.0, 0.01],
            "force_n": [0.0, 0.0, limit + 5.0], "torque_nm": 0.0}
    folder = make_product([{"operations": [pull]}])
    st = _stage(folder, shapes.triangle(0.10))
    assert st.loads[0].feasible and not st.loads[1].feasible
    assert st.violation == pytest.approx(0.8)
