"""The workspace contract: every package builds with colcon and every executable starts from
where `ros2 run PKG EXE` looks for it (ros2_ws/install/PKG/lib/PKG/EXE)."""
import configparser
import os
import signal
import subprocess
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
INSTALL = ROOT / "ros2_ws" / "install"
PACKAGES = sorted(p.parent.name for p in (ROOT / "src").glob("*/package.xml"))


def _executables(pkg: str) -> list[str]:
    try:
        eps = metadata.distribution(pkg).entry_points
    except metadata.PackageNotFoundError:
        pytest.fail(f"{pkg} is not installed in the venv: run tools/setup.sh")
    return sorted(ep.name for ep in eps if ep.group == "console_scripts")


ALL_EXES = [(pkg, exe) for pkg in PACKAGES for exe in _executables(pkg)]


@pytest.mark.parametrize("pkg", PACKAGES + ["fixture_msgs"])
def test_package_xml_is_format_3_with_the_right_build_type(pkg):
    path = ROOT / ("msgs" if pkg == "fixture_msgs" else f"src/{pkg}") / "package.xml"
    root = ET.parse(path).getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == pkg
    build_type = root.find("export/build_type").text
    assert build_type == ("ament_cmake" if pkg == "fixture_msgs" else "ament_python")
    text = path.read_text()
    assert ".venv" not in text and "/work/" not in text  # nothing tied to this machine


@pytest.mark.parametrize("pkg", PACKAGES)
def test_setup_cfg_puts_scripts_where_ros2_run_looks(pkg):
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "src" / pkg / "setup.cfg")
    assert cfg["install"]["install_scripts"] == f"$base/lib/{pkg}"


def test_trial_marker_has_exactly_the_contract_fields():
    from fixture_msgs.msg import TrialMarker
    assert TrialMarker.get_fields_and_field_types() == {
        "header": "std_msgs/Header", "object": "string", "kind": "string", "name": "string",
        "trial": "uint32", "active": "boolean", "stage": "uint8"}


@pytest.mark.parametrize("pkg,exe", ALL_EXES, ids=[f"{p}/{e}" for p, e in ALL_EXES])
def test_executable_is_installed_and_starts(pkg, exe, tmp_path):
    """A CLI answers --help with exit 0; a node keeps running until SIGINT and then exits 0."""
    path = INSTALL / pkg / "lib" / pkg / exe
    assert path.is_file() and os.access(path, os.X_OK), f"{path} missing: colcon build did not install it"
    proc = subprocess.Popen([str(path), "--help"], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=6)
        assert proc.returncode == 0, f"{exe} --help exited {proc.returncode}:\n{out[-3000:]}"
        return
    except subprocess.TimeoutExpired:
        pass  # still running: a node; it must shut down cleanly on SIGINT
    os.killpg(proc.pid, signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=15)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 0, f"node {exe} exited {proc.returncode} on SIGINT:\n{out[-3000:]}"


def test_every_node_package_has_an_executable():
    node_packages = {"fixture_planner_node", "balloon_hand_io", "iiwa_bridge", "ft_sensor_node"}
    missing = [p for p in node_packages if not _executables(p)]
    assert not missing, f"packages without executables: {missing}"
