"""SIGTERM (what `timeout`, systemd and container stops send) stops the demo as SIGINT does:
every node it started ends, the recorder closes its bag, the exit code is the documented 130."""
import os
import signal
from pathlib import Path

from cell_analysis.bag_reader import read_bag


def _children(pid: int) -> list[int]:
    try:
        return [int(k) for k in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _running(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def test_sigterm_mid_stage_stops_every_node_and_closes_the_bag(procs, tmp_path):
    out, bags = tmp_path / "demo", tmp_path / "bags"
    demo = procs.python("-m", "cell_bringup.demo", "--quick", "--out", str(out), "--bags-dir", str(bags), name="demo")
    demo.wait_for_line(r"stage 0: running 1/", timeout_s=400)
    nodes = _children(demo.popen.pid)
    assert len(nodes) >= 7                                  # the cell's processes
    os.kill(demo.popen.pid, signal.SIGTERM)
    assert demo.popen.wait(90) == 130, demo.output[-3000:]
    assert "stopped by SIGTERM" in demo.output
    assert "Traceback" not in demo.output and "terminate called" not in demo.output
    assert [p for p in nodes if _running(p)] == []
    (bag,) = list(bags.iterdir())
    assert (bag / "metadata.yaml").is_file()               # written when the recorder closes
    assert len(read_bag(bag).stamps_ns) > 50
