"""Identification on synthetic F/T windows built from statics worked out here: weights and lever
arms of point masses about the sensor, the table's reaction (force-plate convention)."""
import math

import numpy as np
import pytest

from cell_analysis.identification import (Baseline, IdentificationConfig, IdentificationError, PayloadEstimate,
                                          SensorRange, chain_removed, estimate_payload, measure_baseline,
                                          plausibility_fault, removed_mass, repair_input, saturation,
                                          sensor_T_object, stationarity, up_in_sensor, weak_hands)
from cell_description.geometry import inverse, load_cell_geometry, transform

G = 9.81
SENSOR_WORLD = transform((0.42, 0.0, 0.0))               # the sensor's pose in the world
OBJECT_WORLD = transform((0.55, 0.0, 0.2))               # the object frame's pose in the world


def reaction(masses_at_world, sensor_world=SENSOR_WORLD):
    """The table's wrench on the fixture, about the sensor origin, sensor frame: it balances the
    weights of point masses ``[(kg, (x, y, z) world)]``."""
    F = np.zeros(3)
    M = np.zeros(3)
    s = sensor_world[:3, 3]
    for m, p in masses_at_world:
        weight = np.array([0.0, 0.0, -m * G])           # gravity on the mass
        F -= weight
        M -= np.cross(np.asarray(p, float) - s, weight)
    R = sensor_world[:3, :3]
    return np.concatenate([R.T @ F, R.T @ M])


def world_of(p_obj, object_world=OBJECT_WORLD):
    return (object_world @ np.array([*p_obj, 1.0]))[:3]


FIXTURE = [(2.0, (0.55, 0.0, 0.03)), (0.05, (0.50, 0.04, 0.15)), (0.05, (0.60, -0.04, 0.15))]


def window(product, n=50, noise=(0.02, 0.002), seed=0, sensor_world=SENSOR_WORLD, extra=None):
    rng = np.random.default_rng(seed)
    w = reaction(FIXTURE + product, sensor_world)
    if extra is not None:
        w = w + np.asarray(extra, float)
    sig = np.array([noise[0]] * 3 + [noise[1]] * 3)
    return w + rng.normal(0.0, 1.0, (n, 6)) * sig


def baseline(sensor_world=SENSOR_WORLD):
    return Baseline(reaction(FIXTURE, sensor_world), 50)


S_T_O = inverse(SENSOR_WORLD) @ OBJECT_WORLD


def test_mass_and_cog_of_a_point_mass_in_the_object_frame():
    cog = (0.07, -0.03, 0.02)
    est = estimate_payload(window([(0.41, world_of(cog))]), baseline(), S_T_O, stage=1,
                           file_mass_kg=0.31, file_cog_m=(0.08, -0.022, 0.02))
    assert est.accepted, est.reason
    # noise 0.02 N over 50 samples: standard error 0.02 / sqrt(50) / g = 0.29 g
    assert est.mass_sigma_kg == pytest.approx(0.02 / math.sqrt(50) / G, rel=0.35)
    assert abs(est.mass_kg - 0.41) < 4 * est.mass_sigma_kg
    assert abs(est.cog_m[0] - 0.07) < max(4 * est.cog_sigma_m[0], 1e-4)
    assert abs(est.cog_m[1] + 0.03) < max(4 * est.cog_sigma_m[1], 1e-4)
    assert est.cog_m[2] == pytest.approx(0.02) and math.isnan(est.cog_sigma_m[2])
    # x = -M_y / W, 0.20 m from the sensor: moment noise 0.002 N*m and the weight's 0.02 N noise
    # times the lever, over W, per sqrt(50) samples
    W = 0.41 * G
    assert est.cog_sigma_m[0] == pytest.approx(math.hypot(0.002, 0.20 * 0.02) / W / math.sqrt(50), rel=0.4)
    assert est.sample_count == 50
    line = est.describe()
    assert line.startswith("stage 1: mass 0.41 kg (file 0.31 kg, +32 %), CoG (70, -30) mm (file (80, -22) mm,")
    assert "13 mm off" in line                           # hypot(10, 8) = 12.8 mm


def test_two_masses_weigh_as_their_sum_at_their_common_cog():
    parts = [(0.3, (0.05, 0.0, 0.01)), (0.1, (0.15, -0.04, 0.03))]
    total = sum(m for m, _ in parts)
    cog = sum(m * np.asarray(p) for m, p in parts) / total
    est = estimate_payload(window([(m, world_of(p)) for m, p in parts], noise=(0.0, 0.0)), baseline(), S_T_O,
                           stage=0, file_cog_m=(0, 0, cog[2]))
    assert est.accepted
    assert est.mass_kg == pytest.approx(total, abs=1e-9)
    np.testing.assert_allclose(est.cog_m, cog, atol=1e-9)


def test_a_yawed_sensor_and_a_yawed_object_frame():
    sensor = transform((0.40, 0.10, 0.0), (0.0, 0.0, math.pi / 2))
    obj = transform((0.55, 0.05, 0.2), (0.0, 0.0, -0.3))
    cog = (0.06, 0.02, 0.015)
    est = estimate_payload(window([(0.2, world_of(cog, obj))], noise=(0, 0), sensor_world=sensor),
                           baseline(sensor), inverse(sensor) @ obj, stage=2, file_cog_m=(0.0, 0.0, 0.015))
    assert est.accepted, est.reason
    assert est.mass_kg == pytest.approx(0.2, abs=1e-9)
    np.testing.assert_allclose(est.cog_m, cog, atol=1e-9)


def test_the_cell_geometry_frames():
    geo = load_cell_geometry()
    np.testing.assert_allclose(sensor_T_object(geo)[:3, 3], [0.13, 0.0, 0.2], atol=1e-12)
    np.testing.assert_allclose(up_in_sensor(geo), [0.0, 0.0, 1.0], atol=1e-12)


@pytest.mark.parametrize("case, code", [
    ("no_baseline", "no_baseline"),
    ("few", "too_few_samples"),
    ("arm", "tool_active"),
    ("drift", "not_stationary"),
    ("spread", "not_stationary"),
    ("push_sideways", "tool_contact"),
    ("twist", "tool_contact"),
    ("empty", "no_load"),
])
def test_refusals_are_named(case, code):
    product = [(0.3, world_of((0.07, -0.03, 0.02)))]
    w = window(product)
    base = baseline()
    kwargs = {}
    if case == "no_baseline":
        base = None
    elif case == "few":
        w = w[:5]
    elif case == "arm":
        kwargs["tool_active"] = True
    elif case == "drift":                              # the product settling: F_z creeps by 0.3 N
        w = w + np.outer(np.linspace(0.0, 0.3, len(w)), [0, 0, 1, 0, 0, 0])
    elif case == "spread":                             # vibration: 0.5 N noise
        w = window(product, noise=(0.5, 0.002))
    elif case == "push_sideways":                      # the tool leans on the product: 1 N along x
        w = window(product, extra=[1.0, 0, 0, 0, 0.2, 0])
    elif case == "twist":                              # a screwdriver's reaction torque
        w = window(product, extra=[0, 0, 0, 0, 0, 0.1])
    elif case == "empty":
        w = window([])
    est = estimate_payload(w, base, S_T_O, stage=1, **kwargs)
    assert not est.accepted
    assert est.code == code, est.reason
    if code == "no_load":                               # the mass it came to is kept: ~0 here
        assert abs(est.mass_kg) < 0.005
    else:
        assert math.isnan(est.mass_kg)
    assert est.describe() == f"stage 1: no estimate ({est.reason})"


def test_a_push_down_is_not_a_weight_only_when_it_leans():
    """A vertical push at the CoG cannot be told from weight: the arm's own report must refuse it."""
    cog_w = world_of((0.07, -0.03, 0.02))
    w = window([(0.3, cog_w), (18.0 / G, cog_w)])
    assert estimate_payload(w, baseline(), S_T_O, stage=0).accepted
    assert estimate_payload(w, baseline(), S_T_O, stage=0, tool_active=True).code == "tool_active"


def test_stationarity_thresholds_are_the_config():
    w = window([(0.3, world_of((0, 0, 0)))], noise=(0.1, 0.002))
    assert stationarity(w) == ""
    assert stationarity(w, IdentificationConfig(max_force_std_n=0.05)).startswith("not_stationary: F")
    with pytest.raises(IdentificationError, match="max_force_std_n"):
        IdentificationConfig(max_force_std_n=0.0)


def test_baseline_from_a_window_and_its_refusal():
    w = window([])
    b = measure_baseline(w)
    np.testing.assert_allclose(b.wrench, reaction(FIXTURE), atol=0.02)
    assert b.sample_count == 50
    with pytest.raises(IdentificationError, match="not_stationary"):
        measure_baseline(w + np.outer(np.linspace(0, 1, 50), [0, 0, 1, 0, 0, 0]))
    with pytest.raises(IdentificationError, match="6 finite numbers"):
        Baseline([1.0, 2.0])


def test_removed_component_mass_from_the_drop():
    body, comp = (0.3, (0.06, -0.04, 0.02)), (0.085, (0.02, 0.01, 0.04))
    s0 = estimate_payload(window([(body[0], world_of(body[1])), (comp[0], world_of(comp[1]))], seed=1),
                          baseline(), S_T_O, stage=0)
    s1 = estimate_payload(window([(body[0], world_of(body[1]))], seed=2), baseline(), S_T_O, stage=1)
    m, s = removed_mass(s0, s1)
    assert s == pytest.approx(math.hypot(s0.mass_sigma_kg, s1.mass_sigma_kg))
    assert abs(m - 0.085) < 4 * s
    chained = chain_removed([s1, s0])
    assert [e.stage for e in chained] == [0, 1]
    assert math.isnan(chained[0].removed_mass_kg) and chained[1].removed_mass_kg == pytest.approx(m)
    refused = PayloadEstimate(stage=1, accepted=False, reason="tool_active: x")
    assert all(math.isnan(v) for v in removed_mass(s0, refused))


def _accepted(stage, mass, file_mass=0.3):
    return PayloadEstimate(stage=stage, accepted=True, mass_kg=mass, mass_sigma_kg=0.001,
                           cog_m=(0.07, -0.03, 0.02), file_mass_kg=file_mass)


def test_implausible_mass():
    assert plausibility_fault(_accepted(1, 0.42), 10.0) == ""
    assert plausibility_fault(_accepted(1, -0.01), 10.0).startswith("implausible_mass: stage 1 weighs -0.01 kg (<= 0)")
    assert "more than 10 times off" in plausibility_fault(_accepted(2, 3.5), 10.0)
    assert "more than 10 times off" in plausibility_fault(_accepted(2, 0.02), 10.0)
    assert plausibility_fault(PayloadEstimate(stage=0, accepted=False, reason="no_load: x"), 10.0) == ""
    with pytest.raises(IdentificationError):
        plausibility_fault(_accepted(0, 0.3), 1.0)


#: a sensor that reports +-300 N and +-5 N*m (the numbers are this test's, not a sensor model's)
RANGE = SensorRange([-300.0] * 3 + [-5.0] * 3, [300.0] * 3 + [5.0] * 3, "test sensor")


def clipped(w, rng=RANGE):
    """What the sensor reports: beyond its range, its limit."""
    return np.clip(w, rng.low, rng.high)


def test_a_window_at_the_end_of_the_sensor_range_is_refused_saturated():
    # 1.2 kg 0.2 m ahead of the sensor: M_y = -(2.05 * 0.55 + 1.2 * 0.62 - ...) about the sensor
    # beyond -5 N*m, so the sensor reads its limit and the CoG from the clipped moment is off
    heavy = [(1.2, world_of((0.3, 0.0, 0.02)))]
    true_my = reaction(FIXTURE + heavy)[4]
    assert true_my < -5.0
    w = clipped(window(heavy))
    blind = estimate_payload(w, baseline(), S_T_O, stage=0, file_cog_m=(0.3, 0.0, 0.02))
    assert blind.accepted and blind.cog_m[0] < 0.3 - 0.02        # what happens without the range: 20+ mm off
    est = estimate_payload(w, baseline(), S_T_O, stage=0, sensor_range=RANGE)
    assert not est.accepted and est.code == "saturated", est.reason
    assert est.reason.startswith("saturated: My reads -5 N*m in 50 of 50 samples, within 0.1 N*m of the "
                                 "sensor's limit -5 N*m (range -5..5 N*m (test sensor))"), est.reason
    assert math.isnan(est.mass_kg)
    # near the end (within 1 % of the span) is refused too; clear of it is weighed
    def low_my(v):
        return SensorRange(np.where(np.arange(6) == 4, v, RANGE.low), RANGE.high, "moved")

    near = low_my(true_my - 0.05)                                # margin: 1 % of ~10.3 N*m
    assert estimate_payload(window(heavy), baseline(), S_T_O, stage=0, sensor_range=near).code == "saturated"
    clear = low_my(true_my - 0.3)
    ok = estimate_payload(window(heavy), baseline(), S_T_O, stage=0, sensor_range=clear)
    assert ok.accepted, ok.reason
    assert abs(ok.cog_m[0] - 0.3) < 0.001
    assert saturation(window(heavy), None) == ""                 # no range: nothing to check
    # the margin is the config's, and a force axis saturates the same way (at the upper end here)
    assert estimate_payload(window(heavy), baseline(), S_T_O, stage=0, sensor_range=clear,
                            config=IdentificationConfig(saturation_margin=0.1)).code == "saturated"
    push = clipped(window([(0.3, world_of((0, 0, 0)))], extra=[0, 0, 400.0, 0, 0, 0]))
    assert saturation(push, RANGE).startswith("saturated: Fz reads 300 N")


def test_a_saturated_baseline_is_refused_and_a_range_must_be_a_range():
    w = clipped(window([], extra=[0, 0, 0, 0, -3.0, 0]))         # the empty fixture beyond -5 N*m
    with pytest.raises(IdentificationError, match="empty-fixture baseline refused: saturated: My"):
        measure_baseline(w, sensor_range=RANGE)
    assert measure_baseline(w).sample_count == 50                # without the range it cannot tell
    with pytest.raises(IdentificationError, match="My: high must exceed low"):
        SensorRange([-1.0] * 6, [1.0] * 4 + [-2.0, 1.0])
    with pytest.raises(IdentificationError, match="6 finite numbers"):
        SensorRange([-1.0] * 5, [1.0] * 6)
    with pytest.raises(IdentificationError, match="range_min = '1,x'"):
        SensorRange.from_text("1,x", "2", "diag")
    r = SensorRange.from_text("-1,-2,-3,-4,-5,-6", "1,2,3,4,5,6", "diag")
    assert list(r.high) == [1, 2, 3, 4, 5, 6] and r.source == "diag"
    with pytest.raises(IdentificationError, match="saturation_margin"):
        IdentificationConfig(saturation_margin=0.5)


def test_a_product_lighter_than_the_empty_fixture_is_an_implausible_mass():
    """Less than the baseline (the product missing and a pad gone, a wrong baseline): refused
    no_load with the mass it came to, and that mass is a fault at the stage's start."""
    w = window([], extra=[0, 0, -2.0, 0, 0, 0])                  # 2 N lighter than the baseline
    est = estimate_payload(w, baseline(), S_T_O, stage=2, file_mass_kg=0.3)
    assert est.code == "no_load" and est.mass_kg == pytest.approx(-2.0 / G, abs=0.002)
    fault = plausibility_fault(est, 10.0)
    assert fault.startswith("implausible_mass: stage 2 weighs -0.204 kg (<= 0: no heavier than the "
                            "empty-fixture baseline)"), fault
    nothing = estimate_payload(window([]), baseline(), S_T_O, stage=2, file_mass_kg=0.3)
    assert nothing.code == "no_load" and plausibility_fault(nothing, 10.0).startswith("implausible_mass: stage 2")
    # a refusal for any other reason has no mass to judge
    assert plausibility_fault(estimate_payload(w, None, S_T_O, stage=2, file_mass_kg=0.3), 10.0) == ""


def test_repair_input_and_weak_hands():
    ests = [_accepted(0, 0.57), PayloadEstimate(stage=1, accepted=False, reason="tool_active: x"), _accepted(2, 0.33)]
    losses = [(5_000_000_000, 2), (20_000_000_000, 3), (31_000_000_000, 1)]
    directional = [(10_000_000_000, 19_000_000_000)]        # hand 3 lost 1 s after a directional test
    weak = weak_hands(losses, directional)
    assert weak == [1, 2]
    out = repair_input(ests, weak)
    assert out == {"stages": {"0": {"mass_kg": 0.57, "cog_m": [0.07, -0.03, 0.02]},
                              "2": {"mass_kg": 0.33, "cog_m": [0.07, -0.03, 0.02]}},
                   "weak_hands": [1, 2]}
    d = ests[1].to_dict()
    assert d["mass_kg"] is None and d["accepted"] is False
