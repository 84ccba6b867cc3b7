#!/usr/bin/env python3
"""Time of ``fixture-planner repair`` on measured cases of both built-in products.

Each case runs the CLI as its own process (start-up, product, search, JSON written: what a caller
waits for) on the packaged example layout (``src/fixture_planner_node/examples/``), and prints the
wall time, the exit code, the decision (unchanged / repaired: which hands, cost / no repair) and
the candidates evaluated. Cases per product: no discrepancy, mass +40 %, a CoG shift that breaks a
later stage, a weak hand, and a CoG no change within the costs holds (the whole candidate budget:
the worst case). Target: every case under 30 s on 2 cores.

Usage:
    .venv/bin/python benchmarks/repair_time.py [--products screwdriver shaver] [--json out.json]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "src" / "fixture_planner_node" / "examples"

#: (name, stage, dx [m], dy [m], mass ratio, weak hands)
CASES = {
    "screwdriver": [("none", 1, 0.0, 0.0, 1.0, []), ("mass +40 %", 1, 0.0, 0.0, 1.4, []),
                    ("CoG +30/-30 mm at stage 2", 2, 0.03, -0.03, 1.0, []),
                    ("weak hand 3", 1, 0.0, 0.0, 1.0, [3]),
                    ("CoG +35/-40 mm (beyond repair)", 2, 0.035, -0.04, 1.0, [])],
    "shaver": [("none", 1, 0.0, 0.0, 1.0, []), ("mass +40 %", 1, 0.0, 0.0, 1.4, []),
               ("CoG -12 mm y at stage 2", 2, 0.0, -0.012, 1.0, []),
               ("weak hand 2, CoG -10 mm y", 2, 0.0, -0.010, 1.0, [2]),
               ("CoG -29 mm y (beyond repair)", 2, 0.0, -0.029, 1.0, [])],
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--products", nargs="+", default=["screwdriver", "shaver"])
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    from fixture_planner_node.products import load_product

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for prod in args.products:
            product = load_product(prod)
            for name, s, dx, dy, ratio, weak in CASES[prod]:
                st = product.stages[s]
                m = Path(tmp) / "M.json"
                m.write_text(json.dumps({"stages": {str(s): {"mass_kg": st.mass * ratio,
                                                             "cog_m": [st.cog[0] + dx, st.cog[1] + dy, st.cog[2]]}},
                                         "weak_hands": weak}))
                out = Path(tmp) / "R.json"
                cmd = [sys.executable, "-m", "fixture_planner_node.cli", "repair", "--product", prod, "--layout",
                       str(EXAMPLES / f"{prod}_layout.json"), "--from-stage", str(s), "--measured", str(m),
                       "--out", str(out)]
                t0 = time.monotonic()
                proc = subprocess.run(cmd, capture_output=True, text=True)
                wall = time.monotonic() - t0
                d = json.loads(out.read_text()) if out.exists() else {}
                rep = d.get("repair", {})
                if proc.returncode not in (0, 3):
                    print(proc.stderr, file=sys.stderr)
                decision = ("no repair needed" if rep and not rep.get("repaired") and rep.get("feasible")
                            else "no feasible repair" if rep and not rep.get("feasible") else
                            f"moved {d.get('moved_hands')} models {d.get('changed_models')} "
                            f"retracted {d.get('retracted_hands')} cost {d.get('cost')}")
                row = {"product": prod, "case": name, "from_stage": s, "exit": proc.returncode,
                       "wall_s": round(wall, 2), "search_s": rep.get("time_s"),
                       "candidates": rep.get("candidates_evaluated"), "decision": decision}
                rows.append(row)
                print(f"{prod:12s} {name:30s} S={s} exit {proc.returncode}  wall {wall:6.2f} s  (repair "
                      f"{rep.get('time_s', float('nan')):6.2f} s, {rep.get('candidates_evaluated', 0):6d} "
                      f"candidates)  {decision}", flush=True)
    print(f"max wall {max(r['wall_s'] for r in rows):.2f} s over {len(rows)} cases; load {os.getloadavg()}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
