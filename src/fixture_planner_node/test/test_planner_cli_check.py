"""`fixture-planner check DIR` and `products DIR`: a user's folder summarised per stage; errors
(schema or plausibility) exit 2 naming file, field and value; warnings alone exit 0."""
import json

import pytest
import yaml

from cell_description.products.testing import write_ring_product
from fixture_planner_node.cli import main


def test_check_summarises_a_plausible_folder(tmp_path, capsys):
    folder = write_ring_product(tmp_path / "ring")
    assert main(["check", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "ring_with_block: 3 stages" in out and "stage 2 block_removed: mass 0.25 kg" in out
    assert "closed, volume" in out and "candidate area: SGB10" in out and "0 error(s), 0 warning(s)" in out
    assert "screw_removal 'ring screw removal'" in out and "component_removal 'block pull'" in out
    assert main(["check", str(folder), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["ok"] and data["stages"][0]["watertight"] and data["stages"][0]["candidate_area_m2"]["SGB10"] > 0


def test_check_exits_2_on_implausible_input_naming_file_field_value(tmp_path, capsys):
    folder = write_ring_product(tmp_path / "ring")
    data = yaml.safe_load((folder / "product.yaml").read_text())
    data["stages"][0]["mass_kg"] = 332.0                       # grams written as kilograms
    data["stages"][0]["operations"][0]["point_m"] = [-0.05, 0.0, 3.0]
    (folder / "product.yaml").write_text(yaml.safe_dump(data))
    assert main(["check", str(folder)]) == 2
    err = capsys.readouterr().err
    assert f"error: density: {folder / 'product.yaml'}: stages.0.mass_kg = 332:" in err
    assert "error: point_off_surface:" in err and "stages.0.operations.0.point_m = [-0.05, 0, 3]" in err


def test_check_exits_2_on_a_schema_error_in_one_line(tmp_path, capsys):
    folder = write_ring_product(tmp_path / "ring", overrides={"units": "mm"})
    assert main(["check", str(folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "product.yaml" in err[0] and "units" in err[0]


def test_products_lists_folders_given(tmp_path, capsys):
    folder = write_ring_product(tmp_path / "ring")
    assert main(["products", str(folder), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == ["screwdriver", "shaver", "ring_with_block"]


@pytest.mark.parametrize("fmt", ["obj", "ply"])
def test_check_takes_every_mesh_format(tmp_path, capsys, fmt):
    folder = write_ring_product(tmp_path / "ring", mesh_format=fmt)
    assert main(["check", str(folder)]) == 0
    out = capsys.readouterr().out
    assert f"meshes/ring.{fmt}: extents [140.0, 140.0, 30.0] mm, closed" in out


def test_check_warns_on_an_open_mesh_and_exits_0(tmp_path, capsys):
    import numpy as np
    import trimesh

    folder = write_ring_product(tmp_path / "ring")
    m = trimesh.load(folder / "meshes" / "ring.stl")
    m.update_faces(np.arange(len(m.faces)) != 0)
    m.export(folder / "meshes" / "ring.stl")
    assert main(["check", str(folder)]) == 0
    cap = capsys.readouterr()
    assert "OPEN (not watertight)" in cap.out and "0 error(s), 1 warning(s)" in cap.out
    assert "warning: open_mesh:" in cap.err and "stages.2.mesh" in cap.err
