"""Suction break-away calibration: a single sealed hand lets go at the paper's F_suc and T_suc."""
import pytest

from cell_twin import TwinConfig
from cell_twin.calibration import calibrate_models, pull_test, shear_test, twist_test

# Table tab:sgb_models (mm -> m done in the configuration); the values are typed in from the paper
PAPER = {"SGB10": (7.5, 0.06), "SGB20": (23.0, 0.11), "SGB30": (57.0, 0.17), "SGB40": (85.0, 0.23)}


def test_configuration_carries_the_papers_table():
    cfg = TwinConfig.default()
    for name, (f, t) in PAPER.items():
        m = cfg.model(name)
        assert (m.f_suc_n, m.t_suc_nm) == (f, t)
    assert (cfg.model("SGB30").r_suc_m, cfg.model("SGB30").r_phy_m) == (0.015, 0.033)


@pytest.mark.parametrize("model", sorted(PAPER))
def test_pull_breaks_at_f_suc_and_twist_at_t_suc(model):
    f_suc, t_suc = PAPER[model]
    f_break, f_reason = pull_test(model)
    assert f_reason == "tension"
    assert f_break == pytest.approx(f_suc, rel=0.10)
    t_break, t_reason = twist_test(model)
    assert t_reason == "torsion"
    assert t_break == pytest.approx(t_suc, rel=0.10)


def test_a_changed_suction_force_moves_the_break_away():
    cfg = TwinConfig.from_dict({"models": {"SGB20": {"f_suc_n": 40.0}}})
    f_break, _ = pull_test("SGB20", config=cfg)
    assert f_break == pytest.approx(40.0, rel=0.10)
    res = calibrate_models(["SGB20"], config=cfg)[0]
    assert res.f_suc_n == 40.0 and res.f_ratio == pytest.approx(1.0, abs=0.10)


def test_the_slip_break_away_scales_with_the_products_surface_friction():
    """A sealed SGB30 under a 0.05 kg disc slips at mu (F_suc + W), measured from MuJoCo's
    constraint forces, with mu the product's surface friction (it replaces the hand's own)."""
    w = 0.05 * 9.81
    low, r_low = shear_test("SGB30", surface_friction=0.2)
    high, r_high = shear_test("SGB30", surface_friction=0.6)
    assert r_low == r_high == "shear"
    assert low == pytest.approx(0.2 * (57.0 + w), rel=0.05)
    assert high == pytest.approx(0.6 * (57.0 + w), rel=0.05)
    assert high / low == pytest.approx(3.0, rel=0.05)
    own, _ = shear_test("SGB30")                      # no product friction: twin.yaml's 0.2
    assert own == pytest.approx(low, rel=0.02)
