"""`make demo QUICK=1 PRODUCT=DIR` on a user's folder, not a built-in: a ring with a block on one
side (three stages, one screw, one component pull; cell_description.products.testing), written
by the test. Plan, bring-up, every stage, bag, margins and report must work from the path alone
(the bag is named from the product's name, the sequencer and GetLayout accept the folder)."""
import json
import subprocess
import sys

from cell_analysis import analyse_bags
from cell_description.products.testing import write_ring_product


def test_quick_demo_runs_a_product_folder_end_to_end(tmp_path):
    folder = write_ring_product(tmp_path / "my products" / "ring")   # a space in the path, too
    out, bags = tmp_path / "demo", tmp_path / "bags"
    proc = subprocess.run([sys.executable, "-m", "cell_bringup.demo", "--quick", "--product", str(folder),
                           "--out", str(out), "--bags-dir", str(bags)], capture_output=True, text=True,
                          timeout=600, start_new_session=True)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    assert "Traceback" not in proc.stderr, proc.stderr[-4000:]
    lines = proc.stdout.splitlines()
    for stage in range(3):
        assert any(f"stage {stage}: done" in line for line in lines), proc.stdout[-4000:]
    # On a loaded machine a trial can fail on timing (a sensor sample or CAN heartbeat late, as
    # in test_demo_quick); such a failure is the cell's, not the product folder's. Anything else fails.
    failed = [line for line in lines if ": failed: " in line]
    timing = ("ft_timeout", "heartbeat_lost", "bus_error", "client_lost", "no separation")
    assert all(any(t in line for t in timing) for line in failed), "\n".join(failed)
    layout = json.loads((out / "layout.json").read_text())
    assert [st["name"] for st in layout["stages"]] == ["intact", "unscrewed", "block_removed"]
    assert all(st["feasible"] for st in layout["stages"])
    (bag,) = list(bags.iterdir())
    assert bag.name.startswith("demo_ring_with_block_")
    full = analyse_bags([bag], warn=False).to_dict()
    report = full["objects"]["ring_with_block"]
    if not failed:
        assert set(report["operations"]) == {"removal", "block pull"}
    # the pull's markers carry its stage (an empty set only where that trial failed on timing)
    assert {t["stage"] for t in full["trials"] if t["name"] == "block pull"} == (
        set() if any("block pull" in line for line in failed) else {1})
    assert all(v["mean"] > 0 for v in report["margins"].values())
    text = (out / "report.md").read_text()
    assert text.startswith("# Demo report: ring_with_block")
    assert "| 2 (block_removed) |" in text and "tab:operational_load_margin" in text
    assert "predicted directional limits not available" not in proc.stdout   # loaded from the folder
