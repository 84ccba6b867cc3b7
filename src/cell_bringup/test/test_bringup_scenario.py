"""A discrepancy scenario is the simulated world's truth: `cell-bringup` and the demo give its file
to the cell_twin node only (the planner, the sequencer and the drivers never see it), a bad
scenario stops the demo before anything starts, and the demo report shows the truth beside the
product file."""
import subprocess
import sys
from importlib import resources
from types import SimpleNamespace

import pytest
from cell_description.products import load_product

from cell_bringup.bringup import CellBringup
from cell_bringup.demo import write_report
from cell_bringup.node_specs import sim_cell
from cell_twin.scenario import load_scenario, truth_table

SCENARIOS = resources.files("cell_twin").joinpath("data/scenarios")


def test_the_scenario_file_goes_to_the_twin_only(tmp_path):
    path = str(SCENARIOS.joinpath("screwdriver_heavy_motor.yaml"))
    specs = {s.name: s.params for s in sim_cell("screwdriver", tmp_path, 1, twin_params={"scenario_file": path})}
    assert specs["cell_twin"]["scenario_file"] == path
    for name, params in specs.items():
        if name != "cell_twin":
            assert path not in [str(v) for v in params.values()], name
            assert not any("scenario" in k for k in params), name
    argv = {p.name: p.argv for p in CellBringup("screwdriver", tmp_path, twin_params={"scenario_file": path}).plan()}
    assert f"scenario_file:={path}" in argv["cell_twin"]
    assert [n for n, a in argv.items() if any(path in x for x in a)] == ["cell_twin"]


def test_the_demo_refuses_a_scenario_for_another_product(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("product: shaver\nstages: {0: {mass_scale: 1.2}}\n")
    proc = subprocess.run([sys.executable, "-m", "cell_bringup.demo", "--product", "screwdriver", "--scenario",
                           str(bad), "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert f"--scenario: {bad}: field 'product': value 'shaver': this scenario is not for 'screwdriver'" in proc.stderr
    assert not (tmp_path / "out" / "layout.json").exists()       # nothing was planned


def test_the_report_shows_the_truth_beside_the_file(tmp_path):
    from cell_analysis import paper_peaks_path, report_from_peaks

    scenario = load_scenario(SCENARIOS.joinpath("screwdriver_battery_left_in.yaml"))
    truth = truth_table(scenario, load_product("screwdriver"))
    layout = {"hands": [{"id": i, "model": "SGB30", "position": [0.01 * i, 0.0, 0.0]} for i in (1, 2, 3)],
              "stages": [{"index": 0, "name": "intact", "quality": 0.9, "feasible": True}],
              "C": 1.0, "Q": 0.9, "J": 0.95}
    text = write_report(tmp_path, "screwdriver", layout, [SimpleNamespace(trials_done=1, trials_failed=0)], [],
                        report_from_peaks(paper_peaks_path()), tmp_path / "bag", [],
                        scenario_truth=truth).read_text()
    assert "## Scenario: the twin's truth beside the product file" in text
    # 0.57 kg * 1.4, CoG 20 mm towards -y of the file's (68.5, -37.7, 22.1) mm
    assert "| 0 (intact) | 0.5700 | 0.7980 | +40.0 % | (68.5, -37.7, 22.1) | (68.5, -57.7, 22.1) | 20.0 |" in text
    assert "every hand seals as its model says" in text


def test_the_report_shows_identification_repair_and_outcome():
    from cell_bringup.demo import closed_loop_lines

    scenario = load_scenario(SCENARIOS.joinpath("screwdriver_cog_shift.yaml"))
    truth = truth_table(scenario, load_product("screwdriver"))
    t0 = truth["stages"][0]
    estimates = [{"stage": 0, "accepted": True, "reason": "", "mass_kg": 0.5757,
                  "cog_m": [t0["cog_m"][0] + 0.003, t0["cog_m"][1] - 0.004, 0.02]},
                 {"stage": 1, "accepted": False, "reason": "not_stationary: ...", "mass_kg": float("nan"),
                  "cog_m": [0, 0, 0]}]
    status = [{"stage": 0, "state": "running", "done": 0, "total": 9, "failed": 0,
               "message": "stage 0: repaired (hands [3] move; tips); repair applied in 20.0 s (...)"},
              {"stage": 0, "state": "done", "done": 9, "total": 9, "failed": 0, "message": "stage 0 finished"},
              {"stage": 1, "state": "failed", "done": 0, "total": 2, "failed": 0,
               "message": "stage 1: stopped: a repair is needed and auto_repair is off: x"}]
    text = "\n".join(closed_loop_lines(status, estimates, truth))
    assert "| 0 | 0.5757 | 0.5700 | +1.0 % |" in text and "| 5.0 |" in text        # 3-4-5 mm off the truth
    assert "| 1 | refused: not_stationary: ... |" in text
    assert "- stage 0: repaired (hands [3] move" in text
    assert "- stage 1: failed, 0/2 trials, 0 failed (stage 1: stopped: a repair is needed" in text
    assert "closed loop off" in "\n".join(closed_loop_lines([], [], None))
