"""plan-batch catalogue: expansion into jobs, precedence of settings, and errors naming file, field
and value (no Ray here)."""
from pathlib import Path

import pytest
import yaml

from fixture_planner_node.batch import load_catalogue
from fixture_planner_node.cli import main
from fixture_planner_node.errors import CatalogueError

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "robustness_sweep.yaml"


def write(tmp_path, data, name="cat.yaml"):
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return p


def test_the_example_catalogue_expands_to_its_entries_scenarios_and_sweep():
    data = yaml.safe_load(EXAMPLE.read_text())
    cat = load_catalogue(EXAMPLE)
    sd = [j for j in cat.jobs if j.entry == "screwdriver"]
    sw = data["entries"][0]["sweep"]
    # two listed scenarios, then every mass scale with every CoG offset, mass scale outer
    assert len(sd) == len(data["entries"][0]["scenarios"]) + len(sw["mass_scale"]) * len(sw["cog_offset_m"])
    assert [j.scenario.name for j in sd[:2]] == ["nominal", "heavy_early"]
    assert sd[1].scenario.mass_scale == tuple(data["entries"][0]["scenarios"][1]["mass_scale"])
    swept = [(j.scenario.mass_scale, list(j.scenario.cog_offset_m)) for j in sd[2:]]
    assert swept == [(k, d) for k in sw["mass_scale"] for d in sw["cog_offset_m"]]
    assert len({j.label for j in cat.jobs}) == len(cat.jobs)
    shaver = [j for j in cat.jobs if j.product == "shaver"]
    assert len(shaver) == 1 and shaver[0].entry == "shaver_random_init" and shaver[0].init == "random"
    assert all(j.time_budget_s == data["defaults"]["time_budget_s"] for j in cat.jobs)


def test_settings_precedence_entry_over_command_line_over_defaults(tmp_path):
    p = write(tmp_path, {"defaults": {"seed": 3, "time_budget_s": 50, "seeds": 40},
                         "entries": [{"product": "shaver"}, {"product": "screwdriver", "seed": 9, "time_budget_s": 7}]})
    a, b = load_catalogue(p).jobs
    assert (a.seed, a.time_budget_s, a.seeds) == (3, 50, 40)
    a, b = load_catalogue(p, seed=5, time_budget_s=20).jobs
    assert (a.seed, a.time_budget_s) == (5, 20) and (b.seed, b.time_budget_s) == (9, 7) and b.seeds == 40


def test_relative_product_paths_are_taken_from_the_catalogue_folder(tmp_path):
    (tmp_path / "sub").mkdir()
    p = write(tmp_path / "sub", {"entries": [{"product": "../products/ring"}, {"product": "shaver"}]})
    ring, shaver = load_catalogue(p).jobs
    assert ring.product == str((tmp_path / "products" / "ring").resolve()) and ring.entry == "ring"
    assert shaver.product == "shaver"


@pytest.mark.parametrize("data,needles", [
    ("entries: [", ["not valid YAML"]),
    ("- product: shaver\n", ["a catalogue is a mapping with an 'entries' list, got list"]),
    ({"defaults": {}}, ["entries: Field required"]),
    ({"entries": []}, ["entries: List should have at least 1 item"]),
    ({"format_version": 2, "entries": [{"product": "shaver"}]}, ["format_version", "(got 2)"]),
    ({"entries": [{"produkt": "shaver"}]}, ["entries.0.product: Field required", "entries.0.produkt: Extra inputs"]),
    ({"entries": [{"product": "shaver", "scenarios": [{"mass_scale": -1.0}]}]},
     ["entries.0.scenarios.0.mass_scale", "a factor > 0", "(got -1.0)"]),
    ({"entries": [{"product": "shaver", "scenarios": [{"mass_scale": "1.2"}]}]},
     ["entries.0.scenarios.0.mass_scale", "'1.2'"]),
    ({"entries": [{"product": "shaver", "scenarios": [{"cog_offset_m": [5, 0, 0]}]}]},
     ["entries.0.scenarios.0.cog_offset_m", "offsets are in metres", "[5.0, 0.0, 0.0]"]),
    ({"entries": [{"product": "shaver", "scenarios": [{"cog_offset_m": [0, 0]}]}]},
     ["entries.0.scenarios.0.cog_offset_m", "one [x, y, z] in metres", "(got [0, 0])"]),
    ({"entries": [{"product": "shaver", "sweep": {"cog_offset_m": [[0, 0]]}}]},
     ["entries.0.sweep.cog_offset_m.0", "at least 3 items"]),
    ({"entries": [{"product": "shaver", "seed": True}]}, ["entries.0.seed", "(got True)"]),
    ({"entries": [{"product": "shaver", "time_budget_s": 0}]}, ["entries.0.time_budget_s", "greater than 0"]),
    ({"entries": [{"product": "shaver"}, {"product": "shaver"}]},
     ["entries.1.name: 'shaver' is already the name of entries.0"]),
    ({"entries": [{"product": "shaver", "scenarios": [{"name": "a"}, {"name": "a", "mass_scale": 2.0}]}]},
     ["entries.0: scenario name 'a' appears twice"]),
    ({"entries": [{"product": "shaver", "name": "has space"}]}, ["entries.0.name", "'has space'"]),
    ({"defaults": {"search": {"bo": {"pool_size": -3}}}, "entries": [{"product": "shaver"}]},
     ["defaults.search.bo.pool_size", "(got -3)"]),
    ({"entries": [{"product": "shaver", "search": {"bo": {"pool_sise": 5}}}]}, ["entries.0.search.bo.pool_sise"]),
    ({"entries": [{"product": "shaver", "weights": "J99"}]}, ["entries.0.weights", "unknown objective weights 'J99'"]),
    ({"entries": [{"product": "shaver", "config": "missing.yaml"}]},
     ["entries.0.config: 'missing.yaml': no such configuration file"]),
])
def test_bad_catalogues_name_the_file_the_field_and_the_value(tmp_path, data, needles):
    p = write(tmp_path, data)
    with pytest.raises(CatalogueError) as ei:
        load_catalogue(p)
    msg = str(ei.value)
    assert msg.startswith(str(p)), msg
    for n in needles:
        assert n in msg, msg


def test_the_command_rejects_a_bad_catalogue_with_exit_2_before_starting_ray(tmp_path, capsys):
    p = write(tmp_path, {"entries": [{"product": "shaver", "scenarios": [{"mass_scale": 0}]}]})
    assert main(["plan-batch", str(p), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"fixture-planner: error: {p}: entries.0.scenarios.0.mass_scale" in err
    assert not (tmp_path / "out").exists()
    assert main(["plan-batch", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "out")]) == 2
    assert "none.yaml: cannot read catalogue" in capsys.readouterr().err
    assert main(["plan-batch", str(EXAMPLE), "--out", str(tmp_path / "out"), "--time-budget", "0"]) == 2
    assert "--time-budget: must be > 0 s (got 0.0)" in capsys.readouterr().err


def test_method_is_passed_where_plan_takes_it_and_rejected_where_it_does_not(tmp_path):
    from fixture_planner_node.batch.job import plan_keywords

    p = write(tmp_path, {"defaults": {"method": "paper"}, "entries": [{"product": "shaver"}]})
    if "method" in plan_keywords():
        assert load_catalogue(p).jobs[0].method == "paper"
    else:
        with pytest.raises(CatalogueError, match=r"cat.yaml: defaults.method: 'paper': this version of the planner"):
            load_catalogue(p)
