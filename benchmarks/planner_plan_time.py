#!/usr/bin/env python3
"""Wall time of a default plan (DDPM R0..R5 + 500 seeds + 1000 BO iterations + verification) per
product, as ``fixture-planner plan`` runs it (torch threads from search.torch_threads = 1).

Target: under 3 minutes per product on the 2-core development machine.

Usage:
    .venv/bin/python benchmarks/planner_plan_time.py [--products screwdriver shaver] [--seed 0]
        [--init ddpm] [--blas-threads N] [--config planner.yaml]
"""
import os
import sys

if "--blas-threads" in sys.argv:
    _n = sys.argv[sys.argv.index("--blas-threads") + 1]
    for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[_v] = _n

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--products", nargs="+", default=["screwdriver", "shaver"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--init", default="ddpm", choices=("ddpm", "random"))
    ap.add_argument("--blas-threads", default=None, help="BLAS threads (default: the library default)")
    ap.add_argument("--json", default=None, help="also write the figures as JSON")
    ap.add_argument("--config", default=None, help="planner configuration YAML (default: the packaged one)")
    args = ap.parse_args()

    from fixture_planner_node.resolve import load_evaluator
    from fixture_planner_node.search import plan

    print(f"cpus: {os.cpu_count()}, load average: {', '.join(f'{x:.2f}' for x in os.getloadavg())}, "
          f"BLAS threads: {args.blas_threads or 'default'}")
    rows = []
    for prod in args.products:
        t0 = time.perf_counter()
        ev = load_evaluator(prod, args.config)
        t_prep = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = plan(ev, seed=args.seed, init=args.init)
        wall = time.perf_counter() - t0
        t = res.timings_s
        st = res.statistics
        row = {"product": prod, "wall_s": wall, "prepare_s": t_prep, "init_s": t["init"], "bo_s": t["bo"],
               "verify_s": t["verify"], "J": res.layout["J"], "success": res.success,
               "evaluations": st["n_evaluations"], "unique_all_feasible_bo": st["unique_all_feasible"],
               "r44_percent": st["r44_percent"], "load_after": os.getloadavg()[0]}
        rows.append(row)
        print(f"{prod:12s} plan {wall:6.1f} s (surface model {t_prep:.1f} s, {args.init} {t['init']:.1f} s, "
              f"BO {t['bo']:.1f} s, verify {t['verify']:.2f} s)  J* = {res.layout['J']:.4f}  "
              f"BO: r4/4 {st['r44_percent']:.1f} %, {st['unique_all_feasible']} unique all-stage feasible; "
              f"evaluations {st['n_evaluations']}  {'OK' if wall < 180 else 'OVER 3 min'}", flush=True)
    print(f"load average at the end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
