#!/usr/bin/env python3
"""Throughput of ``fixture-planner plan-batch`` (plans per minute) on a local Ray for 1 and 2 workers.

The catalogue is 8 generated variants of one product: stage masses x0.9 / x1.1, each with four CoG
offsets (none, +4 mm x, +4 mm y, -4 mm x and y). Every plan gets the same fixed evaluation budget
(``--method evolve``, the default: 40,000 evaluations; ``--method paper``: a reduced DDPM of 2
rounds, then 50 seeds and 40 BO iterations), so each one does the same work and the figure shows
how well Ray spreads the plans. A wall-time budget would give 60 / T plans per
minute per worker by construction. Ray is started afresh for each worker count; the plans-per-minute
figure leaves Ray's start out, the wall time includes it. Each task's CPU time beside its wall time
shows how much of a core it got: on a shared machine, that decides what a second worker buys. Run it under tools/isolated (network rule):

    tools/isolated .venv/bin/python benchmarks/plan_batch_throughput.py [--workers 1 2] [--product screwdriver]
        [--method evolve|paper] [--json out.json]
"""
import argparse
import json
import os
import tempfile
import time

#: the per-plan budget of each method (the same for every plan): method evolve, a third of its
#: default evaluations; method paper, a reduced DDPM initialisation and a short BO
EVOLVE_EVALUATIONS = 40_000
SEARCH = {"ddpm": {"rounds": 2, "random_samples": 500, "samples_per_round": 200, "train_top": 200,
                   "train_steps_first": 300, "train_steps_refine": 100, "diffusion_steps": 50},
          "evolve": {"evaluations": EVOLVE_EVALUATIONS}}
SEEDS, ITERATIONS = 50, 40
MASS_SCALES = [0.9, 1.1]
COG_OFFSETS_M = [[0.0, 0.0, 0.0], [0.004, 0.0, 0.0], [0.0, 0.004, 0.0], [-0.004, -0.004, 0.0]]


def load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--product", default="screwdriver")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--method", choices=("evolve", "paper"), default="evolve")
    ap.add_argument("--json", default=None, help="also write the figures as JSON")
    args = ap.parse_args()

    from fixture_planner_node.batch import catalogue_from_dict, run_batch

    cat = catalogue_from_dict({"defaults": {"seed": args.seed, "method": args.method, "init": "ddpm", "seeds": SEEDS,
                                            "iterations": ITERATIONS, "search": SEARCH},
                               "entries": [{"product": args.product,
                                            "sweep": {"mass_scale": MASS_SCALES, "cog_offset_m": COG_OFFSETS_M}}]},
                              os.path.join(os.getcwd(), "generated.yaml"))
    n = len(cat.jobs)
    budget = (f"{EVOLVE_EVALUATIONS} evaluations" if args.method == "evolve" else
              f"DDPM {SEARCH['ddpm']['rounds']} rounds, {SEEDS} seeds, {ITERATIONS} BO iterations")
    print(f"cpus: {os.cpu_count()}, {n} plans ({args.product}, {len(MASS_SCALES)} mass scales x "
          f"{len(COG_OFFSETS_M)} CoG offsets), method {args.method}, budget: {budget}")
    rows = []
    for w in args.workers:
        before = load()
        with tempfile.TemporaryDirectory() as out:
            res = run_batch(cat.jobs, out, workers=w)
        plan_s = res.wall_s - res.ray_start_s
        task_s = [r["time_s"] for r in res.rows]
        cpu_s = [r["cpu_s"] for r in res.rows]
        row = {"workers": w, "plans": n, "feasible": res.counts["feasible"], "failed": res.counts["failed"],
               "wall_s": round(res.wall_s, 1), "ray_start_s": round(res.ray_start_s, 1), "plan_s": round(plan_s, 1),
               "plans_per_min": round(60.0 * n / plan_s, 2), "plans_per_min_with_start": round(60.0 * n / res.wall_s, 2),
               "mean_task_s": round(sum(task_s) / n, 1), "mean_task_cpu_s": round(sum(cpu_s) / n, 1),
               "load_before": before, "load_after": load()}
        rows.append(row)
        print(f"workers {w}: {row['plans_per_min']:.2f} plans/min ({row['plans_per_min_with_start']:.2f} with Ray's "
              f"start); wall {row['wall_s']} s (Ray start {row['ray_start_s']} s), mean task {row['mean_task_s']} s "
              f"({row['mean_task_cpu_s']} s CPU); "
              f"{row['feasible']}/{n} feasible, {row['failed']} failed; load average {before} -> {row['load_after']}")
        time.sleep(1.0)
    if len(rows) > 1:
        print(f"speed-up {rows[-1]['workers']} vs {rows[0]['workers']} workers: "
              f"{rows[-1]['plans_per_min'] / rows[0]['plans_per_min']:.2f}x")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
