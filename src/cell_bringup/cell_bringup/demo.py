"""The main job on the simulated cell: plan, fixture, disassemble, record, analyse.

    python -m cell_bringup.demo [--product screwdriver|shaver|PRODUCT_DIR] [--quick] [--out out/demo]
                                [--scenario SCENARIO.yaml]

1. plans the shared layout with `fixture-planner plan` (the default method, evolve);
2. brings the cell up, every node its own process (cell_bringup.bringup), the planner node
   publishing that layout on /fixture/layout;
3. arms the fixture (fixture/arm), applies the layout over CAN (ApplyLayout), has the sequencer
   take the empty-fixture baseline (cell/record_baseline) and grips (Grip);
4. runs stages 0..S with the paper's protocol, each triggered by a StageRequest on /cell/stage,
   each weighed first (cell/payload_estimate), while the recorder writes everything to an MCAP
   bag in bags/;
5. runs the margin analysis on the bag and writes OUT/report.md: the layout, per-stage quality,
   the margin table, the twin's directional peaks and margins beside the paper's, and the plots.

With ``--scenario`` the twin (and only the twin: its `scenario_file` parameter) plays a product
that is not what its file says (cell_twin.scenario); the report starts with that truth beside
the file.
"""
from __future__ import annotations

import argparse
import json
import math
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from cell_common.futures import wait_for_future
from cell_description import topics

ROOT = Path(__file__).resolve().parents[3]


def log(msg: str) -> None:
    print(f"[demo {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def plan_layout(product: str, out: Path, seed: int) -> dict:
    from .bringup import executable
    cmd = [executable("fixture_planner_node", "fixture-planner"), "plan", "--product", product,
           "--out", str(out / "layout.json"), "--seed", str(seed), "--plots", str(out / "plots")]
    # quick or not, the default plan (method evolve, about 17 s of CPU): its budget is not what
    # makes the full demo long
    log("planning: " + " ".join(cmd[1:]))
    subprocess.run(cmd, check=True)
    return json.loads((out / "layout.json").read_text())


class CellClient:
    """The demo's own ROS node: the operator's side of the cell."""

    def __init__(self):
        import rclpy
        from cell_common.action_client import ActionClient
        from std_msgs.msg import String

        from cell_common.executor import CellExecutor
        from cell_description.qos import LATCHED
        from std_srvs.srv import SetBool, Trigger
        from fixture_msgs.action import ApplyLayout, Grip
        from fixture_msgs.msg import FixtureFault, FixtureLayout

        from .stage_request import StageRequester

        self.rclpy = rclpy
        rclpy.init()
        self.node = rclpy.create_node("cell_demo")
        latched = LATCHED
        self.layout = None
        self.status = None
        self.support_log: list[dict] = []
        self.status_log: list[dict] = []       # every distinct status, in order (the summary's)
        self._cond = threading.Condition()
        self.node.create_subscription(FixtureLayout, topics.FIXTURE_LAYOUT, self._on_layout, latched)
        self.stages = StageRequester(self.node, on_status=self._on_status)
        self.node.create_subscription(String, topics.TWIN_SUPPORT, self._on_support, latched)
        self.fault = None
        self.node.create_subscription(FixtureFault, topics.FIXTURE_FAULT, self._on_fault, latched)
        self.reset_faults = self.node.create_client(Trigger, topics.FIXTURE_RESET_FAULTS)
        self.arm_fixture_client = self.node.create_client(SetBool, topics.FIXTURE_ARM)
        self.baseline_client = self.node.create_client(Trigger, topics.CELL_RECORD_BASELINE)
        self.apply = ActionClient(self.node, ApplyLayout, topics.FIXTURE_APPLY_LAYOUT)
        self.grip = ActionClient(self.node, Grip, topics.FIXTURE_GRIP)
        self.ApplyLayout, self.Grip, self.Trigger = ApplyLayout, Grip, Trigger
        self.SetBool = SetBool
        self.executor = CellExecutor()
        self.executor.add_node(self.node)
        self._spinner = threading.Thread(target=self.executor.spin, daemon=True)
        self._spinner.start()

    def _on_layout(self, msg):
        with self._cond:
            self.layout = msg
            self._cond.notify_all()

    def _on_fault(self, msg):
        with self._cond:
            self.fault = msg
            self._cond.notify_all()

    def _on_status(self, msg):
        with self._cond:
            if self.status is None or (msg.stage, msg.trials_done, msg.state) != (
                    self.status.stage, self.status.trials_done, self.status.state):
                log(f"stage {msg.stage}: {msg.state} {msg.trials_done}/{msg.trials_total} "
                    f"({msg.trials_failed} failed) {msg.message}")
                self.status_log.append({"stage": int(msg.stage), "state": msg.state, "done": int(msg.trials_done),
                                        "total": int(msg.trials_total), "failed": int(msg.trials_failed),
                                        "message": msg.message, "wall_time_s": time.time()})
            self.status = msg
            self._cond.notify_all()

    def _on_support(self, msg):
        """Keep the twin's support transitions (lost / supported again), not every sample."""
        state = json.loads(msg.data)
        if not state.get("ready"):
            return
        last = self.support_log[-1] if self.support_log else {"lost": False}
        if state["lost"] != last["lost"]:
            self.support_log.append(state)

    def wait_for(self, predicate, timeout_s: float, what: str):
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not predicate():
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise TimeoutError(f"timed out after {timeout_s:.0f} s waiting for {what}")
                self._cond.wait(min(remaining, 0.5))

    def fixture_ready(self, timeout_s: float = 60.0) -> None:
        """Wait until balloon_hand_io reports no fault. A fault latched while the cell was coming
        up, or by a failed set-up step about to be retried, is reset as the operator would:
        ``fixture/reset_faults``, which clears only faults whose cause is gone."""
        deadline = time.monotonic() + timeout_s
        self.wait_for(lambda: self.fault is not None, timeout_s, "the fixture's first /fixture/fault")
        while self.fault.active:
            if time.monotonic() > deadline:
                raise TimeoutError(f"the fixture's fault did not clear in {timeout_s:.0f} s: "
                                   f"{self.fault.code} (hand {self.fault.hand_id}) {self.fault.description}")
            log(f"fixture fault latched: {self.fault.code} (hand {self.fault.hand_id}) "
                f"{self.fault.description}; resetting")
            if self.reset_faults.wait_for_service(timeout_sec=5.0):
                try:
                    reply = wait_for_future(self.reset_faults.call_async(self.Trigger.Request()),
                                            10.0, topics.FIXTURE_RESET_FAULTS)
                    if not reply.success:
                        log(f"reset refused: {reply.message}")
                except TimeoutError as exc:
                    log(str(exc))
            try:
                self.wait_for(lambda: not self.fault.active, 2.0, "the fault to clear")
            except TimeoutError:
                pass

    def _result(self, client, goal, timeout_s, what):
        """Send an action goal and return its result, all within ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        if not client.wait_for_server(timeout_sec=timeout_s):
            raise TimeoutError(f"no {what} action server")
        handle = wait_for_future(client.send_goal_async(goal), max(0.0, deadline - time.monotonic()),
                                 f"the {what} goal response")
        if not handle.accepted:
            raise RuntimeError(f"{what} goal rejected")
        return wait_for_future(handle.get_result_async(), max(0.0, deadline - time.monotonic()),
                               what).result

    def arm_fixture(self, timeout_s=10.0):
        """Arm the fixture: its modules move and its valves vent only while armed (the operator's
        step before the layout goes on)."""
        if not self.arm_fixture_client.wait_for_service(timeout_sec=timeout_s):
            raise TimeoutError(f"no {topics.FIXTURE_ARM} service within {timeout_s:.0f} s")
        reply = wait_for_future(self.arm_fixture_client.call_async(self.SetBool.Request(data=True)),
                                timeout_s, topics.FIXTURE_ARM)
        if not reply.success:
            raise RuntimeError(f"arming the fixture refused: {reply.message}")

    def record_baseline(self, timeout_s=15.0) -> str:
        """Have the sequencer take the empty-fixture baseline (the layout applied, the product not
        yet on): what the product is weighed against at every stage."""
        if not self.baseline_client.wait_for_service(timeout_sec=timeout_s):
            raise TimeoutError(f"no {topics.CELL_RECORD_BASELINE} service within {timeout_s:.0f} s")
        reply = wait_for_future(self.baseline_client.call_async(self.Trigger.Request()), timeout_s,
                                topics.CELL_RECORD_BASELINE)
        if not reply.success:
            raise RuntimeError(f"baseline refused: {reply.message}")
        return reply.message

    def apply_layout(self, timeout_s=60.0):
        result = self._result(self.apply, self.ApplyLayout.Goal(layout=self.layout), timeout_s,
                              topics.FIXTURE_APPLY_LAYOUT)
        if not result.success:
            raise RuntimeError(f"apply layout failed: {result.message}")
        return result

    def grip_all(self, timeout_s=30.0):
        result = self._result(self.grip, self.Grip.Goal(grip=True), timeout_s, topics.FIXTURE_GRIP)
        if not result.success:
            raise RuntimeError(f"grip failed: {result.message}")
        return result

    def release_holding(self, timeout_s=30.0) -> str:
        """The explicit release of a held product (the fixture armed, the arm idle)."""
        result = self._result(self.grip, self.Grip.Goal(grip=False, release_holding=True), timeout_s,
                              f"{topics.FIXTURE_GRIP} release")
        if not result.success:
            raise RuntimeError(f"release refused: {result.message}")
        return result.message

    def run_stage(self, product: str, stage: int, timeout_s: float):
        """What `cell-ctl stage N` does, then wait for the stage's end: the request is repeated
        until the sequencer answers it; a rejection raises with its reason."""
        request = self.stages.request(product, stage, timeout_s=60.0)
        return self.stages.wait_finished(request, timeout_s, progress=log)

    def close(self):
        # the spinning thread leaves rclpy before anything is destroyed (else a C++ terminate)
        self.executor.shutdown(timeout_sec=5.0)
        self._spinner.join(5.0)
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def _retry(action, what, before_retry=None, attempts=3, pause_s=2.0):
    """A CAN transfer can time out on a machine this busy; the operator would simply retry,
    after ``before_retry()`` (e.g. resetting a fault latched by the failed attempt)."""
    for attempt in range(1, attempts + 1):
        try:
            return action()
        except RuntimeError as exc:
            if attempt == attempts:
                raise
            log(f"{what} failed ({exc}); retrying ({attempt}/{attempts - 1})")
            time.sleep(pause_s)
            if before_retry is not None:
                before_retry()


def _num(value, spec: str = ".2f") -> str:
    """A table cell: the number, or "n/a" where the run measured nothing (a failed trial kind)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return format(value, spec)


def predicted_limits(product: str, layout: dict) -> dict:
    """The planner model's predicted limit of each directional test at stage 0 for ``layout``
    (``fixture_planner_node.physics.directional_limits``, slip on, physical capacity F_suc as the
    twin's seals hold, rotations as turns about the TCP against the hands' compliance), as the F/T
    sensor under the fixture would read it there (``DirectionalLimit.measured_at``, the cell
    geometry's sensor): ``{direction: |dF| or |dM|}`` in N or N*m; ``{}`` where it cannot be
    computed (the report then reads n/a: the demo never fails on it)."""
    try:
        import numpy as np
        from fixture_planner_node.physics.directional_limits import layout_directional_limits, sensor_point
        from fixture_planner_node.resolve import load_evaluator

        ev = load_evaluator(product)
        pos = np.array([h["position"] for h in layout["hands"]], float)
        mdl = [ev.models.index(h["model"]) for h in layout["hands"]]
        lim = layout_directional_limits(ev, pos, mdl, slip=True, alpha_sf=1.0)[0]
        sensor = sensor_point()
        return {d.direction: d.measured_at(sensor) for d in lim}
    except Exception as exc:  # noqa: BLE001 - a report column, not a reason to fail the demo
        log(f"predicted directional limits not available ({type(exc).__name__}: {exc})")
        return {}


def scenario_lines(truth: dict) -> list[str]:
    """The report's section on a discrepancy scenario: per stage the twin's truth beside the
    product file (what the planner planned with), and the weakened seals. ``truth`` is
    :func:`cell_twin.scenario.truth_table`."""
    lines = ["## Scenario: the twin's truth beside the product file", "",
             f"Scenario `{truth['name']}` (`{truth['source']}`)" + (f": {truth['description']}"
                                                                    if truth.get("description") else "")
             + ". Only the twin was given it; the planner and the sequencer planned and ran with the file.", "",
             "| stage | file mass [kg] | true mass [kg] | change | file CoG [mm] | true CoG [mm] | CoG offset [mm] |",
             "|---|---|---|---|---|---|---|"]
    for r in truth["stages"]:
        mm = lambda v: "(" + ", ".join(f"{1000 * x:.1f}" for x in v) + ")"   # noqa: E731
        off = math.dist(r["cog_m"], r["file_cog_m"]) * 1000
        lines.append(f"| {r['stage']} ({r['name']}) | {r['file_mass_kg']:.4f} | {r['mass_kg']:.4f} | "
                     f"{100 * r['mass_change']:+.1f} % | {mm(r['file_cog_m'])} | {mm(r['cog_m'])} | {off:.1f} |")
    weak = truth.get("weak_hands") or {}
    lines += [""] + ([f"- hand {h}: seal at {f['force_factor']:g} x F_suc, {f['torque_factor']:g} x T_suc"
                      for h, f in sorted(weak.items())] or ["- every hand seals as its model says"])
    return lines + [""]


def payload_estimates(bag: Path) -> list[dict]:
    """The identification's estimates recorded in ``bag`` (``/cell/payload_estimate``), as dicts;
    [] where the bag has none (a sequencer without identification, or a bag that does not read)."""
    try:
        from cell_bag.reader import iter_decoded
        out = []
        for _raw, m in iter_decoded(bag, topics=["/" + getattr(topics, "CELL_PAYLOAD_ESTIMATE", "cell/payload_estimate").lstrip("/")]):
            out.append({"stage": int(m.stage), "accepted": bool(m.accepted), "reason": m.reason,
                        "mass_kg": float(m.mass_kg), "mass_sigma_kg": float(m.mass_sigma_kg),
                        "cog_m": [float(m.cog_m.x), float(m.cog_m.y), float(m.cog_m.z)],
                        "file_mass_kg": float(m.file_mass_kg),
                        "removed_mass_kg": float(m.removed_mass_kg)})
        return out
    except Exception as exc:  # noqa: BLE001 - a report section, not a reason to fail the demo
        log(f"no identification in the bag ({type(exc).__name__}: {exc})")
        return []


def closed_loop_lines(status_log: list, estimates: list, truth: dict | None) -> list[str]:
    """The report's section on identification, repair and outcome: per stage what the cell
    weighed (beside the twin's truth where a scenario gave one), what the closed loop decided,
    and how the stage ended."""
    lines = ["## Identification, repair and outcome", ""]
    true = {r["stage"]: r for r in (truth or {}).get("stages", [])}
    if estimates:
        lines += ["| stage | identified mass [kg] | truth [kg] | error | identified CoG x, y [mm] | "
                  "truth [mm] | CoG error [mm] |", "|---|---|---|---|---|---|---|"]
        for e in estimates:
            t = true.get(e["stage"])
            if not e["accepted"]:
                lines.append(f"| {e['stage']} | refused: {e['reason']} | | | | | |")
                continue
            cx, cy = (1000 * v for v in e["cog_m"][:2])
            if t is not None:
                tx, ty = (1000 * v for v in t["cog_m"][:2])
                lines.append(f"| {e['stage']} | {e['mass_kg']:.4f} | {t['mass_kg']:.4f} | "
                             f"{100 * (e['mass_kg'] / t['mass_kg'] - 1):+.1f} % | ({cx:.1f}, {cy:.1f}) | "
                             f"({tx:.1f}, {ty:.1f}) | {math.hypot(cx - tx, cy - ty):.1f} |")
            else:
                lines.append(f"| {e['stage']} | {e['mass_kg']:.4f} | | | ({cx:.1f}, {cy:.1f}) | | |")
        lines.append("")
    else:
        lines += ["- no identification recorded", ""]
    loop = [st for st in status_log if any(k in st["message"] for k in
                                               ("the layout holds", "repaired (", "stopped:", "repair check failed"))]
    lines += [f"- {st['message']}" for st in loop] or ["- closed loop off (the layout was not re-checked)"]
    finals = {}
    for st in status_log:
        if st["state"] in ("done", "failed"):
            finals[st["stage"]] = st
    lines += [""] + [f"- stage {s}: {st['state']}, {st['done']}/{st['total']} trials, {st['failed']} failed"
                     + ("" if st["state"] == "done" else f" ({st['message']})") for s, st in sorted(finals.items())]
    return lines + [""]


def surface_line(product: str) -> str:
    """The product's contact assumptions (``surface:`` in its product.yaml) as one report line."""
    try:
        from cell_description.products import load_product

        p = load_product(product)
    except Exception as exc:  # noqa: BLE001 - a report line, not a reason to fail the demo
        return f"Contact assumptions: n/a ({type(exc).__name__})"
    if p.surface_friction is None:
        return "Contact assumptions: none in the product (each hand model's catalogue mu_s, twin.yaml's grip)."
    twist = (f", grip twist torque {p.grip_twist_torque_nm:g} N·m" if p.grip_twist_torque_nm is not None
             else ", grip twist torque from twin.yaml")
    return f"Contact assumptions (product.yaml `surface:`): pad friction {p.surface_friction:g}{twist}; source: {p.surface_source}"


def write_report(out: Path, product: str, layout: dict, statuses: list, support_log: list,
                 report, bag: Path, plots: list, product_ref: str = "", scenario_truth: dict | None = None,
                 status_log: list | None = None, estimates: list | None = None) -> Path:
    """``product`` is the product's name (the analysis' key); ``product_ref`` what the demo was
    given to load it (a built-in name or a folder; default: ``product``); ``scenario_truth`` the
    twin's scenario (:func:`cell_twin.scenario.truth_table`), None without one."""
    from cell_analysis import paper_peaks_path, render_report, report_from_peaks

    paper = report_from_peaks(paper_peaks_path()).to_dict()["objects"].get(product, {})
    ours = report.to_dict()["objects"].get(product, {})
    lines = [f"# Demo report: {product}", "", f"Bag: `{bag}`", ""]
    if scenario_truth is not None:
        lines += scenario_lines(scenario_truth)
    if status_log is not None:
        lines += closed_loop_lines(status_log, estimates or [], scenario_truth)
    lines += ["## Layout", "",
             "| hand | model | x [m] | y [m] | z [m] |", "|---|---|---|---|---|"]
    for h in layout["hands"]:
        lines.append(f"| {h['id']} | {h['model']} | " + " | ".join(f"{v:.4f}" for v in h["position"]) + " |")
    lines += ["", "| stage | planner quality Q_s | feasible | trials | failed |", "|---|---|---|---|---|"]
    for st, status in zip(layout["stages"], statuses):
        lines.append(f"| {st['index']} ({st['name']}) | {st['quality']:.3f} | {st['feasible']} | "
                     f"{status.trials_done} | {status.trials_failed} |")
    lines += ["", f"C = {layout['C']:.3f}, Q = {layout['Q']:.3f}, J = {layout['J']:.4f}", "",
              "## Support in the twin", "",
              "What the physics showed (the directional tests load until support is lost, so losses "
              "there are expected; anywhere else they are not):", ""]
    losses: dict = {}
    for e in support_log:
        if e["lost"]:
            losses.setdefault(e["stage"], []).append(str(e["reason"]))
    lines += [f"- stage {s}: lost {len(r)} times ({', '.join(f'{k} x{r.count(k)}' for k in sorted(set(r)))})"
              for s, r in sorted(losses.items())] or ["- support was never lost"]
    pred = predicted_limits(product_ref or product, layout)
    lines += ["", "## Directional peaks: twin beside the paper (Table tab:directional_limits)", "",
              "Model: the planner's predicted limit at stage 0 as the F/T sensor reads it (|ΔF| for x/y/z, "
              "|ΔM| about the sensor for a/b/c; slip on, capacity F_suc, rotations about the TCP).", "",
              surface_line(product_ref or product), "",
              "| direction | model limit | twin |ΔF| [N] | paper |ΔF| [N] | twin |ΔM| [N·m] | paper |ΔM| [N·m] "
              "| twin/paper |",
              "|---|---|---|---|---|---|---|"]
    for d, v in ours.get("directions", {}).items():
        pv = paper.get("directions", {}).get(d, {})
        key = "F" if d[:1] in "xyz" else "M"          # the test's resistance: |ΔF| for x/y/z, |ΔM| for a/b/c
        tw, pp = v.get(key), pv.get(key)
        dev = f"{100.0 * (tw / pp - 1.0):+.1f} %" if isinstance(tw, (int, float)) and pp else "n/a"
        lines.append(f"| {d} | {_num(pred.get(d))} | {_num(v.get('F'))} | {_num(pv.get('F'))} | {_num(v.get('M'))} | "
                     f"{_num(pv.get('M'))} | {dev} |")
    lines += ["", "## Margins: twin beside the paper (Table tab:operational_load_margin)", "",
              "| operation | twin mean ξ [%] | paper mean ξ [%] |", "|---|---|---|"]
    for op, v in ours.get("margins", {}).items():
        pv = paper.get("margins", {}).get(op, {})
        lines.append(f"| {op} | {_num(v.get('mean'), '.1f')} | {_num(pv.get('mean'), '.1f')} |")
    lines += ["", f"Object mean margin: twin {_num(ours.get('mean'), '.1f')} %, "
              f"paper {_num(paper.get('mean'), '.1f')} %", "", "## Full tables (twin)", "", "```",
              render_report(report), "```", "", "## Plots", ""] + [f"- `{p}`" for p in plots]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


#: exit code of a demo stopped by SIGINT or SIGTERM (the shell's 128 + SIGINT)
STOPPED_EXIT = 130


def _stop_on_signal(signum, _frame):
    # one stop: a second signal must not cut short the stopping of the nodes (which is bounded)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    raise KeyboardInterrupt(signal.Signals(signum).name)


def main(argv=None) -> int:
    """SIGINT and SIGTERM stop the demo the same way: every node is stopped (the fixture keeps
    its vacuum, the recorder closes its bag) and the exit code is STOPPED_EXIT."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _stop_on_signal)
    try:
        return _run(argv)
    except KeyboardInterrupt as exc:
        log(f"stopped by {exc or 'SIGINT'}: every node stopped, the bag closed")
        return STOPPED_EXIT


def _run(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="cell-demo", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--product", default=None,
                        help="a built-in product name or a product folder (default: the scenario's "
                        "product, else screwdriver)")
    parser.add_argument("--quick", action="store_true", help="the short protocol (fewer trials per test)")
    parser.add_argument("--out", type=Path, default=Path("out/demo"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--bags-dir", type=Path, default=ROOT / "bags", help="where the bag is recorded")
    parser.add_argument("--stage-timeout-s", type=float, default=900.0)
    parser.add_argument("--scenario", type=Path, help="a discrepancy scenario YAML (cell_twin.scenario): "
                        "the twin's truth, given to the cell_twin node only")
    parser.add_argument("--layout", type=Path, help="a layout JSON written by `fixture-planner plan`: run it "
                        "instead of planning")
    parser.add_argument("--closed-loop", action="store_true", help="the sequencer re-checks the layout at "
                        "each stage's start with what it measured (closed_loop)")
    parser.add_argument("--auto-repair", action="store_true", help="with --closed-loop: apply a needed "
                        "repair and go on (auto_repair); without: stop the stage and report it")
    args = parser.parse_args(argv)

    from cell_analysis import analyse_bags, render_report
    from cell_analysis.plots import write_plots
    from cell_description.products import load_product

    from .bringup import CellBringup

    t0 = time.monotonic()
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    truth, twin_params, scenario = None, {}, None
    if args.scenario is not None:
        from cell_twin.errors import CellTwinError
        from cell_twin.scenario import check_for_product, load_scenario, truth_table
        try:
            scenario = load_scenario(args.scenario)
        except CellTwinError as exc:
            parser.error(f"--scenario: {exc}")
    if args.product is None:
        args.product = scenario.product if scenario is not None else "screwdriver"
    product = load_product(args.product)
    if scenario is not None:
        try:
            check_for_product(scenario, product)
        except CellTwinError as exc:
            parser.error(f"--scenario: {exc}")
        truth = truth_table(scenario, product)       # for the report; the planner never gets it
        twin_params = {"scenario_file": str(args.scenario.resolve())}
        log(f"scenario {scenario.name!r} for the twin only: {args.scenario}")
    if args.layout is not None:
        layout = json.loads(args.layout.read_text())
        if not all(k in layout for k in ("hands", "stages", "C", "Q", "J")):
            parser.error(f"--layout: {args.layout} lacks the planner's hands, stages, C, Q or J "
                         "(write it with `fixture-planner plan`)")
        (out / "layout.json").write_text(json.dumps(layout, indent=2))
        log(f"layout from {args.layout} (not planned)")
    else:
        layout = plan_layout(args.product, out, args.seed)
    log("layout: " + ", ".join(f"hand {h['id']} {h['model']} at "
                               f"{[round(v, 4) for v in h['position']]}" for h in layout["hands"]))
    log("per-stage quality: " + ", ".join(f"{st['name']} Q={st['quality']:.3f}"
                                          + ("" if st["feasible"] else " INFEASIBLE")
                                          for st in layout["stages"])
        + f"; C={layout['C']:.3f} Q={layout['Q']:.3f} J={layout['J']:.4f}")
    # a plain directory name whatever --product was (a built-in name or a folder path)
    bag_name = time.strftime(f"demo_{product.slug()}_%Y%m%d_%H%M%S")
    from .node_specs import SIM_SEQUENCER_PARAMS
    sequencer = {**SIM_SEQUENCER_PARAMS, "closed_loop": bool(args.closed_loop),
                 "auto_repair": bool(args.closed_loop and args.auto_repair)}
    cell = CellBringup(args.product, out / "cell", out / "layout.json", bag_name,
                       bags_dir=args.bags_dir, quick=args.quick, twin_params=twin_params,
                       sequencer_params=sequencer)
    client = None
    statuses = []
    try:
        log("bringing up the cell (logs in " + str(out / "cell" / "logs") + ")")
        cell.start()
        client = CellClient()
        for sig in (signal.SIGINT, signal.SIGTERM):    # rclpy.init installed its own handlers
            signal.signal(sig, _stop_on_signal)
        client.wait_for(lambda: client.layout is not None, 60, "the planner's /fixture/layout")
        # balloon_hand_io publishes a cleared fault once its CANopen devices are connected
        client.fixture_ready(60.0)
        log("arming the fixture; applying the layout over CAN")
        client.arm_fixture()
        applied = _retry(client.apply_layout, "apply layout", before_retry=client.fixture_ready)
        log(f"modules at {[round(h, 4) for h in applied.heights]} m")
        try:   # without it every stage's weighing is refused (no_baseline); the demo goes on
            log(_retry(client.record_baseline, "empty-fixture baseline"))
        except (RuntimeError, TimeoutError) as exc:
            log(f"no empty-fixture baseline ({exc}): the stages will not be weighed")
        log("the product goes on; gripping")
        gripped = _retry(client.grip_all, "grip", before_retry=client.fixture_ready)
        log(f"holding: {list(gripped.holding)}")
        for stage in range(product.n_stages):  # what `cell-ctl stage N` does, N = 0..S
            dead = cell.dead()
            if dead:
                raise RuntimeError(f"{dead[0].name} died; see {dead[0].log_path}")
            log(f"stage {stage} ({product.stages[stage].name})")
            statuses.append(client.run_stage(product.name, stage, args.stage_timeout_s))
        # the recorder stops spinning at once on its signal: give it the last stage's messages
        # (its final status, its payload estimate) first; at load 17 they were lost without this
        time.sleep(2.0)
        cell.stop("recorder")  # closes the bag
    finally:
        support_log = client.support_log if client else []
        status_log = client.status_log if client else []
        if client is not None:
            client.close()
        cell.stop()
    bag = args.bags_dir.resolve() / bag_name
    log(f"analysing {bag}")
    report = analyse_bags([bag])
    estimates = payload_estimates(bag)
    (out / "margins.json").write_text(report.to_json())
    plots = write_plots(report, out / "plots")
    print(render_report(report))
    path = write_report(out, product.name, layout, statuses, support_log, report, bag, plots,
                        product_ref=args.product, scenario_truth=truth, status_log=status_log,
                        estimates=estimates)
    summary = {"product": product.name, "scenario": truth, "closed_loop": bool(args.closed_loop),
               "auto_repair": bool(args.closed_loop and args.auto_repair), "bag": str(bag),
               "layout": layout, "statuses": status_log, "support_log": support_log, "estimates": estimates,
               "total_s": time.monotonic() - t0}
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=str))
    log(f"report: {path}; plots in {out / 'plots'}; summary {out / 'summary.json'}; "
        f"total {time.monotonic() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
