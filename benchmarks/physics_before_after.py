"""What the physics fixes change on the built-in products: verdicts and the planned layout.

For each product: the default plan (this tree's code, seed 0) gives its archive of evaluated
layouts; every distinct layout of it is evaluated by this tree's evaluator and by the evaluator of
the code before the fixes (``--before``, checked out into a temporary git worktree and run in
its own interpreter, so nothing of it is imported here). Prints how many all-stage-feasible
verdicts change (each way), how many layouts' J moves by more than 1e-9, and whether the layout
with the best J changes.

The fixes: moments about a line of hands carried by the suction discs or named infeasible,
the operation-failure fraction over operations only, one tolerance on every threshold.

Run: tools/isolated .venv/bin/python benchmarks/physics_before_after.py [--products screwdriver shaver]
     [--before REV] [--seed 0]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FIX_SUBJECT = "physics: moments the point forces cannot balance"

# run by the interpreter of the old tree: evaluate the layouts of an npz, write the verdicts
OLD_EVALUATE = """
import sys, time, numpy as np
from fixture_planner_node.resolve import load_evaluator
data = np.load(sys.argv[2])
ev = load_evaluator(sys.argv[1])
t0 = time.perf_counter()
res = ev.evaluate_batch(data["positions"], data["models"])
np.savez(sys.argv[3], feasible=res.feasible, J=res.J, seconds=time.perf_counter() - t0)
"""


def _before_rev() -> str:
    """The commit before the physics fixes (found by their subject, so it survives a rebase)."""
    fix = subprocess.run(["git", "log", "-1", "--format=%H", f"--grep={FIX_SUBJECT}"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout.strip()
    if not fix:
        raise SystemExit(f"physics_before_after: no commit with subject '{FIX_SUBJECT}...'; pass --before")
    return fix + "^"


def _old_verdicts(rev: str, product: str, positions: np.ndarray, models: np.ndarray, tmp: Path) -> dict:
    tree = tmp / "before"
    if not tree.exists():
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(tree), rev], cwd=ROOT, check=True)
    inp, out = tmp / f"{product}_layouts.npz", tmp / f"{product}_before.npz"
    np.savez(inp, positions=positions, models=models)
    paths = ":".join(str(p) for p in sorted((tree / "src").iterdir()) if p.is_dir())
    subprocess.run([sys.executable, "-c", OLD_EVALUATE, product, str(inp), str(out)], check=True,
                   env={"PYTHONPATH": paths, "PATH": "/usr/bin:/bin"})
    return dict(np.load(out))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--products", nargs="+", default=["screwdriver", "shaver"])
    ap.add_argument("--before", help="the revision to compare with (default: the commit before the fixes)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args(argv)
    from fixture_planner_node.resolve import load_evaluator
    from fixture_planner_node.search import plan

    rev = args.before or _before_rev()
    rows = []
    with tempfile.TemporaryDirectory(prefix="physics_before_after_") as td:
        tmp = Path(td)
        try:
            for product in args.products:
                ev = load_evaluator(product)
                t0 = time.monotonic()
                print(f"{product}: default plan, seed {args.seed} ...", flush=True)
                result = plan(ev, seed=args.seed)
                archive = result.archive
                u = archive.unique_rows()
                positions = archive.space.positions(archive.idx[u])
                models = archive.models[u]
                t1 = time.perf_counter()
                new = ev.evaluate_batch(positions, models)
                new_s = time.perf_counter() - t1
                old = _old_verdicts(rev, product, positions, models, tmp)
                new_ok, old_ok = new.all_feasible, old["feasible"].all(axis=1)
                best_new = int(np.argmax(np.where(new_ok, new.J, -np.inf)))
                best_old = int(np.argmax(np.where(old_ok, old["J"], -np.inf)))
                planned = result.layout["hands"] if result.layout else None
                row = dict(product=product, layouts=int(len(u)), feasible_before=int(old_ok.sum()),
                           feasible_after=int(new_ok.sum()), lost=int((old_ok & ~new_ok).sum()),
                           gained=int((~old_ok & new_ok).sum()),
                           stage_verdicts_changed=int((old["feasible"] != new.feasible).sum()),
                           J_moved=int((np.abs(old["J"] - new.J) > 1e-9).sum()),
                           best_layout_same=best_new == best_old,
                           best_J_before=float(old["J"][best_old]), best_J_after=float(new.J[best_new]),
                           planned_J=float(result.layout["J"]) if planned else None,
                           evaluate_s_before=float(old["seconds"]), evaluate_s_after=new_s,
                           wall_s=time.monotonic() - t0)
                rows.append(row)
                print(f"  {row['layouts']} distinct layouts; all-stage feasible {row['feasible_before']} before, "
                      f"{row['feasible_after']} after ({row['lost']} lost, {row['gained']} gained); stage verdicts "
                      f"changed {row['stage_verdicts_changed']}; J moved on {row['J_moved']}; best layout "
                      f"{'unchanged' if row['best_layout_same'] else 'CHANGED'} (J {row['best_J_before']:.5f} -> "
                      f"{row['best_J_after']:.5f}); planned J {row['planned_J']}; evaluating them took "
                      f"{row['evaluate_s_before']:.2f} s before, {new_s:.2f} s after; {row['wall_s']:.0f} s",
                      flush=True)
        finally:
            if (tmp / "before").exists():
                subprocess.run(["git", "worktree", "remove", "--force", str(tmp / "before")], cwd=ROOT, check=False)
    if args.json:
        Path(args.json).write_text(json.dumps(dict(before=rev, rows=rows), indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
