"""The cell's node lists (cell_bringup.node_specs) and the Jazzy launch file that starts them.

`launch` and `launch_ros` are not on PyPI, so the launch file cannot run here. Its own logic
(arguments, the sim/real choice, one Node per spec) is run against minimal stand-ins for those
two modules that record what the file hands them; the node lists themselves are checked against
the console scripts each package really installs and against what `cell-bringup` starts.
"""
import importlib.util
import os
import sys
import types
from importlib import metadata
from pathlib import Path

import pytest

from cell_bringup.bringup import CellBringup, NodeProcess
from cell_bringup.node_specs import SIM_BRIDGE_PARAMS, SIM_SEQUENCER_PARAMS, real_cell, sim_cell

LAUNCH = Path(__file__).resolve().parents[1] / "launch" / "cell.launch.py"
CELL_NODES = {"planner", "balloon_hand_io", "iiwa_bridge", "ft_sensor", "recorder", "cell_sequencer"}


def _scripts(package):
    return {ep.name for ep in metadata.distribution(package).entry_points if ep.group == "console_scripts"}


@pytest.mark.parametrize("specs", [sim_cell("screwdriver", "/tmp/dev", 41414), real_cell("shaver")],
                         ids=["sim", "real"])
def test_every_node_names_an_executable_its_package_installs(specs):
    assert CELL_NODES <= {s.name for s in specs}
    for s in specs:
        assert s.executable in _scripts(s.package), f"{s.package} has no executable {s.executable!r}"
        for key, value in s.params.items():
            assert isinstance(value, (str, int, float, bool, list)), (s.name, key, value)


def test_the_simulated_drivers_point_at_the_twins_devices():
    specs = {s.name: s.params for s in sim_cell("shaver", "/run/dev", 41999, quick=True)}
    twin = specs["cell_twin"]
    assert specs["ft_sensor"]["port"] == twin["dynpick_link"] == "/run/dev/dynpick"
    assert specs["iiwa_bridge"]["gripper_port"] == twin["hande_link"]
    assert specs["iiwa_bridge"]["screwdriver_url"] == f"http://127.0.0.1:{twin['screwdriver_port']}/"
    assert specs["balloon_hand_io"]["can_interface"] == twin["can_interface"] == "udp_multicast"
    assert specs["iiwa_bridge"]["limits.ft_timeout_s"] == SIM_BRIDGE_PARAMS["limits.ft_timeout_s"]
    assert specs["cell_sequencer"] == {"product": "shaver", "quick": True, **SIM_SEQUENCER_PARAMS}


def test_the_real_cell_keeps_every_real_default():
    specs = {s.name: s.params for s in real_cell("screwdriver", can_channel="can1")}
    assert "cell_twin" not in specs
    assert specs["balloon_hand_io"] == {"simulate": False, "can_interface": "socketcan", "can_channel": "can1"}
    assert not set(SIM_BRIDGE_PARAMS) & set(specs["iiwa_bridge"])
    assert specs["iiwa_bridge"]["backend"] == "joint_trajectory"
    assert specs["cell_sequencer"] == {"product": "screwdriver"}


def test_cell_bringup_starts_the_simulated_list(tmp_path):
    cell = CellBringup("screwdriver", tmp_path, bag_name="b", bags_dir=tmp_path / "bags")
    argv = {p.name: p.argv for p in cell.plan()}
    assert set(argv) == {s.name for s in sim_cell("screwdriver", tmp_path / "dev", 1)}
    assert "limits.ft_timeout_s:=1.0" in argv["iiwa_bridge"]
    assert f"output_dir:={(tmp_path / 'bags').resolve()}" in argv["recorder"]


def test_the_device_processes_run_ahead_of_ordinary_work(tmp_path):
    """Under load the simulated devices and their drivers must keep their heartbeats and streams
    (a busy machine silenced the twin's CAN nodes: a false bus_error); the rest stays at 0."""
    nice = {p.name: p.nice for p in CellBringup("screwdriver", tmp_path).plan()}
    assert {n for n, v in nice.items() if v < 0} == {"cell_twin", "ft_sensor", "balloon_hand_io", "iiwa_bridge"}
    assert {nice[n] for n in ("recorder", "planner", "cell_sequencer")} == {0}


@pytest.mark.skipif(os.geteuid() != 0, reason="only root may raise a process's priority")
def test_cell_bringup_starts_a_device_process_at_its_nice_value(tmp_path):
    cell = CellBringup("screwdriver", tmp_path)
    probe = NodeProcess("probe", [sys.executable, "-c", "import os; print(os.getpriority(os.PRIO_PROCESS, 0))"],
                        tmp_path / "probe.log", nice=-7)
    cell.plan = lambda: [probe]
    cell.start()
    assert probe.popen.wait(20) == 0
    assert probe.log_path.read_text().split() == ["-7"]


# ---------------------------------------------------------------- the launch file itself
class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context[self.name]


def _load_launch_file(monkeypatch):
    launch = types.ModuleType("launch")
    launch.LaunchDescription = _Recorded
    actions = types.ModuleType("launch.actions")
    actions.DeclareLaunchArgument = _Recorded
    actions.OpaqueFunction = _Recorded
    substitutions = types.ModuleType("launch.substitutions")
    substitutions.LaunchConfiguration = _LaunchConfiguration
    launch_ros = types.ModuleType("launch_ros")
    ros_actions = types.ModuleType("launch_ros.actions")
    ros_actions.Node = _Recorded
    for name, module in {"launch": launch, "launch.actions": actions, "launch.substitutions": substitutions,
                         "launch_ros": launch_ros, "launch_ros.actions": ros_actions}.items():
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location("cell_launch", LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _launch(monkeypatch, **overrides):
    module = _load_launch_file(monkeypatch)
    description = module.generate_launch_description()
    *declared, opaque = description.args[0]
    context = {d.args[0]: d.kwargs["default_value"] for d in declared}
    context.update(overrides)
    return {n.kwargs["name"]: n.kwargs for n in opaque.kwargs["function"](context)}


def test_launch_file_sim_runs_the_simulated_cell_with_its_parameters(monkeypatch):
    nodes = _launch(monkeypatch, product="shaver", quick="true")
    expected = {s.name: s for s in sim_cell("shaver", "/tmp/cell_twin", 41414, quick=True)}
    assert set(nodes) == set(expected)
    for name, spec in expected.items():
        assert (nodes[name]["package"], nodes[name]["executable"]) == (spec.package, spec.executable)
        assert nodes[name]["parameters"] == [spec.params]
        assert nodes[name].get("prefix") == (f"nice -n {spec.nice}" if spec.nice else None)


def test_launch_file_real_runs_the_real_devices(monkeypatch):
    nodes = _launch(monkeypatch, sim="false", can_channel="can1", ft_port="/dev/dynpick")
    assert "cell_twin" not in nodes
    assert nodes["balloon_hand_io"]["parameters"][0]["can_channel"] == "can1"
    assert nodes["ft_sensor"]["parameters"][0]["port"] == "/dev/dynpick"
    assert nodes["iiwa_bridge"]["parameters"][0]["backend"] == "joint_trajectory"
