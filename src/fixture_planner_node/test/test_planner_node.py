"""The planner node across processes: action with feedback and result, latched layout for a late
subscriber, GetLayout, one goal at a time, cancel returning the best so far, layout_file."""
import json
import sys
from pathlib import Path

PEER = str(Path(__file__).with_name("planner_node_peer.py"))


def _report(proc, timeout_s=90):
    return json.loads(proc.wait_for_line(r"^REPORT (.*)$", timeout_s=timeout_s).group(1))


def _start_node(procs, tmp_path, tiny_config, *params):
    args = [sys.executable, "-m", "fixture_planner_node.planner_node", "--ros-args",
            "-p", f"output_dir:={tmp_path / 'out'}", "-p", f"config_file:={tiny_config}", "-p", "product:=shaver"]
    for p in params:
        args += ["-p", p]
    node = procs.start(args, name="planner")
    node.wait_for_line(r"planner ready", timeout_s=60)
    return node


def test_plan_action_feedback_result_latched_layout(procs, tmp_path, tiny_config):
    node = _start_node(procs, tmp_path, tiny_config)
    client = procs.python(PEER, "goal", "shaver", "3", "20", "25", "ddpm", "-", "second", name="client")
    rep = _report(client)
    assert rep["status"] == "succeeded" and rep["result"]["success"], rep["result"]
    assert rep["second_accepted"] is False                         # one goal at a time
    phases = [f[0] for f in rep["feedback"]]
    assert phases[0] == "ddpm" and "bo" in phases and phases[-1] == "verify"
    bo = [f for f in rep["feedback"] if f[0] == "bo"]
    assert bo[-1][1] == bo[-1][2] == 25                             # last BO feedback: iteration 25 of 25
    assert bo[-1][3] > 0.9                                          # best all-stage-feasible J so far
    lay = rep["result"]["layout"]
    assert len(lay["hands"]) == 3 and all(lay["stage_feasible"]) and lay["frame_id"] == "object"
    # the JSON beside it holds the same layout
    written = json.loads((tmp_path / "out" / "shaver_layout.json").read_text())
    assert [[h["id"], h["model"], h["position"]] for h in written["hands"]] == lay["hands"]
    assert written["J"] == lay["J"]
    # a subscriber started after the plan still receives it (reliable + transient-local)
    listener = procs.python(PEER, "listen", "30", name="listener")
    got = _report(listener, 60)
    assert got["layout"]["hands"] == lay["hands"] and got["layout"]["J"] == lay["J"]
    assert got["service"]["current"]["available"] and got["service"]["current"]["layout"]["hands"] == lay["hands"]
    assert not got["service"]["other_product"]["available"]
    assert node.popen.poll() is None


def test_cancel_returns_best_so_far_and_layout_file(procs, tmp_path, tiny_config):
    ex = Path(__file__).parents[1] / "examples" / "shaver_layout.json"
    node = _start_node(procs, tmp_path, tiny_config, f"layout_file:={ex}")
    listener = procs.python(PEER, "listen", "30", name="listener")
    got = _report(listener, 60)
    ex_hands = json.loads(ex.read_text())["hands"]
    assert [h[1] for h in got["layout"]["hands"]] == [h["model"] for h in ex_hands]
    client = procs.python(PEER, "goal", "shaver", "1", "20", "100000", "random", "5", name="canceller")
    rep = _report(client)
    assert rep["cancel_sent"] and rep["status"] == "canceled"
    assert rep["result"]["message"].startswith("cancelled; best so far")
    assert len(rep["result"]["layout"]["hands"]) == 3
    assert rep["result"]["success"] == all(rep["result"]["layout"]["stage_feasible"])
    assert max(f[1] for f in rep["feedback"] if f[0] == "bo") < 1000
    assert not (tmp_path / "out" / "shaver_layout.json").exists()   # a cancelled plan is not published
    assert node.popen.poll() is None


def test_a_goal_with_a_time_budget_returns_the_best_layout_within_it(procs, tmp_path, tiny_config):
    """An evolve goal with no evaluation bound runs until its 6 s budget, then returns its best
    layout; a paper goal whose BO would take far longer returns at the node's budget parameter.
    (6 s: at load 20 a 3 s budget ended after one screening batch of 1024 infeasible layouts.)"""
    _start_node(procs, tmp_path, tiny_config, "time_budget_s:=4.0")
    goals = [{"product": "shaver", "seed": 1, "method": "evolve", "time_budget_s": 6.0},
             {"product": "shaver", "seed": 1, "seeds": 20, "iterations": 100000, "init": "random", "method": "paper"}]
    client = procs.python(PEER, "goals", json.dumps(goals), name="client")
    rep = _report(client, 180)
    ev, paper = rep["goals"]
    assert ev["accepted"] and ev["status"] == "succeeded" and ev["success"], ev["message"]
    assert "time budget of 6 s spent; best so far: all-stage-feasible layout found" in ev["message"]
    # the paper method may find no feasible layout in 4 s on a busy machine: still the best so far
    assert paper["accepted"] and paper["status"] == ("succeeded" if paper["success"] else "aborted")
    assert paper["message"].startswith("time budget of 4 s spent; best so far: ")
    for g, budget in ((ev, 6.0), (paper, 4.0)):
        assert g["hands"] == 3 and g["feedback"] > 0
        # the budget plus slack for the verification, the report and a busy machine
        assert budget <= g["elapsed_s"] < budget + 20.0, g


def test_plan_on_start_publishes_and_writes(procs, tmp_path, tiny_config):
    _start_node(procs, tmp_path, tiny_config, "plan_on_start:=true", "seeds:=20", "iterations:=10", "init:=ddpm",
                "seed:=3")
    listener = procs.python(PEER, "listen", "60", name="listener")
    got = _report(listener, 90)
    assert got["layout"] is not None and len(got["layout"]["hands"]) == 3 and all(got["layout"]["stage_feasible"])
    written = json.loads((tmp_path / "out" / "shaver_layout.json").read_text())
    assert written["J"] == got["layout"]["J"] and written["seed"] == 3 and written["iterations"] == 10


def test_invalid_parameter_is_refused(procs, tmp_path, tiny_config):
    args = [sys.executable, "-m", "fixture_planner_node.planner_node", "--ros-args", "-p", "init:=bogus"]
    node = procs.start(args, name="bad-planner")
    node.wait_for_line(r"planner: invalid configuration: parameter init = .bogus.: must be one of", timeout_s=60)
    assert node.popen.wait(20) == 2
