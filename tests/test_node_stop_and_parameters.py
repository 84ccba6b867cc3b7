"""Every node, as its own process started the way its console script starts it: one way to stop
and one way to refuse a bad parameter (cell_common.node_main.run_node, cell_common.params).

- SIGINT or SIGTERM early in the start-up (during the node module's imports: rclpy, numpy,
  MuJoCo, torch; during rclpy.init and the node's construction) and after the node is ready ends
  the process with exit code 0, without "Traceback" or "terminate called" in its output. The
  moments count from the line ``NAME: starting``, the first thing ``run_node`` prints once its
  handlers are in: before the interpreter has run a line of ours (about 70 ms of Python's own
  start-up) no process can handle a signal.
- A bad parameter ends the node with exit code 2 and one line
  ``NAME: invalid configuration: parameter NAME = VALUE: REASON``, and no traceback.

The command is what ``setup.py``'s console_scripts entry names (``module:function``), so the test
does not depend on an install being up to date; the entry module must not import rclpy.
"""
from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: node -> (package, console script, ready line, parameters for a standalone start in the sandbox)
NODES = {
    "balloon_hand_io": ("balloon_hand_io", "balloon_hand_io", r"balloon_hand_io ready", []),
    "iiwa_bridge": ("iiwa_bridge", "iiwa_bridge", r"iiwa_bridge ready", []),
    "ft_sensor": ("ft_sensor_node", "ft_sensor", r"DynPick connected on", []),
    "recorder": ("cell_recorder", "recorder", r"recording \[", ["output_dir:={tmp}"]),
    "cell_twin": ("cell_twin", "cell_twin", r"cell_twin: product=",
                  ["dynpick_link:={tmp}/dynpick", "hande_link:={tmp}/hande",
                   "screwdriver_port:={port}", "can_channel:=239.74.163.3:{port}"]),
    "cell_sequencer": ("cell_bringup", "cell_sequencer", r"cell_sequencer: product=", []),
    "planner": ("fixture_planner_node", "planner", r"planner ready", ["output_dir:={tmp}/out"]),
}

#: (node, a bad value, the start of the one line it must give after "NODE: invalid configuration: ");
#: at least one per node, and one of the libraries' own configuration errors (the bridge's)
BAD = [
    ("balloon_hand_io", "can_interface:=pcan", "parameter can_interface = 'pcan': must be one of virtual"),
    ("iiwa_bridge", "tool:=hammer", "parameter tool = 'hammer': must be one of screwdriver, gripper, both"),
    ("iiwa_bridge", "limits.max_force_n:=-1.0", "<parameters>: field limits.max_force_n: "),
    ("ft_sensor", "rate_hz:=5000.0", "parameter rate_hz = 5000.0: must be a finite number in (0, 1000] Hz"),
    ("recorder", "flush_period_s:=-1", "parameter flush_period_s = -1: must be a finite number in (0, 1] s"),
    ("cell_twin", "product:=no_such_product", "parameter product = 'no_such_product': unknown product"),
    ("cell_sequencer", "product:=no_such_product", "parameter product = 'no_such_product': unknown product"),
    ("planner", "seeds:=0", "parameter seeds = 0: must be an integer in [1, "),
]

#: (moment, signal): seconds after "NAME: starting", or "ready"; both signals share one handler,
#: so they alternate over the moments instead of doubling the processes (CI has 2 cores)
MOMENTS = [(0.05, signal.SIGTERM), (0.2, signal.SIGINT), (0.5, signal.SIGTERM),
           ("ready", signal.SIGINT), ("ready", signal.SIGTERM)]


def _entry(package: str, script: str) -> str:
    """``module:function`` of ``script`` in ``src/PACKAGE/setup.py``."""
    text = (ROOT / "src" / package / "setup.py").read_text()
    match = re.search(rf'"{re.escape(script)}\s*=\s*([\w.]+:\w+)"', text)
    assert match, f"{script}: no console_scripts entry in src/{package}/setup.py"
    return match.group(1)


def _command(node: str) -> list[str]:
    module, func = _entry(*NODES[node][:2]).split(":")
    return [sys.executable, "-c", f"import sys; from {module} import {func}; sys.exit({func}())"]


def _params(node: str, tmp: Path, port: int, *extra: str) -> list[str]:
    out = ["--ros-args"]
    for p in [*NODES[node][3], *extra]:
        out += ["-p", p.format(tmp=tmp, port=port)]
    return out


def test_the_entry_modules_import_nothing_heavy():
    modules = sorted({_entry(pkg, script).split(":")[0] for pkg, script, _, _ in NODES.values()})
    code = ("import sys\n" + "".join(f"import {m}\n" for m in modules)
            + "heavy = [m for m in ('rclpy', 'numpy', 'torch', 'mujoco', 'can') if m in sys.modules]\n"
            "assert not heavy, heavy\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr


def _clean(proc) -> None:
    text = proc.output
    assert "Traceback" not in text and "terminate called" not in text, text[-4000:]


@pytest.mark.parametrize("node", list(NODES))
def test_a_stop_signal_at_any_moment_exits_0_without_a_traceback(procs, tmp_path, node):
    def start(i, moment, sig):
        tmp = tmp_path / f"run{i}"
        tmp.mkdir()
        port = 43400 + 10 * list(NODES).index(node) + i
        return procs.start(_command(node) + _params(node, tmp, port), name=f"{node}-{moment}-{sig.name}",
                           cwd=tmp)

    # the ready ones start first and come up while the early ones are stopped one by one
    started = [(m, s, start(i, m, s)) for i, (m, s) in enumerate(MOMENTS) if m == "ready"]
    for i, (moment, sig) in enumerate(MOMENTS):
        if moment == "ready":
            continue
        proc = start(i, moment, sig)
        proc.wait_for_line(rf"^{node}: starting$", timeout_s=60)
        time.sleep(moment)
        assert proc.popen.poll() is None, (moment, sig.name, proc.output[-3000:])
        proc.popen.send_signal(sig)
        started.append((moment, sig, proc))
    for moment, sig, proc in started:
        if moment == "ready":
            proc.wait_for_line(NODES[node][2], timeout_s=180)
            time.sleep(0.2)
            assert proc.popen.poll() is None, (moment, sig.name, proc.output[-3000:])
            proc.popen.send_signal(sig)
    for moment, sig, proc in started:
        code = proc.popen.wait(60)
        assert code == 0, (moment, sig.name, code, proc.output[-4000:])
        _clean(proc)


def test_a_bad_parameter_exits_2_with_one_line_naming_it(procs, tmp_path):
    assert {node for node, _, _ in BAD} == set(NODES)
    started = []
    for i, (node, value, expected) in enumerate(BAD):
        tmp = tmp_path / f"bad{i}"
        tmp.mkdir()
        proc = procs.start(_command(node) + _params(node, tmp, 43480 + i, value), name=f"{node}-bad", cwd=tmp)
        started.append((node, expected, proc))
    for node, expected, proc in started:
        code = proc.popen.wait(120)
        prefix = f"{node}: invalid configuration: "
        lines = [line for line in proc.output.splitlines() if "invalid configuration" in line]
        assert code == 2 and len(lines) == 1, (node, code, proc.output[-3000:])
        assert lines[0].startswith(prefix + expected), (node, lines[0])
        _clean(proc)
