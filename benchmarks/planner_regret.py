#!/usr/bin/env python3
"""Regret of the planner against the exhaustive optimum of J on a coarse grid of candidate points.

The grid: G_0 points whose x, y are multiples of ``--pitch`` (default 10 mm). Every unordered
triple of grid points with every model combination (4^3) is scored: the stage-0 geometry (coverage,
spacing) is checked for all of them (cheap); the combinations that pass are evaluated at every
stage. This is exact for the optimum: a combination failing the stage-0 geometry has v_0 = 1,
c_0 = exp(-beta), hence C <= (w_mean_C (S-1+c_0)/S + (1 - w_mean_C) c_0) and J <= C, which is below
w_C <= J of any all-stage-feasible layout (checked at run time). The planner (default plan) runs on
the full 1 mm domain, so it may beat the grid; regret = (J_grid - J_planner) / J_grid.

Target: within 2 %.

Usage:
    .venv/bin/python benchmarks/planner_regret.py [--products screwdriver shaver] [--pitch 0.010] [--seed 0]
        [--config planner.yaml]
"""
import argparse
import math
import os
import time
from itertools import combinations

import numpy as np


def exhaustive(ev, space, pitch, chunk=200_000):
    from fixture_planner_node.search.initialisation.ddpm import model_combinations

    g = ev.domain_points
    on = (np.abs(np.round(g[:, 0] / pitch) * pitch - g[:, 0]) < 1e-6) & (np.abs(np.round(g[:, 1] / pitch) * pitch - g[:, 1]) < 1e-6)
    pts = np.nonzero(on)[0]
    tri = np.array(list(combinations(pts.tolist(), 3)), np.int64)
    combos = model_combinations(len(ev.models))
    n_total = len(tri) * len(combos)
    best_J, best = -1.0, None
    n_geo = 0
    n_feas = 0
    w = ev.config.objective.weights(None)
    for a in range(0, len(tri), max(1, chunk // len(combos))):
        t = tri[a:a + max(1, chunk // len(combos))]
        ii = np.repeat(t, len(combos), axis=0)
        mm = np.tile(combos, (len(t), 1))
        geo = space.stage0(ii, mm).geometric
        if not geo.any():
            continue
        ii, mm = ii[geo], mm[geo]
        n_geo += len(ii)
        r = ev.evaluate_batch(space.positions(ii), mm)
        n_feas += int(r.all_feasible.sum())
        k = int(np.argmax(r.J))
        if r.J[k] > best_J:
            best_J, best = float(r.J[k]), (ii[k], mm[k], bool(r.all_feasible[k]))
    S = ev.n_stages
    c0 = math.exp(-ev.config.objective.beta)
    bound = w.w_mean_c * (S - 1 + c0) / S + (1 - w.w_mean_c) * c0
    return {"grid_points": int(len(pts)), "triples": int(len(tri)), "combinations": int(n_total),
            "stage0_geometric": int(n_geo), "all_feasible": int(n_feas), "best_J": best_J,
            "best": best, "pruned_bound": bound, "exact": bool(best is not None and best[2] and bound < w.w_c)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--products", nargs="+", default=["screwdriver", "shaver"])
    ap.add_argument("--pitch", type=float, default=0.010, help="grid pitch [m]")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--config", default=None, help="planner configuration YAML (default: the packaged one)")
    args = ap.parse_args()
    import torch

    torch.set_num_threads(1)
    from fixture_planner_node.resolve import load_evaluator
    from fixture_planner_node.search import CandidateSpace, plan

    print(f"cpus {os.cpu_count()}, load average {os.getloadavg()[0]:.2f}; grid pitch {args.pitch * 1e3:.0f} mm")
    for prod in args.products:
        ev = load_evaluator(prod, args.config)
        space = CandidateSpace(ev)
        t0 = time.perf_counter()
        ex = exhaustive(ev, space, args.pitch)
        t_ex = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = plan(ev, seed=args.seed)
        t_pl = time.perf_counter() - t0
        jp = res.layout["J"] if res.success else float("nan")
        regret = (ex["best_J"] - jp) / ex["best_J"]
        idx, mdl, _ = ex["best"]
        hands = "; ".join(f"{ev.models.names[m]} [{p[0] * 1e3:.0f}, {p[1] * 1e3:.0f}] mm"
                          for p, m in zip(ev.domain_points[idx], mdl))
        print(f"{prod}: grid {ex['grid_points']} points, {ex['triples']} triples x 64 models = {ex['combinations']} "
              f"candidates, {ex['stage0_geometric']} pass the stage-0 geometry and were evaluated, "
              f"{ex['all_feasible']} all-stage feasible ({t_ex:.0f} s); pruning exact: {ex['exact']} "
              f"(bound {ex['pruned_bound']:.3f} < w_C)")
        print(f"  grid optimum J = {ex['best_J']:.4f} ({hands})")
        print(f"  planner (default plan, seed {args.seed}) J* = {jp:.4f} ({t_pl:.0f} s); regret "
              f"{100 * regret:+.2f} % ({'within' if regret <= 0.02 else 'OUTSIDE'} 2 %; negative = better than the grid)",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
