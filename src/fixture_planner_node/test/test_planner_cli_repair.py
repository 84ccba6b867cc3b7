"""fixture-planner repair (in process): exit 0 with a repaired or unchanged layout, 3 when no repair
exists (the reason still written), 2 for bad input naming the file, field and value."""
import json
from pathlib import Path

import pytest
import yaml

from fixture_planner_node.cli import main
from fixture_planner_node.layout_io import read_layout
from fixture_planner_node.products import load_product

EXAMPLE = Path(__file__).parents[1] / "examples" / "shaver_layout.json"


def _measured(tmp_path, data, name="M.json"):
    p = tmp_path / name
    p.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return p


def _stage2(dx=0.0, dy=0.0, ratio=1.0, weak=()):
    st = load_product("shaver").stages[2]
    return {"stages": {"2": {"mass_kg": st.mass * ratio, "cog_m": [st.cog[0] + dx, st.cog[1] + dy, st.cog[2]]}},
            "weak_hands": list(weak)}


def _run(tmp_path, measured, layout=EXAMPLE, stage="2", product="shaver", config=None):
    out = tmp_path / "R.json"
    rc = main(["repair", "--product", product, "--layout", str(layout), "--from-stage", stage,
               "--measured", str(measured), "--out", str(out)] + (["--config", str(config)] if config else []))
    return rc, out


def test_repair_writes_a_layout_plan_and_evaluate_read(tmp_path, capsys):
    rc, out = _run(tmp_path, _measured(tmp_path, _stage2(dy=-0.012)))
    assert rc == 0
    d = json.loads(out.read_text())
    lay = read_layout(out)                                  # the layout reader takes it
    assert d["moved_hands"] and d["reason"].startswith("repaired") and d["cost"] > 0
    assert d["all_feasible"] and all(s["feasible"] for s in d["stages"]) and d["current_stage"] == 2
    assert lay.ids == [1, 2, 3]
    assert "wrote" in capsys.readouterr().out
    # the repaired layout evaluates (the z of a moved hand is its G_0 point's)
    assert main(["evaluate", "--product", "shaver", "--layout", str(out), "--no-limits"]) == 0


def test_no_repair_needed_exits_0_unchanged(tmp_path):
    rc, out = _run(tmp_path, _measured(tmp_path, _stage2(ratio=1.1)))
    d = json.loads(out.read_text())
    assert rc == 0 and d["moved_hands"] == [] and d["reason"].startswith("no repair needed")
    assert d["hands"] == json.loads(EXAMPLE.read_text())["hands"]


def test_no_feasible_repair_exits_3_with_the_reason(tmp_path, capsys):
    from fixture_planner_node.config import load_config_dict

    cfg = load_config_dict()
    cfg["repair"]["max_candidates"] = 5000               # a smaller search: nothing holds it anyway
    small = tmp_path / "planner.yaml"
    small.write_text(yaml.safe_dump(cfg, sort_keys=False))
    # CoG on the shaver's -y edge: no support holds it
    rc, out = _run(tmp_path, _measured(tmp_path, _stage2(dy=-0.029)), stage="2", config=small)
    err = capsys.readouterr().err
    assert rc == 3 and "no feasible repair" in err
    d = json.loads(out.read_text())
    assert d["reason"].startswith("no feasible repair") and d["moved_hands"] == [] and not d["all_feasible"]


@pytest.mark.parametrize("data,stage,needle", [
    (_stage2(ratio=0.0), "2", "M.json: stages.2.mass_kg: must be > 0 kg (got 0.0)"),
    (_stage2(ratio=11.0), "2", "M.json: stages.2.mass_kg: 1.287 kg is more than 10 times"),
    (_stage2(weak=[4]), "2", "M.json: weak_hands.0: the layout has no hand 4"),
    ('{"stages": ', "2", "M.json: not valid JSON"),
    ({"stages": {"2": {"mass_kg": 0.1}}}, "2", "M.json: stages.2.cog_m: Field required"),
    (_stage2(), "9", "from_stage: 9 is not a stage of the product 'shaver'"),
    (_stage2(), "-1", "--from-stage: must be a stage index >= 0 (got -1)"),
])
def test_bad_input_exits_2_naming_file_field_value(tmp_path, capsys, data, stage, needle):
    rc, out = _run(tmp_path, _measured(tmp_path, data), stage=stage)
    assert rc == 2 and needle in capsys.readouterr().err and not out.exists()


def test_a_stage_already_done_and_another_products_layout(tmp_path, capsys):
    lay = json.loads(EXAMPLE.read_text())
    done = tmp_path / "L.json"
    done.write_text(json.dumps(dict(lay, current_stage=3)))
    rc, _ = _run(tmp_path, _measured(tmp_path, _stage2()), layout=done, stage="2")
    assert rc == 2 and f"from_stage: 2 is a stage already done: the layout {done} is in use from stage 3" \
        in capsys.readouterr().err
    other = tmp_path / "O.json"
    other.write_text(json.dumps(dict(lay, product="screwdriver")))
    rc, _ = _run(tmp_path, _measured(tmp_path, _stage2()), layout=other, stage="2")
    assert rc == 2 and "product: the layout is for 'screwdriver', the node's product is 'shaver'" \
        in capsys.readouterr().err
