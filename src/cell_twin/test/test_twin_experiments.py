"""Directional-load tests: rise then collapse on a good layout, the gripper's z-p ending, the peak
extraction."""
import numpy as np
import pytest

from cell_twin.experiments import DIRECTIONS, LoadTrial, directional_load, trial_peaks

from twin_test_products import G


def test_x_push_on_a_good_layout_rises_then_collapses(make_twin):
    twin = make_twin("SGB30", mass=1.0)
    trial = directional_load(twin, "x-p", rate_m_s=0.01, post_s=0.3)
    assert trial.termination == "support-lost" and trial.lost
    f = np.linalg.norm(trial.d_force, axis=1)
    loading = trial.t >= trial.load_start_s
    peak = trial.peaks()["F"]
    assert peak > 20.0
    assert f[loading][:10].max() < 0.1 * peak                 # starts from the baseline ...
    i_peak = int(np.argmax(f))
    assert trial.load_start_s < trial.t[i_peak] <= trial.end_s + 0.02   # ... peaks at the loss ...
    assert f[-50:].mean() < 0.5 * peak                        # ... and collapses after it
    # the resistance is bounded by friction on the summed suction preload (three sealed pads)
    h = twin.hands[0]
    assert peak < 3 * h.friction * (h.f_suc_n + G / 3) * 1.1
    assert any(e.kind == "unseal" for e in trial.events)


def test_z_p_ends_with_the_gripper_detaching_while_the_hands_hold(make_twin):
    twin = make_twin("SGB30", mass=1.0)
    # slow enough that the 0.1 s window resolves the rise (0.64 s of loading): the window, cut at
    # the termination, averages the last 50 ms of it, so a rise as short as the window reads low
    trial = directional_load(twin, "z-p", rate_m_s=0.002)
    assert trial.termination == "gripper-detached" and not trial.lost
    loading = (trial.t >= trial.load_start_s) & (trial.t <= trial.end_s)
    raw = float(np.abs(trial.d_force[loading, 2]).max())
    assert raw == pytest.approx(twin.config.grip.pull_out_force_n, rel=0.05)     # lets go there
    assert 0.9 * raw < trial.peaks()["Fz"] < raw
    assert twin.sealed() == [True, True, True]
    assert not twin.support_state().lost


def test_rotation_about_the_vertical_slips_between_the_torsion_and_shear_bounds(make_twin):
    # tool turning about the vertical through the CoG (hands at r = 0.05 around it): the product
    # twists loose once every hand's torsion + friction is used up, and not before the summed T_suc
    twin = make_twin("SGB30", mass=1.0)
    trial = directional_load(twin, "a-p", rate_rad_s=0.2)
    assert trial.lost and trial.reason == "slip"
    h = twin.hands[0]
    upper = 3 * (h.t_suc_nm + h.friction * (h.f_suc_n + G / 3) * 0.05)
    mz = trial.peaks()["Mz"]
    assert 3 * h.t_suc_nm < mz <= 1.1 * upper
    assert any(e.kind == "unseal" for e in trial.events)


def test_unknown_direction_is_rejected(make_twin):
    from cell_twin import TwinSpecError
    with pytest.raises(TwinSpecError, match="direction"):
        directional_load(make_twin(), "z-n")
    assert len(DIRECTIONS) == 11


def _trial(t, force, torque, load_start, end):
    from cell_twin.twin import SupportState
    st = SupportState(False, None, 0.0, 0.0, 0.0, np.zeros(3), np.zeros(3), [True] * 3, [], [], [])
    return LoadTrial("syn", t, force, torque, np.zeros(6), load_start, end, "completed", False, None, None, st)


def test_trial_peaks_smooth_over_the_window_and_ignore_post_termination_samples():
    dt = 0.001
    t = np.arange(0.0, 2.0, dt)
    force = np.zeros((t.size, 3))
    torque = np.zeros((t.size, 3))
    force[:, 0] = np.where(t < 1.0, 10.0 * t, 0.0)          # ramp to 10 N at t = 1 s
    force[500, 1] = 50.0                                    # one-sample spike: 50 N / 100 samples
    force[1500:, 2] = 99.0                                  # after termination: ignored
    torque[:, 2] = -np.where(t < 1.0, 2.0 * t, 0.0)
    pk = trial_peaks(_trial(t, force, torque, 0.0, 1.0), smooth_s=0.1)
    assert pk["Fy"] == pytest.approx(0.5, rel=0.02)
    assert pk["Fz"] == 0.0
    assert 9.0 < pk["Fx"] < 10.0                            # smoothed ramp end sits just below 10 N
    assert pk["Mz"] == pytest.approx(pk["Fx"] / 5.0, rel=0.02)
    assert pk["M"] == pytest.approx(pk["Mz"], rel=1e-6)


def test_a_products_grip_twist_torque_ends_the_twist_at_the_gripper(make_twin):
    """The same twist as above on a product whose grip turns at 0.6 N*m (below the hands' slip):
    the fingers let go there (reason twist_torque_nm), the hands keep their seals; a bending
    moment about the TCP does not count against the twist limit."""
    twin = make_twin("SGB30", mass=1.0, grip_twist_torque_nm=0.6)
    trial = directional_load(twin, "a-p", rate_rad_s=0.2)
    assert trial.termination == "gripper-detached" and not trial.lost
    detach = [e for e in trial.events if e.kind == "grip-detach"]
    assert [e.reason for e in detach] == ["twist_torque_nm"]
    assert abs(detach[0].wrench[5]) == pytest.approx(0.6, rel=0.05)   # the TCP's moment about the tool axis
    assert twin.sealed() == [True, True, True]
    assert trial.peaks()["Mz"] < 0.6 * 1.05
    tilt = directional_load(make_twin("SGB30", mass=1.0, grip_twist_torque_nm=0.6), "b-p", rate_rad_s=0.2)
    assert all(e.reason != "twist_torque_nm" for e in tilt.events if e.kind == "grip-detach")


def test_the_products_surface_friction_sets_the_twins_lateral_slip(make_twin):
    """x-p on the same layout with the product's friction 0.2 and 0.4: the slip peak grows by the
    friction's change times the summed preload 3 (F_suc + W/3) (the seal rule), and stays under it."""
    peaks = {}
    for mu in (0.2, 0.4):
        twin = make_twin("SGB30", mass=1.0, surface_friction=mu)
        trial = directional_load(twin, "x-p", rate_m_s=0.01)
        assert trial.reason == "slip"
        peaks[mu] = trial.peaks()["F"]
    preload = 3 * (twin.hands[0].f_suc_n + G / 3)
    assert (peaks[0.4] - peaks[0.2]) / 0.2 == pytest.approx(preload, rel=0.05)
    assert peaks[0.4] < 0.4 * preload
