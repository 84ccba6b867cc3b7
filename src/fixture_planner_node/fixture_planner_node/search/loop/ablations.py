"""Ablations: the runs behind the paper's tables (formatted by :mod:`..reporting.tables`).

* :func:`weight_ablation` — Table ``tab:jk_preset_results``: the objective presets J1..J10 with the
  same initial data (DDPM seeds generated once, under the default preset), the same BO seed and
  budget; statistics over the BO evaluations (seeds excluded); a "Trimmed mean" and a "Best new"
  row per preset.
* :func:`init_ablation` — Table ``tab:dp_seed_ablation``: structured-random versus DDPM
  initialisation under one preset, same BO seed and budget; with ``time_budget_s`` both get the
  same wall time instead (the BO runs until the budget is spent, so the variant without DDPM gets
  the DDPM's time as extra BO iterations).

Both run the paper's method (``method="paper"``), whatever ``search.method`` says.

Both take the product's :class:`~fixture_planner_node.physics.Evaluator` (built at the edge) and
optionally a search configuration, as :func:`.planner.plan` does.
"""
from __future__ import annotations

from typing import Any, Callable, Dict, List, Optional, Sequence

from ...config import SearchConfig
from ...physics.evaluator import Evaluator
from .planner import PlanResult, plan


def weight_ablation(evaluator: Evaluator, *, search: Optional[SearchConfig] = None, seed: int = 0,
                    presets: Optional[Sequence[str]] = None, seeds: Optional[int] = None,
                    iterations: Optional[int] = None, progress: Optional[Callable] = None,
                    on_result: Optional[Callable[[str, PlanResult], None]] = None) -> List[Dict[str, Any]]:
    """Run BO once per preset from the same initialisation; returns one dict per preset:
    ``{preset, triplet, statistics, J_star, success}``."""
    base = plan(evaluator, search=search, seed=seed, method="paper", init="ddpm", seeds=seeds, iterations=0,
                progress=progress)
    objective = evaluator.config.objective
    names = list(presets) if presets else list(objective.presets)
    rows = []
    for name in names:
        w = objective.weights(name)
        res = plan(evaluator, search=search, seed=seed, method="paper", iterations=iterations, weights=name,
                   progress=progress, initial=base.initial)
        if on_result:
            on_result(name, res)
        rows.append({"preset": w.name, "triplet": [w.w_c, w.w_mean_c, w.w_worst_q], "statistics": res.statistics,
                     "J_star": res.layout["J"] if res.layout else None, "success": res.success})
    return rows


#: BO iterations of an init ablation at equal wall time when none are given: the budget ends it first
EQUAL_TIME_ITERATIONS = 100_000


def init_ablation(evaluator: Evaluator, *, search: Optional[SearchConfig] = None, seed: int = 0,
                  weights: Optional[str] = None, seeds: Optional[int] = None, iterations: Optional[int] = None,
                  progress: Optional[Callable] = None, time_budget_s: Optional[float] = None) -> List[Dict[str, Any]]:
    """Structured-random versus DDPM initialisation; one dict per variant:
    ``{init, statistics, J_star, success, time_s, n_evaluations, unique_all_feasible_archive}``.

    With ``time_budget_s`` each variant gets that wall time (and, unless ``iterations`` is given,
    BO iterations until it is spent)."""
    if time_budget_s and iterations is None:
        iterations = EQUAL_TIME_ITERATIONS
    out = []
    for init in ("random", "ddpm"):
        res = plan(evaluator, search=search, seed=seed, method="paper", init=init, seeds=seeds, iterations=iterations,
                   weights=weights, progress=progress, time_budget_s=time_budget_s)
        out.append({"init": init, "statistics": res.statistics, "J_star": res.layout["J"] if res.layout else None,
                    "success": res.success, "time_s": res.timings_s["total"], "n_evaluations": dict(res.n_evaluations),
                    "unique_all_feasible_archive": res.statistics["unique_all_feasible_archive"],
                    "budget_spent": res.budget_spent})
    return out
