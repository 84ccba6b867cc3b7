"""Closed-loop campaign (#17): discrepancy scenarios run open loop and closed loop on the quick
protocol of the simulated cell, and what each run showed.

    tools/isolated .venv/bin/python benchmarks/closed_loop.py [--products screwdriver,shaver]
        [--scenarios cog_x+5,mass+40,...] [--modes open,closed] [--out out/closed_loop]
        [--timeout-s 900] [--list]

Per built-in product, 12 scenarios (``SCENARIOS``): CoG offsets of 5 to 25 mm in different
directions at every stage, every stage's mass +40 % and -40 %, one hand at 10 % of its suction,
a component 40 % heavier than stated, and two combinations. ``HARD`` adds harder ones, run by
name: 2.5 times the mass with 25 mm, the weak hand with 25 mm, two weak hands, hand 3 at 5 %, and
+40 % mass with a 30-40 mm CoG shift from stage 1 on (``LATE``: stage 0 as its file). The shaver
stands on three hands along one line and is put on them before the first vacuum: its CoG offsets
across that line (y) start at stage 1 (``ACROSS_THE_LINE_FROM_STAGE_1``), the x part at stage 0.
Each is a scenario file (cell_twin.scenario: the twin's truth only) written under OUT/scenarios/. One layout per product
is planned once with the quick budget (OUT/layouts/, reused when present) so open and closed loop
run the same layout. Each run is ``python -m cell_bringup.demo --quick --layout L --scenario S``
(closed: ``--closed-loop --auto-repair``), its summary.json read back.

Per run it reports: the identification error (largest |mass error| and CoG x, y error over the
stages, identified against the twin's truth), whether a repair was made, the hands moved, re-modelled and retracted, the
repair time (the seven-step hand-over), the twin's support losses outside the directional tests
(a loss whose time falls outside every directional trial's active interval, 2 s after it
included), and the failed trials. The markdown table goes to OUT/closed_loop.md (and stdout),
the rows to OUT/closed_loop.json. A run of fewer scenarios or products than the full set is
labelled partial.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Optional

import yaml

ROOT = Path(__file__).resolve().parents[1]
PRODUCTS = ("screwdriver", "shaver")
#: hand id of the weak-hand scenario (every layout has hands 1, 2, 3)
WEAK_HAND = 2


def _cog(dx_mm: float, dy_mm: float) -> dict:
    return {"cog_offset_m": [dx_mm / 1000.0, dy_mm / 1000.0, 0.0]}


#: name -> (what it is, per-stage override, component overrides, hands)
SCENARIOS = {
    "cog_x+5": ("CoG 5 mm +x", _cog(5, 0), None, None),
    "cog_y-10": ("CoG 10 mm -y", _cog(0, -10), None, None),
    "cog_xy+15": ("CoG 15 mm towards +x+y", _cog(10.6, 10.6), None, None),
    "cog_x-20": ("CoG 20 mm -x", _cog(-20, 0), None, None),
    "cog_y+25": ("CoG 25 mm +y", _cog(0, 25), None, None),
    "cog_xy-25": ("CoG 25 mm towards -x-y", _cog(-17.7, -17.7), None, None),
    "cog_x+25_y-10": ("CoG 27 mm (+25 x, -10 y)", _cog(25, -10), None, None),
    "mass+40": ("every stage +40 % mass", {"mass_scale": 1.4}, None, None),
    "mass-40": ("every stage -40 % mass", {"mass_scale": 0.6}, None, None),
    "mass+40_cog_y-15": ("+40 % mass and CoG 15 mm -y", {"mass_scale": 1.4, **_cog(0, -15)}, None, None),
    "component+40": ("the second removed component +40 %", None, {"index": 1, "mass_scale": 1.4}, None),
    "weak_hand": (f"hand {WEAK_HAND} at 10 % of its suction", None, None,
                  {WEAK_HAND: {"force_factor": 0.1, "torque_factor": 0.1}}),
}
#: harder than the issue's ranges, for when the open loop never fails (run them by name)
HARD = {
    "hard_mass+150_cog_x+25": ("every stage 2.5 x its mass, CoG 25 mm +x", {"mass_scale": 2.5, **_cog(25, 0)},
                               None, None),
    "hard_weak_hand_cog_y+25": (f"hand {WEAK_HAND} at 10 % of its suction and CoG 25 mm +y", _cog(0, 25), None,
                                {WEAK_HAND: {"force_factor": 0.1, "torque_factor": 0.1}}),
    "hard_two_weak_hands": ("hands 2 and 3 at 10 % of their suction", None, None,
                            {2: {"force_factor": 0.1, "torque_factor": 0.1},
                             3: {"force_factor": 0.1, "torque_factor": 0.1}}),
    "hard_weak_hand_3_5pct": ("hand 3 at 5 % of its suction", None, None,
                              {3: {"force_factor": 0.05, "torque_factor": 0.05}}),
    "hard_late_cog_x-40_mass+40": ("from stage 1 on: +40 % mass and CoG 40 mm -x (stage 0 as its file)",
                                   {"mass_scale": 1.4, **_cog(-40, 0)}, None, None),
    "hard_late_cog_y-30_mass+40": ("from stage 1 on: +40 % mass and CoG 30 mm -y (stage 0 as its file)",
                                   {"mass_scale": 1.4, **_cog(0, -30)}, None, None),
}
#: scenarios whose stage override starts at stage 1 (stage 0 is what its file says)
LATE = {n for n in HARD if n.startswith("hard_late_")}
#: products placed on hands that stand on one line (the shaver's three SGB20 along x, y within
#: 2 mm): the twin puts stage 0 on the pads before the first vacuum, and a CoG off that line tips
#: it there, before anything can weigh it (cog_y-10 did). Their CoG offsets across the line (y)
#: start at stage 1, which is placed with the vacuum on; along the line (x) they start at stage 0.
ACROSS_THE_LINE_FROM_STAGE_1 = {"shaver"}


def scenario_file(product, name: str, folder: Path) -> Path:
    """Write scenario ``name`` for the loaded ``product`` (cell_description Product) under ``folder``."""
    from cell_description.vocabulary import COMPONENT_REMOVAL

    what, stage_ov, comp_ov, hands = {**SCENARIOS, **HARD}[name]
    data = {"format_version": 1, "name": f"{product.name}_{name}", "product": product.name, "description": what}
    if stage_ov:
        first = 1 if name in LATE else 0
        data["stages"] = {i: dict(stage_ov) for i in range(first, product.n_stages)}
        cog = stage_ov.get("cog_offset_m")
        if first == 0 and cog and cog[1] and product.name in ACROSS_THE_LINE_FROM_STAGE_1:
            data["stages"][0]["cog_offset_m"] = [cog[0], 0.0, cog[2]]
            data["description"] = f"{what} (the y part from stage 1 on: placed on hands along one line)"
        if "mass_scale" in stage_ov and stage_ov["mass_scale"] < 1:
            # a lighter stage must stay heavier than the component its removal takes away
            for i in range(product.n_stages - 1):
                removes = any(op.kind == COMPONENT_REMOVAL for op in product.stages[i].operations)
                comp = product.stages[i].mass - product.stages[i + 1].mass
                if i in data["stages"] and removes and product.stages[i].mass * stage_ov["mass_scale"] <= comp * 1.05:
                    data["stages"][i]["mass_scale"] = round(comp * 1.2 / product.stages[i].mass, 3)
    if comp_ov:
        removals = [op for st in product.stages for op in st.operations if op.kind == COMPONENT_REMOVAL]
        op = removals[min(comp_ov["index"], len(removals) - 1)]
        data["components"] = {op.component or op.name: {"mass_scale": comp_ov["mass_scale"]}}
    if hands:
        data["hands"] = hands
    path = folder / f"{product.slug()}_{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def plan_layout(product: str, folder: Path) -> Path:
    path = folder / f"{product}_layout.json"
    if not path.exists():
        folder.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, "-m", "fixture_planner_node.cli", "plan", "--product", product, "--out",
                        str(path), "--method", "paper", "--seeds", "100", "--iterations", "100", "--seed", "0"],
                       check=True, timeout=1800)  # the layouts the campaign in BENCHMARKS.md ran on
    return path


def directional_windows(bag: Path) -> list:
    """(start, end) [s, wall clock] of every directional trial's active interval in ``bag``."""
    from cell_analysis.bag_reader import read_bag

    data = read_bag(bag)
    open_, out = {}, []
    for m in data.markers:
        if m.kind != "directional":
            continue
        key = (m.name, m.trial, m.stage)
        if m.active:
            open_[key] = m.stamp_ns / 1e9
        elif key in open_:
            out.append((open_.pop(key), m.stamp_ns / 1e9))
    return out


def metrics(summary: dict) -> dict:
    """One run's figures from the demo's summary.json (see the module docstring)."""
    truth = {r["stage"]: r for r in (summary.get("scenario") or {}).get("stages", [])}
    mass_err, cog_err, refused = [], [], 0
    for e in summary.get("estimates", []):
        t = truth.get(e["stage"])
        if not e["accepted"]:
            refused += 1
            continue
        if t is not None:
            mass_err.append(100.0 * (e["mass_kg"] / t["mass_kg"] - 1.0))
            cog_err.append(1000.0 * math.hypot(e["cog_m"][0] - t["cog_m"][0], e["cog_m"][1] - t["cog_m"][1]))
    # the sequencer's decision "stage S: repaired (...)"; a stop quotes the planner's reason, which
    # may say "repaired (...)" of a repair that could not be applied
    repairs = [s["message"] for s in summary["statuses"] if re.match(r"stage \d+: repaired \(", s["message"])]
    stops = [s["message"] for s in summary["statuses"] if ": stopped: " in s["message"]]
    moved = sorted({int(h) for msg in repairs for grp in re.findall(r"hands \[([\d, ]*)\] move", msg)
                    for h in grp.split(",") if h.strip()})
    models = sorted({int(h) for msg in repairs for grp in re.findall(r"hands \[([\d, ]*)\] change model", msg)
                     for h in grp.split(",") if h.strip()})
    # the planner's reason names the change set: "repaired (retract 2, move 1; cost 3)"
    retracted = sorted({int(h) for msg in repairs for grp in re.findall(r"repaired \(retract ([\d+]+)", msg)
                        for h in grp.split("+") if h})
    times = [float(x) for msg in repairs for x in re.findall(r"repair applied in ([\d.]+) s", msg)]
    # why each stop: the change the planner asked for and where its hand-over failed, or no repair
    why_stopped = []
    for msg in stops:
        change = re.search(r"repaired \(([^;]*); cost", msg)
        failed = re.search(r"repair failed at (\w+): (.*)", msg)
        if failed:
            code = re.search(r"bus_error|heartbeat_lost|client_lost|vacuum_lost|not holding|[a-z_]+_timeout",
                             failed.group(2))
            failed = (failed.group(1), code.group(0) if code else failed.group(2)[:30])
        text = ("no feasible repair" if "no feasible repair" in msg else
                "auto_repair off" if "auto_repair is off" in msg else
                "faults remain" if "fixture faults remain" in msg else "")
        if change:
            text = (text + " " if text else "") + change.group(1)
        if failed:
            text += f", failed at {failed[0]} ({failed[1]})"
        why_stopped.append(f"stage {msg.split(':')[0].split()[-1]}: {text or msg[:60]}")
    try:
        windows = directional_windows(Path(summary["bag"]))
    except Exception:  # noqa: BLE001 - no markers: every loss counts as outside
        windows = []
    # a hand-over (a repair's seven steps, ending with its status) is not a loss either: the arm
    # holds the product while the pads move under it
    for st in summary["statuses"]:
        done = re.search(r"repair (?:applied in|failed at \w+: .*\() ?([\d.]+) s", st["message"])
        if re.match(r"stage \d+: (repaired|stopped)", st["message"]) and "wall_time_s" in st:
            spent = sum(float(x) for x in re.findall(r"\b[a-z_]+ ([\d.]+) s[,)]", st["message"].rsplit("(", 1)[-1]))
            if done or spent:
                windows.append((st["wall_time_s"] - max(spent, float(done.group(1)) if done else 0.0) - 1.0,
                                st["wall_time_s"] - 2.0))
    losses = [e for e in summary.get("support_log", []) if e.get("lost")]
    outside = [e for e in losses if not any(a - 0.2 <= e.get("wall_time_s", -1) <= b + 2.0 for a, b in windows)]
    finals = {}
    for s in summary["statuses"]:
        if s["state"] in ("done", "failed"):
            finals[s["stage"]] = s
    # failed operations whose cause is the product's hold (a seal lost outside the directional
    # tests), apart from the cell's own timing faults on a busy machine (ft_timeout, bus_error ...)
    from cell_description.vocabulary import DIRECTIONAL_TESTS
    directional = {t.name for t in DIRECTIONAL_TESTS}
    seal = [s for s in summary["statuses"]
            if re.match(r"(\S+) #\d+: failed: .*vacuum_lost", s["message"])
            and s["message"].split(" #")[0] not in directional]
    return {"failed_seal": len(seal), "failed_seal_stages": sorted({s["stage"] for s in seal}), "mass_err_pct": max(mass_err, key=abs) if mass_err else None,
            "cog_err_mm": max(cog_err) if cog_err else None, "refused": refused,
            "repaired": bool(repairs), "stopped": len(stops), "hands_moved": moved, "models_changed": models,
            "retracted": retracted, "why_stopped": why_stopped,
            "repair_s": sum(times) if times else None, "losses_outside": len(outside),
            "losses_outside_stages": sorted({e["stage"] for e in outside}),
            "failed_trials": sum(s["failed"] for s in finals.values()),
            "stages_failed": sorted(k for k, s in finals.items() if s["state"] != "done"),
            "total_s": summary.get("total_s")}


def _loadavg() -> float:
    """The 1-minute load average now (the machine's, as uptime prints it)."""
    return float(Path("/proc/loadavg").read_text().split()[0])


def _load_from_log(summary: dict, log: Path) -> Optional[float]:
    """The 1-minute load of ``log`` (lines ``HH:MM:SS l1 l5 l15``, UTC, one a minute) nearest the
    run's first status, for runs recorded before the rows carried their load."""
    import datetime

    times = [s.get("wall_time_s") for s in summary.get("statuses", []) if s.get("wall_time_s")]
    if not times:
        return None
    t = datetime.datetime.fromtimestamp(min(times), datetime.timezone.utc)
    best = None
    for line in log.read_text().splitlines():
        parts = line.split()
        if len(parts) < 2:
            continue
        h, m, sec = (int(x) for x in parts[0].split(":"))
        d = abs((t.hour * 3600 + t.minute * 60 + t.second) - (h * 3600 + m * 60 + sec))
        if d <= 90 and (best is None or d < best[0]):
            best = (d, float(parts[1]))
    return None if best is None else best[1]


def run_one(product: str, layout: Path, scen: Path, mode: str, out: Path, timeout_s: float) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "cell_bringup.demo", "--quick", "--product", product, "--layout", str(layout),
           "--scenario", str(scen), "--out", str(out), "--bags-dir", str(out / "bags")]
    if mode == "closed":
        cmd += ["--closed-loop", "--auto-repair"]
    t0 = time.monotonic()
    load0 = _loadavg()
    with open(out / "demo.log", "w") as log:
        proc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, timeout=timeout_s)
    row = {"product": product, "scenario": scen.stem, "mode": mode, "rc": proc.returncode,
           "wall_s": time.monotonic() - t0, "load_start": load0, "load_end": _loadavg()}
    summary = out / "summary.json"
    if proc.returncode == 0 and summary.exists():
        row.update(metrics(json.loads(summary.read_text())))
    return row


def _fmt(v, spec=".1f"):
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return format(v, spec)
    return str(v)


def _hands(r: dict) -> str:
    parts = [f"moved {r['hands_moved']}"] if r.get("hands_moved") else []
    parts += [f"model {r['models_changed']}"] if r.get("models_changed") else []
    parts += [f"retracted {r['retracted']}"] if r.get("retracted") else []
    parts += [f"stopped ({'; '.join(r['why_stopped'])})"] if r.get("why_stopped") else []
    return ", ".join(parts) or "-"


def _seal(r: dict) -> str:
    n = r.get("failed_seal", 0)
    return f"{n}: stages {r['failed_seal_stages']}" if n and r.get("failed_seal_stages") else str(n)


def table(rows: list, partial: bool, load: str) -> str:
    lines = [("Partial campaign: " if partial else "Campaign: ") + f"{len(rows)} runs; load at start: {load}", "",
             "| product | scenario | loop | mass err | CoG err [mm] | repair | hands moved | repair [s] | "
             "losses outside directional | failed trials (seal lost) | stages failed | run [s] | load |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r.get("rc") != 0:
            lines.append(f"| {r['product']} | {r['scenario']} | {r['mode']} | run failed (exit {r['rc']}) "
                         f"| | | | | | | | | {_fmt(r.get('load_start'))} |")
            continue
        me = "n/a" if r["mass_err_pct"] is None else f"{r['mass_err_pct']:+.1f} %"
        lines.append(f"| {r['product']} | {r['scenario']} | {r['mode']} | {me} | {_fmt(r['cog_err_mm'])} | "
                     f"{'yes' if r['repaired'] else ('stopped' if r['stopped'] else 'no')} | "
                     f"{_hands(r)} | {_fmt(r['repair_s'])} | {r['losses_outside']}"
                     f"{' (stages ' + str(r['losses_outside_stages']) + ')' if r['losses_outside'] else ''} | "
                     f"{r['failed_trials']} ({_seal(r)}) | {r['stages_failed'] or '-'} | {_fmt(r['wall_s'], '.0f')} | {_fmt(r.get('load_start'))} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--products", default=",".join(PRODUCTS))
    parser.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma-separated names (--list)")
    parser.add_argument("--modes", default="open,closed")
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "closed_loop")
    parser.add_argument("--timeout-s", type=float, default=900.0)
    parser.add_argument("--list", action="store_true", help="print the scenarios and exit")
    parser.add_argument("--tabulate", nargs="+", type=Path, metavar="OUT",
                        help="no runs: the table again from these campaigns' closed_loop.json and run summaries")
    parser.add_argument("--load-log", type=Path, default=None, metavar="FILE",
                        help="with --tabulate: the load of runs whose rows lack it, from FILE (lines "
                             "'HH:MM:SS l1 l5 l15' UTC: date -u +%%T and /proc/loadavg once a minute)")
    parser.add_argument("--exclude", default="", metavar="RUN,...",
                        help="with --tabulate: leave out these runs (PRODUCT_SCENARIO_MODE, as under OUT/runs/, or "
                             "OUTNAME/PRODUCT_SCENARIO_MODE for one campaign's: runs superseded by a later one)")
    args = parser.parse_args(argv)
    if args.tabulate:
        rows, load = [], []
        excluded = {x for x in args.exclude.split(",") if x}
        for out in args.tabulate:
            for row in json.loads((out / "closed_loop.json").read_text()):
                run = f"{row['product']}_{row['scenario'].split('_', 1)[1]}_{row['mode']}"
                if run in excluded or f"{out.name}/{run}" in excluded:
                    continue
                summary = out / "runs" / run / "summary.json"
                if row.get("rc") == 0 and summary.exists():
                    data = json.loads(summary.read_text())
                    row.update(metrics(data))
                    if row.get("load_start") is None and args.load_log is not None:
                        row["load_start"] = _load_from_log(data, args.load_log)
                rows.append(row)
            first = (out / "closed_loop.md").read_text().splitlines()[0]
            load.append(first.split("load at start: ", 1)[-1])
        print(table(rows, True, "; ".join(load)))
        return 0
    if args.list:
        for name, (what, *_rest) in {**SCENARIOS, **HARD}.items():
            print(f"{name:24s} {what}{'  (harder than the issue asks)' if name in HARD else ''}")
        return 0
    from cell_description.products import load_product

    products = [p for p in args.products.split(",") if p]
    names = [n for n in args.scenarios.split(",") if n]
    modes = [m for m in args.modes.split(",") if m]
    bad = [n for n in names if n not in SCENARIOS and n not in HARD] + [m for m in modes if m not in ("open", "closed")]
    if bad:
        parser.error(f"unknown scenarios or modes: {bad} (scenarios: {list(SCENARIOS)}; modes: open, closed)")
    partial = set(products) != set(PRODUCTS) or not set(SCENARIOS) <= set(names) or set(modes) != {"open", "closed"}
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    (args.out / "scenarios").mkdir(parents=True, exist_ok=True)
    rows = []
    for product in products:
        prod = load_product(product)
        layout = plan_layout(product, args.out / "layouts")
        for name in names:
            scen = scenario_file(prod, name, args.out / "scenarios")
            for mode in modes:
                print(f"[closed_loop] {product} {name} {mode} ...", flush=True)
                row = run_one(product, layout, scen, mode, args.out / "runs" / f"{product}_{name}_{mode}",
                              args.timeout_s)
                rows.append(row)
                print(json.dumps(row), flush=True)
                (args.out / "closed_loop.json").write_text(json.dumps(rows, indent=1))
                (args.out / "closed_loop.md").write_text(table(rows, partial, load))
    text = table(rows, partial, load)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
