#!/usr/bin/env python3
"""Planner versus alternatives at the same evaluation budget, over seeds and products.

Methods (each gets B = seeds + iterations = 500 + 1000 = 1500 evaluated layouts, all stages):

* ``planner``        DDPM initialisation (its own physics evaluations are reported separately) +
                     500 seeds + 1000 BO iterations (the default plan)
* ``planner-random`` the same BO from 500 structured-random seeds (no DDPM)
* ``optuna-tpe``     Optuna TPE (multivariate), 1500 trials: x, y of each hand in the G_0 bounding
                     box (snapped to the nearest G_0 point) and a categorical model per hand
* ``random``         1500 structured-random layouts (each hand where its model is covered)
* ``random-total``   structured-random layouts with as many evaluations as the planner used in
                     total (DDPM phase included)

Figures per run: unique all-stage-feasible layouts among the method's evaluations, best J of an
all-stage-feasible layout (nan if none), wall time. Targets: a feasible layout in every seed, and
ahead of Optuna TPE on both measures.

Usage:
    .venv/bin/python benchmarks/planner_compare.py [--seeds 0 1 2 3 4] [--products screwdriver shaver]
        [--methods planner planner-random optuna-tpe random random-total] [--jobs 2] [--json out.json]
        [--config planner.yaml] [--budget 500 1000]
"""
import argparse
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

BUDGET_SEEDS, BUDGET_ITER = 500, 1000


def _space(product, config=None):
    from fixture_planner_node.resolve import load_evaluator
    from fixture_planner_node.search import CandidateSpace

    ev = load_evaluator(product, config)
    return ev, CandidateSpace(ev)


def _summary(space, idx, models, J, feas):
    keys = space.keys(idx, models)
    return {"unique_feasible": int(len(np.unique(keys[feas]))),
            "best_J": float(J[feas].max()) if feas.any() else float("nan"), "n": int(len(J))}


def run_one(job):
    import torch

    torch.set_num_threads(1)
    method, product, seed, n_total, config, (n_seeds, n_iter) = job
    t0 = time.perf_counter()
    out = {"method": method, "product": product, "seed": seed}
    if method in ("planner", "planner-random"):
        from fixture_planner_node.search import plan

        ev, _ = _space(product, config)
        res = plan(ev, seed=seed, init="ddpm" if method == "planner" else "random", seeds=n_seeds, iterations=n_iter)
        a = res.archive
        rows = np.concatenate([res.seed_rows, res.bo_rows])
        feas = a.all_feasible[rows]
        out.update(_summary(a.space, a.idx[rows], a.models[rows], a.J[rows], feas))
        out["best_J_archive"] = float(res.layout["J"]) if res.success else float("nan")
        out["init_evaluations"] = int(res.n_evaluations["init"])   # DDPM phase, or the random seeds
        out["total_evaluations"] = int(res.n_evaluations["init"] + res.n_evaluations["bo"])
        out["unique_feasible_archive"] = int(res.statistics["unique_all_feasible_archive"])
    elif method == "optuna-tpe":
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        ev, space = _space(product, config)
        lo, hi = ev.domain_bounds
        rec = {"idx": [], "m": [], "J": [], "f": []}

        def objective(trial):
            xy = np.array([[trial.suggest_float(f"x{i}", lo[0], hi[0]), trial.suggest_float(f"y{i}", lo[1], hi[1])]
                           for i in range(3)])
            m = np.array([[trial.suggest_categorical(f"m{i}", list(range(len(ev.models)))) for i in range(3)]])
            idx, mm = space.order(space.snap(xy)[None], m)
            r = ev.evaluate_batch(space.positions(idx), mm)
            rec["idx"].append(idx[0]); rec["m"].append(mm[0]); rec["J"].append(r.J[0]); rec["f"].append(r.all_feasible[0])
            return float(r.J[0])

        study = optuna.create_study(direction="maximize",
                                    sampler=optuna.samplers.TPESampler(seed=seed, multivariate=True))
        study.optimize(objective, n_trials=n_seeds + n_iter)
        out.update(_summary(space, np.array(rec["idx"]), np.array(rec["m"]), np.array(rec["J"]), np.array(rec["f"])))
    elif method in ("random", "random-total"):
        ev, space = _space(product, config)
        n = n_seeds + n_iter if method == "random" else int(n_total)
        rng = np.random.default_rng(seed)
        idx, models = space.sample(rng, n)
        res = ev.evaluate_batch(space.positions(idx), models)
        out.update(_summary(space, idx, models, res.J, res.all_feasible))
    out["wall_s"] = time.perf_counter() - t0
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    ap.add_argument("--products", nargs="+", default=["screwdriver", "shaver"])
    ap.add_argument("--methods", nargs="+", default=["planner", "planner-random", "optuna-tpe", "random", "random-total"])
    ap.add_argument("--jobs", type=int, default=1, help="parallel worker processes")
    ap.add_argument("--json", default=None)
    ap.add_argument("--config", default=None, help="planner configuration YAML (default: the packaged one)")
    ap.add_argument("--budget", nargs=2, type=int, default=[BUDGET_SEEDS, BUDGET_ITER], metavar=("SEEDS", "ITER"),
                    help=f"BO seeds and iterations per run (default {BUDGET_SEEDS} {BUDGET_ITER})")
    args = ap.parse_args()
    budget = tuple(args.budget)
    print(f"cpus: {os.cpu_count()}, load average {os.getloadavg()[0]:.2f}; budget {budget[0]} + {budget[1]} "
          f"evaluated layouts per method and run", flush=True)
    first = [(m, p, s, 0, args.config, budget) for m in args.methods if m != "random-total" for p in args.products
             for s in args.seeds]
    results = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for r in pool.map(run_one, first):
            results.append(r)
            print(f"  {r['method']:15s} {r['product']:12s} seed {r['seed']}: unique feasible {r['unique_feasible']:5d}  "
                  f"best J {r['best_J']:.4f}  ({r['wall_s']:.0f} s)", flush=True)
    if "random-total" in args.methods:
        job_total = {}
        for r in results:
            if r["method"] == "planner":
                job_total[(r["product"], r["seed"])] = r["total_evaluations"]
        missing = [(p, s) for p in args.products for s in args.seeds if (p, s) not in job_total]
        if missing:
            print("  random-total needs the planner runs; skipped for", missing)
        for p in args.products:
            for s in args.seeds:
                if (p, s) in job_total:
                    r = run_one(("random-total", p, s, job_total[(p, s)], args.config, budget))
                    results.append(r)
                    print(f"  {'random-total':15s} {p:12s} seed {s}: n {r['n']}, unique feasible {r['unique_feasible']:5d}  "
                          f"best J {r['best_J']:.4f}  ({r['wall_s']:.0f} s)", flush=True)
    print()
    print(f"{'product':12s} {'method':15s} {'feasible seeds':>14s} {'unique feasible (mean, min..max)':>34s} "
          f"{'best J (mean, min)':>20s} {'evals':>8s} {'time s':>7s}")
    for p in args.products:
        for m in args.methods:
            rs = [r for r in results if r["product"] == p and r["method"] == m]
            if not rs:
                continue
            u = np.array([r["unique_feasible"] for r in rs])
            bj = np.array([r["best_J"] for r in rs])
            ok = int(np.isfinite(bj).sum())
            jm = f"{np.nanmean(bj):.4f}, {np.nanmin(bj):.4f}" if ok else "--"
            ev = int(np.mean([r.get("total_evaluations", r["n"]) for r in rs]))
            print(f"{p:12s} {m:15s} {ok:>8d}/{len(rs):<5d} {u.mean():>16.1f}, {u.min():d}..{u.max():d}{'':10s} "
                  f"{jm:>20s} {ev:>8d} {np.mean([r['wall_s'] for r in rs]):7.0f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2, default=lambda o: None if isinstance(o, float) and math.isnan(o) else o)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
