"""``fixture-planner plan`` and the ablation subcommands (``ablate-weights``, ``ablate-init``).

Registered by :func:`add_plan` (discovered by :mod:`.cli`). Progress bars (tqdm, one per phase:
phase, best J, and the time left under ``--time-budget``) go to stderr when it is a terminal,
unless ``--quiet``. ``--method`` picks the planning method (``default``: the configured
``search.method``); ``--time-budget S`` makes the plan anytime: it returns the best layout found in
S seconds. Exit codes: 0 = an all-stage-feasible layout
was written, 1 = none exists (the report names the blocking stage and check; nothing is written to
``--out``), 2 = bad input, 130 = interrupted.

Each handler resolves ``--product`` and ``--config`` once (:func:`_evaluator`) and hands the
evaluator (its ``config.search`` is the search configuration) to the search.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from .errors import FixturePlannerError


class PhaseBars:
    """``progress(phase, i, total, best_J)`` callback showing one tqdm bar per phase on stderr, with
    the best J and, under a time budget, the seconds left."""

    NAMES = {"ddpm": "DDPM rounds", "init": "initial seeds", "bo": "BO iterations", "verify": "verification",
             "screen": "screening", "cma": "CMA-ES", "polish": "grid polish", "expand": "archive expansion"}

    def __init__(self, enabled: bool, time_budget_s: float = 0.0):
        import time

        self.enabled = enabled
        self.phase = None
        self.bar = None
        self._clock = time.monotonic
        self.deadline = self._clock() + time_budget_s if time_budget_s else None

    def postfix(self, best: float) -> str:
        """``best J 0.9926, 12 s left`` (the parts that are known)."""
        parts = [] if math.isnan(best) else [f"best J {best:.4f}"]
        if self.deadline is not None:
            parts.append(f"{max(self.deadline - self._clock(), 0.0):.0f} s left")
        return ", ".join(parts)

    def __call__(self, phase: str, i: int, total: int, best: float) -> None:
        if not self.enabled:
            return
        from tqdm import tqdm

        if phase != self.phase:
            self.close()
            self.phase = phase
            self.bar = tqdm(total=total, desc=self.NAMES.get(phase, phase), file=sys.stderr, leave=True,
                            dynamic_ncols=True)
        self.bar.n = i
        text = self.postfix(best)
        if text:
            self.bar.set_postfix_str(text, refresh=False)
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _bars(args) -> PhaseBars:
    return PhaseBars(enabled=(not args.quiet) and sys.stderr.isatty(),
                     time_budget_s=getattr(args, "time_budget", None) or 0.0)


def _method(args):
    """``--method``: None (the configured default) for ``default``."""
    m = getattr(args, "method", None)
    return None if m in (None, "default") else m


def _common(p) -> None:
    p.add_argument("--product", required=True, help="built-in product name or product folder")
    p.add_argument("--config", default=None, help="planner configuration YAML (default: packaged config/planner.yaml)")
    p.add_argument("--seed", type=int, default=0, help="random seed (same seed, same layout; default 0)")
    p.add_argument("--seeds", type=int, default=None, help="BO seeds (default search.seeds: 500)")
    p.add_argument("--iterations", type=int, default=None, help="BO iterations (default search.iterations: 1000)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bars")


def _evaluator(args):
    """The evaluator of ``--product`` under ``--config``: the one place the command resolves names."""
    from .resolve import load_evaluator

    return load_evaluator(args.product, args.config)


def _check_budget(args) -> None:
    if args.seeds is not None and args.seeds < 1:
        raise FixturePlannerError(f"--seeds: must be >= 1 (got {args.seeds})")
    if args.iterations is not None and args.iterations < 0:
        raise FixturePlannerError(f"--iterations: must be >= 0 (got {args.iterations})")
    tb = getattr(args, "time_budget", None)
    if tb is not None and not (math.isfinite(tb) and tb > 0):
        raise FixturePlannerError(f"--time-budget: must be a number of seconds > 0 (got {tb})")
    ne = getattr(args, "evaluations", None)
    if ne is not None and ne < 1:
        raise FixturePlannerError(f"--evaluations: must be >= 1 (got {ne})")


# ------------------------------------------------------------------------- plan
def _run_plan(args) -> int:
    from .search import plan

    _check_budget(args)
    out = Path(args.out)
    if out.parent and not out.parent.exists():
        raise FixturePlannerError(f"--out {out}: folder {out.parent} does not exist")
    ev = _evaluator(args)
    method = _method(args) or ev.config.search.method
    paper_only = [flag for flag, v in (("--seeds", args.seeds), ("--iterations", args.iterations),
                                       ("--init", args.init)) if v is not None]
    if method != "paper" and paper_only:
        print(f"fixture-planner plan: {', '.join(paper_only)} only apply to --method paper; method "
              f"{method} ignores them (its budget: --evaluations or --time-budget)", file=sys.stderr)
    bars = _bars(args)
    try:
        res = plan(ev, seed=args.seed, method=_method(args), init=args.init, seeds=args.seeds,
                   iterations=args.iterations, evaluations=args.evaluations, time_budget_s=args.time_budget,
                   weights=args.weights, progress=bars)
    finally:
        bars.close()
    st = res.statistics
    t = res.timings_s
    print(f"{res.evaluator.product.name}: {res.message}", file=sys.stderr if not res.success else sys.stdout)
    ne = res.n_evaluations
    if res.method == "evolve":
        print(f"method evolve: time {t['total']:.1f} s (search {t['search']:.1f} s, verification {t['verify']:.2f} s); "
              f"evaluations: screening {ne['screen']}, CMA-ES {ne['cma']}, polish {ne['polish']}, verification "
              f"{ne['verify']}; {st['unique_all_feasible_archive']} distinct all-stage-feasible layouts")
    else:
        print(f"method paper: time {t['total']:.1f} s (init {t['init']:.1f} s, BO {t['bo']:.1f} s); evaluations: "
              f"init {ne['init']}, BO {ne['bo']}, verification {ne['verify']}")
    if st["n"] and res.method == "paper":
        q = ", ".join(f"{x:.3f}" for x in st["Q_trimmed"])
        print(f"BO statistics (seeds excluded): Q trimmed [{q}], r4/4 {st['r44_percent']:.1f} %, r_feas "
              f"{st['r_feas_trimmed']:.3f}, v {st['v_trimmed']:.3f}, J trimmed {st['J_trimmed']:.3f}, J top-"
              f"{st['top_n']} {st['J_top']:.4f}, unique all-stage-feasible {st['unique_all_feasible']}")
    if args.plots:
        from .search.reporting.plots import write_plots

        try:
            for p in write_plots(res, args.plots):
                print(f"wrote {p}")
        except OSError as exc:
            raise FixturePlannerError(f"--plots {args.plots}: cannot write figures ({exc.strerror})") from None
    if not res.success:
        if res.diagnosis is not None:
            for stg in res.diagnosis["stages"]:
                checks = ", ".join(f"{k} {100 * v:.0f} %" for k, v in stg["checks"].items()) or "-"
                print(f"  stage {stg['index']} ({stg['name']}): infeasible in {100 * stg['infeasible_fraction']:.1f} % "
                      f"of evaluated layouts; failed checks among the best: {checks}", file=sys.stderr)
        print(f"no layout written to {out}", file=sys.stderr)
        return 1
    try:
        out.write_text(json.dumps(res.layout, indent=2) + "\n")
    except OSError as exc:
        raise FixturePlannerError(f"{out}: cannot write layout JSON ({exc.strerror})") from None
    hands = "; ".join(f"{h['id']}: {h['model']} [{', '.join(f'{v * 1e3:.1f}' for v in h['position'])}] mm"
                      for h in res.layout["hands"])
    print(f"wrote {out}: J = {res.layout['J']:.4f}, hands {hands}")
    return 0


# ------------------------------------------------------------------------- ablations
def _run_ablate_weights(args) -> int:
    from .search import weight_ablation
    from .search.reporting import format_weight_table

    _check_budget(args)
    presets = [p.strip() for p in args.presets.split(",")] if args.presets else None
    ev = _evaluator(args)
    bars = _bars(args)
    try:
        rows = weight_ablation(ev, seed=args.seed, presets=presets, seeds=args.seeds, iterations=args.iterations,
                               progress=bars)
    finally:
        bars.close()
    S = len(rows[0]["statistics"]["Q_trimmed"]) if rows else 0
    print(format_weight_table(rows, S))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")
    return 0


def _run_ablate_init(args) -> int:
    from .search import init_ablation
    from .search.reporting import format_init_table

    _check_budget(args)
    ev = _evaluator(args)
    bars = _bars(args)
    try:
        rows = init_ablation(ev, seed=args.seed, weights=args.weights, seeds=args.seeds, iterations=args.iterations,
                             progress=bars, time_budget_s=args.time_budget)
    finally:
        bars.close()
    print(format_init_table(rows, len(rows[0]["statistics"]["Q_trimmed"])))
    for r in rows:
        j = f"{r['J_star']:.5f}" if r["success"] else "none"
        print(f"{r['init']:6s}: best all-stage-feasible J {j}, {r['n_evaluations']['init']} initialisation + "
              f"{r['n_evaluations']['bo']} BO evaluations, {r['unique_all_feasible_archive']} distinct all-stage-feasible "
              f"layouts, {r['time_s']:.1f} s" + (" (time budget spent)" if r["budget_spent"] else ""))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")
    return 0


def add_plan(sub) -> None:
    """Register ``plan``, ``ablate-weights`` and ``ablate-init``."""
    p = sub.add_parser("plan", help="plan one shared layout over all stages")
    _common(p)
    p.add_argument("--out", required=True, help="layout JSON to write")
    p.add_argument("--method", choices=("default", "evolve", "paper"), default="default",
                   help="planning method: evolve (batched CMA-ES over model combinations + grid polish), paper "
                        "(DDPM + BO, the paper's planner), default (search.method)")
    p.add_argument("--time-budget", type=float, default=None, metavar="S",
                   help="anytime planning: return the best layout found in S seconds (the result then depends "
                        "on the machine's speed)")
    p.add_argument("--evaluations", type=int, default=None,
                   help="method evolve: physics evaluations (default search.evolve.evaluations; with --time-budget "
                        "and no --evaluations the time alone bounds it)")
    p.add_argument("--init", choices=("ddpm", "random"), default=None, help="initialisation (default search.init: ddpm)")
    p.add_argument("--weights", default=None, help="objective weight preset J1..J10 (default J4)")
    p.add_argument("--plots", default=None, metavar="DIR", help="write ddpm_rounds.png and bo_result.png into DIR")
    p.set_defaults(func=_run_plan)

    p = sub.add_parser("ablate-weights", help="Table tab:jk_preset_results: the presets J1..J10 from the same seeds "
                                              "(method paper)")
    _common(p)
    p.add_argument("--presets", default=None, help="comma-separated presets (default all: J1..J10)")
    p.add_argument("--json", default=None, metavar="OUT", help="also write the rows as JSON")
    p.set_defaults(func=_run_ablate_weights)

    p = sub.add_parser("ablate-init", help="Table tab:dp_seed_ablation: structured-random versus DDPM initialisation")
    _common(p)
    p.add_argument("--time-budget", type=float, default=None, metavar="S",
                   help="equal wall time: each variant plans for S seconds (BO iterations until then, unless "
                        "--iterations is given)")
    p.add_argument("--weights", default=None, help="objective weight preset (default J4)")
    p.add_argument("--json", default=None, metavar="OUT", help="also write the rows as JSON")
    p.set_defaults(func=_run_ablate_init)
