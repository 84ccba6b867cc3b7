"""Static readings: the F/T sensor under the fixture, load sharing among the hands, the screw-press
lever, component removal and stage changes."""
import math

import numpy as np
import pytest
import trimesh

from cell_twin import CellGeometry, RemovableComponent, StageSpec
from cell_twin.experiments import component_pull, screw_press

from twin_test_products import BOTTOM, BOX, G


def _expected_static_moment(twin, sensor_pos):
    """Reaction moment about the sensor origin: M = g * sum m_i (r_y, -r_x, 0), r_i = CoG_i - sensor."""
    geo = twin.geometry
    items = [(geo.fixture_mass_kg, np.array([*geo.object_xy_world, 0.0]))]
    items += [(h.pad_mass_kg, twin.data.xipos[hi.pad_body]) for h, hi in zip(twin.hands, twin.index.hands)]
    items += [(twin.index.object_mass_kg, twin.object_cog_world())]
    m = np.zeros(3)
    for mass, p in items:
        r = p - sensor_pos
        m += G * mass * np.array([r[1], -r[0], 0.0])
    return m


def test_sensor_reads_total_weight_and_each_hand_carries_a_third(make_twin):
    twin = make_twin("SGB30", mass=1.2)
    f, m = twin.sensor_wrench()
    total = twin.geometry.fixture_mass_kg + sum(h.pad_mass_kg for h in twin.hands) + 1.2
    assert f[2] == pytest.approx(G * total, rel=2e-3)
    assert abs(f[0]) < 0.02 and abs(f[1]) < 0.02
    np.testing.assert_allclose(m, _expected_static_moment(twin, twin.geometry.sensor_pos_world), atol=0.01)
    # each axial spring carries its pad's weight plus a third of the product's weight
    share = twin.hand_spring_forces() - np.array([h.pad_mass_kg * G for h in twin.hands])
    np.testing.assert_allclose(share, 1.2 * G / 3, rtol=0.02)
    assert twin.sealed() == [True, True, True]
    assert not twin.support_state().lost


def test_off_centre_cog_shifts_the_load_as_a_rigid_body_on_springs(make_twin):
    # Rigid product on three vertical springs k plus each sealed pad's bending spring k_b: the
    # compression field c(x, y) = c0 + a x + b y satisfies force and moment balance
    #   sum k c_i = W,   sum k c_i x_i + 3 k_b a = W cx,   sum k c_i y_i + 3 k_b b = W cy.
    cog = (0.02, 0.01, 0.0)
    twin = make_twin("SGB30", mass=1.0, cog=cog)
    h = twin.hands[0]
    k, kb, w = h.axial_stiffness_n_per_m, h.bending_stiffness_nm_per_rad, 1.0 * G
    xy = np.array([hh.position_obj[:2] for hh in twin.hands])
    x, y = xy[:, 0], xy[:, 1]
    a_mat = np.array([[3 * k, k * x.sum(), k * y.sum()],
                      [k * x.sum(), k * (x * x).sum() + 3 * kb, k * (x * y).sum()],
                      [k * y.sum(), k * (x * y).sum(), k * (y * y).sum() + 3 * kb]])
    c0, a, b = np.linalg.solve(a_mat, [w, w * cog[0], w * cog[1]])
    expected = k * (c0 + a * x + b * y)
    share = twin.hand_spring_forces() - np.array([hh.pad_mass_kg * G for hh in twin.hands])
    np.testing.assert_allclose(share, expected, rtol=0.03)
    assert share[0] > 1.5 * share[2]           # and clearly not an even split


def test_rotated_sensor_frame_rotates_the_reading(make_twin):
    q = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))          # sensor x along world y
    base = make_twin(geometry=CellGeometry())
    rot = make_twin(geometry=CellGeometry(sensor_quat_world=q))
    f0, m0 = base.sensor_wrench()
    f1, m1 = rot.sensor_wrench()
    # world (x, y) components appear as sensor (y, -x); the weight stays on z
    np.testing.assert_allclose(f1, [f0[1], -f0[0], f0[2]], atol=1e-4)
    np.testing.assert_allclose(m1, [m0[1], -m0[0], m0[2]], atol=1e-4)
    assert abs(m0[1]) > 1.0                                               # the lever is really there


def test_screw_push_of_18_n_at_a_013_m_lever_gives_about_2_3_nm(make_twin):
    # default geometry: object origin 0.13 m (horizontally) from the sensor axis; push on the top face there
    twin = make_twin("SGB30")
    trial = screw_press(twin, (0.0, 0.0, BOX[2] / 2), force_n=18.0, hold_s=0.3)
    assert trial.termination == "completed" and not trial.lost
    end = trial.t >= trial.end_s - 0.05
    d_f = trial.d_force[end].mean(axis=0)
    d_m = trial.d_torque[end].mean(axis=0)
    assert d_f[2] == pytest.approx(18.0, rel=0.01)
    assert np.linalg.norm(d_m) == pytest.approx(18.0 * 0.13, rel=0.02)   # 2.34 N*m (paper: ~2.3)
    assert trial.peaks()["M"] == pytest.approx(2.34, rel=0.03)


def _lidded_stage(attach_strength_n=15.0):
    body = trimesh.creation.box(BOX)
    lid = trimesh.creation.box((0.04, 0.04, 0.01))
    lid.apply_translation((0.05, 0.0, BOX[2] / 2 + 0.005))
    whole = trimesh.util.concatenate([body, lid])
    m_body, m_lid = 1.0, 0.15
    lid_cog = np.array([0.05, 0.0, BOX[2] / 2 + 0.005])
    cog = (m_lid * lid_cog) / (m_body + m_lid)
    comp = RemovableComponent("lid", m_lid, lid_cog, lid_cog + [0, 0, 0.005], attach_strength_n, mesh=lid)
    before = StageSpec("with lid", whole, m_body + m_lid, cog, component=comp)
    after = StageSpec("without lid", body, m_body, (0.0, 0.0, 0.0))
    return before, after, m_lid


def test_component_removal_reduces_static_fz_by_the_component_weight(make_twin):
    before, after, m_lid = _lidded_stage(attach_strength_n=15.0)
    twin = make_twin("SGB30", mass=before.mass_kg, cog=before.cog_obj, mesh=before.mesh, component=before.component)
    fz0 = twin.sensor_wrench()[0][2]
    trial = component_pull(twin, rate_m_s=0.01, lift_m=0.03, remove=True)
    assert trial.termination == "separated"
    breaks = [e for e in trial.events if e.kind == "attach-break"]
    assert len(breaks) == 1
    # the pull that separates it: attachment strength (the lid's own weight rides on the tool)
    assert np.linalg.norm(breaks[0].wrench[:3]) == pytest.approx(15.0, rel=0.05)
    fz1 = twin.sensor_wrench()[0][2]
    assert fz0 - fz1 == pytest.approx(m_lid * G, rel=0.02)
    assert not twin.support_state().lost and twin.sealed() == [True, True, True]
    # next stage: the same body without the lid; the reading stays, the seals are kept
    twin.set_stage(after)
    twin.settle(0.2)
    assert twin.sensor_wrench()[0][2] == pytest.approx(fz1, rel=0.005)
    assert twin.sealed() == [True, True, True]
    assert twin.stage.name == "without lid"


def test_remove_component_directly_and_twice_is_an_error(make_twin):
    from cell_twin import TwinStateError
    before, _, m_lid = _lidded_stage()
    twin = make_twin("SGB30", mass=before.mass_kg, cog=before.cog_obj, mesh=before.mesh, component=before.component)
    fz0 = twin.sensor_wrench()[0][2]
    twin.remove_component()
    twin.settle(0.3)
    assert fz0 - twin.sensor_wrench()[0][2] == pytest.approx(m_lid * G, rel=0.02)
    with pytest.raises(TwinStateError, match="no component"):
        twin.remove_component()


def test_stage_change_that_lowers_the_surface_unseals_the_hand_there(make_twin):
    # stage 2 has a 5 mm deep pocket in the underside above hand 0: its pad no longer reaches
    twin = make_twin("SGB30")
    pocket = trimesh.creation.box((0.03, 0.03, 0.01))
    pocket.apply_translation((0.05, 0.0, BOTTOM))
    body2 = trimesh.boolean.difference([trimesh.creation.box(BOX), pocket], engine="manifold")
    changes = []
    twin.add_seal_listener(lambda hid, sealed, why: changes.append((hid, sealed, why)))
    twin.set_stage(StageSpec("pocketed", body2, 1.0, (0.0, 0.0, 0.0)))
    assert twin.sealed() == [False, True, True]
    assert changes == [(0, False, "stage-change")]


def test_tool_press_pushes_through_a_compliant_point_contact(make_twin):
    from cell_twin.experiments import _tool_down_quat
    twin = make_twin("SGB30")
    top = (0.0, 0.0, BOX[2] / 2)
    f0 = twin.sensor_wrench()[0]
    q = _tool_down_quat(twin)
    twin.tool_press(top, stiffness_n_per_m=5000.0)
    twin.set_tool_pose(twin.point_world(top) + [0, 0, 0.002], q)        # 2 mm above: no contact
    twin.settle(0.1)
    assert twin.press_force() == 0.0
    assert twin.sensor_wrench()[0][2] == pytest.approx(f0[2], abs=1e-3)
    twin.set_tool_pose(twin.point_world(top) - [0, 0, 0.0036], q)       # 3.6 mm into the screw head
    twin.settle(0.3)
    f = twin.press_force()
    # the product sinks on its three hand springs in series with the 5000 N/m contact
    k_fix = sum(h.axial_stiffness_n_per_m for h in twin.hands)
    assert f == pytest.approx(5000.0 * 0.0036 / (1 + 5000.0 / k_fix), rel=0.08)
    assert twin.sensor_wrench()[0][2] - f0[2] == pytest.approx(f, rel=0.01)
    twin.tool_press(None)
    twin.settle(0.3)
    assert twin.sensor_wrench()[0][2] == pytest.approx(f0[2], abs=0.02)


def test_snap_to_surface_puts_pads_on_the_underside():
    from cell_twin import HandSpec, snap_to_surface
    stage = StageSpec("box", trimesh.creation.box(BOX), 1.0, (0, 0, 0))
    hands = [HandSpec.from_model(0, "SGB20", (0.01, 0.02, 0.0)), HandSpec.from_model(1, "SGB20", (0.5, 0.0, 0.3))]
    out = snap_to_surface(hands, stage)
    np.testing.assert_allclose(out[0].position_obj, [0.01, 0.02, BOTTOM])
    np.testing.assert_allclose(out[1].position_obj, [0.5, 0.0, 0.3])     # nothing above: unchanged
    assert out[0].f_suc_n == 23.0 and hands[0].position_obj[2] == 0.0


def test_empty_fixture_wrench_is_the_reading_less_the_product(make_twin):
    """The empty fixture's wrench (the identification's baseline) plus the product's own weight
    at its CoG, worked out by hand, is what the sensor reads with the product on."""
    twin = make_twin("SGB30", mass=1.2)
    empty = twin.empty_fixture_wrench()
    r = twin.object_cog_world() - np.asarray(twin.geometry.sensor_pos_world)
    weight = 1.2 * G
    product = np.array([0.0, 0.0, weight, weight * r[1], -weight * r[0], 0.0])
    np.testing.assert_allclose(twin.sensor_wrench6() - empty, product, atol=2e-3)
    # and the empty fixture alone weighs the fixture and the pads
    pads = sum(h.pad_mass_kg for h in twin.hands)
    assert empty[2] == pytest.approx(G * (twin.geometry.fixture_mass_kg + pads), rel=1e-9)
