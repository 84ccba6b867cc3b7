#!/usr/bin/env python3
"""The fixture planner against its peers on the same evaluator, at equal time and equal evaluation count.

Every run is one worker process with one thread (OMP/MKL/OpenBLAS and torch set to 1), the clock
starting after the evaluator is built. Methods (``benchmarks/planner_peers_methods.py``):

* ``planner``        ``plan(evaluator, seed=...)`` with its defaults (``method="default"`` where
                     ``plan()`` has ``method=``);
* ``planner-paper``  the paper's DDPM + BO (``method="paper"``); before ``plan()`` has ``method=``
                     it is the same call as ``planner``, and its rows are the planner's;
* ``planner-evolve`` (not run by default) ``method="evolve"`` (batched CMA-ES + grid polish);
* ``planner-random`` (not run by default) the planner with structured-random initialisation;
* ``random``         vectorised structured-random search, 4096 layouts per batch;
* ``cma``            CMA-ES (``cma``), one restart per hand-model combination, snapped to G_0;
* ``optuna-tpe``, ``optuna-gp``: Optuna TPE (multivariate) and GPSampler, feasibility as constraint;
* ``botorch``        BoTorch MixedSingleTaskGP + LogEI (skipped with a message when not installed).

Budgets. T (``--time-budget``, default: the median of the planner's own default run time over the
seeds, measured first in this run) for every method; the planner runs its defaults when
``--time-budget`` is not given, otherwise it is stopped at T (``should_stop``) and, on the wall
clock, also told ``time_budget_s=T`` (where ``plan()`` has it: a wall-clock budget). Each peer
run also records where it stood after N evaluations (``--equal-evals``, default the median of the
planner's own evaluation count, DDPM phase included); a peer that has not reached N at T runs on
to ``--evals-cap`` x T at most (default 1: N not reached is reported).

Figures per product x method x seed: best all-stage-feasible J, unique all-stage-feasible layouts
(canonical hand order, ``CandidateSpace.keys``), evaluations, and the time to reach J* (the best J
of any run of that product; ``--jstar-factor K`` also runs the best peer and the planner for K x T
to estimate J*). Markdown tables on stdout, everything (traces, thinned logs) with ``--json OUT``,
rewritten after every run (``"partial": true`` until the end). ``--tables-from A.json B.json``
prints the tables of earlier files, merged; ``--reuse-peers OLD.json`` re-cuts earlier peer runs at
a new (shorter) T and N and runs only the planner rows again (after a change to the planner).

Products: built-in names, product folders, ``ring`` (a ring with a block in three stages, written
by ``cell_description.products.testing.write_ring_product`` into ``--out-dir``) or ``tee`` (a flat
T-shaped handle with a knob, ``write_tee_product``: 1 random layout in about 2,000 all-stage
feasible).

Usage:
    .venv/bin/python benchmarks/planner_peers.py [--products screwdriver shaver ring] [--seeds 0 1 2]
        [--methods planner,planner-paper,random,cma,optuna-tpe,optuna-gp,botorch] [--time-budget S]
        [--equal-evals N] [--clock wall|cpu] [--jobs 1] [--jstar-factor K] [--json out.json] [--smoke]
        [--reuse-peers OLD.json] | --tables-from A.json [B.json ...]
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import multiprocessing as mp  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, Dict, List, Optional  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from planner_peers_methods import PEERS, PLANNERS, plan_keywords, recut, run_job  # noqa: E402

DEFAULT_METHODS = ["planner", "planner-paper", "random", "cma", "optuna-tpe", "optuna-gp", "botorch"]
REPO = Path(__file__).resolve().parents[1]

#: ``--smoke``: a plan of about a second (the planner tests' tiny search) and 3 s per peer
SMOKE_SEARCH = {
    "seeds": 20, "iterations": 20,
    "ddpm": {"random_samples": 96, "samples_per_round": 48, "rounds": 2, "train_top": 64, "train_steps_first": 40,
             "train_steps_refine": 15, "diffusion_steps": 20, "beta_end": 0.4, "hidden": 32, "layers": 2,
             "batch_size": 64},
    "bo": {"pool_size": 96, "pool_refill": 24, "pool_refill_every": 5},
    "gp": {"fit_max_points": 48, "refit_every": 20, "max_fit_iterations": 20, "context_records": 20},
}


def product_refs(names: List[str], out_dir: Path) -> Dict[str, str]:
    """Product label -> what ``load_evaluator`` takes (a built-in name or a folder)."""
    refs = {}
    for name in names:
        if name == "ring":
            from cell_description.products.testing import write_ring_product

            refs[name] = str(write_ring_product(out_dir / "products" / "ring_with_block"))
        elif name == "tee":
            from cell_description.products.testing import write_tee_product

            refs[name] = str(write_tee_product(out_dir / "products" / "tee_handle"))
        else:
            refs[name] = name
    return refs


def run_all(jobs: List[Dict[str, Any]], n_workers: int, note) -> List[Dict[str, Any]]:
    """Each job in a fresh spawned worker process (no state shared between runs)."""
    out = []
    if not jobs:
        return out
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx, max_tasks_per_child=1) as pool:
        for r in pool.map(run_job, jobs):
            note(r)
            out.append(r)
    return out


def _fmt(x, f="{:.5f}"):
    return "--" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f.format(x)


def _int(x):
    return "n/a" if x is None else str(x)


def time_to(trace: List[list], target: float, tol: float) -> Optional[float]:
    """First trace time whose best J is within ``tol`` of ``target`` (None: never)."""
    for t, _, b in trace:
        if b is not None and b >= target - tol:
            return float(t)
    return None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--products", nargs="+", default=["screwdriver", "shaver", "ring"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--methods", nargs="+", default=DEFAULT_METHODS, help="names, space or comma separated")
    ap.add_argument("--time-budget", type=float, default=None, metavar="S",
                    help="T for every method [s] (default: the planner's own default run time, measured first)")
    ap.add_argument("--equal-evals", type=int, default=None, metavar="N",
                    help="evaluation count of the equal-evaluation cut (default: the planner's; 0: none)")
    ap.add_argument("--evals-cap", type=float, default=1.0, metavar="F",
                    help="a peer short of N evaluations at T runs on to F x T at most (default 1)")
    ap.add_argument("--jstar-factor", type=float, default=0.0, metavar="K",
                    help="also run the best peer and the planner for K x T (J* 'with K x T'; default off)")
    ap.add_argument("--jstar-tol", type=float, default=1e-6, help="|J - J*| counted as reaching J*")
    ap.add_argument("--clock", choices=["wall", "cpu"], default="wall",
                    help="wall time, or each worker's CPU time (fair while the machine is shared)")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes at once (default 1: runs alone)")
    ap.add_argument("--json", default=None, metavar="OUT")
    ap.add_argument("--config", default=None, help="planner configuration YAML (default: the packaged one)")
    ap.add_argument("--out-dir", default=str(REPO / "out" / "planner_peers"), help="generated products go here")
    ap.add_argument("--reuse-peers", default=None, metavar="JSON",
                    help="take the peer runs from an earlier --json of this script (same clock), cut again at "
                         "this run's T and N where T is within their budget; run only the rest")
    ap.add_argument("--tables-from", nargs="+", default=None, metavar="JSON",
                    help="run nothing: print the tables of earlier --json files (merged, a later file's run "
                         "replacing an earlier one; partial files too)")
    ap.add_argument("--cut-at", type=float, default=None, metavar="S",
                    help="with --tables-from: every run cut at S seconds (the planner by its anytime trace: best "
                         "J only), for products whose peers ran shorter than the planner")
    ap.add_argument("--smoke", action="store_true", help="tiny planner search, 3 s per peer (seconds in all)")
    args = ap.parse_args()
    if args.tables_from:
        return tables_from(args)
    methods = [m for a in args.methods for m in a.split(",") if m]
    unknown = [m for m in methods if m not in PEERS + PLANNERS]
    if unknown:
        ap.error(f"--methods: unknown {unknown}; known: {', '.join(PLANNERS + PEERS)}")
    overrides = {"search": SMOKE_SEARCH} if args.smoke else None
    if args.smoke and args.time_budget is None:
        args.time_budget = 3.0
    refs = product_refs(args.products, Path(args.out_dir))
    kw = plan_keywords()
    paper_distinct = "method" in kw
    load0 = os.getloadavg()
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    print(f"# planner_peers {time.strftime('%Y-%m-%d %H:%M:%S %Z')}, commit {commit}, {os.cpu_count()} cpus, "
          f"load {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, clock {args.clock}, jobs {args.jobs}", flush=True)
    print(f"# plan() keywords: method= {'yes' if paper_distinct else 'no'}, time_budget_s= "
          f"{'yes' if 'time_budget_s' in kw else 'no'}", flush=True)

    def base(method, product, seed, mode, budget, n_target=0, cap=None):
        return {"method": method, "product": product, "product_ref": refs[product], "seed": seed, "mode": mode,
                "budget_s": budget, "n_target": n_target, "cap_s": cap, "clock": args.clock,
                "config": args.config, "overrides": overrides}

    def note(r):
        if r.get("skipped"):
            print(f"  {r['method']:14s} {r['product']:12s} seed {r['seed']}: {r['skipped']}", flush=True)
            return
        t = r["time"]
        e = r.get("evals")
        ev_txt = "" if not e or r["method"] in PLANNERS else (
            f"; at N={r['n_target']}: J {_fmt(e['best_J'])}, {e['unique_feasible']} feasible"
            f"{'' if e['reached'] else ' (N not reached: ' + str(e['evaluations']) + ')'}")
        mode = r["mode"] + (", re-cut" if "reused_from_budget_s" in r else "")
        print(f"  {r['method']:14s} {r['product']:12s} seed {r['seed']} [{mode}]: best J {_fmt(t['best_J'])}, "
              f"{t['unique_feasible']} unique feasible, {t['evaluations']} evaluations, {t['elapsed_s']:.1f} s"
              f"{ev_txt}", flush=True)

    results: List[Dict[str, Any]] = []
    T, N = {}, {}

    def save(partial=True, summary=None):
        if args.json:
            write_json(Path(args.json), {
                "partial": partial, "commit": commit, "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "clock": args.clock, "jobs": args.jobs, "load_start": load0, "load_now": os.getloadavg(),
                "cpus": os.cpu_count(), "plan_keywords": sorted(kw), "products": args.products, "seeds": args.seeds,
                "methods": methods, "T_s": T, "N": N, "summary": summary, "runs": results})

    def note_save(r):
        note(r)
        results.append(r)
        save()

    # 1. the planner's own runs: they give T and N
    first = ["planner"] if ("planner" in methods or args.time_budget is None) else []
    run_all([base("planner", p, s, "time", args.time_budget) for p in args.products for s in args.seeds
             for m in first], args.jobs, note_save)
    for p in args.products:
        rs = [r for r in results if r["product"] == p and r["method"] == "planner" and "time" in r]
        own_t = [r["time"]["elapsed_s"] for r in rs]
        T[p] = args.time_budget if args.time_budget is not None else float(np.median(own_t))
        if args.equal_evals is not None:
            N[p] = args.equal_evals
        else:
            N[p] = int(np.median([r["time"]["evaluations"] for r in rs])) if rs else 0
        print(f"# {p}: T = {T[p]:.1f} s ({args.clock}), N = {N[p]} evaluations", flush=True)
    # 2. everything else at T (and N)
    old = {}
    if args.reuse_peers:
        prev = json.loads(Path(args.reuse_peers).read_text())
        if prev["clock"] != args.clock:
            ap.error(f"--reuse-peers {args.reuse_peers}: clock {prev['clock']!r}, this run {args.clock!r}")
        old = {(r["method"], r["product"], r["seed"]): r for r in prev["runs"]
               if r["method"] in PEERS and r.get("mode") == "time" and "log" in r}
    second = []
    for p in args.products:
        for s in args.seeds:
            for m in methods:
                if m == "planner" or (m == "planner-paper" and not paper_distinct):
                    continue
                prev_run = old.get((m, p, s))
                if prev_run is not None and prev_run["budget_s"] >= T[p] - 1e-6:
                    note_save(recut(prev_run, T[p], N[p]))
                    continue
                cap = T[p] * args.evals_cap if m in PEERS else None
                second.append(base(m, p, s, "time", T[p], N[p] if m in PEERS else 0, cap))
    run_all(second, args.jobs, note_save)
    if "planner-paper" in methods and not paper_distinct:
        for r in [r for r in results if r["method"] == "planner" and r["mode"] == "time"]:
            results.append(dict(r, method="planner-paper", note="plan() has no method=: the same run as planner"))
    # 3. optional long runs for J*
    if args.jstar_factor > 0:
        long_jobs = []
        for p in args.products:
            peer = best_peer(results, p)
            for m in ["planner"] + ([peer] if peer else []):
                for s in args.seeds:
                    long_jobs.append(base(m, p, s, "long", T[p] * args.jstar_factor, 0, None))
        run_all(long_jobs, args.jobs, note_save)
    load1 = os.getloadavg()
    report = summarise(results, args, T, N, methods)
    print(f"\n# load at the end {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    save(partial=False, summary=report)
    return 0


def write_json(path: Path, data: Dict[str, Any]) -> None:
    """Write atomically (the file is rewritten after every run: an interrupted benchmark leaves its runs)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def tables_from(args) -> int:
    """``--tables-from``: the tables of earlier JSON files, merged (their products, seeds, runs)."""
    runs, T, N, products, seeds, clocks, partial = [], {}, {}, [], set(), set(), False
    for f in args.tables_from:
        d = json.loads(Path(f).read_text())
        runs += d["runs"]
        T.update(d["T_s"])
        N.update(d["N"])
        clocks.add(d["clock"])
        partial |= bool(d.get("partial", False))
        products += [p for p in d.get("products", d["T_s"]) if p not in products]
        seeds |= {r["seed"] for r in d["runs"]}
    # T and N as a full run sets them: from the planner's own default runs (a file interrupted
    # during the planner's runs has not written them yet)
    for p in products:
        own = [r for r in runs if r["product"] == p and r["method"] == "planner" and r.get("mode") == "time"
               and r.get("budget_s") is None and "time" in r]
        if own:
            T[p] = float(np.median([r["time"]["elapsed_s"] for r in own]))
            N[p] = int(np.median([r["time"]["evaluations"] for r in own]))
    products = [p for p in products if p in T]
    if args.cut_at is not None:
        for r in runs:
            if r["method"] in PLANNERS and "trace" in r and r["time"]["elapsed_s"] > args.cut_at:
                tr = [e for e in r["trace"] if e[0] <= args.cut_at]
                best = max((e[2] for e in tr if e[2] is not None), default=None)
                r["time"] = {"elapsed_s": args.cut_at, "evaluations": None, "best_J": best,
                             "unique_feasible": None, "reached": True}
                r["evals"] = None
                r["trace"] = tr + [[args.cut_at, None, best]]
                r["cut_from_trace"] = True
        T = {p: args.cut_at for p in T}
    # peer runs with a longer budget than the product's T (taken from the last file, the one with the
    # planner's runs) are cut again at T and N, as --reuse-peers does
    by_key = {}
    for r in runs:
        if r["method"] in PEERS and "log" in r and r["budget_s"] > T.get(r["product"], math.inf) + 1e-6:
            r = recut(r, T[r["product"]], N.get(r["product"], 0))
        by_key[(r["method"], r["product"], r["seed"], r.get("mode"))] = r
    runs = list(by_key.values())
    short = sorted({(r["method"], r["product"]) for r in runs if r["method"] in PEERS and "time" in r
                    and r["budget_s"] < T.get(r["product"], 0) - 1e-6})
    if short:
        print(f"# NOTE: runs with less than T: {short}")
    present = {r["method"] for r in runs}
    methods = [m for m in DEFAULT_METHODS + ["planner-evolve", "planner-random"] if m in present]
    args.products, args.seeds, args.clock = products, sorted(seeds), "/".join(sorted(clocks))
    print(f"# tables of {', '.join(args.tables_from)}{' (partial: an interrupted run)' if partial else ''}")
    summarise(runs, args, T, N, methods)
    return 0


def best_peer(results, product) -> Optional[str]:
    """The peer with the highest mean best J at T on ``product`` (ties: the earlier in PEERS)."""
    scores = {}
    for m in PEERS:
        rs = [r for r in results if r["product"] == product and r["method"] == m and r["mode"] == "time"
              and "time" in r]
        js = [r["time"]["best_J"] for r in rs if r["time"]["best_J"] is not None]
        if rs:
            scores[m] = float(np.mean(js)) if len(js) == len(rs) else -math.inf
    return max(scores, key=lambda m: (scores[m], -PEERS.index(m))) if scores else None


def summarise(results, args, T, N, methods) -> Dict[str, Any]:
    """J* and time to J* per run; prints the markdown tables; returns the summary for the JSON."""
    ok = [r for r in results if "time" in r]
    summary: Dict[str, Any] = {}
    seeds = args.seeds
    for p in args.products:
        rs = [r for r in ok if r["product"] == p]
        js = [r["time"]["best_J"] for r in rs if r["time"]["best_J"] is not None]
        jstar = max(js) if js else None
        summary[p] = {"J_star": jstar, "T_s": T[p], "N": N[p], "best_peer": best_peer(results, p)}
        for r in rs:
            r["t_jstar_s"] = time_to(r["trace"], jstar, args.jstar_tol) if jstar is not None else None
    print(f"\n## Equal time T ({args.clock} clock, one thread per run)\n")
    print("Cells per seed " + " / ".join(map(str, seeds)) + ". t(J*): time to reach J*, '--' = not within T.\n")
    print("| product | T [s] | method | best all-stage-feasible J | unique feasible layouts | evaluations "
          "| t(J*) [s] |")
    print("|---|---|---|---|---|---|---|")
    for p in args.products:
        for m in methods:
            rs = {r["seed"]: r for r in ok if r["product"] == p and r["method"] == m and r["mode"] == "time"}
            skipped = [r for r in results if r["product"] == p and r["method"] == m and r.get("skipped")]
            if not rs:
                if skipped:
                    print(f"| {p} | {T[p]:.0f} | {m} | {skipped[0]['skipped']} | | | |")
                continue
            cell = lambda f: " / ".join(f(rs[s]) if s in rs else "--" for s in seeds)  # noqa: E731
            print(f"| {p} | {T[p]:.0f} | {m} | {cell(lambda r: _fmt(r['time']['best_J']))} | "
                  f"{cell(lambda r: _int(r['time']['unique_feasible']))} | "
                  f"{cell(lambda r: _int(r['time']['evaluations']))} | "
                  f"{cell(lambda r: _fmt(r['t_jstar_s'], '{:.1f}'))} |")
    if getattr(args, "cut_at", None) is not None:
        print(f"\n(--cut-at {args.cut_at:g}: no equal-evaluation table; the planner's rows are its best so far at "
              f"{args.cut_at:g} s in a run that was not told this budget)")
        return summary_time_to(ok, args, summary)
    print(f"\n## Equal evaluation count N (the planner's own count, DDPM phase included, unless --equal-evals)\n")
    print("| product | N | method | best J at N | unique feasible at N | time to N [s] |")
    print("|---|---|---|---|---|---|")
    for p in args.products:
        for m in methods:
            rs = {r["seed"]: r for r in ok if r["product"] == p and r["method"] == m and r["mode"] == "time"}
            if not rs:
                continue
            ev = {s: (r["evals"] or r["time"]) for s, r in rs.items()}
            cell = lambda f: " / ".join(f(ev[s]) if s in ev else "--" for s in seeds)  # noqa: E731
            mark = lambda e: "" if e["reached"] else f" (reached {e['evaluations']})"  # noqa: E731
            print(f"| {p} | {N[p]} | {m} | {cell(lambda e: _fmt(e['best_J']) + mark(e))} | "
                  f"{cell(lambda e: _int(e['unique_feasible']))} | {cell(lambda e: _fmt(e['elapsed_s'], '{:.1f}'))} |")
    return summary_time_to(ok, args, summary)


def summary_time_to(ok, args, summary) -> Dict[str, Any]:
    """The time-to-J* table (planner against the best peer, per seed)."""
    seeds = args.seeds
    print("\n## Time to J*: the planner against the best peer\n")
    print("| product | J* | best peer | seed | planner t(J*) [s] | best peer t(J*) [s] | ratio planner / peer |")
    print("|---|---|---|---|---|---|---|")
    for p in args.products:
        peer = summary[p]["best_peer"]
        for s in seeds:
            for mode in ("time", "long"):
                pl = [r for r in ok if r["product"] == p and r["method"] == "planner" and r["seed"] == s
                      and r["mode"] == mode]
                pe = [r for r in ok if r["product"] == p and r["method"] == peer and r["seed"] == s
                      and r["mode"] == mode]
                if not pl and not pe:
                    continue
                tp = pl[0]["t_jstar_s"] if pl else None
                tq = pe[0]["t_jstar_s"] if pe else None
                ratio = tp / tq if tp is not None and tq else None
                label = f"{s}" + (f" ({args.jstar_factor:g} x T)" if mode == "long" else "")
                print(f"| {p} | {_fmt(summary[p]['J_star'])} | {peer} | {label} | {_fmt(tp, '{:.1f}')} | "
                      f"{_fmt(tq, '{:.1f}')} | {_fmt(ratio, '{:.2f}')} |")
                summary[p].setdefault("t_jstar", []).append({"seed": s, "mode": mode, "planner_s": tp, "peer_s": tq})
    return summary


if __name__ == "__main__":
    raise SystemExit(main())
