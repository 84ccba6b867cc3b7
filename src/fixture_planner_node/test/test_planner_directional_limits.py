"""The model's predicted limits of the 11 directional tests, and slip as a capacity check
(issue 14, item 5): closed forms on symmetric supports and plate products derived by hand."""
import math

import numpy as np
import pytest

from cell_description.hands import DEFAULT_FRICTION, hand_catalogue
from cell_description.vocabulary import ROTATION, TRANSLATION
from fixture_planner_node.physics import directional_limits as dl
from fixture_planner_node.resolve import load_evaluator

G0 = 9.81
MASS = 0.5
F_CAP = 20.0                      # per hand [N]
T_CAP = 0.2                       # per hand [N*m]
MU = 0.3
R_SUC = 0.015
SIDE = 0.12                       # equilateral triangle centred on the CoG


def _triangle():
    r = SIDE / math.sqrt(3.0)
    return np.array([[r * math.cos(a), r * math.sin(a), 0.0] for a in (0.0, 2 * math.pi / 3, 4 * math.pi / 3)])


def _limits(grip_z=0.03, slip=True, **kw):
    args = dict(mass=MASS, g0=G0, d_g=(0.0, 0.0, -1.0), cog=np.array([0.0, 0.0, 0.01]),
                grip=np.array([0.0, 0.0, grip_z]), positions=_triangle(), active=np.ones(3, bool),
                r_suc=np.full(3, R_SUC), f_cap=np.full(3, F_CAP), t_cap=np.full(3, T_CAP), mu=np.full(3, MU),
                slip=slip)
    args.update(kw)
    return {d.direction: d for d in dl.directional_limits(**args)}


def test_shear_capacity_is_friction_on_normal_force_plus_suction():
    f = np.array([2.0, -5.0, -30.0])                  # the third hand pulled beyond its suction
    cap = dl.shear_capacity(f, F_CAP, MU, np.array([True, True, True]))
    assert cap == pytest.approx(MU * (22.0 + 15.0 + 0.0))
    assert dl.shear_capacity(f, F_CAP, MU, np.array([True, False, True])) == pytest.approx(MU * 22.0)


def test_a_push_at_the_cog_height_slips_at_mu_times_weight_plus_suction():
    """Grip at the CoG: no moment, the normal forces stay M g / 3; slip at mu (M g + 3 F_cap) in
    every horizontal direction, and without the slip term nothing limits the push."""
    lim = _limits(grip_z=0.01)
    want = MU * (MASS * G0 + 3 * F_CAP)
    for d in ("x-p", "x-n", "y-p", "y-n"):
        assert lim[d].limit == pytest.approx(want, rel=1e-6)
        assert lim[d].check == "slip"
    paper = _limits(grip_z=0.01, slip=False)
    assert math.isinf(paper["x-p"].limit) and paper["x-p"].check is None


def test_an_upward_pull_above_the_cog_parts_at_the_suction_minus_the_weight():
    lim = _limits()
    assert lim["z-p"].limit == pytest.approx(3 * F_CAP + MASS * G0, rel=1e-6)
    assert lim["z-p"].check in ("tension", "bending")


def test_a_twist_about_z_paper_rule_and_with_friction_on_the_lever_arms():
    paper = _limits(slip=False)
    assert paper["a-p"].limit == pytest.approx(3 * T_CAP, rel=1e-6)
    assert paper["a-n"].check == "torsion"
    with_slip = _limits()
    arm = SIDE / math.sqrt(3.0)
    want = 3 * T_CAP + MU * (MASS * G0 + 3 * F_CAP) * arm
    assert with_slip["a-p"].limit == pytest.approx(want, rel=1e-6)


def test_a_tilt_about_y_parts_the_lifted_hands_at_their_suction():
    """A moment M_y = lam (right hand about +y) presses the hand at +x (x = r) and lifts the two at
    x = -r/2: min-norm point forces f_i = M g/3 + lam x_i / (1.5 r^2). b-n lifts hand 0 at
    lam / (1.5 r) per newton (parts at 1.5 r (M g/3 + F_cap)); b-p lifts hands 1 and 2 at half that
    rate (parts at 3 r (M g/3 + F_cap))."""
    lim = _limits()
    r = SIDE / math.sqrt(3.0)
    base = MASS * G0 / 3 + F_CAP
    assert lim["b-n"].limit == pytest.approx(1.5 * r * base, rel=1e-6)
    assert lim["b-n"].check == "tension" and lim["b-n"].hand == 0
    assert lim["b-p"].limit == pytest.approx(3.0 * r * base, rel=1e-6)
    assert lim["b-p"].check == "tension" and lim["b-p"].hand in (1, 2)


def test_no_active_hand_or_a_failed_tipping_margin_gives_zero():
    lim = _limits(tip_ok=False)
    assert all(d.limit == 0.0 and d.check == "tipping" for d in lim.values())
    heavy = _limits(mass=10.0)                          # a heavier product is pulled out later
    assert heavy["z-p"].limit == pytest.approx(3 * F_CAP + 10.0 * G0, rel=1e-6)


def test_grip_point_is_the_mesh_top_above_the_point(shapes):
    m = shapes.plate_mesh(thick=0.02)
    assert dl.grip_point(m.vertices, m.faces, (0.01, 0.02)) == pytest.approx([0.01, 0.02, 0.02])
    assert dl.grip_point(m.vertices, m.faces, (1.0, 1.0))[2] == pytest.approx(0.02)   # outside: top z


def test_the_catalogue_friction_is_optional_with_a_documented_default(tmp_path):
    cat = hand_catalogue()
    assert cat["SGB30"].friction == pytest.approx(0.2)
    assert cat.friction("MY_OWN_HAND") == DEFAULT_FRICTION
    from cell_description.hands import load_hand_catalogue

    p = tmp_path / "hands.yaml"
    p.write_text("models:\n  - {name: X, r_suc_m: 0.01, r_phy_m: 0.02, f_suc_n: 10, t_suc_nm: 0.1}\n")
    old = load_hand_catalogue(p)
    assert old["X"].mu_s is None and old["X"].friction == DEFAULT_FRICTION
    assert "mu_s" not in old.rows()[0]


def _lateral(fx):
    return {"type": "screw_removal", "name": "side push", "point_m": [0.0, 0.0, 0.01],
            "force_n": [fx, 0.0, -5.0], "torque_nm": 0.0}


def test_slip_switched_on_fails_a_lateral_operation_beyond_friction(make_product, shapes):
    """1 kg plate on three SGB30 (F_cap = 28.5 N): with slip on, a side push of fx fails once
    fx > 0.2 (9.81 + 5 + 3 x 28.5) = 20.06 N; with slip off (the default) J is the paper's."""
    pos = np.asarray(shapes.triangle(0.12), float)
    for fx, holds in ((15.0, True), (25.0, False)):
        off = make_product([{"operations": [_lateral(fx)]}])
        on = make_product([{"operations": [_lateral(fx)]}],
                          evaluator={"physics": {"cog_uncertainty_offsets_m": [], "slip": True}})
        r_off = load_evaluator(off).evaluate_layout(pos, [2, 2, 2])
        r_on = load_evaluator(on).evaluate_layout(pos, [2, 2, 2])
        assert r_off.stages[0].feasible
        assert r_on.stages[0].feasible is holds
        if not holds:
            assert any("slip" in f for f in r_on.stages[0].failed_checks)
        else:
            assert r_on.J == pytest.approx(r_off.J)


def test_layout_limits_of_a_builtin_product(evaluators):
    ev = evaluators.get("screwdriver")
    pos = [[0.143, -0.001, 0.0], [0.034, 0.001, 0.0], [0.023, -0.128, 0.002]]
    mdl = [ev.models.index("SGB40")] * 3
    lim = dl.layout_directional_limits(ev, pos, mdl)
    assert len(lim) == ev.n_stages and all(len(s) == 11 for s in lim)
    assert all(d.limit > 0 for s in lim for d in s)
    one = dl.layout_directional_limits(ev, pos, mdl, alpha_sf=1.0)[0]
    assert one[0].limit > lim[0][0].limit               # the physical capacity holds more
    text = dl.format_limits([s.name for s in ev.stages], lim, (1, 2, 3))
    assert "x-p" in text and "c-n" in text


def test_a_products_own_row_may_set_its_friction(make_product):
    rows = [{"name": "GRIPPY", "r_suc_m": 0.015, "r_phy_m": 0.033, "f_suc_n": 57.0, "t_suc_nm": 0.17, "mu_s": 0.5},
            "SGB30"]
    ev = load_evaluator(make_product([{}], models=rows))
    assert ev.friction.tolist() == pytest.approx([0.5, 0.2])


def test_the_products_surface_friction_is_the_models_slip_friction(make_product, shapes):
    """A product's ``surface.friction`` replaces every model's mu_s in the evaluator, and the
    predicted x-p slip limit of a plate on three SGB30 is that friction on the summed preload
    M g + 3 F_suc (alpha_sf = 1): 0.2 -> 0.5 scales it by 2.5."""
    pos = np.asarray(shapes.triangle(0.12), float)
    limits = {}
    for mu in (0.2, 0.5):
        ev = load_evaluator(make_product([{}], surface={"friction": mu, "source": "a test"}))
        assert ev.friction.tolist() == pytest.approx([mu] * len(ev.models))
        lim = {d.direction: d for d in dl.layout_directional_limits(ev, pos, [2, 2, 2], alpha_sf=1.0)[0]}
        assert lim["x-p"].check == "slip"
        limits[mu] = lim["x-p"].limit
        assert limits[mu] == pytest.approx(mu * (1.0 * G0 + 3 * 57.0), rel=1e-3)
    assert limits[0.5] / limits[0.2] == pytest.approx(2.5, rel=1e-3)


K_AX, K_LAT, K_BEND, K_TORS = 5000.0, 3000.0, 1.0, 0.65
COMPLIANCE = np.tile([K_AX, K_LAT, K_BEND, K_TORS], (3, 1))
LINE = np.array([[-0.05, 0.0, 0.0], [0.0, 0.0, 0.0], [0.05, 0.0, 0.0]])   # three hands on the x axis


def test_a_turn_about_a_horizontal_axis_above_the_pads_drags_them_sideways():
    """Turn about x through a TCP h above three pads on the x axis: each pad moves theta h along
    +y and its disc tilts by theta, so per hand the balloon pushes back k_lat h theta and the disc
    k_bend theta. The tool's load per N*m about the TCP: force 3 k_lat h / (3 k_lat h^2 + 3 k_bend)
    along +y, no axial force (the pads lie on the axis' vertical plane)."""
    h = 0.04
    load = dl.kinematic_load(ROTATION, (1.0, 0.0, 0.0), np.array([0.0, 0.0, h]), LINE, np.ones(3, bool), COMPLIANCE)
    assert load.moment == pytest.approx([1.0, 0.0, 0.0], abs=1e-12)
    per_nm = K_LAT * h / (K_LAT * h * h + K_BEND)
    assert load.force == pytest.approx([0.0, per_nm, 0.0], rel=1e-12, abs=1e-12)
    assert load.lateral == pytest.approx(np.tile([0.0, -per_nm / 3, 0.0], (3, 1)), rel=1e-12, abs=1e-12)
    # about z through a TCP above the middle pad: the outer pads are dragged along -y and +y
    # (their forces cancel), the torsion adds k_tors per hand
    load = dl.kinematic_load(ROTATION, (0.0, 0.0, 1.0), np.array([0.0, 0.0, h]), LINE, np.ones(3, bool), COMPLIANCE)
    assert load.force == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    per_nm = 1.0 / (2 * K_LAT * 0.05 ** 2 + 3 * K_TORS)
    assert load.twist == pytest.approx([-K_TORS * per_nm] * 3, rel=1e-12)
    with pytest.raises(ValueError, match="no active hand"):
        dl.kinematic_load(ROTATION, (1.0, 0.0, 0.0), np.zeros(3), LINE, np.zeros(3, bool), COMPLIANCE)


def test_a_sideways_move_of_the_held_product_shears_the_pads_without_tilting_them():
    """With the grip holding the orientation, a move along x shears every pad by the same
    distance: per newton along x each hand carries k_lat_i / sum k_lat, and the normal forces keep
    the weight's share, so the push slips where the first hand's shear reaches its friction
    mu (M g / 3 + F_cap): for three equal hands at 3 mu (M g / 3 + F_cap), the paper's reading's
    value at the CoG height, however high the TCP."""
    k = COMPLIANCE.copy()
    load = dl.kinematic_load(TRANSLATION, (1.0, 0.0, 0.0), np.array([0.0, 0.0, 0.06]), _triangle(), np.ones(3, bool), k)
    assert load.force == pytest.approx([1.0, 0.0, 0.0])
    assert load.lateral == pytest.approx(np.tile([-1 / 3, 0.0, 0.0], (3, 1)))
    lim = {d.direction: d for d in dl.directional_limits(
        mass=MASS, g0=G0, d_g=(0.0, 0.0, -1.0), cog=np.array([0.0, 0.0, 0.01]), grip=np.array([0.0, 0.0, 0.06]),
        positions=_triangle(), active=np.ones(3, bool), r_suc=np.full(3, R_SUC), f_cap=np.full(3, F_CAP),
        t_cap=np.full(3, T_CAP), mu=np.full(3, MU), compliance=k, directions=("x-p", "y-n"))}
    for d in ("x-p", "y-n"):
        assert lim[d].check == "slip"
        assert lim[d].limit == pytest.approx(MU * (MASS * G0 + 3 * F_CAP), rel=1e-6)
    # a free force at that height (the paper's reading) tilts the product and parts a hand first
    free = _limits(grip_z=0.06)["x-p"]
    assert free.limit < lim["x-p"].limit


def _line_limits(**kw):
    args = dict(mass=MASS, g0=G0, d_g=(0.0, 0.0, -1.0), cog=np.zeros(3), grip=np.array([0.0, 0.0, 0.04]),
                positions=LINE, active=np.ones(3, bool), r_suc=np.full(3, R_SUC), f_cap=np.full(3, F_CAP),
                t_cap=np.full(3, T_CAP), mu=np.full(3, MU), directions=("c-p", "x-p"))
    args.update(kw)
    return {d.direction: d for d in dl.directional_limits(**args)}


def test_with_compliance_a_roll_above_collinear_pads_ends_in_slip_not_in_tension():
    """The shaver's case: hands almost on one line, the tool turns the product about that line
    from 40 mm above. As a pure moment the roll must be carried by the discs (bending/tension at
    about sum (f_i + F_cap) R); as a turn about the TCP most of it is the lateral drag on the
    pads' lever, and the product slips when that drag reaches the shear capacity
    mu (M g + 3 F_cap), the same capacity a sideways push (x-p at the CoG height) meets."""
    pure = _line_limits()["c-p"]
    assert pure.check in ("bending", "tension")
    assert pure.force == (0.0, 0.0, 0.0) and pure.moment[0] == pytest.approx(pure.limit)
    turn = _line_limits(compliance=COMPLIANCE, grip=np.array([0.0, 0.0, 0.04]))["c-p"]
    assert turn.check == "slip"
    cap = MU * (MASS * G0 + 3 * F_CAP)
    assert math.hypot(turn.force[0], turn.force[1]) == pytest.approx(cap, rel=1e-6)
    assert turn.moment[0] == pytest.approx(turn.limit)
    # a sensor 0.2 m below the pads reads the drag on its 0.24 m lever as well, against the
    # turn: M_x = lam - F_y 0.24 m
    below = np.array([0.0, 0.0, -0.2])
    assert turn.measured_at(below) == pytest.approx(abs(turn.limit - cap * 0.24), rel=1e-6)
    # a translation reads the same anywhere; without compliance the sensor reads the moment alone
    push = _line_limits(compliance=COMPLIANCE)["x-p"]
    assert push.measured_at(below) == pytest.approx(push.limit) == pytest.approx(push.measured_at(np.zeros(3)))
    assert pure.measured_at(below) == pytest.approx(pure.limit)


def test_layout_limits_use_the_catalogue_compliance_where_every_model_has_it(evaluators):
    ev = evaluators.get("shaver")
    pos = [[0.090, -0.006, 0.0], [0.022, 0.001, 0.0], [0.142, 0.007, 0.006]]
    mdl = [ev.models.index(m) for m in ("SGB20", "SGB40", "SGB20")]
    turn = {d.direction: d for d in dl.layout_directional_limits(ev, pos, mdl, alpha_sf=1.0)[0]}
    pure = {d.direction: d for d in dl.layout_directional_limits(ev, pos, mdl, alpha_sf=1.0, compliance=False)[0]}
    # along x the held product shears the pads (the SGB20s, stiff as the SGB40 at a quarter of
    # its suction, slip first); along y its free reading tilts it off its hands first
    assert turn["x-p"].check == "slip" and turn["x-p"].hand in (0, 2) and turn["x-p"].limit < pure["x-p"].limit
    assert pure["y-p"].check == "tension" and turn["y-p"].check == "slip"
    for d in ("b-p", "c-p", "c-n"):                 # a turn about a horizontal axis pulls sideways
        assert np.linalg.norm(turn[d].force) > 1.0 and pure[d].force == (0.0, 0.0, 0.0)
    assert np.linalg.norm(dl.sensor_point()) > 0.1  # the packaged cell's sensor is under the fixture


def test_the_catalogue_compliance_is_one_place_for_the_planner_and_the_twin(tmp_path):
    from cell_description.hands import load_hand_catalogue

    cat = hand_catalogue()
    assert cat.compliance("SGB40") == (10000.0, 6000.0, 3.0, 1.35)
    assert cat.compliance("MY_OWN_HAND") is None
    p = tmp_path / "hands.yaml"
    p.write_text("models:\n  - {name: X, r_suc_m: 0.01, r_phy_m: 0.02, f_suc_n: 10, t_suc_nm: 0.1,"
                 " axial_stiffness_n_per_m: 100}\n")
    part = load_hand_catalogue(p)["X"]
    assert part.compliance is None                  # all four or none
    assert part.values()["axial_stiffness_n_per_m"] == 100


def test_a_products_own_model_rows_carry_their_compliance(tmp_path):
    """A product's own model row with all four stiffnesses is read with them (a softer lateral
    stiffness takes less of a sideways load, so the layout's limits change); a row without them
    overriding a catalogue model keeps the catalogue's; a new model without them gives the paper's
    reading for any layout that uses it."""
    from cell_description.products.testing import write_ring_product

    cat = hand_catalogue()
    base = {k: v for k, v in cat["SGB40"].values().items() if "stiffness" not in k}
    k40 = dict(zip(("axial_stiffness_n_per_m", "lateral_stiffness_n_per_m", "bending_stiffness_nm_per_rad",
                    "torsional_stiffness_nm_per_rad"), cat.compliance("SGB40")))
    soft = dict(name="SOFT40", **base, **{**k40, "lateral_stiffness_n_per_m": k40["lateral_stiffness_n_per_m"] / 10})
    rows = ["SGB20", soft, dict(name="PLAIN40", **base), dict(name="SGB40", **base)]
    ev = load_evaluator(write_ring_product(tmp_path / "ring", overrides={"models": rows}))
    assert ev.models.compliance == (cat.compliance("SGB20"), tuple(soft[f] for f in k40), None, cat.compliance("SGB40"))
    pos = [[0.0, 0.05, 0.0], [-0.0433, -0.025, 0.0], [0.0433, -0.025, 0.0]]     # on the ring, 120 deg apart

    def limits(names, **kw):
        out = dl.layout_directional_limits(ev, pos, [ev.models.index(n) for n in names], alpha_sf=1.0, **kw)
        return {d.direction: (d.limit, d.check) for d in out[-1]}

    stiff, softer = limits(["SGB40"] * 3), limits(["SOFT40", "SGB40", "SGB40"])
    # the soft hand shears less, the stiff ones take more of a sideways push and slip sooner
    assert softer["x-p"][0] < stiff["x-p"][0] - 1.0 and softer["x-p"][1] == stiff["x-p"][1] == "slip"
    plain = limits(["PLAIN40", "SGB40", "SGB40"])
    assert plain == limits(["PLAIN40", "SGB40", "SGB40"], compliance=False) != stiff
