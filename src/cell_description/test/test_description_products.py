"""Built-in products and every bad-input path of the product loader (no planner involved)."""
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml

from cell_description.errors import CellDescriptionError, ProductError
from cell_description.hands import hand_catalogue
from cell_description.products import BUILTIN_DIR, builtin_products, load_product
# Table tab:operational_wrenches, peak |F_x|, |F_y|, |F_z| and |M_z| of dis-1..dis-3
WRENCH = {"screwdriver": [(1.17, 1.71, 7.42, 0.30), (1.39, 3.34, 13.44, 0.06), (3.47, 2.17, 3.13, 0.31)],
          "shaver": [(3.34, 3.76, 9.11, 0.31), (1.81, 1.72, 12.44, 0.15), (2.49, 1.67, 7.60, 0.16)]}


def test_builtin_products_and_model_table():
    assert builtin_products() == ["screwdriver", "shaver"]
    for name in builtin_products():
        p = load_product(name)
        assert p.name == name and p.n_stages == 4
        assert p.models.names == ("SGB10", "SGB20", "SGB30", "SGB40")
        assert p.models.r_suc.tolist() == [0.005, 0.010, 0.015, 0.020]
        assert p.models.r_phy.tolist() == [0.015, 0.0215, 0.033, 0.0375]
        assert p.models.f_suc.tolist() == [7.5, 23.0, 57.0, 85.0]
        assert p.models.t_suc.tolist() == [0.06, 0.11, 0.17, 0.23]
        masses = [s.mass for s in p.stages]
        assert all(a > b for a, b in zip(masses, masses[1:]))
        for s in p.stages:
            assert s.mesh_path.stat().st_size < 200 * 1024
        removals = [op for s in p.stages for op in s.operations if op.kind == "component_removal"]
        assert [op.name for op in removals] == ["dis-1", "dis-2", "dis-3"]
        for op, (fx, fy, fz, mz) in zip(removals, WRENCH[name]):
            assert op.force.tolist() == [fx, fy, fz] and op.torque == mz
        assert p.stages[3].operations == ()


def test_screwdriver_screw_operations():
    p = load_product("screwdriver")
    ops = p.stages[0].operations
    rem = [o for o in ops if o.kind == "screw_removal"]
    tig = [o for o in ops if o.kind == "screw_tightening"]
    assert len(rem) == len(tig) == 7
    for o in rem:
        assert o.force.tolist() == [0.0, 0.0, -18.0] and o.torque == 0.0
    for o in tig:
        assert abs(o.torque) == 0.5
    assert len({tuple(o.point) for o in rem}) == 7
    # the CoG is offset (L shape): it lies outside the product's own footprint box centre
    c = p.stages[0].cog
    lo = p.stages[0].vertices.min(0)
    hi = p.stages[0].vertices.max(0)
    assert np.linalg.norm(c[:2] - (lo[:2] + hi[:2]) / 2) > 0.01


# ------------------------------------------------------------------ bad input
@pytest.fixture
def good(tmp_path):
    """A copy of the shaver folder, to be broken by the tests."""
    dst = tmp_path / "prod"
    shutil.copytree(BUILTIN_DIR / "shaver", dst)
    return dst


def _edit(folder, fn):
    f = folder / "product.yaml"
    data = yaml.safe_load(f.read_text())
    fn(data)
    f.write_text(yaml.safe_dump(data, sort_keys=False))
    return f


def _expect(folder, *needles):
    with pytest.raises(ProductError) as ei:
        load_product(folder)
    msg = str(ei.value)
    for n in needles:
        assert n in msg, msg
    return msg


def test_copy_of_a_builtin_loads_from_its_folder(good):
    p = load_product(good)
    assert p.folder == good.resolve() and p.n_stages == 4
    assert load_product(good / "product.yaml").name == "shaver"


def test_unknown_product_and_empty_folder(tmp_path):
    _expect(tmp_path / "nope", "unknown product", "screwdriver")
    (tmp_path / "empty").mkdir()
    _expect(tmp_path / "empty", "empty", "product.yaml")


def test_invalid_yaml_and_not_a_mapping(good):
    f = good / "product.yaml"
    f.write_text("name: [unclosed\n")
    _expect(good, str(f), "not valid YAML", "line")
    f.write_text("- a\n- b\n")
    _expect(good, str(f), "must be a mapping")


@pytest.mark.parametrize("edit, needles", [
    (lambda d: d.pop("stages"), ["stages", "Field required"]),
    (lambda d: d.update(units="mm"), ["units", "'mm'"]),
    (lambda d: d.update(format_version=2), ["format_version", "2"]),
    (lambda d: d.update(name="bad name!"), ["name", "bad name!"]),
    (lambda d: d.update(stages=[]), ["stages", "at least 1"]),
    (lambda d: d["stages"][1].update(mass_kg=-0.1), ["stages.1.mass_kg", "-0.1"]),
    (lambda d: d["stages"][1].update(mass_kg="heavy"), ["stages.1.mass_kg", "heavy"]),
    (lambda d: d["stages"][0].update(cog_m=[0.0, 0.0]), ["stages.0.cog_m", "at least 3"]),
    (lambda d: d["stages"][0].update(cog_m=[0.0, float("nan"), 0.0]), ["stages.0.cog_m.1", "finite"]),
    (lambda d: d["stages"][0].update(mesh="meshes/a.step"), ["stages.0.mesh", "a.step"]),
    (lambda d: d["stages"][0].update(colour="red"), ["stages.0.colour", "Extra inputs"]),
    (lambda d: d["stages"][2].update(name=d["stages"][1]["name"]), ["used twice", "upper_cover_removed"]),
    (lambda d: d["stages"][0]["operations"][0].update(type="drill"), ["stages.0.operations.0", "drill"]),
    (lambda d: d["stages"][0]["operations"][0].pop("grip_point_m"), ["stages.0.operations.0", "grip_point_m"]),
    (lambda d: d["stages"][0]["operations"][0].update(force_n=[0, 0, "up"]), ["operations.0", "force_n", "up"]),
    (lambda d: _rows(d)[0].update(r_phy_m=0.001), ["models.0", "r_phy_m", "0.001"]),
    (lambda d: _rows(d)[1].update(f_suc_n=0), ["models.1.f_suc_n", "0"]),
    (lambda d: _rows(d).append(dict(d["models"][0])), ["models", "SGB10", "used twice"]),
    (lambda d: d.update(models=["SGB20", "SGB50"]), ["models", "SGB50", "hand catalogue"]),
    (lambda d: d.update(models=[]), ["models", "at least 1"]),
])
def test_schema_errors_name_file_field_and_value(good, edit, needles):
    f = _edit(good, edit)
    _expect(good, str(f), *needles)


def _rows(data):
    """The product's own model rows (a user folder written before the catalogue existed)."""
    data.setdefault("models", hand_catalogue().rows())
    return data["models"]


def test_models_come_from_the_catalogue_by_default_by_name_or_as_own_rows(good):
    catalogue = hand_catalogue()
    assert "models" not in yaml.safe_load((good / "product.yaml").read_text())   # built-ins refer to it
    assert load_product(good).models.names == catalogue.names
    _edit(good, lambda d: d.update(models=["SGB30", "SGB10"]))                  # a subset, by name
    m = load_product(good).models
    assert m.names == ("SGB30", "SGB10") and m.f_suc.tolist() == [57.0, 7.5]
    own = {"name": "SGB30", "r_suc_m": 0.015, "r_phy_m": 0.033, "f_suc_n": 50.0, "t_suc_nm": 0.17}
    _edit(good, lambda d: d.update(models=["SGB10", own, {**own, "name": "XL60", "r_phy_m": 0.05}]))
    m = load_product(good).models                                               # overridden and added rows
    assert m.names == ("SGB10", "SGB30", "XL60") and m.f_suc.tolist() == [7.5, 50.0, 50.0]


def test_the_evaluator_section_is_kept_as_written_for_the_planner(good):
    # the planner checks it (fixture_planner_node test_planner_products); the description keeps it
    _edit(good, lambda d: d.update(evaluator={"physics": {"alpha_sf": 0.5}}))
    assert load_product(good).evaluator_overrides == {"physics": {"alpha_sf": 0.5}}


def test_errors_are_the_descriptions_own():
    assert issubclass(ProductError, CellDescriptionError)


def test_mesh_missing_unreadable_empty_or_not_in_metres(good):
    f = good / "product.yaml"
    (good / "meshes" / "stage2_battery_removed.stl").unlink()
    _expect(good, str(f), "stages.2.mesh", "not found", "stage2_battery_removed.stl")
    (good / "meshes" / "stage2_battery_removed.stl").write_bytes(b"\x00garbage" * 3)
    _expect(good, str(f), "stages.2.mesh", "stage2_battery_removed.stl")
    (good / "meshes" / "stage2_battery_removed.stl").write_text("solid empty\nendsolid empty\n")
    _expect(good, str(f), "stages.2.mesh")
    import trimesh

    m = trimesh.load(good / "meshes" / "stage0_intact.stl")
    m.apply_scale(1000.0)
    m.export(good / "meshes" / "stage2_battery_removed.stl")
    _expect(good, str(f), "stages.2.mesh", "metres")


def test_json_product_file_binary_file_and_non_finite_mesh(good):
    data = yaml.safe_load((good / "product.yaml").read_text())
    (good / "product.yaml").unlink()
    (good / "product.json").write_text(json.dumps(data))
    assert load_product(good).name == "shaver"  # a JSON product file works too
    (good / "product.json").write_text("{\"name\": ")
    _expect(good, "product.json", "not valid JSON")
    (good / "product.json").unlink()
    (good / "product.yaml").write_bytes(b"\xff\xfe\x00\x81binary")
    _expect(good, "product.yaml", "cannot read product file")
    (good / "meshes" / "bad.obj").write_text("v 0 0 0\nv nan 0 0\nv 0 0.01 0\nf 1 2 3\n")
    data["stages"][1]["mesh"] = "meshes/bad.obj"
    (good / "product.yaml").write_text(yaml.safe_dump(data))
    _expect(good, "stages.1.mesh", "bad.obj")


def test_generator_reproduces_the_committed_builtin_files(tmp_path):
    from cell_description.products.generate_meshes import main as generate

    assert generate(["--out", str(tmp_path)]) == 0
    for name in ("screwdriver", "shaver"):
        committed = sorted(p.relative_to(BUILTIN_DIR / name) for p in (BUILTIN_DIR / name).rglob("*") if p.is_file())
        fresh = sorted(p.relative_to(tmp_path / name) for p in (tmp_path / name).rglob("*") if p.is_file())
        assert committed == fresh
        for rel in committed:
            assert (tmp_path / name / rel).read_bytes() == (BUILTIN_DIR / name / rel).read_bytes(), rel


def test_the_description_loads_without_the_planner_ros_or_torch():
    code = ("import sys; from cell_description.products import load_product; "
            "from cell_description import geometry, hands, topics, vocabulary; load_product('shaver'); "
            "print(sorted(m for m in ('torch', 'rclpy', 'fixture_planner_node', 'iiwa_bridge', 'pinocchio') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "[]"


def _surface(data, **kw):
    data["surface"] = {**{"friction": 0.5, "source": "a test"}, **kw}


@pytest.mark.parametrize("kw, needles", [
    (dict(friction=0), ["surface.friction", "greater than 0"]),
    (dict(friction=2.5), ["surface.friction", "2.5"]),
    (dict(friction="0.3"), ["surface.friction", "0.3"]),
    (dict(friction=True), ["surface.friction", "True"]),
    (dict(friction=float("nan")), ["surface.friction", "finite"]),
    (dict(source=""), ["surface.source"]),
    (dict(source="   "), ["surface.source", "where the value comes from"]),
    (dict(grip_twist_torque_nm=-1.0), ["surface.grip_twist_torque_nm", "-1"]),
    (dict(colour="grey"), ["surface.colour", "Extra inputs"]),
])
def test_the_surface_block_is_checked_naming_file_field_and_value(good, kw, needles):
    f = _edit(good, lambda d: _surface(d, **kw))
    _expect(good, str(f), *needles)
    f = _edit(good, lambda d: d.update(surface={"friction": 0.5}))
    _expect(good, str(f), "surface.source", "Field required")


def test_the_surface_friction_replaces_every_models_mu_s(good):
    _edit(good, lambda d: d.pop("surface", None))
    plain = load_product(good)
    assert plain.surface_friction is None and plain.grip_twist_torque_nm is None and plain.surface_source == ""
    assert plain.models.friction.tolist() == [m.friction for m in hand_catalogue()]       # catalogue default
    _edit(good, lambda d: _surface(d, friction=0.45, grip_twist_torque_nm=1.5, source="measured on a tilt table"))
    p = load_product(good)
    assert p.models.friction.tolist() == [0.45] * len(p.models)
    assert (p.surface_friction, p.grip_twist_torque_nm, p.surface_source) == (0.45, 1.5, "measured on a tilt table")


def test_the_builtins_state_their_fitted_surface_with_its_source():
    for name in builtin_products():
        p = load_product(name)
        assert 0 < p.surface_friction <= 2 and "fitted" in p.surface_source
        assert "tab:directional_limits" in p.surface_source
