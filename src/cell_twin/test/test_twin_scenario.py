"""Discrepancy scenarios (cell_twin.scenario): the twin really carries the overridden mass and CoG
(read back from MuJoCo's compiled model and from the F/T sensor, not from the override code), a
weakened hand lets go earlier under a pull, bad files are rejected naming file, field and value,
and the packaged examples load."""
import json
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import yaml
from cell_description.products import load_product

from cell_twin import CellGeometry, CellTwin, TwinSpecError, hands_from_layout
from cell_twin.scenario import (check_for_product, check_hand_ids, load_scenario, scenario_from_dict,
                                truth_table, weaken_hands)
from cell_twin.simulated_cell import stage_specs

LAYOUT = json.loads((Path(__file__).parents[2] / "fixture_planner_node" / "examples"
                     / "screwdriver_layout.json").read_text())
G = 9.81


def _write(tmp_path, data, name="s.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def _model_mass_and_cog(twin):
    """Mass [kg] and CoG (object frame) of the product's bodies, read from MuJoCo's model and
    data: body_mass and xipos of the object (and of its still attached component)."""
    m, d, ix = twin.model, twin.data, twin.index
    bodies = [ix.object_body] + ([ix.component_body] if ix.component_body >= 0 else [])
    masses = np.array([m.body_mass[b] for b in bodies])
    xipos = np.array([d.xipos[b] for b in bodies])
    cog_world = (masses[:, None] * xipos).sum(0) / masses.sum()
    R = d.xmat[ix.object_body].reshape(3, 3)
    return float(masses.sum()), R.T @ (cog_world - d.xpos[ix.object_body])


def _twin(spec, hands=None):
    return CellTwin(spec, hands or hands_from_layout(LAYOUT), CellGeometry())


@pytest.fixture(scope="module")
def screwdriver():
    return load_product("screwdriver")


def test_stage_override_is_in_mujocos_model_and_on_the_sensor(tmp_path, screwdriver):
    scenario = load_scenario(_write(tmp_path, {
        "product": "screwdriver",
        "stages": {0: {"mass_scale": 1.3, "cog_offset_m": [0.012, -0.008, 0.0]},
                   3: {"mass_offset_kg": 0.05}}}))
    plain, changed = stage_specs(screwdriver), stage_specs(screwdriver, scenario)
    file0 = screwdriver.stages[0]
    twin = _twin(changed[0])
    mass, cog = _model_mass_and_cog(twin)
    assert mass == pytest.approx(0.57 * 1.3, rel=1e-6)
    np.testing.assert_allclose(cog, np.asarray(file0.cog) + [0.012, -0.008, 0.0], atol=1e-6)
    # the sensor under the fixture weighs the difference
    base = _twin(plain[0])
    dfz = twin.sensor_wrench()[0][2] - base.sensor_wrench()[0][2]
    assert dfz == pytest.approx(0.57 * 0.3 * G, rel=0.02)
    mass3, cog3 = _model_mass_and_cog(_twin(changed[3]))
    assert mass3 == pytest.approx(0.285 + 0.05, rel=1e-6)
    np.testing.assert_allclose(cog3, screwdriver.stages[3].cog, atol=1e-6)
    # stages without an override are the file's
    mass1, cog1 = _model_mass_and_cog(_twin(changed[1]))
    assert mass1 == pytest.approx(0.485, rel=1e-6)
    np.testing.assert_allclose(cog1, screwdriver.stages[1].cog, atol=1e-6)


def test_heavier_component_weighs_in_every_stage_that_holds_it(tmp_path, screwdriver):
    """The motor (removed at stage 1: file 0.485 - 0.315 = 0.170 kg) 50 % heavier: stages 0 and 1
    gain 85 g at the motor's CoG, stage 2 does not, and the part the arm pulls off at stage 1
    weighs 0.255 kg (the drop across its removal)."""
    scenario = load_scenario(_write(tmp_path, {"product": "screwdriver",
                                               "components": {"motor": {"mass_scale": 1.5}}}))
    st = screwdriver.stages
    m_motor = st[1].mass - st[2].mass
    c_motor = (st[1].mass * np.asarray(st[1].cog) - st[2].mass * np.asarray(st[2].cog)) / m_motor
    dm = 0.5 * m_motor
    specs = stage_specs(screwdriver, scenario)
    for i in (0, 1):
        mass, cog = _model_mass_and_cog(_twin(specs[i]))
        assert mass == pytest.approx(st[i].mass + dm, rel=1e-6)
        # the component is its own body on a soft weld: it sags by a micrometre
        np.testing.assert_allclose(cog, (st[i].mass * np.asarray(st[i].cog) + dm * c_motor) / (st[i].mass + dm),
                                   atol=1e-5)
    mass2, _ = _model_mass_and_cog(_twin(specs[2]))
    assert mass2 == pytest.approx(st[2].mass, rel=1e-6)
    twin = _twin(specs[1])
    before = twin.sensor_wrench()[0][2]
    twin.remove_component()
    twin.settle(0.2)
    assert before - twin.sensor_wrench()[0][2] == pytest.approx(1.5 * m_motor * G, rel=0.02)


def test_a_weak_hand_lets_go_earlier_under_a_pull(tmp_path, screwdriver):
    """An upward pull on the product above hand 2, rising until a seal breaks: with hand 2 at
    30 % of its suction, hand 2 is the one that lets go, at a smaller pull."""
    scenario = load_scenario(_write(tmp_path, {"product": "screwdriver",
                                               "hands": {2: {"force_factor": 0.3, "torque_factor": 0.3}}}))
    spec = stage_specs(screwdriver)[3]
    above = next(h for h in LAYOUT["hands"] if h["id"] == 2)["position"]
    point = (above[0], above[1], float(np.max(spec.mesh.vertices[:, 2])))

    def pull_until_unseal(hands):
        twin = _twin(spec, hands)
        n0, t0, rate = len(twin.events), twin.time, 100.0          # N/s
        while twin.time - t0 < 3.0:
            load = rate * (twin.time - t0)
            twin.apply_wrench_at(point, (0.0, 0.0, load), frame="object")
            twin.step(1)
            unseals = [e for e in twin.events[n0:] if e.kind == "unseal"]
            if unseals:
                return load, unseals[0].hand_id
        return float("nan"), None

    normal = hands_from_layout(LAYOUT)
    weak = weaken_hands(normal, scenario)
    assert [h.f_suc_n for h in weak] == pytest.approx([normal[0].f_suc_n, 0.3 * normal[1].f_suc_n, normal[2].f_suc_n])
    f_normal, _ = pull_until_unseal(normal)
    f_weak, hand = pull_until_unseal(weak)
    assert hand == 2
    assert f_weak < 0.7 * f_normal, (f_weak, f_normal)


@pytest.mark.parametrize("data, field, value, reason", [
    ({}, "product", None, "missing"),
    ({"product": "screwdriver", "format_version": 2}, "format_version", 2, "expected 1"),
    ({"product": "screwdriver", "stage": {}}, "stage", {}, "unknown key"),
    ({"product": "screwdriver", "stages": {0: {"mass_scale": 0}}}, "stages.0.mass_scale", 0, "must be > 0"),
    ({"product": "screwdriver", "stages": {0: {"mass_scale": 11}}}, "stages.0.mass_scale", 11, "must be <= 10"),
    ({"product": "screwdriver", "stages": {0: {"mass_scale": 1.2, "mass_offset_kg": 0.1}}},
     "stages.0.mass_offset_kg", 0.1, "not both"),
    ({"product": "screwdriver", "stages": {0: {"cog_offset_m": [10, 0, 0]}}}, "stages.0.cog_offset_m", [10, 0, 0],
     "metres, not millimetres"),
    ({"product": "screwdriver", "stages": {0: {"cog_offset_m": [0.01, 0]}}}, "stages.0.cog_offset_m", [0.01, 0],
     "expected [dx, dy, dz]"),
    ({"product": "screwdriver", "stages": {0: {"cog_offset_m": [0.01, "x", 0]}}}, "stages.0.cog_offset_m[1]", "x",
     "expected a number"),
    ({"product": "screwdriver", "stages": {"first": {}}}, "stages.first", "first", "expected an integer"),
    ({"product": "screwdriver", "hands": {2: {"force_factor": 1.5}}}, "hands.2.force_factor", 1.5, "must be <= 1"),
    ({"product": "screwdriver", "hands": {2: {"force_factor": 0.0}}}, "hands.2.force_factor", 0.0, "must be > 0"),
    ({"product": "screwdriver", "hands": {2: {"leak": 0.1}}}, "hands.2.leak", 0.1, "unknown key"),
    ({"product": "screwdriver", "components": {"motor": {"mass_scale": True}}}, "components.motor.mass_scale",
     True, "expected a number"),
])
def test_bad_files_are_rejected_naming_file_field_and_value(tmp_path, data, field, value, reason):
    path = _write(tmp_path, data)
    with pytest.raises(TwinSpecError) as err:
        load_scenario(path)
    e = err.value
    assert (e.field, e.value, e.source) == (field, value, str(path)), str(e)
    assert reason in e.reason and str(path) in str(e) and repr(value) in str(e)


@pytest.mark.parametrize("data, field, reason", [
    ({"product": "shaver"}, "product", "not for 'screwdriver'"),
    ({"product": "screwdriver", "stages": {4: {"mass_scale": 1.1}}}, "stages.4", "has stages 0..3"),
    ({"product": "screwdriver", "components": {"battery": {"mass_scale": 1.1}}}, "components.battery",
     "removes no such component"),
    ({"product": "screwdriver", "components": {"motor": {"mass_offset_kg": -0.2}}}, "components.motor",
     "must stay > 0"),
    ({"product": "screwdriver", "stages": {1: {"mass_scale": 0.3}}}, "stages.1", "above its component's"),
])
def test_a_scenario_that_does_not_fit_the_product_is_rejected(tmp_path, screwdriver, data, field, reason):
    path = _write(tmp_path, data)
    scenario = load_scenario(path)
    with pytest.raises(TwinSpecError) as err:
        check_for_product(scenario, screwdriver)
    assert err.value.field == field and reason in err.value.reason and str(path) in str(err.value), str(err.value)


def test_hand_ids_are_checked(tmp_path):
    scenario = scenario_from_dict({"product": "screwdriver", "hands": {7: {"force_factor": 0.5}}}, source="x.yaml")
    with pytest.raises(TwinSpecError, match=r"x.yaml: field 'hands.7': value 7: the fixture has no such hand"):
        check_hand_ids(scenario, [1, 2, 3])
    with pytest.raises(TwinSpecError, match="the layout has no such hand"):
        weaken_hands(hands_from_layout(LAYOUT), scenario)


def test_unreadable_file(tmp_path):
    with pytest.raises(TwinSpecError, match="cannot read the scenario file"):
        load_scenario(tmp_path / "missing.yaml")
    (tmp_path / "bad.yaml").write_text("stages: [\n")
    with pytest.raises(TwinSpecError, match="not valid YAML"):
        load_scenario(tmp_path / "bad.yaml")


def test_packaged_examples_fit_their_products():
    folder = resources.files("cell_twin").joinpath("data/scenarios")
    files = sorted(p for p in folder.iterdir() if p.name.endswith(".yaml"))
    assert len(files) >= 4
    for path in files:
        scenario = load_scenario(path)
        product = load_product(scenario.product)
        check_for_product(scenario, product)
        table = truth_table(scenario, product)
        changed = any(abs(r["mass_change"]) > 1e-9 or np.linalg.norm(r["cog_offset_m"]) > 1e-9
                      for r in table["stages"]) or table["weak_hands"]
        assert changed, f"{path.name} changes nothing"


def test_no_scenario_is_the_file(screwdriver):
    for spec, st in zip(stage_specs(screwdriver, None), screwdriver.stages):
        assert spec.mass_kg == st.mass
        np.testing.assert_array_equal(spec.cog_obj, st.cog)


def test_hands_move_under_the_held_product_and_hold_it_again(screwdriver):
    """A repair as the twin plays it: the tool holds the product, the hands vent, the tool lifts
    it 20 mm, hand 3 moves 15 mm (the repaired layout), the tool lowers it back, the vacuum
    comes on, the hands seal at their new places and the product stays when the tool lets go."""
    spec = stage_specs(screwdriver)[3]
    twin = _twin(spec)
    top = float(np.max(spec.mesh.vertices[:, 2]))
    grip = twin.point_world((spec.cog_obj[0], spec.cog_obj[1], top))
    down = (0.0, 0.0, 1.0, 0.0)                   # tool z along -z (pi about y)
    twin.set_tool_pose(grip, down)
    twin.grasp("object")
    with pytest.raises(Exception, match="still seal the product"):
        twin.relocate_hands(hands_from_layout(LAYOUT))
    for h in twin.hands:
        twin.set_vacuum(h.id, False)
    for k in range(1, 201):                       # lift 20 mm in 0.2 s
        twin.set_tool_pose(np.asarray(grip) + [0, 0, 0.0001 * k], down)
        twin.step(1)
    moved = json.loads(json.dumps(LAYOUT))
    hand3 = next(h for h in moved["hands"] if h["id"] == 3)
    hand3["position"][0] += 0.015
    hands = hands_from_layout(moved)
    twin.relocate_hands(hands)
    # MuJoCo's pads are where the new layout puts them (object frame, pad tops)
    pads = twin.hand_heights()
    assert len(pads) == 3 and not any(twin.sealed())
    m, d, ix = twin.model, twin.data, twin.index
    R, p0 = d.xmat[ix.object_body].reshape(3, 3), d.xpos[ix.object_body]
    k3 = [h.id for h in twin.hands].index(3)
    pad3 = R.T @ (d.xpos[ix.hands[k3].pad_body] - p0)
    assert pad3[0] == pytest.approx(hand3["position"][0], abs=2e-3)
    for k in range(199, -1, -1):                  # lower it back
        twin.set_tool_pose(np.asarray(grip) + [0, 0, 0.0001 * k], down)
        twin.step(1)
    for h in twin.hands:
        twin.set_vacuum(h.id, True)
    twin.settle(0.1)
    assert all(twin.sealed())
    twin.release()
    twin.reset_reference()
    twin.settle(0.3)
    assert not twin.support_state().lost
    assert twin.sensor_wrench()[0][2] == pytest.approx(twin.total_mass_kg() * G, rel=0.02)
