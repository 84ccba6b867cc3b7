"""fixture-planner plan / ablate-weights / ablate-init (in process, tiny budgets via --config)."""
import json

import pytest

from fixture_planner_node.cli import main
from fixture_planner_node.layout_io import read_layout


def test_plan_writes_the_same_layout_for_the_same_seed(tmp_path, tiny_config, capsys):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    args = ["plan", "--product", "shaver", "--config", str(tiny_config), "--seed", "4", "--seeds", "20",
            "--iterations", "12", "--quiet"]
    assert main(args + ["--out", str(a), "--plots", str(tmp_path / "plots")]) == 0
    out = capsys.readouterr().out
    assert "wrote" in out and "BO statistics" in out and "r4/4" in out
    assert main(args + ["--out", str(b)]) == 0
    assert a.read_text() == b.read_text()
    d = json.loads(a.read_text())
    lay = read_layout(a)
    assert len(lay.ids) == 3 and d["all_feasible"] and d["success"]
    assert len(d["stages"]) == 4 and all(s["feasible"] for s in d["stages"])
    for k in ("C", "Q", "J", "weights", "seed", "statistics"):
        assert k in d
    st = d["statistics"]
    for k in ("Q_trimmed", "r44_percent", "r_feas_trimmed", "v_trimmed", "J_trimmed", "J_top", "unique_all_feasible"):
        assert k in st
    pngs = sorted(p.name for p in (tmp_path / "plots").iterdir())
    assert pngs == ["bo_result.png", "ddpm_rounds.png"]
    assert all((tmp_path / "plots" / p).stat().st_size > 10_000 for p in pngs)


def test_plan_on_a_blocked_product_exits_1_and_writes_nothing(tmp_path, tiny_config, blocked_product, capsys):
    out = tmp_path / "x.json"
    rc = main(["plan", "--product", str(blocked_product), "--config", str(tiny_config), "--seeds", "15",
               "--iterations", "5", "--out", str(out), "-q"])
    err = capsys.readouterr().err
    assert rc == 1 and not out.exists()
    assert "no all-stage-feasible layout: stage 1 ('shifted') failed tipping" in err
    assert "stage 1 (shifted): infeasible in 100.0 %" in err


@pytest.mark.parametrize("extra,needle", [(["--seeds", "0"], "--seeds: must be >= 1 (got 0)"),
                                           (["--iterations", "-1"], "--iterations: must be >= 0 (got -1)"),
                                           (["--weights", "J99"], "unknown objective weights 'J99'")])
def test_plan_bad_arguments_exit_2(tmp_path, tiny_config, capsys, extra, needle):
    rc = main(["plan", "--product", "shaver", "--config", str(tiny_config), "--out", str(tmp_path / "o.json"), "-q"] + extra)
    assert rc == 2
    assert needle in capsys.readouterr().err


def test_ablation_tables(tmp_path, tiny_config, capsys):
    rc = main(["ablate-init", "--product", "shaver", "--config", str(tiny_config), "--seeds", "20", "--iterations",
               "10", "-q", "--json", str(tmp_path / "init.json")])
    out = capsys.readouterr().out
    assert rc == 0
    assert "Without DDPM seeds" in out and "With DDPM seeds" in out and "N_uniq" in out
    rows = json.loads((tmp_path / "init.json").read_text())
    assert [r["init"] for r in rows] == ["random", "ddpm"] and all(r["statistics"]["n"] == 10 for r in rows)
    rc = main(["ablate-weights", "--product", "shaver", "--config", str(tiny_config), "--seeds", "20",
               "--iterations", "8", "--presets", "J1,J10", "-q", "--json", str(tmp_path / "w.json")])
    out = capsys.readouterr().out
    assert rc == 0
    assert "J1 (0.60,0.70,0.60)" in out and "J10 (0.60,0.70,0.80)" in out
    assert out.count("Trimmed mean") == 2 and out.count("Best new") == 2
    rows = json.loads((tmp_path / "w.json").read_text())
    assert [r["preset"] for r in rows] == ["J1", "J10"] and all(r["statistics"]["n"] == 8 for r in rows)


def test_plan_method_and_time_budget(tmp_path, tiny_config, capsys):
    out = tmp_path / "e.json"
    base = ["plan", "--product", "shaver", "--config", str(tiny_config), "-q"]
    assert main(base + ["--method", "evolve", "--evaluations", "8000", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    d = json.loads(out.read_text())
    assert d["method"] == "evolve" and d["evaluations"] == 8000 and "method evolve" in text
    # the paper method's budget flags are not silently dropped: the user is told
    assert main(base + ["--method", "evolve", "--evaluations", "8000", "--seeds", "20", "--out", str(out)]) == 0
    assert "--seeds only apply to --method paper; method evolve ignores them" in capsys.readouterr().err
    # default: the configured search.method (paper in the tiny configuration)
    assert main(base + ["--seed", "4", "--seeds", "20", "--iterations", "12", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["method"] == "paper"
    capsys.readouterr()
    assert main(base + ["--method", "evolve", "--time-budget", "1.5", "--out", str(out)]) == 0
    assert "time budget of 1.5 s spent" in capsys.readouterr().out
    assert json.loads(out.read_text())["time_budget_s"] == 1.5


@pytest.mark.parametrize("extra,needle", [(["--time-budget", "0"], "--time-budget: must be a number of seconds > 0"),
                                           (["--time-budget", "nan"], "--time-budget: must be a number of seconds > 0"),
                                           (["--evaluations", "0"], "--evaluations: must be >= 1 (got 0)")])
def test_plan_bad_budget_exits_2(tmp_path, tiny_config, capsys, extra, needle):
    rc = main(["plan", "--product", "shaver", "--config", str(tiny_config), "--out", str(tmp_path / "o.json"), "-q"] + extra)
    assert rc == 2 and needle in capsys.readouterr().err


def test_phase_bars_show_best_j_and_time_left():
    from fixture_planner_node.cli_plan import PhaseBars

    bars = PhaseBars(enabled=False, time_budget_s=30.0)
    text = bars.postfix(0.98765)
    assert text.startswith("best J 0.9877, ") and text.endswith(" s left") and 28 <= float(text.split(", ")[1].split()[0]) <= 30
    assert PhaseBars(enabled=False).postfix(float("nan")) == ""
