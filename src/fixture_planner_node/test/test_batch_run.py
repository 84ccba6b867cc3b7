"""plan-batch on a local Ray with 2 workers: rows, layout files, a broken and an infeasible entry
reported while the others finish."""
import csv
import json

import pytest
import yaml

from fixture_planner_node.cli import main
from fixture_planner_node.layout_io import read_layout


@pytest.fixture
def catalogue(tmp_path, make_product, blocked_product, tiny_search_overrides):
    good = make_product([{"name": "intact"}, {"name": "opened", "mass_kg": 0.8}], name="plate")
    broken = make_product([{}], name="broken")
    (broken / "product.yaml").write_text((broken / "product.yaml").read_text().replace("units: SI", "units: [SI"))
    data = {"format_version": 1,
            "defaults": {"init": "random", "seeds": 20, "iterations": 8, "search": tiny_search_overrides},
            "entries": [
                {"product": str(good), "name": "plate",
                 "scenarios": [{"name": "nominal"}, {"name": "heavy", "mass_scale": [1.5, 1.2],
                                                      "cog_offset_m": [0.004, 0.0, 0.0]}]},
                {"product": str(broken), "name": "broken"},
                {"product": str(blocked_product), "name": "blocked", "seed": 3}]}
    p = tmp_path / "catalogue.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def test_plan_batch_on_two_workers_writes_the_table_and_the_layouts(tmp_path, catalogue, capsys):
    out = tmp_path / "out"
    rc = main(["plan-batch", str(catalogue), "--out", str(out), "--workers", "2", "--seed", "7", "-q"])
    o = capsys.readouterr()
    assert rc == 1, o  # two entries are not feasible
    assert "4 plans on 2 workers (local Ray on 127.0.0.1)" in o.out and "2 feasible, 1 infeasible, 1 failed" in o.out
    rows = json.loads((out / "summary.json").read_text())
    assert [(r["entry"], r["scenario"], r["seed"], r["status"]) for r in rows] == [
        ("plate", "nominal", 7, "feasible"), ("plate", "heavy", 7, "feasible"),
        ("broken", "nominal", 7, "failed"), ("blocked", "nominal", 3, "infeasible")]
    broken, blocked = rows[2], rows[3]
    assert "product.yaml: not valid YAML" in broken["reason"] and broken["layout_file"] == ""
    assert "stage 1 ('shifted') failed tipping" in blocked["reason"] and blocked["layout_file"] == ""
    assert "broken / nominal: failed" in o.err and "blocked / nominal: infeasible" in o.err
    for r, sc in zip(rows[:2], [{"name": "nominal", "mass_scale": 1.0, "cog_offset_m": [0.0, 0.0, 0.0]},
                                {"name": "heavy", "mass_scale": [1.5, 1.2], "cog_offset_m": [0.004, 0.0, 0.0]}]):
        assert r["feasible"] and r["reason"] == "" and r["time_s"] > 0 and r["cpu_s"] > 0
        assert r["layout_file"] == f"layouts/plate__{sc['name']}__seed7.json"
        lay = read_layout(out / r["layout_file"])  # the layout JSON that `plan` writes, plus the scenario
        d = json.loads((out / r["layout_file"]).read_text())
        assert len(lay.ids) == 3 and d["all_feasible"] and d["success"] and d["seed"] == 7
        assert d["J"] == pytest.approx(r["J"], abs=1e-6) and d["scenario"] == sc
        assert [s["name"] for s in d["stages"]] == ["intact", "opened"]
    assert sorted(p.name for p in (out / "layouts").iterdir()) == ["plate__heavy__seed7.json",
                                                                   "plate__nominal__seed7.json"]
    with (out / "summary.csv").open() as f:
        csv_rows = list(csv.DictReader(f))
    assert [(r["entry"], r["status"], r["layout_file"]) for r in csv_rows] == [
        (r["entry"], r["status"], r["layout_file"]) for r in rows]
    md = (out / "summary.md").read_text()
    assert "| entry | product | scenario | seed | status | feasible | J | time_s | cpu_s | layout_file | reason |" in md
    assert md.count("\n| plate |") == 2 and "\n| broken |" in md and "\n| blocked |" in md


def test_local_ray_is_refused_where_it_could_leave_the_machine(monkeypatch, tmp_path):
    from ray._private import ray_constants

    from fixture_planner_node.batch import RayStartError, runner

    monkeypatch.setattr(runner, "loopback_only", lambda: False)
    monkeypatch.setattr(ray_constants, "ENABLE_RAY_CLUSTER", True)
    with pytest.raises(RayStartError, match="under tools/isolated"):
        with runner.ray_session(1):
            pass
