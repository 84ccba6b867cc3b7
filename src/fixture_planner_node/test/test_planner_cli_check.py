"""`fixture-planner check DIR` and `products DIR`: a user's folder summarised per stage; errors
(schema or plausibility) exit 2 naming file, field and value; warnings alone exit 0."""
import json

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
