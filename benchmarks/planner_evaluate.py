#!/usr/bin/env python3
"""Benchmark of the planner's vectorised cross-stage evaluator (fixture_planner_node).

Prints, for each built-in product, candidate-stage evaluations per second of
``Evaluator.evaluate_batch`` on one core (BLAS/OpenMP threads pinned to 1), the one-off
preparation time of the stage surface model, the time of one detailed ``evaluate_layout``, and
the fraction of random stage-0-domain layouts that are feasible at every stage.

Usage:
    .venv/bin/python benchmarks/planner_evaluate.py [--n 20000] [--repeats 5] [--products screwdriver shaver]
"""
import os

for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from fixture_planner_node.resolve import load_evaluator  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000, help="candidates per batch")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--products", nargs="+", default=["screwdriver", "shaver"])
    args = ap.parse_args()
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        pinned = "pinned to one core"
    except (AttributeError, OSError):
        pinned = "not pinned"
    print(f"# planner_evaluate: numpy {np.__version__}, Python {platform.python_version()}, {platform.machine()}, "
          f"threads=1, {pinned}, N={args.n}, repeats={args.repeats}")
    for name in args.products:
        t0 = time.perf_counter()
        ev = load_evaluator(name)
        prep = time.perf_counter() - t0
        rng = np.random.default_rng(0)
        pos = ev.sample_domain(rng, args.n)
        mdl = rng.integers(0, len(ev.models), size=(args.n, 3))
        ev.evaluate_batch(pos[:256], mdl[:256])  # warm-up
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            res = ev.evaluate_batch(pos, mdl, weights="J4")
            times.append(time.perf_counter() - t0)
        best, med = min(times), float(np.median(times))
        evals = args.n * ev.n_stages
        n_loads = [len(st.load_names) for st in ev.stages]
        t0 = time.perf_counter()
        for _ in range(20):
            ev.evaluate_layout(pos[0], mdl[0])
        t_detail = (time.perf_counter() - t0) / 20
        print(f"{name}: {ev.n_stages} stages, load cases per stage {n_loads}, CoG cases {len(ev.stages[0].cog_cases)}, "
              f"|G_0| = {len(ev.domain_points)}")
        print(f"  surface-model preparation      {prep:8.3f} s")
        print(f"  evaluate_batch                 {evals / best:10.0f} candidate-stage evals/s (best of {args.repeats}), "
              f"{evals / med:.0f} (median); {best / args.n * 1e6:.1f} us per candidate")
        print(f"  evaluate_layout (detailed)     {t_detail * 1e3:8.2f} ms per layout")
        print(f"  all-stage feasible, uniform G_0 positions, random models: {res.all_feasible.mean() * 100:.2f} %")
        pos_v = ev.sample_domain(rng, args.n, mdl)
        r = ev.evaluate_batch(pos_v, mdl)
        print(f"  all-stage feasible, model-covered G_0 positions, random models: {r.all_feasible.mean() * 100:.2f} %")
        for m in range(len(ev.models)):
            mm = np.full((args.n, 3), m)
            r = ev.evaluate_batch(ev.sample_domain(rng, args.n, mm), mm)
            print(f"  all-stage feasible, model-covered G_0 positions, 3 x {ev.models.names[m]}: "
                  f"{r.all_feasible.mean() * 100:.2f} % (stage 0 alone {r.feasible[:, 0].mean() * 100:.2f} %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
