"""``fixture-planner`` CLI: products, evaluate, show, and clean errors."""
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from fixture_planner_node.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_products_lists_the_builtins(capsys):
    assert main(["products", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == ["screwdriver", "shaver"]
    assert rows[0]["stages"] == ["intact", "upper_housing_removed", "motor_removed", "circuit_board_removed"]


def test_evaluate_prints_and_writes_json(tmp_path, capsys):
    out = tmp_path / "r.json"
    rc = main(["evaluate", "--product", "screwdriver", "--layout", str(EXAMPLES / "screwdriver_layout.json"),
               "--json", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    for needle in ("stage 0 (intact): FEASIBLE", "stage 3 (circuit_board_removed)", "tipping margin", "J = "):
        assert needle in text
    rep = json.loads(out.read_text())
    assert rep["all_feasible"] and rep["weights"] == "J4" and len(rep["stages"]) == 4
    st0 = rep["stages"][0]
    assert st0["active_hands"] == [1, 2, 3] and st0["failed_checks"] == []
    assert len(st0["loads"]) == 1 + 14 + 1  # gravity only, 7 removals, 7 tightenings, dis-1
    h = st0["hands"][0]
    assert h["force_capacity_n"] == pytest.approx(-85.0 / 2) and h["torsion_capacity_nm"] == 0.23
    assert rep["layout"]["hands"][0]["model"] == "SGB40"


def test_evaluate_reports_the_failed_checks_of_a_bad_layout(tmp_path, capsys):
    lay = json.loads((EXAMPLES / "screwdriver_layout.json").read_text())
    lay["hands"][0]["model"] = "SGB10"  # too weak for the 0.5 N*m tightening torque
    f = tmp_path / "l.json"
    f.write_text(json.dumps(lay))
    out = tmp_path / "r.json"
    assert main(["evaluate", "--product", "screwdriver", "--layout", str(f), "--json", str(out), "-v"]) == 0
    rep = json.loads(out.read_text())
    assert not rep["stages"][0]["feasible"] and not rep["all_feasible"]
    assert any("torsion" in c and "hand 1" in c for c in rep["stages"][0]["failed_checks"])
    assert rep["C"] < 1.0


def test_show_writes_a_png(tmp_path, capsys):
    out = tmp_path / "s.png"
    assert main(["show", "--product", "screwdriver", "--stage", "2", "--layout",
                 str(EXAMPLES / "screwdriver_layout.json"), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10000


def test_errors_are_one_line_without_traceback(tmp_path, capsys):
    assert main(["evaluate", "--product", "nonexistent", "--layout", str(EXAMPLES / "shaver_layout.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("fixture-planner: error: unknown product 'nonexistent'") and "Traceback" not in err
    assert main(["show", "--product", "shaver", "--stage", "7", "--out", str(tmp_path / "x.png")]) == 2
    assert "stages 0..3" in capsys.readouterr().err


def test_a_product_folder_written_elsewhere_just_works(tmp_path, capsys):
    dst = tmp_path / "my_shaver"
    from cell_description.products import BUILTIN_DIR

    shutil.copytree(BUILTIN_DIR / "shaver", dst)
    assert main(["evaluate", "--product", str(dst), "--layout", str(EXAMPLES / "shaver_layout.json")]) == 0
    assert "all-stage feasible: yes" in capsys.readouterr().out


def test_console_script_is_installed():
    exe = Path(sys.executable).with_name("fixture-planner")
    assert exe.exists()
    r = subprocess.run([str(exe), "products"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "screwdriver" in r.stdout


def _console(*args, **kwargs):
    return subprocess.run([str(Path(sys.executable).with_name("fixture-planner")), *args], text=True, timeout=120,
                          **kwargs)


def test_a_reader_that_leaves_ends_the_output_quietly():
    """`fixture-planner evaluate ... | head`: the reader is gone before the report is written."""
    import os
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        r = _console("evaluate", "--product", "screwdriver", "--layout", str(EXAMPLES / "screwdriver_layout.json"),
                     "--verbose", stdout=write_end, stderr=subprocess.PIPE)
    finally:
        os.close(write_end)
    assert r.returncode == 141 and "Traceback" not in r.stderr and "BrokenPipe" not in r.stderr, r.stderr


def test_a_layout_height_off_the_surface_is_warned_not_silently_ignored(tmp_path, capsys):
    data = json.loads((EXAMPLES / "screwdriver_layout.json").read_text())
    data["hands"][0]["position"][2] = 0.05            # 50 mm above a hand that sits on the surface
    f = tmp_path / "high.json"
    f.write_text(json.dumps(data))
    assert main(["evaluate", "--product", "screwdriver", "--layout", str(f)]) == 0
    err = capsys.readouterr().err
    assert f"warning: {f}: hand 1: z = 50.0 mm" in err and "z is not used" in err
    assert main(["evaluate", "--product", "screwdriver", "--layout", str(EXAMPLES / "screwdriver_layout.json")]) == 0
    assert "warning" not in capsys.readouterr().err


def test_a_bad_value_in_the_config_file_is_blamed_on_that_file(tmp_path, capsys):
    from fixture_planner_node.config import loading
    text = Path(loading.__file__).resolve().parents[2].joinpath("config", "planner.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("alpha_sf: 2.0", "alpha_sf: -1.0", 1))
    assert main(["evaluate", "--product", "screwdriver", "--config", str(bad), "--layout",
                 str(EXAMPLES / "screwdriver_layout.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"fixture-planner: error: {bad}: physics.alpha_sf") and "-1.0" in err
    assert "product.yaml" not in err and len(err.splitlines()) == 1
