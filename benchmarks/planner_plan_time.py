#!/usr/bin/env python3
"""Wall and CPU time of a default plan per product, as ``fixture-planner plan`` runs it.

``--method default`` (the configured search.method: evolve, its default evaluation budget) or
``--method paper`` (DDPM R0..R5 + 500 seeds + 1000 BO iterations + verification, torch threads from
search.torch_threads = 1). CPU time is this process's (on a shared machine wall time is load).

Target: a default plan under 60 s on 2 cores.

Usage:
    .venv/bin/python benchmarks/planner_plan_time.py [--products screwdriver shaver] [--seed 0]
        [--method default|evolve|paper] [--init ddpm] [--blas-threads N] [--config planner.yaml]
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
    ap.add_argument("--method", default="default", choices=("default", "evolve", "paper"))
    ap.add_argument("--init", default="ddpm", choices=("ddpm", "random"), help="method paper's initialisation")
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
        t0, c0 = time.perf_counter(), time.process_time()
        res = plan(ev, seed=args.seed, method=args.method, init=args.init)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        t = res.timings_s
        st = res.statistics
        row = {"product": prod, "method": res.method, "wall_s": wall, "cpu_s": cpu, "prepare_s": t_prep,
               "timings_s": t, "J": res.layout["J"], "success": res.success, "evaluations": res.n_evaluations,
               "unique_all_feasible_archive": st["unique_all_feasible_archive"], "load_after": os.getloadavg()[0]}
        rows.append(row)
        if res.method == "paper":
            phases = f"{args.init} {t['init']:.1f} s, BO {t['bo']:.1f} s, verify {t['verify']:.2f} s"
        else:
            phases = f"search {t['search']:.1f} s, verify {t['verify']:.2f} s"
        print(f"{prod:12s} {res.method} plan {wall:6.1f} s wall, {cpu:6.1f} s CPU (surface model {t_prep:.1f} s, "
              f"{phases})  J* = {res.layout['J']:.5f}  {st['unique_all_feasible_archive']} distinct all-stage-feasible "
              f"layouts; evaluations {res.n_evaluations}  {'OK' if wall < 60 else 'OVER 60 s'}", flush=True)
    print(f"load average at the end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
