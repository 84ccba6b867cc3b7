"""``fixture-planner plan-batch CATALOGUE.yaml --out DIR``: many plans on Ray (registered by
:func:`add_plan_batch`, discovered by :mod:`.cli`).

Exit codes: 0 = every plan found an all-stage-feasible layout, 1 = the batch ran but some plans are
infeasible or failed (the summary table says why), 2 = bad input (the catalogue, the arguments) or
Ray did not start, 130 = interrupted (the rows done so far are written).
"""
from __future__ import annotations

import sys

from .errors import FixturePlannerError


def _run_plan_batch(args) -> int:
    from .batch import load_catalogue, run_batch
    from .batch.summary import short_reason

    if args.time_budget is not None and not args.time_budget > 0:
        raise FixturePlannerError(f"--time-budget: must be > 0 s (got {args.time_budget})")
    if args.seed is not None and args.seed < 0:
        raise FixturePlannerError(f"--seed: must be >= 0 (got {args.seed})")
    cat = load_catalogue(args.catalogue, seed=args.seed, time_budget_s=args.time_budget)
    res = run_batch(cat.jobs, args.out, workers=args.workers, address=args.address,
                    progress=(not args.quiet) and sys.stderr.isatty())
    c = res.counts
    ray_at = f"Ray cluster {args.address}" if args.address else f"local Ray on {res.node_ip}"
    print(f"{len(res.rows)} plans on {res.workers} workers ({ray_at}) in {res.wall_s:.1f} s: {c['feasible']} feasible, "
          f"{c['infeasible']} infeasible, {c['failed']} failed")
    for r in res.rows:
        if r["status"] != "feasible":
            print(f"  {r['entry']} / {r['scenario']}: {r['status']}: {short_reason(r['reason'])}",
                  file=sys.stderr)
    print("wrote " + ", ".join(str(p) for p in res.files))
    return 0 if c["feasible"] == len(res.rows) else 1


def add_plan_batch(sub) -> None:
    p = sub.add_parser("plan-batch", help="plan every entry (and mass/CoG scenario) of a catalogue on Ray")
    p.add_argument("catalogue", metavar="CATALOGUE.yaml", help="the catalogue (format: planner README, plan-batch)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder: summary.md/.csv/.json and layouts/ENTRY__SCENARIO__seedK.json")
    p.add_argument("--workers", type=int, default=None,
                   help="plans at a time (local Ray: its CPUs; default min(plans, CPUs); with --address: the cluster's CPUs)")
    p.add_argument("--address", default=None, metavar="ADDR",
                   help="join this Ray cluster (host:port or ray://...) instead of starting a local Ray")
    p.add_argument("--time-budget", type=float, default=None, metavar="S",
                   help="wall-time budget of each plan [s] (replaces the catalogue's defaults; an entry's own wins)")
    p.add_argument("--seed", type=int, default=None, metavar="K",
                   help="random seed of each plan (replaces the catalogue's defaults; an entry's own wins; default 0)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.set_defaults(func=_run_plan_batch)
