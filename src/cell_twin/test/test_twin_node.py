"""The cell_twin node as its own process: a bad product, stage or layout_file ends it with exit
code 2 and one line; a stop signal during its start-up exits 0 without a traceback; a bad
cell/reposition request is answered with its reason and changes nothing, a good one works."""
import os
import signal
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
EXAMPLE = Path(__file__).parents[2] / "fixture_planner_node" / "examples" / "screwdriver_layout.json"


def _args(tmp_path, port, *params):
    args = [BIN / "cell_twin", "--ros-args", "-p", f"dynpick_link:={tmp_path / 'dynpick'}",
            "-p", f"hande_link:={tmp_path / 'hande'}", "-p", f"screwdriver_port:={port}",
            "-p", f"can_channel:=239.74.163.2:{port}"]
    for p in params:
        args += ["-p", p]
    return args


def test_validate_reposition():
    from cell_twin.cell_twin_node import RepositionRequestError, validate_reposition

    validate_reposition(3, 0.002, 0.02, 4)
    validate_reposition(0, 0.0, 0.0, 4)
    for args, message in [
        ((4, 0.0, 0.0), "invalid request: stage = 4: must be a stage index in [0, 3]"),
        ((0, float("nan"), 0.0), "invalid request: noise_m = nan: must be a finite number >= 0 m"),
        ((0, -0.001, 0.0), "invalid request: noise_m = -0.001: must be a finite number >= 0 m"),
        ((0, 0.5, 0.0), "invalid request: noise_m = 0.5: must be at most 0.05 m"),
        ((0, 0.0, float("inf")), "invalid request: noise_rad = inf: must be a finite number >= 0 rad"),
        ((0, 0.0, 2.0), "invalid request: noise_rad = 2.0: must be at most 0.5 rad"),
    ]:
        with pytest.raises(RepositionRequestError) as err:
            validate_reposition(*args, 4)
        assert str(err.value) == message or str(err.value).startswith(message), str(err.value)


def test_bad_start_up_configuration_exits_2_with_one_line(procs, tmp_path):
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "product.yaml").write_text("format_version: 1\nname: broken\nunits: SI\nstages: []\n")
    not_json = tmp_path / "layout.json"
    not_json.write_text("{\"hands\": [")
    other = tmp_path / "shaver_scenario.yaml"
    other.write_text("product: shaver\n")
    no_hand = tmp_path / "no_hand.yaml"
    no_hand.write_text("product: screwdriver\nhands: {7: {force_factor: 0.5}}\n")
    cases = {
        "unknown product": (["product:=no_such_product"], "parameter product = 'no_such_product': unknown product"),
        "broken product": ([f"product:={broken}"], f"parameter product = '{broken}': "),
        "stage": (["stage:=9"], "parameter stage = 9: must be a stage index of 'screwdriver' in [0, 3]"),
        "layout_file": ([f"layout_file:={not_json}"], f"parameter layout_file = '{not_json}': "),
        "rate": (["support_rate_hz:=0.0"], "parameter support_rate_hz = 0.0: must be a finite number"),
        "scenario missing": ([f"scenario_file:={tmp_path / 'none.yaml'}"],
                             f"parameter scenario_file = '{tmp_path / 'none.yaml'}': "),
        # (a long value is shortened in the middle: the reason is checked at the line's end)
        "scenario product": ([f"scenario_file:={other}"], "parameter scenario_file = '",
                             "shaver_scenario.yaml: field 'product': value 'shaver': this scenario is not for "
                             "'screwdriver'"),
        "scenario hand": ([f"scenario_file:={no_hand}"], "parameter scenario_file = '",
                          "no_hand.yaml: field 'hands.7': value 7: the fixture has no such hand (hands [1, 2, 3])"),
    }
    started = {name: procs.start(_args(tmp_path / name, 43300 + i, *params), name=name)
               for i, (name, (params, *_)) in enumerate(cases.items())}
    for name, proc in started.items():
        line = proc.wait_for_line(r"cell_twin: invalid configuration: ", timeout_s=120).string
        assert proc.popen.wait(30) == 2, (name, proc.output)
        assert line.startswith("cell_twin: invalid configuration: " + cases[name][1]), (name, line)
        assert line.rstrip().endswith(cases[name][2] if len(cases[name]) > 2 else ""), (name, line)
        assert "Traceback" not in proc.output, (name, proc.output)
        assert [l for l in proc.output.splitlines() if "invalid configuration" in l] == [line]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_stop_signal_during_start_up_exits_0(procs, tmp_path, sig):
    """From ``cell_twin: starting`` (main running) through MuJoCo, the device simulators and the
    node's construction."""
    import time

    for i, delay_s in enumerate((0.0, 0.3, 1.0, 2.5)):
        proc = procs.start(_args(tmp_path / f"{sig.name}{i}", 43320 + i + 10 * (sig == signal.SIGTERM)),
                           name=f"twin-{sig.name}")
        proc.wait_for_line(r"^cell_twin: starting$", timeout_s=60)
        time.sleep(delay_s)
        os.kill(proc.popen.pid, sig)
        code = proc.popen.wait(30)
        assert code == 0 and "Traceback" not in proc.output, (delay_s, code, proc.output)


def test_reposition_requests_are_validated(procs, ros_probe, tmp_path):
    from fixture_msgs.srv import Reposition

    scenario = Path(__file__).parents[1] / "cell_twin" / "data" / "scenarios" / "screwdriver_weak_hand.yaml"
    proc = procs.start(_args(tmp_path, 43340, f"layout_file:={EXAMPLE}", f"scenario_file:={scenario}"),
                       name="cell_twin")
    line = proc.wait_for_line(r"cell_twin: scenario 'screwdriver_weak_hand'", timeout_s=120).string
    assert "hand 2 seal F_suc x0.3, T_suc x0.3" in line
    proc.wait_for_line(r"cell_twin: product=screwdriver", timeout_s=120)
    bad = [
        (Reposition.Request(stage=4, noise_m=0.002, noise_rad=0.02), "invalid request: stage = 4: must be a stage index"),
        (Reposition.Request(stage=1, noise_m=float("nan")), "invalid request: noise_m = nan: must be a finite number >= 0 m"),
        (Reposition.Request(stage=1, noise_m=-0.002), "invalid request: noise_m = -0.002: must be a finite number >= 0 m"),
        (Reposition.Request(stage=1, noise_m=1.0), "invalid request: noise_m = 1.0: must be at most 0.05 m"),
        (Reposition.Request(stage=1, noise_rad=float("inf")), "invalid request: noise_rad = inf: must be a finite"),
        (Reposition.Request(stage=1, noise_rad=-0.1), "invalid request: noise_rad = -0.1: must be a finite number >= 0 rad"),
    ]
    for request, reason in bad:
        response = ros_probe.call(Reposition, "cell/reposition", request, timeout_s=30)
        assert not response.success and response.message.startswith(reason), (reason, response.message)
    response = ros_probe.call(Reposition, "cell/reposition", Reposition.Request(stage=1, noise_m=0.002,
                                                                                noise_rad=0.02, seed=3), timeout_s=60)
    assert response.success, response.message
    assert proc.popen.poll() is None and "Traceback" not in proc.output
