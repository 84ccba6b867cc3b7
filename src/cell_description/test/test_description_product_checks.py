"""Plausibility checks of a product folder (cell_description.products.checks) and how a folder
stands in for a product's name (Product.refers_to, Product.slug)."""
import numpy as np
import pytest
import yaml

from cell_description.errors import ProductError
from cell_description.products import builtin_products, load_product
from cell_description.products.checks import check_product, stage_geometry
from cell_description.products.testing import write_ring_product


@pytest.fixture(scope="module")
def ring(tmp_path_factory):
    return write_ring_product(tmp_path_factory.mktemp("p") / "ring")


def _edit(folder, fn):
    path = folder / "product.yaml"
    data = yaml.safe_load(path.read_text())
    fn(data)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return load_product(folder)


def test_builtins_and_the_ring_are_plausible(ring):
    for ref in builtin_products() + [ring]:
        assert check_product(load_product(ref)) == []
    geo = stage_geometry(load_product(ring).stages[2])
    assert geo.watertight and 500 < geo.density_kg_m3 < 1500 and geo.extents_m[0] == pytest.approx(0.14, abs=1e-3)


def test_refers_to_and_slug(ring, tmp_path):
    p = load_product(ring)
    assert p.refers_to("ring_with_block") and p.refers_to(str(ring)) and p.refers_to(ring / "product.yaml")
    assert not p.refers_to("screwdriver") and not p.refers_to("") and not p.refers_to(tmp_path)
    assert p.slug() == "ring_with_block"
    weird = write_ring_product(tmp_path / "w", name="ring.v2")
    assert load_product(weird).slug() == "ring_v2"


@pytest.mark.parametrize("edit, code, field", [
    (lambda d: d["stages"][0].update(mass_kg=332.0), "density", "stages.0.mass_kg"),
    (lambda d: d["stages"][1].update(cog_m=[2.0, 0.0, 0.015]), "cog_outside", "stages.1.cog_m"),
    (lambda d: d["stages"][0]["operations"][0].update(point_m=[-0.05, 0.0, 3.0]), "point_off_surface",
     "stages.0.operations.0.point_m"),
    (lambda d: d["stages"][1]["operations"][0].update(grip_point_m=[0.05, 0.0, 0.2]), "point_off_surface",
     "stages.1.operations.0.grip_point_m"),
    (lambda d: d["stages"][2].update(mass_kg=0.4), "mass_increase", "stages.2.mass_kg"),
])
def test_each_implausible_input_is_a_named_error(tmp_path, edit, code, field):
    p = _edit(write_ring_product(tmp_path / "r"), edit)
    found = [f for f in check_product(p) if f.code == code]
    assert found and found[0].level == "error" and found[0].field == field, check_product(p)
    assert str(p.source) in str(found[0]) and field in str(found[0])


def test_open_mesh_is_a_named_warning(tmp_path):
    import trimesh

    folder = write_ring_product(tmp_path / "r")
    m = trimesh.load(folder / "meshes" / "ring.stl")
    m.update_faces(np.arange(len(m.faces)) != 0)          # punch a hole: one triangle less
    m.export(folder / "meshes" / "ring.stl")
    (f,) = check_product(load_product(folder))
    assert (f.level, f.code, f.field) == ("warning", "open_mesh", "stages.2.mesh")


def test_both_product_yaml_and_yml_is_an_error(tmp_path):
    folder = write_ring_product(tmp_path / "r")
    (folder / "product.yml").write_text((folder / "product.yaml").read_text())
    with pytest.raises(ProductError, match="product.yaml and product.yml"):
        load_product(folder)


def test_mass_properties_from_geometry(tmp_path):
    def edit(d):
        d["stages"][2].pop("mass_kg")
        d["stages"][2].pop("cog_m")
        d["stages"][2]["density_kg_m3"] = 1000.0
        d["stages"][1].pop("cog_m")
    p = _edit(write_ring_product(tmp_path / "r"), edit)
    s1, s2 = p.stages[1], p.stages[2]
    assert s2.computed == ("mass_kg", "cog_m") and s1.computed == ("cog_m",) and p.stages[0].computed == ()
    vol = np.pi * (0.07 ** 2 - 0.03 ** 2) * 0.03                  # the 64-gon is a little smaller
    assert s2.mass == pytest.approx(1000.0 * vol, rel=0.01)
    assert s2.cog == pytest.approx([0.0, 0.0, 0.015], abs=1e-6)
    assert s1.cog[0] > 0.001 and s1.mass == 0.33                  # the block's side


def test_mass_properties_need_one_mass_and_a_closed_mesh(tmp_path):
    with pytest.raises(ProductError, match="stages.0: .*exactly one of mass_kg"):
        _edit(write_ring_product(tmp_path / "a"), lambda d: d["stages"][0].update(density_kg_m3=900.0))
    with pytest.raises(ProductError, match="stages.0: .*exactly one of mass_kg"):
        _edit(write_ring_product(tmp_path / "b"), lambda d: d["stages"][0].pop("mass_kg"))
    import trimesh

    folder = write_ring_product(tmp_path / "c")
    m = trimesh.load(folder / "meshes" / "ring.stl")
    m.update_faces(np.arange(len(m.faces)) != 0)
    m.export(folder / "meshes" / "ring.stl")
    with pytest.raises(ProductError, match="stages.2.cog_m: left out: .*closed"):
        _edit(folder, lambda d: d["stages"][2].pop("cog_m"))


def test_step_meshes_load_in_metres_or_name_the_missing_reader(tmp_path):
    """STEP (here millimetres, as CAD exports) loads through trimesh + cascadio, converted to
    metres; without cascadio the error names the package and the field."""
    folder = write_ring_product(tmp_path / "r", mesh_format="step")
    try:
        import cascadio  # noqa: F401
    except ImportError:
        with pytest.raises(ProductError, match=r"stages.0.mesh: .*body.step: STEP meshes need the package cascadio"):
            load_product(folder)
        return
    p = load_product(folder)
    stl = load_product(write_ring_product(tmp_path / "s"))
    for a, b in zip(p.stages, stl.stages):
        assert np.ptp(a.vertices, axis=0) == pytest.approx(np.ptp(b.vertices, axis=0), abs=1e-6)
    assert check_product(p) == [] and all(stage_geometry(s).watertight for s in p.stages)
