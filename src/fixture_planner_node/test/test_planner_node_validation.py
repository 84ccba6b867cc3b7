"""The planner node across processes: every PlanLayout goal field validated before a plan starts,
GetLayout requests validated, start-up validation (exit 2, one line) and a clean stop on SIGINT
and SIGTERM at any moment of the start-up (exit 0, no traceback)."""
import json
import os
import re
import signal
import sys
import time
from pathlib import Path

import pytest

PEER = str(Path(__file__).with_name("planner_node_peer.py"))
EXAMPLES = Path(__file__).parents[1] / "examples"
NODE = [sys.executable, "-m", "fixture_planner_node.planner_node"]


def _report(proc, timeout_s=120):
    return json.loads(proc.wait_for_line(r"^REPORT (.*)$", timeout_s=timeout_s).group(1))


def _broken_product(tmp_path):
    """A product folder whose YAML has a negative stage mass."""
    folder = tmp_path / "broken"
    folder.mkdir()
    (folder / "product.yaml").write_text(
        "format_version: 1\nname: broken\nunits: SI\nstages:\n"
        "  - {name: intact, mesh: meshes/none.stl, mass_kg: -1.0, cog_m: [0, 0, 0], operations: []}\n")
    return folder


def test_every_bad_plan_goal_field_is_refused_with_its_reason_then_a_good_goal_plans(procs, tmp_path, tiny_config):
    out = tmp_path / "out"
    node = procs.start(NODE + ["--ros-args", "-p", f"output_dir:={out}", "-p", f"config_file:={tiny_config}",
                               "-p", "product:=shaver"], name="planner")
    node.wait_for_line(r"planner ready", timeout_s=60)
    good = {"product": "shaver", "seed": 3, "seeds": 20, "iterations": 10, "init": "ddpm", "weights": "J4"}
    bad = [
        ({"product": "no_such_product"}, "product = 'no_such_product': unknown product"),
        ({"product": str(_broken_product(tmp_path))}, "product = '"),
        ({"product": "shaver\n"}, "product = 'shaver\\n': must not contain control characters"),
        ({"product": " shaver"}, "product = ' shaver': must not start or end with white space"),
        ({"seed": -1}, "seed = -1: must be an integer in [0, 9223372036854775807]"),
        ({"seeds": 200000}, "seeds = 200000: must be a number of BO seeds in [1, 100000]"),
        ({"iterations": 200000}, "iterations = 200000: must be a number of BO iterations in [0, 100000]"),
        ({"init": "bogus"}, "init = 'bogus': must be one of ddpm, random"),
        ({"weights": "J99"}, "weights = 'J99': must be one of the objective presets J1"),
    ]
    goals = [dict(good, **fields) for fields, _ in bad] + [good]
    from cell_description.products import BUILTIN_DIR
    folder = str(BUILTIN_DIR / "shaver")                       # the folder names the product as well
    requests = ["shaver\x01", "", "shaver", folder, folder + "/product.yaml", "screwdriver"]
    client = procs.python(PEER, "goals", json.dumps(goals), json.dumps(requests), name="client")
    rep = _report(client, 240)
    assert len(rep["goals"]) == len(goals)
    for (fields, reason), got in zip(bad, rep["goals"]):
        assert got["accepted"] and got["status"] == "aborted" and got["success"] is False, got
        assert got["message"].startswith("invalid goal: ") and reason in got["message"], (fields, got["message"])
        assert got["feedback"] == 0, got                       # no plan started: not even its first phase
    assert "mass_kg" in rep["goals"][1]["message"]             # the broken product names its field
    last = rep["goals"][-1]
    assert last["status"] == "succeeded" and last["success"], last
    assert last["feedback"] > 0
    # the node logged each refusal, planned exactly once, and is still up
    text = node.output
    assert text.count("; nothing planned") == len(bad)
    assert len(re.findall(r"planner/plan: \{'product'", text)) == 1
    assert (out / "shaver_layout.json").exists()
    req = {r["product"]: r for r in rep["requests"]}
    assert not req["shaver\x01"]["available"]
    assert req["shaver\x01"]["message"].startswith("invalid request: product = 'shaver\\x01': must not contain")
    assert req[""]["available"] and req["shaver"]["available"]
    assert req[folder]["available"] and req[folder + "/product.yaml"]["available"]
    assert not req["screwdriver"]["available"]
    assert node.popen.poll() is None and "Traceback" not in text


def _bad_layout(tmp_path, name, mutate):
    data = json.loads((EXAMPLES / "shaver_layout.json").read_text())
    mutate(data)
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return path


def _startup_cases(tmp_path):
    def other_model(d):
        d["hands"][1]["model"] = "SGB99"

    def off_product(d):
        d["hands"][2]["position"] = [0.9, 0.9, 0.0]

    def other_product(d):
        d["product"] = "screwdriver"

    def nan_position(d):
        d["hands"][0]["position"][0] = float("nan")

    not_json = tmp_path / "not_json.json"
    not_json.write_text("{\"hands\": [")
    return {
        "unknown product": (["product:=no_such_product"], "parameter product = 'no_such_product'",
                            "unknown product"),
        "broken product": ([f"product:={_broken_product(tmp_path)}"], "parameter product = ", "mass_kg"),
        "layout not json": ([f"layout_file:={not_json}"], f"parameter layout_file = '{not_json}'", "not valid JSON"),
        "layout missing": ([f"layout_file:={tmp_path / 'missing.json'}"], "parameter layout_file = ",
                           "cannot read layout file"),
        "unknown model": ([f"layout_file:={_bad_layout(tmp_path, 'model', other_model)}"], "hands.1.model",
                          "'SGB99'"),
        "off the product": ([f"layout_file:={_bad_layout(tmp_path, 'off', off_product)}"], "hands.2.position",
                            "not on the product 'shaver'"),
        "another product": ([f"layout_file:={_bad_layout(tmp_path, 'other', other_product)}"], "product:",
                            "the layout is for 'screwdriver'"),
        "nan position": ([f"layout_file:={_bad_layout(tmp_path, 'nan', nan_position)}"], "hands.0.position",
                         "finite"),
        "weights": (["weights:=J99"], "parameter weights = 'J99'", "objective presets"),
        "seed": (["seed:=-5"], "parameter seed = -5", "[0, "),
        "feedback period": (["feedback_period_s:=-1.0"], "parameter feedback_period_s = -1.0", "[0, 60] s"),
    }


def test_bad_configuration_at_start_up_exits_2_with_one_line(procs, tmp_path):
    cases = _startup_cases(tmp_path)
    started = {}
    for name, (params, where, what) in cases.items():
        args = NODE + ["--ros-args", "-p", "product:=shaver"]
        for p in params:
            args += ["-p", p]
        started[name] = procs.start(args, name=name)
    for name, proc in started.items():
        _params, where, what = cases[name]
        line = proc.wait_for_line(r"planner: invalid configuration: ", timeout_s=90).string
        assert proc.popen.wait(30) == 2, (name, proc.output)
        assert where in line and what in line, (name, line)
        assert "Traceback" not in proc.output and "planner ready" not in proc.output, (name, proc.output)
        errors = [l for l in proc.output.splitlines() if "invalid configuration" in l]
        assert errors == [line], (name, proc.output)


def _stop_during_start_up(procs, sig, delay_s, *params):
    args = NODE + ["--ros-args", "-p", "product:=shaver"]
    for p in params:
        args += ["-p", p]
    proc = procs.start(args, name=f"planner-{sig.name}-{delay_s}")
    proc.wait_for_line(r"^planner: starting$", timeout_s=60)
    time.sleep(delay_s)
    t0 = time.monotonic()
    os.kill(proc.popen.pid, sig)
    code = proc.popen.wait(30)
    return code, time.monotonic() - t0, proc.output


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_stop_signal_during_start_up_exits_0_without_a_traceback(procs, sig):
    """From the first line of the node's own code to ready: imports of rclpy, numpy, trimesh,
    the product's meshes and surface model, the node's construction."""
    for delay_s in (0.0, 0.05, 0.15, 0.3, 0.5, 0.8, 1.2):
        code, took, output = _stop_during_start_up(procs, sig, delay_s)
        assert code == 0, (delay_s, output)
        assert "Traceback" not in output and "RCLError" not in output, (delay_s, output)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_single_stop_signal_ends_a_running_plan(procs, tmp_path, sig):
    """plan_on_start with the full default budget (a plan of minutes): one signal, exit 0 within
    seconds; the process no longer waits for the plan thread to finish."""
    for delay_s in (1.5, 3.0):
        code, took, output = _stop_during_start_up(procs, sig, delay_s, "plan_on_start:=true",
                                                   f"output_dir:={tmp_path / 'out'}")
        assert code == 0 and took < 15.0, (delay_s, code, took, output)
        assert "Traceback" not in output, (delay_s, output)
    assert not (tmp_path / "out" / "shaver_layout.json").exists()
