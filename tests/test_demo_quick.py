"""The main job, short: plan, bring the simulated cell up (every node its own process), apply the
layout over CAN, grip, run every stage, record, analyse. `make demo QUICK=1` is this run."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from cell_analysis import analyse_bags
from cell_bag.reader import bag_info


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    bags = out / "bags"
    proc = subprocess.run([sys.executable, "-m", "cell_bringup.demo", "--quick", "--out", str(out),
                           "--bags-dir", str(bags)], capture_output=True, text=True, timeout=600,
                          start_new_session=True)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    return out, bags, proc.stdout


def test_every_stage_ran_to_the_end(demo):
    _, _, stdout = demo
    done = [next(l for l in stdout.splitlines() if f"stage {stage}: done" in l) for stage in range(4)]
    failed = [l for l in stdout.splitlines() if ": failed: " in l]
    # Known: about one component pull in ten ends "no separation" in the twin (see the issue
    # notes); every other trial kind must succeed.
    assert len(failed) <= 1 and all("no separation" in l for l in failed), "\n".join(failed)
    assert all("done" in l for l in done)


def test_layout_planned_and_applied_is_all_stage_feasible(demo):
    out, _, stdout = demo
    layout = json.loads((out / "layout.json").read_text())
    assert len(layout["hands"]) == 3
    assert [st["feasible"] for st in layout["stages"]] == [True] * 4
    assert "holding: [True, True, True]" in stdout


def test_the_bag_carries_every_trial_and_the_report_is_written(demo):
    out, bags, _ = demo
    (bag,) = list(bags.iterdir())
    full = analyse_bags([bag], warn=False).to_dict()
    report = full["objects"]["screwdriver"]
    # every marker carries its stage (dis-2 comes off at stage 1, dis-3 at stage 2), and the
    # sequencer's progress is recorded beside them
    stages = {}
    for t in full["trials"]:
        stages.setdefault(t["name"], set()).add(t["stage"])
    assert stages.pop("dis-2", None) == {1} and stages.pop("dis-3", None) == {2}, stages
    assert all(v == {0} for v in stages.values()), stages
    assert "/cell/stage_status" in {t.name for t in bag_info(bag).topics}
    assert set(report["operations"]) == {"removal", "tightening", "dis-1", "dis-2", "dis-3"}
    assert set(report["directions"]) == {"x-p", "y-n", "z-p", "a-p", "b-n", "c-p"}
    # the fixture held through every operation: every margin positive, as in the paper
    assert all(v["mean"] > 0 for v in report["margins"].values())
    # an 18 N axial push measured under the fixture
    assert 15.0 < report["operations"]["removal"]["F"] < 30.0
    text = (out / "report.md").read_text()
    assert "tab:directional_limits" in text and "tab:operational_load_margin" in text
    assert (out / "plots").is_dir() and any((out / "plots").glob("*.png"))
