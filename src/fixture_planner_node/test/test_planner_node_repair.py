"""The planner node's planner/repair action across processes: a repair with feedback and the
repaired layout, an unchanged layout, bad goals aborted with their reason, cancel."""
import json
import sys
from pathlib import Path

from fixture_planner_node.products import load_product

PEER = str(Path(__file__).with_name("repair_node_peer.py"))
EXAMPLE = Path(__file__).parents[1] / "examples" / "shaver_layout.json"


def _stage2(dy):
    st = load_product("shaver").stages[2]
    return json.dumps({"stages": {"2": {"mass_kg": st.mass, "cog_m": [st.cog[0], st.cog[1] + dy, st.cog[2]]}}})


def test_repair_action(procs, tmp_path, tiny_config):
    node = procs.start([sys.executable, "-m", "fixture_planner_node.planner_node", "--ros-args",
                        "-p", f"output_dir:={tmp_path / 'out'}", "-p", f"config_file:={tiny_config}",
                        "-p", "product:=shaver"], name="planner")
    node.wait_for_line(r"planner ready", timeout_s=60)
    layout = EXAMPLE.read_text()
    goals = [
        dict(product="", layout_json=layout, from_stage=2, measured_json=_stage2(-0.012)),       # repaired
        dict(product="shaver", layout_json=layout, from_stage=1, measured_json=_stage2(0.0)),    # unchanged
        dict(product="", layout_json=layout, from_stage=2, measured_json='{"stages": {"2": {"mass_kg": -1, '
                                                                         '"cog_m": [0.1, 0.0]}}}'),
        dict(product="", layout_json="{not json", from_stage=2, measured_json=_stage2(0.0)),
        dict(product="", layout_json=layout, from_stage=7, measured_json=_stage2(0.0)),
        dict(product="", layout_json=layout, from_stage=2, measured_json=_stage2(-0.029), cancel=True),
    ]
    gfile = tmp_path / "goals.json"
    gfile.write_text(json.dumps(goals))
    client = procs.python(PEER, str(gfile), name="repair-client")
    rep = json.loads(client.wait_for_line(r"^REPORT (.*)$", timeout_s=300).group(1))
    assert rep["server"]
    fixed, same, neg, bad_json, bad_stage, cancelled = rep["goals"]
    assert fixed["status"] == "succeeded" and fixed["success"] and fixed["moved_hands"]
    assert fixed["reason"].startswith("repaired") and fixed["layout_json"]["moved_hands"] == fixed["moved_hands"]
    assert [f[0] for f in fixed["feedback"]][0] == "check" and "move1" in [f[0] for f in fixed["feedback"]]
    assert [[h["id"], h["model"], h["position"]] for h in fixed["layout_json"]["hands"]] == fixed["msg_hands"]
    assert same["status"] == "succeeded" and same["moved_hands"] == [] and same["reason"].startswith("no repair needed")
    assert neg["status"] == "aborted" and "goal.measured_json: stages.2.mass_kg: must be > 0 kg" in neg["reason"]
    assert bad_json["status"] == "aborted" and "invalid goal: layout_json" in bad_json["reason"]
    assert bad_stage["status"] == "aborted" and "from_stage: 7 is not a stage" in bad_stage["reason"]
    assert cancelled["status"] == "canceled" and cancelled["moved_hands"] == [] and "cancelled" in cancelled["reason"]
    assert node.popen.poll() is None
