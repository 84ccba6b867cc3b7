"""cell-bringup: start every node of the simulated cell as its own process, as a user would with
`ros2 run PKG EXE` in separate terminals, plus the simulated world (the `cell_twin` node).

    cell-bringup [--product screwdriver] [--layout LAYOUT.json] [--run-dir out/cell] [--quick] [--scenario S.yaml]

Each process logs to RUN_DIR/logs/<name>.log; the command runs until Ctrl-C, then stops every
process it started (SIGINT first: each node's clean shutdown; the recorder closes its bag).
Must run inside one network namespace with all its peers (`tools/isolated cell-bringup`). On a
real Jazzy install, `ros2 launch cell_bringup cell.launch.py` starts the same nodes.
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .node_specs import SIM_BRIDGE_PARAMS, SIM_SEQUENCER_PARAMS, sim_cell


@dataclass
class NodeProcess:
    name: str
    argv: list[str]
    log_path: Path
    nice: int = 0                # see node_specs.NodeSpec.nice
    popen: subprocess.Popen | None = None

    def alive(self) -> bool:
        return self.popen is not None and self.popen.poll() is None


def executable(pkg: str, exe: str) -> str:
    """The file `ros2 run PKG EXE` would start: ros2_ws/install/PKG/lib/PKG/EXE if built there,
    else the console script on PATH (the same entry point, installed editable)."""
    root = Path(__file__).resolve().parents[3]
    built = root / "ros2_ws" / "install" / pkg / "lib" / pkg / exe
    if built.is_file() and os.access(built, os.X_OK):
        return str(built)
    found = shutil.which(exe) or str(Path(sys.executable).parent / exe)
    return found


def ros_args(params: dict) -> list[str]:
    out = ["--ros-args"]
    for key, value in params.items():
        if isinstance(value, bool):
            value = "true" if value else "false"
        elif isinstance(value, (list, tuple)):
            value = "[" + ",".join(str(v) for v in value) + "]"
        out += ["-p", f"{key}:={value}"]
    return out


def _set_nice(nice: int):
    """A preexec_fn giving the child the nice value ``nice`` where this process may (root or
    CAP_SYS_NICE for a negative one); elsewhere the child keeps the default priority."""
    def apply() -> None:
        try:
            os.setpriority(os.PRIO_PROCESS, 0, nice)
        except OSError:
            pass
    return apply if nice else None


@dataclass
class CellBringup:
    """The simulated cell's processes; start() in dependency order, stop() in reverse."""

    product: str
    run_dir: Path
    layout_file: Path | None = None
    bag_name: str = "cell"
    bags_dir: Path = Path("bags")
    quick: bool = False
    sequencer_params: dict = field(default_factory=lambda: dict(SIM_SEQUENCER_PARAMS))
    exclude: tuple = ()          # node names not to start (e.g. one run by hand in a terminal)
    # the bridge's dotted parameters (`-p limits.max_force_n:=...`); see node_specs.SIM_BRIDGE_PARAMS
    bridge_params: dict = field(default_factory=lambda: dict(SIM_BRIDGE_PARAMS))
    # the cell_twin node's own parameters, e.g. scenario_file (the twin's truth: no other node's)
    twin_params: dict = field(default_factory=dict)
    processes: list[NodeProcess] = field(default_factory=list)

    def plan(self) -> list[NodeProcess]:
        port = 41000 + os.getpid() % 500
        specs = sim_cell(self.product, self.run_dir / "dev", port, self.bags_dir.resolve(), self.bag_name,
                         self.layout_file, self.quick, self.bridge_params, self.sequencer_params,
                         self.twin_params)
        logs = self.run_dir / "logs"
        return [NodeProcess(s.name, [executable(s.package, s.executable), *ros_args(s.params)],
                            logs / f"{s.name}.log", s.nice) for s in specs if s.name not in self.exclude]

    def start(self, wait_for_devices_s: float = 30.0) -> None:
        (self.run_dir / "logs").mkdir(parents=True, exist_ok=True)
        (self.run_dir / "dev").mkdir(parents=True, exist_ok=True)
        for proc in self.plan():
            self._launch(proc, wait_for_devices_s)
            self.processes.append(proc)

    def _launch(self, proc: NodeProcess, wait_for_devices_s: float, log_mode: str = "w") -> None:
        log = open(proc.log_path, log_mode)
        proc.popen = subprocess.Popen(proc.argv, stdout=log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, start_new_session=True,
                                      preexec_fn=_set_nice(proc.nice))
        if proc.name == "cell_twin":  # the devices must exist before their drivers start
            devices = [self.run_dir / "dev" / "dynpick", self.run_dir / "dev" / "hande"]
            self._wait_for_paths(devices, wait_for_devices_s, proc)

    def restart(self, name: str, wait_for_devices_s: float = 30.0, params: dict | None = None) -> None:
        """Start the process ``name`` again after it ended (killed, crashed, or stop(name)), with
        the same command line, ``params`` overriding its parameters; its log is appended to."""
        proc = next(p for p in self.processes if p.name == name)
        if proc.alive():
            raise RuntimeError(f"{name} is still running")
        if params:
            proc.argv = proc.argv + ros_args(params)[1:]       # a later -p overrides an earlier one
        if name == "cell_twin":                     # its new devices are waited for anew
            for link in ("dynpick", "hande"):
                (self.run_dir / "dev" / link).unlink(missing_ok=True)
        self._launch(proc, wait_for_devices_s, log_mode="a")

    def kill(self, name: str) -> None:
        """SIGKILL the process ``name`` (fault injection: no clean shutdown) and reap it."""
        proc = next(p for p in self.processes if p.name == name)
        if proc.alive():
            os.killpg(proc.popen.pid, signal.SIGKILL)
            proc.popen.wait(10)

    def _wait_for_paths(self, paths, timeout_s, proc):
        deadline = time.monotonic() + timeout_s
        while not all(p.exists() for p in paths):
            if not proc.alive():
                raise RuntimeError(f"{proc.name} exited ({proc.popen.returncode}); see {proc.log_path}")
            if time.monotonic() > deadline:
                raise RuntimeError(f"{proc.name} did not create {paths} in {timeout_s} s; see {proc.log_path}")
            time.sleep(0.1)

    def dead(self) -> list[NodeProcess]:
        return [p for p in self.processes if not p.alive()]

    def stop(self, name: str | None = None, timeout_s: float = 10.0) -> None:
        """SIGINT, then SIGTERM, then SIGKILL, to each process (group) this bringup started."""
        targets = [p for p in reversed(self.processes) if name is None or p.name == name]
        for proc in targets:
            for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
                if not proc.alive():
                    break
                try:
                    os.killpg(proc.popen.pid, sig)
                    proc.popen.wait(timeout_s)
                except (ProcessLookupError, subprocess.TimeoutExpired):
                    continue
        if name is None:
            self.processes.clear()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="cell-bringup", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--product", default="screwdriver")
    parser.add_argument("--layout", type=Path, help="layout JSON the planner node publishes at start")
    parser.add_argument("--run-dir", type=Path, default=Path("out/cell"))
    parser.add_argument("--bag-name", default=time.strftime("cell_%Y%m%d_%H%M%S"))
    parser.add_argument("--quick", action="store_true", help="the short protocol (fewer trials)")
    parser.add_argument("--scenario", type=Path, help="discrepancy scenario YAML for the twin only "
                        "(cell_twin.scenario)")
    args = parser.parse_args(argv)
    twin = {"scenario_file": str(args.scenario.resolve())} if args.scenario else {}
    cell = CellBringup(args.product, args.run_dir, args.layout, args.bag_name, quick=args.quick,
                       twin_params=twin)
    try:
        cell.start()
        print(f"cell-bringup: {len(cell.processes)} processes up, logs in {args.run_dir / 'logs'}; "
              "trigger a stage with `cell-ctl stage N`; Ctrl-C stops everything", flush=True)
        while not cell.dead():
            time.sleep(0.5)
        for p in cell.dead():
            print(f"cell-bringup: {p.name} exited with {p.popen.returncode}; see {p.log_path}",
                  file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    finally:
        cell.stop()


if __name__ == "__main__":
    sys.exit(main())
