"""Bad input gives clear errors naming the file, field and value; layouts and configs load."""
import numpy as np
import pytest
import trimesh

from cell_twin import (CellGeometry, CellTwin, HandSpec, StageSpec, TwinConfig, TwinSpecError,
                       hands_from_layout)


def test_layout_json_becomes_hands_with_the_model_table():
    hands = hands_from_layout({"hands": [{"id": 0, "model": "SGB10", "position": [0.01, 0.0, -0.02]},
                                         {"id": 2, "model": "SGB40", "position": [0.0, 0.05, -0.02]}]})
    assert [h.id for h in hands] == [0, 2]
    assert (hands[0].f_suc_n, hands[0].r_suc_m, hands[1].t_suc_nm) == (7.5, 0.005, 0.23)
    np.testing.assert_allclose(hands[1].position_obj, [0.0, 0.05, -0.02])


@pytest.mark.parametrize("make,field", [
    (lambda: HandSpec.from_model(0, "SGB99", (0, 0, 0)), "hands[0].model"),
    (lambda: HandSpec.from_model(1, "SGB20", (0, 0)), "hands[1].position_obj"),
    (lambda: HandSpec.from_model(0, "SGB20", (0, 0, 0), f_suc_n=-3.0), "hands[0].f_suc_n"),
    (lambda: HandSpec.from_model(0, "SGB20", (0, 0, 0), r_suc_m=0.05), "hands[0].r_suc_m"),
    (lambda: hands_from_layout({"hands": [{"id": 0, "model": "SGB20"}]}), "hands[0].position"),
    (lambda: CellGeometry.from_dict({"sensor_pos": [0, 0, 0]}), "geometry.sensor_pos"),
    (lambda: CellGeometry(sensor_quat_world=(0, 0, 0, 0)), "geometry.sensor_quat_world"),
    (lambda: TwinConfig.from_dict({"seal": {"seal_gap": 0.001}}), "seal.seal_gap"),
    (lambda: TwinConfig.from_dict({"sim": {"timestep_s": 0.01}}), "sim.timestep_s"),
    (lambda: TwinConfig.from_dict({"grip": {"solref": [0.001, 1.0]}}), "grip.solref[0]"),
    (lambda: StageSpec("s1", "/nonexistent/stage.stl", 1.0, (0, 0, 0)), "stage[s1].mesh"),
    (lambda: StageSpec("s1", trimesh.creation.box((0.1, 0.1, 0.1)), 0.0, (0, 0, 0)), "stage[s1].mass_kg"),
])
def test_bad_specs_name_the_field(make, field):
    with pytest.raises(TwinSpecError) as info:
        make()
    assert info.value.field == field
    assert field in str(info.value)


def test_config_file_errors_name_the_file(tmp_path):
    p = tmp_path / "twin.yaml"
    p.write_text("support:\n  slip_m: fast\n")
    with pytest.raises(TwinSpecError) as info:
        TwinConfig.load(p)
    assert info.value.source == str(p) and info.value.field == "support.slip_m"
    assert str(p) in str(info.value) and "'fast'" in str(info.value)
    p.write_text("support:\n  slip_m: 0.004\n")
    assert TwinConfig.load(p).support.slip_m == 0.004
    assert TwinConfig.load(p).support.liftoff_m == TwinConfig.default().support.liftoff_m


def test_stage_mesh_loads_from_a_file_in_millimetres(tmp_path):
    path = tmp_path / "stage.stl"
    trimesh.creation.box((200.0, 120.0, 40.0)).export(path)
    st = StageSpec("mm", str(path), 1.0, (0, 0, 0), mesh_scale=0.001)
    np.testing.assert_allclose(st.mesh.extents, [0.2, 0.12, 0.04])


def test_pad_below_the_worktable_is_rejected():
    stage = StageSpec("box", trimesh.creation.box((0.2, 0.12, 0.04)), 1.0, (0, 0, 0))
    hands = [HandSpec.from_model(0, "SGB20", (0.0, 0.0, -0.02))]
    with pytest.raises(TwinSpecError, match="height module"):
        CellTwin(stage, hands, CellGeometry(object_z_world=0.05))


def test_duplicate_hand_ids_are_rejected():
    stage = StageSpec("box", trimesh.creation.box((0.2, 0.12, 0.04)), 1.0, (0, 0, 0))
    hands = [HandSpec.from_model(0, "SGB20", (0.0, 0.0, -0.02)), HandSpec.from_model(0, "SGB20", (0.05, 0, -0.02))]
    with pytest.raises(TwinSpecError, match="distinct"):
        CellTwin(stage, hands)


@pytest.mark.parametrize("field, value", [("surface_friction", 0.0), ("surface_friction", 2.5),
                                          ("surface_friction", "rough"), ("surface_friction", True),
                                          ("grip_twist_torque_nm", -1.0)])
def test_a_stages_surface_assumptions_are_checked(field, value):
    with pytest.raises(TwinSpecError) as ei:
        StageSpec("box", trimesh.creation.box((0.1, 0.1, 0.02)), 0.5, (0, 0, 0), **{field: value})
    assert field in str(ei.value)


def test_the_twins_stages_carry_the_products_surface():
    from cell_description.products import load_product
    from cell_twin.simulated_cell import stage_specs

    p = load_product("shaver")
    specs = stage_specs(p)
    assert {s.surface_friction for s in specs} == {p.surface_friction}
    assert {s.grip_twist_torque_nm for s in specs} == {p.grip_twist_torque_nm}
    hand = HandSpec.from_model(0, "SGB30", (0, 0, 0))
    assert specs[0].pad_friction(hand) == p.surface_friction != hand.friction
    assert specs[0].grip(TwinConfig.default()).twist_torque_nm == p.grip_twist_torque_nm
    plain = StageSpec("box", trimesh.creation.box((0.1, 0.1, 0.02)), 0.5, (0, 0, 0))
    assert plain.pad_friction(hand) == hand.friction and plain.grip(TwinConfig.default()) is TwinConfig.default().grip
