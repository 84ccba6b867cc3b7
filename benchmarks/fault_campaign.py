"""Fault-injection campaign on the simulated cell: what happens when something goes wrong.

The whole-cell cases bring the simulated cell up (every node its own process, `CellBringup`), arm
the fixture, apply a quickly planned screwdriver layout, grip, run the quick protocol's stage 0
(screw removal, tightening, the dis-1 pull, six directional tests) and inject one fault at a
named moment. Every case prints one row: what was injected, what the cell did, each failed trial
with its named reason, and whether the expected behaviour held. Every wait is bounded; a case
that hangs or breaks is reported as such.

Cases (`--cases`, default all):
- ``dynpick_faults``, ``can_node_silent``, ``recorder_kill`` (fault_cases/serial.py, can_bus.py,
  recorder.py): serial garbage, a stall then burst, corrupt counts, unplug and replug of the
  DynPick (no wrong or stale sample published); one CAN node falling silent (heartbeat_lost,
  vacuum kept); kill -9 of the recorder, then `cell-bag recover` (loss <= flush_period_s).
- ``stray_vent``: during the dis-1 pull, a HandCommand RELEASE to every hand on /fixture/command.
  Expected: refused, every hand still holds, the pull succeeds.
- ``kill_<node>`` for balloon_hand_io, ft_sensor, cell_sequencer, iiwa_bridge, recorder, planner:
  ``kill -9`` of the node during the directional test x-p, then a restart. Expected: the arm
  stops for the named reason (fixture_state_timeout, ft_timeout, client_lost), the object stays
  held, the trial under way fails with a named reason, and stage 1 then runs with no failure.
- ``twin_restart``: after stage 0 the twin (every simulated device) is killed and restarted: a
  power cycle of the fixture and the tools. Expected: the fixture refuses to clear its faults
  (homing would move a module under the held product) until the product is released explicitly;
  then reset, apply, grip, and stage 1's pull (the Hand-E, reconnected) runs with no failure.
- ``load``: the quick demo ``--runs`` times with two busy loops on the cores. Expected: zero
  false ``bus_error``, no hang; every run completes its trials or fails them with named reasons.

Run alone on the machine (it is a load test): tools/isolated .venv/bin/python
benchmarks/fault_campaign.py [--cases stray_vent kill_ft_sensor ...] [--runs 5] [--keep]
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from cell_common.futures import wait_for_future
from fault_cases import can_bus, recorder, serial
from fault_cases.common import Row

ROOT = Path(__file__).resolve().parents[1]
ROS_LOG = re.compile(r"\[(?:INFO|WARN|ERROR)\] \[(\d+\.\d+)\] \[[^\]]+\]: (.*)$")
FAILED = re.compile(r"(\S+ #\d+): failed: (.*)$")


def log_lines_after(path: Path, t0: float, pattern: str) -> list[tuple[float, str]]:
    """ROS log lines of ``path`` stamped after ``t0`` (wall clock) whose text matches ``pattern``."""
    out = []
    for line in path.read_text(errors="replace").splitlines():
        m = ROS_LOG.search(line)
        if m and float(m.group(1)) >= t0 and re.search(pattern, m.group(2)):
            out.append((float(m.group(1)), m.group(2)))
    return out


class Cell:
    """One simulated cell with the operator's client (the demo's CellClient) and the extra
    channels a fault needs: trial markers, the fixture's state, a stray command publisher."""

    def __init__(self, run_dir: Path, layout_file: Path):
        from cell_bringup.bringup import CellBringup
        from cell_bringup.demo import CellClient
        from fixture_msgs.msg import FixtureState, HandCommand, TrialMarker
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.bringup = CellBringup("screwdriver", run_dir, layout_file, "campaign",
                                   bags_dir=run_dir / "bags", quick=True)
        self.bringup.start()
        self.client = CellClient()
        node = self.client.node
        self.HandCommand = HandCommand
        self.markers: list = []
        self.state = None
        self._marker_event = threading.Condition()
        node.create_subscription(TrialMarker, "cell/trial", self._on_marker,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        node.create_subscription(FixtureState, "fixture/state", self._on_state,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.command_pub = node.create_publisher(HandCommand, "fixture/command", 10)
        self.statuses: list = []

    def _on_marker(self, msg) -> None:
        with self._marker_event:
            self.markers.append(msg)
            self._marker_event.notify_all()

    def _on_state(self, msg) -> None:
        self.state = msg

    def log(self, name: str) -> Path:
        return self.bringup.run_dir / "logs" / f"{name}.log"

    def set_up(self) -> None:
        c = self.client
        c.wait_for(lambda: c.layout is not None, 60, "the planner's /fixture/layout")
        c.fixture_ready(60.0)
        c.arm_fixture()
        c.apply_layout()
        c.grip_all()

    def start_stage(self, stage: int):
        """Run ``stage`` in a thread; returns the thread (its result lands in self.statuses)."""
        def run():
            try:
                self.statuses.append(self.client.run_stage("screwdriver", stage, 300.0))
            except Exception as exc:  # noqa: BLE001 - reported as the case's outcome
                self.statuses.append(exc)
        thread = threading.Thread(target=run, daemon=True)
        thread.start()
        return thread

    def run_stage_outcome(self, stage: int) -> tuple[str, int]:
        """Run ``stage`` to its end: its final state ("done", or what went wrong) and its number
        of failed trials (-1 where the stage never reported one)."""
        self.start_stage(stage).join(300)
        last = self.statuses[-1]
        return getattr(last, "state", str(last)), getattr(last, "trials_failed", -1)

    def wait_marker(self, name: str, timeout_s: float = 120.0):
        deadline = time.monotonic() + timeout_s
        with self._marker_event:
            while True:
                hit = next((m for m in self.markers if m.name == name and m.active), None)
                if hit is not None:
                    return hit
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise TimeoutError(f"no active trial marker for {name} within {timeout_s:.0f} s")
                self._marker_event.wait(min(remaining, 0.5))

    def reset_faults(self) -> tuple[bool, str]:
        c = self.client
        if not c.reset_faults.wait_for_service(timeout_sec=10.0):
            return False, "no fixture/reset_faults service"
        reply = wait_for_future(c.reset_faults.call_async(c.Trigger.Request()), 30.0, "fixture/reset_faults")
        return reply.success, reply.message

    def release_holding(self) -> str:
        """The explicit release of a held product (the fixture armed, the arm idle)."""
        self.client.arm_fixture()
        return self.client.release_holding()

    def holding(self) -> list[bool]:
        return [h.holding for h in self.state.hands] if self.state is not None else []

    def stage_failures(self) -> list[str]:
        """The failed trials of every stage run so far, named, from the sequencer's log."""
        return [m.group(1) + ": " + m.group(2) for _, text in log_lines_after(self.log("cell_sequencer"), 0, "failed")
                for m in [FAILED.search(text)] if m]

    def close(self) -> None:
        try:
            self.client.close()
        finally:
            self.bringup.stop()


def case_stray_vent(cell: Cell) -> Row:
    row = Row("stray_vent", "HandCommand RELEASE to hands 1-3 during the dis-1 pull")
    thread = cell.start_stage(0)
    cell.wait_marker("dis-1")
    t0 = time.time()
    for hand in (1, 2, 3):
        cell.command_pub.publish(cell.HandCommand(hand_id=hand, valve=cell.HandCommand.VALVE_RELEASE))
    time.sleep(1.0)
    holding = cell.holding()
    refused = log_lines_after(cell.log("balloon_hand_io"), t0 - 0.5, "refused")
    thread.join(300)
    dis1 = [f for f in cell.stage_failures() if f.startswith("dis-1")]
    row.failures = cell.stage_failures()
    row.ok = holding == [True, True, True] and len(refused) >= 3 and not dis1
    row.outcome = (f"{len(refused)} command(s) refused; holding 1 s later {holding}; dis-1 "
                   + ("ok" if not dis1 else f"failed ({dis1[0]})"))
    return row


#: what each node's death must cause: the bridge's stop reason (None: no operation is stopped),
#: and whether a trial may fail (the one under way when the node died)
KILL_EXPECT = {
    "balloon_hand_io": ("fixture_state_timeout", True),   # the arm stops on the fixture's silence
    "ft_sensor": ("ft_timeout", True),                     # ... on the F/T silence
    "cell_sequencer": ("client_lost", False),              # the orphaned operation is stopped
    "iiwa_bridge": (None, True),                           # the arm dies with it; the trial fails named
    "recorder": (None, False),                             # nothing stops; the bag up to the kill stays
    "planner": (None, False),                              # nothing stops; the layout is latched again
}


def case_kill(cell: Cell, name: str) -> Row:
    """kill -9 of ``name`` during the directional test x-p, then a restart; stage 1 must then run."""
    stop_reason, may_fail = KILL_EXPECT[name]
    row = Row(f"kill_{name}", f"kill -9 {name} during directional x-p; restart; stage 1")
    seq_lines_before = len(cell.stage_failures())
    thread = cell.start_stage(0)
    cell.wait_marker("x-p")
    time.sleep(0.3)
    t_kill = time.time()
    cell.bringup.kill(name)
    time.sleep(1.0)
    holding = cell.holding() if name != "balloon_hand_io" else "(its state is what died)"
    if name == "recorder":                          # a new bag: the killed one is salvaged offline
        cell.bringup.restart(name, params={"bag_name": "campaign_after_kill"})
    elif name != "cell_sequencer":                  # the sequencer's stage is lost with it
        cell.bringup.restart(name)
    ended = log_lines_after(cell.log("iiwa_bridge"), t_kill, r"motion stopped|operation \S+ (succeeded|failed)")
    first = ended[0] if ended else None
    if name == "cell_sequencer":
        time.sleep(2.0)
        cell.bringup.restart(name)
    thread.join(300)
    c = cell.client
    try:
        if name == "balloon_hand_io":
            # the devices kept their outputs: the new supervisor adopts the held product (vacuum
            # on) and the modules' heights; only its arming went with the process. Stage 1's
            # trial repositions, re-grips and clears the faults of stage 0's last directional
            # test (which ends in a loss of support) as every trial does
            c.arm_fixture()
        resumed, resumed_failed = cell.run_stage_outcome(1)
    except Exception as exc:  # noqa: BLE001
        resumed, resumed_failed = f"not resumed: {exc}", -1
    row.failures = cell.stage_failures()[seq_lines_before:]
    stage0_failed = [f for f in row.failures if not f.startswith("dis-2")]
    named = all(": " in f and f.split(": ", 1)[1].strip() for f in stage0_failed)
    stopped_right = (first is not None and stop_reason in first[1]) if stop_reason else True
    row.ok = (stopped_right and named and (may_fail or not stage0_failed)
              and resumed == "done" and resumed_failed == 0
              and (holding == [True, True, True] or name == "balloon_hand_io"))
    how = (f"operation ended {first[0] - t_kill:.3f} s after the kill: {first[1][:80]}" if first
           else "no operation was stopped by the bridge")
    row.outcome = f"{how}; holding 1 s after: {holding}; stage 1 after the restart: {resumed}, {resumed_failed} failed"
    return row


def case_twin_restart(cell: Cell) -> Row:
    """The operator's procedure after a power cycle of the fixture: the modules lost their homing
    and the vacuum dropped, so the product is released explicitly (armed, arm idle), the drives
    are homed by reset_faults, the layout is applied again, and the product gripped again."""
    row = Row("twin_restart", "kill -9 cell_twin after stage 0 and restart it (power cycle)")
    cell.start_stage(0).join(300)
    cell.bringup.kill("cell_twin")
    time.sleep(1.0)
    cell.bringup.restart("cell_twin")
    time.sleep(3.0)
    c = cell.client
    before = cell.reset_faults()
    try:
        released = cell.release_holding()
        after_release = cell.reset_faults()
        c.apply_layout()
        c.grip_all()
        outcome, failed = cell.run_stage_outcome(1)
    except Exception as exc:  # noqa: BLE001
        released, after_release, outcome, failed = "", "", f"not resumed: {exc}", -1
    row.failures = [f for f in cell.stage_failures() if f.startswith("dis-2")]
    row.ok = (not before[0]) and outcome == "done" and failed == 0
    row.outcome = (f"reset before the release: {before[1][:120]}; explicit release: {released}; reset after it: "
                   f"{after_release[1][:60] if after_release else ''}; stage 1 (Hand-E pull) after apply + grip: "
                   f"{outcome}, {failed} failed")
    return row


def _burn(stop) -> None:
    while not stop.is_set():
        pass


def case_load(out: Path, runs: int) -> Row:
    row = Row("load", f"quick demo x{runs} with two busy loops on the 2 cores")
    stop = multiprocessing.Event()
    burners = [multiprocessing.Process(target=_burn, args=(stop,), daemon=True) for _ in range(2)]
    for b in burners:
        b.start()
    results = []
    try:
        for k in range(runs):
            run_out = out / f"load_{k}"
            try:
                proc = subprocess.run([sys.executable, "-m", "cell_bringup.demo", "--quick", "--out", str(run_out),
                                       "--bags-dir", str(run_out / "bags")], capture_output=True, text=True,
                                      timeout=900, start_new_session=True)
                rc, text = proc.returncode, proc.stdout + proc.stderr
            except subprocess.TimeoutExpired as exc:
                rc, text = "hang", (exc.stdout or b"").decode(errors="replace") if isinstance(exc.stdout, bytes) else str(exc.stdout or "")
            logs = run_out / "cell" / "logs"
            fixture_log = (logs / "balloon_hand_io.log").read_text(errors="replace") if (logs / "balloon_hand_io.log").exists() else ""
            bus_errors = len(re.findall(r"fixture fault bus_error", fixture_log))
            failed = [m.group(1) + ": " + m.group(2) for line in text.splitlines() for m in [FAILED.search(line)] if m]
            results.append((rc, bus_errors, failed))
            print(f"  load run {k}: exit {rc}, bus_error {bus_errors}, failed {failed}", flush=True)
    finally:
        stop.set()
        for b in burners:
            b.join(5)
    row.failures = [f"run {k}: {f}" for k, (_, _, fs) in enumerate(results) for f in fs]
    row.ok = all(bus == 0 and rc != "hang" for rc, bus, _ in results)
    row.outcome = (f"exit codes {[r[0] for r in results]}; bus_error per run {[r[1] for r in results]}; "
                   f"failed trials per run {[len(r[2]) for r in results]}")
    return row


CELL_CASES = {"stray_vent": case_stray_vent,
              **{f"kill_{name}": (lambda cell, name=name: case_kill(cell, name)) for name in KILL_EXPECT},
              "twin_restart": case_twin_restart}
#: cases that start only what they need (no whole cell): fn(out_dir) -> Row
STANDALONE_CASES = {**serial.CASES, **can_bus.CASES, **recorder.CASES}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    every = [*STANDALONE_CASES, *CELL_CASES, "load"]
    parser.add_argument("--cases", nargs="+", default=every, choices=every)
    parser.add_argument("--runs", type=int, default=5, help="quick demo runs of the load case")
    parser.add_argument("--keep", action="store_true", help="keep the run folders (node logs)")
    args = parser.parse_args(argv)
    out = Path(tempfile.mkdtemp(prefix="fault_campaign_"))
    print(f"fault campaign in {out} (load average {os.getloadavg()[0]:.2f} at start)", flush=True)
    rows = []
    layout = None
    for name in args.cases:
        t0 = time.monotonic()
        if name == "load":
            row = case_load(out, args.runs)
        elif name in STANDALONE_CASES:
            try:
                row = STANDALONE_CASES[name](out / name)
            except Exception as exc:  # noqa: BLE001 - a case that breaks is a finding, not a crash
                row = Row(name, "see the case", f"case broke: {type(exc).__name__}: {exc}")
        else:
            if layout is None:
                from cell_bringup.demo import plan_layout
                plan_layout("screwdriver", out, seed=0)
                layout = out / "layout.json"
            cell = None
            try:
                cell = Cell(out / name, layout)
                cell.set_up()
                row = CELL_CASES[name](cell)
            except Exception as exc:  # noqa: BLE001 - a case that breaks is a finding, not a crash
                row = Row(name, "see the case", f"case broke: {type(exc).__name__}: {exc}")
            finally:
                if cell is not None:
                    cell.close()
        print(f"== {row.case}: {'PASS' if row.ok else 'FAIL'} in {time.monotonic() - t0:.0f} s\n"
              f"   injected: {row.injected}\n   outcome: {row.outcome}", flush=True)
        for f in row.failures:
            print(f"   failed trial: {f}", flush=True)
        rows.append(row)
    print("\n| case | injected | outcome | failed trials (named) | verdict |\n|---|---|---|---|---|")
    for r in rows:
        print(f"| {r.case} | {r.injected} | {r.outcome} | {'; '.join(r.failures) or 'none'} | "
              f"{'pass' if r.ok else 'FAIL'} |")
    if not args.keep:
        shutil.rmtree(out, ignore_errors=True)
    return 0 if all(r.ok for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
