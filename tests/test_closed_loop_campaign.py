"""benchmarks/closed_loop.py without running the cell: every scenario it writes is a valid
scenario for its product that changes what it says; a run's figures are read from the demo's
summary as defined (identification against the truth, repairs, losses outside the directional
tests, failed trials)."""
import importlib.util
import json
from pathlib import Path

import pytest
from cell_description.products import load_product

from cell_twin.scenario import check_for_product, load_scenario, truth_table

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("closed_loop", ROOT / "benchmarks" / "closed_loop.py")
closed_loop = importlib.util.module_from_spec(spec)
spec.loader.exec_module(closed_loop)


@pytest.mark.parametrize("product", closed_loop.PRODUCTS)
def test_every_campaign_scenario_is_valid_and_changes_the_truth(tmp_path, product):
    prod = load_product(product)
    assert len(closed_loop.SCENARIOS) >= 12
    offsets = []
    for name in closed_loop.SCENARIOS:
        sc = load_scenario(closed_loop.scenario_file(prod, name, tmp_path))
        check_for_product(sc, prod)
        t = truth_table(sc, prod)
        off = max(1000 * sum(v * v for v in r["cog_offset_m"][:2]) ** 0.5 for r in t["stages"])
        mass = max(abs(r["mass_change"]) for r in t["stages"])
        assert off > 1 or mass > 0.01 or t["weak_hands"], name
        if name.startswith("cog_"):
            offsets.append(off)
    assert min(offsets) == pytest.approx(5, abs=0.1) and max(offsets) > 25
    for name in closed_loop.HARD:                          # the harder ones are valid too
        check_for_product(load_scenario(closed_loop.scenario_file(prod, name, tmp_path)), prod)


def test_the_shaver_gets_its_cross_line_offsets_once_the_vacuum_is_on(tmp_path):
    # the shaver stands on three hands along x: stage 0 (placed before the first vacuum) keeps the
    # x part of an offset, the later stages (placed with the vacuum on) get all of it
    prod = load_product("shaver")
    t = truth_table(load_scenario(closed_loop.scenario_file(prod, "cog_xy-25", tmp_path)), prod)
    offs = [r["cog_offset_m"] for r in t["stages"]]
    assert offs[0][0] == pytest.approx(-0.0177) and offs[0][1] == pytest.approx(0.0, abs=1e-9)
    assert all(o[1] == pytest.approx(-0.0177) for o in offs[1:])
    sd = load_product("screwdriver")
    t = truth_table(load_scenario(closed_loop.scenario_file(sd, "cog_xy-25", tmp_path)), sd)
    assert t["stages"][0]["cog_offset_m"][1] == pytest.approx(-0.0177)
    # a late scenario leaves stage 0 as its file says
    t = truth_table(load_scenario(closed_loop.scenario_file(sd, "hard_late_cog_x-40_mass+40", tmp_path)), sd)
    assert t["stages"][0]["mass_change"] == pytest.approx(0.0) and t["stages"][0]["cog_offset_m"][0] == 0.0
    assert t["stages"][1]["mass_change"] == pytest.approx(0.4) and t["stages"][1]["cog_offset_m"][0] == pytest.approx(-0.04)


def test_a_runs_figures_from_its_summary(tmp_path):
    truth = {"stages": [{"stage": 0, "mass_kg": 0.5, "cog_m": [0.07, -0.03, 0.02]},
                        {"stage": 1, "mass_kg": 0.4, "cog_m": [0.07, -0.04, 0.02]}]}
    summary = {
        "scenario": truth, "bag": str(tmp_path / "no_bag"),
        "estimates": [{"stage": 0, "accepted": True, "mass_kg": 0.505, "cog_m": [0.073, -0.026, 0.02]},
                      {"stage": 1, "accepted": False, "reason": "not_stationary", "mass_kg": 0, "cog_m": [0, 0, 0]}],
        "statuses": [
            {"stage": 0, "state": "running", "done": 0, "total": 5, "failed": 0,
             "message": "stage 0: repaired (hands [3] move, hands [2] change model; stage 0 tips); repair applied in 21.5 s (hold 2.0 s)"},
            {"stage": 0, "state": "running", "done": 0, "total": 5, "failed": 0,
             "message": "stage 1: repaired (hands [1] move; repaired (retract 2, move 1; cost 3): feasible at stages 1..3); "
                        "repair applied in 1.5 s (hold 1.0 s)", "wall_time_s": 150.0},
            {"stage": 0, "state": "running", "done": 1, "total": 5, "failed": 1,
             "message": "tightening #0: failed: fixture_fault: vacuum_lost (hand 2): hand 2 lost vacuum"},
            {"stage": 0, "state": "running", "done": 2, "total": 5, "failed": 1,
             "message": "x-p #0: failed: fixture_fault: vacuum_lost (hand 1): ..."},
            {"stage": 0, "state": "done", "done": 5, "total": 5, "failed": 1, "message": "stage 0 finished"},
            {"stage": 1, "state": "failed", "done": 0, "total": 2, "failed": 0,
             "message": "stage 1: stopped: no feasible repair: x (no hand moves)"},
            {"stage": 1, "state": "failed", "done": 0, "total": 2, "failed": 0,
             "message": "stage 1: stopped: the repair could not be applied: repaired (retract 3, move 1; cost 3): "
                        "... (hands [1] move); repair failed at grip: grip failed: not holding within 2.0 s (hold 1.1 s)"}],
        "support_log": [{"stage": 0, "lost": True, "wall_time_s": 100.0}, {"stage": 0, "lost": False},
                        {"stage": 1, "lost": True, "wall_time_s": 200.0},
                        {"stage": 1, "lost": False},     # in the hand-over that ended at 150 s: no loss
                        {"stage": 1, "lost": True, "wall_time_s": 149.6}]}
    m = closed_loop.metrics(summary)
    assert m["mass_err_pct"] == pytest.approx(1.0) and m["cog_err_mm"] == pytest.approx(5.0)
    assert m["refused"] == 1 and m["repaired"] and m["stopped"] == 2
    assert m["hands_moved"] == [1, 3] and m["models_changed"] == [2] and m["repair_s"] == pytest.approx(23.0)
    assert m["retracted"] == [2]
    assert m["why_stopped"] == ["stage 1: no feasible repair", "stage 1: retract 3, move 1, failed at grip (not holding)"]
    assert m["failed_seal"] == 1 and m["failed_seal_stages"] == [0]      # x-p is a directional test
    assert m["losses_outside"] == 2 and m["failed_trials"] == 1 and m["stages_failed"] == [1]
    assert m["failed_seal"] == 1                       # the tightening's, not the directional test's
    text = closed_loop.table([{"product": "p", "scenario": "s", "mode": "closed", "rc": 0, "wall_s": 60.0, **m}],
                             partial=True, load="load average: 1.0")
    assert text.startswith("Partial campaign: 1 runs") and "| p | s | closed | +1.0 % | 5.0 | yes | moved [1, 3], model [2], retracted [2], stopped (" in text
