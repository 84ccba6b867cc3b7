"""``repair_layout``: re-check a layout with the measured mass properties from a stage on, and
plan the smallest change that makes it acceptable again (the library behind
``fixture-planner repair`` and the planner node's ``planner/repair`` action).

The stages before ``from_stage`` are done: they are neither re-checked nor held against a repair.
The current layout is evaluated at the stages from ``from_stage`` on, under the measured masses and
CoGs (:mod:`.measured`) and with the weak hands' reduced capacities (:mod:`.weak`). It needs a repair
when one of those stages is infeasible or its quality Q_s is below ``repair.min_stage_quality``;
then :func:`.search.search_repair` finds the cheapest change set that fixes it (best J within).

The result's ``layout`` is the layout JSON with the keys ``fixture-planner plan`` writes
(``product``, ``weights``, ``hands``, ``stages``, ``C``, ``Q_rob``, ``Q``, ``J``, ``all_feasible``;
here over the stages still to come), plus ``current_stage`` (= ``from_stage``: a later repair from
an earlier stage is refused), ``moved_hands``, ``changed_models``, ``retracted_hands``, ``reason``,
``cost`` and ``repair`` (the measured properties used, the layout's state before, the change sets
tried, time). A retracted hand keeps its x, y; its z is ``retract_drop_m`` below the stage-0
surface there (its module lowered out of contact).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence

import numpy as np

from ..errors import LayoutError
from ..layout_io import Layout, layout_from_dict, layout_to_dict
from ..physics.evaluator import Evaluator, LayoutReport
from ..validation import check_layout_fits
from .config import RepairConfig, repair_config
from .measured import Measured, MeasuredError, StageProperties, stage_properties
from .search import RETRACTED_XY, Candidate, search_repair
from .weak import capacity_scale, weak_mask

#: exit code of ``fixture-planner repair`` when no change within the configured costs makes the
#: layout feasible at the stages still to come (the reason is still written)
EXIT_NO_REPAIR = 3


class RepairRequestError(LayoutError):
    """The repair request does not fit: a stage already done, a layout for another product."""


@dataclass
class RepairResult:
    """What :func:`repair_layout` decided.

    ``success``: the returned layout is feasible at every stage from ``from_stage`` on (unchanged
    or repaired); ``repaired``: it differs from the input; ``layout``: the output JSON (see the
    module doc; on failure the input hands with the reason).
    """

    success: bool
    repaired: bool
    layout: Dict[str, Any]
    moved_hands: List[int]
    changed_models: List[int]
    retracted_hands: List[int]
    reason: str
    cost: float
    cancelled: bool = False
    seconds: float = 0.0
    evaluated: int = 0
    stage_properties: List[StageProperties] = field(default_factory=list)


def _check_request(ev: Evaluator, layout: Layout, from_stage: Any, measured: Measured) -> int:
    src = layout.source
    n = ev.n_stages
    if isinstance(from_stage, bool) or not isinstance(from_stage, (int, np.integer)):
        raise RepairRequestError(f"from_stage: must be a stage index 0..{n - 1} (got {from_stage!r})")
    s = int(from_stage)
    if not 0 <= s < n:
        raise RepairRequestError(f"from_stage: {s} is not a stage of the product {ev.product.name!r} "
                                 f"(stages 0..{n - 1})")
    cur = layout.extra.get("current_stage")
    if cur is not None:
        if isinstance(cur, bool) or not isinstance(cur, int) or not 0 <= cur < n:
            raise RepairRequestError(f"{src}: current_stage: must be a stage index 0..{n - 1} (got {cur!r})")
        if s < cur:
            raise RepairRequestError(f"from_stage: {s} is a stage already done: the layout {src} is in use from "
                                     f"stage {cur} (current_stage = {cur})")
    check_layout_fits(layout, ev)          # its product, its models, its hands on the product
    for k, hid in enumerate(measured.weak_hands):
        if hid not in layout.ids:
            raise MeasuredError(f"{measured.source}: weak_hands.{k}: the layout has no hand {hid}")
    return s


def _retracted_already(ev: Evaluator, layout: Layout, cfg: RepairConfig) -> List[int]:
    """Indices of the hands that a previous repair retracted: listed in the layout's
    ``retracted_hands``, or with a z more than half ``retract_drop_m`` below the stage-0 surface at
    their x, y (what is left of a retraction once the layout went through a FixtureLayout message)."""
    listed = layout.extra.get("retracted_hands", [])
    if not isinstance(listed, list) or not all(isinstance(h, int) and not isinstance(h, bool) for h in listed):
        raise LayoutError(f"{layout.source}: retracted_hands: must be a list of hand ids (got {listed!r})")
    for k, hid in enumerate(listed):
        if hid not in layout.ids:
            raise LayoutError(f"{layout.source}: retracted_hands.{k}: the layout has no hand {hid}")
    surf0 = ev.stages[0].surface
    idx, _ = surf0.map_to_good(layout.positions[:, :2], np.inf)
    low = layout.positions[:, 2] < surf0.g_points[idx, 2] - 0.5 * cfg.retract_drop_m
    return [i for i in range(3) if layout.ids[i] in listed or bool(low[i])]


def _report_dict(rep: LayoutReport, stages: Sequence[int]) -> List[Dict[str, Any]]:
    out = []
    for st in rep.stages:
        if st.index not in stages:
            continue
        tm = st.tipping_margin_m
        out.append({"index": st.index, "name": st.name, "feasible": bool(st.feasible), "quality": float(st.quality),
                    "violation": float(st.violation), "soft_feasibility": float(st.soft_feasibility),
                    "active_hands": list(st.active_hands),
                    "tipping_margin_m": float(tm) if np.isfinite(tm) else None,
                    "mass_kg": float(st.mass_kg), "cog_m": [float(v) for v in st.cog_m],
                    "failed_checks": list(st.failed_checks)})
    return out


def _diagnose(stage_rows: List[Dict[str, Any]], thr: float) -> List[str]:
    """Why each stage still to come fails (infeasible: its failed checks; or its quality)."""
    out = []
    for st in stage_rows:
        if not st["feasible"]:
            checks = "; ".join(st["failed_checks"][:3]) + (" ..." if len(st["failed_checks"]) > 3 else "")
            out.append(f"stage {st['index']} ({st['name']}) infeasible: {checks or 'no feasible contact set'}")
        elif st["quality"] < thr:
            out.append(f"stage {st['index']} ({st['name']}) quality Q = {st['quality']:.3f} < "
                       f"min_stage_quality {thr:g}")
    return out


def repair_layout(evaluator: Evaluator, layout: Layout, from_stage: int, measured: Measured, *,
                  weights: Optional[str] = None, seed: int = 0,
                  progress: Optional[Callable[[str, float, int], None]] = None,
                  should_stop: Optional[Callable[[], bool]] = None,
                  config: Optional[RepairConfig] = None) -> RepairResult:
    """Re-check ``layout`` from ``from_stage`` on under ``measured`` and repair it if needed.

    Args:
        evaluator: the product's evaluator (file properties; :func:`~fixture_planner_node.resolve.load_evaluator`).
        layout: the current layout (:func:`~fixture_planner_node.layout_io.read_layout`).
        from_stage: the first stage still to come.
        measured: the measured properties (:func:`.measured.read_measured`).
        weights: objective preset (default: the configuration's). seed: sub-sampling seed.
        progress: ``progress(phase, fraction, candidates)``; phases ``check``, ``height``,
            ``move1``, ``move2``, ``model``.
        should_stop: polled between batches; True ends the search (``cancelled``; nothing repaired).
        config: the ``repair:`` section (default: the evaluator's configuration's).

    Raises:
        RepairRequestError, MeasuredError, LayoutError, ConfigError: bad input, naming the field and value.
    """
    t0 = time.monotonic()
    cfg = config if config is not None else repair_config(evaluator.config)
    s0 = _check_request(evaluator, layout, from_stage, measured)
    stages = list(range(s0, evaluator.n_stages))
    props = stage_properties(evaluator.product, measured, s0, cfg.propagate)
    ev = evaluator.with_mass_properties({p.index: (p.mass_kg, p.cog_m) for p in props})
    ids = list(layout.ids)
    base_mdl = layout.model_indices(ev.models.names)
    base_pos = np.asarray(layout.positions, float)
    pre = _retracted_already(ev, layout, cfg)
    base_eval = base_pos.copy()
    for i in pre:
        base_eval[i, :2] = RETRACTED_XY
    weak = weak_mask(ids, measured.weak_hands)
    thr = cfg.min_stage_quality
    w = ev.config.objective.weights(weights)
    if progress is not None:
        progress("check", 0.0, 0)

    def report(pos, mdl) -> LayoutReport:
        sc = capacity_scale(weak, mdl != base_mdl, cfg.weak_hands)[0]
        return ev.evaluate_layout(pos, mdl, weights=w, hand_ids=ids, capacity_scale=sc)

    def scores(pos, mdl):
        sc = capacity_scale(weak, mdl != base_mdl, cfg.weak_hands)
        return ev.evaluate_stages(pos[None], mdl[None], stages, w, sc)

    before_rep = report(base_eval, base_mdl)
    before_rows = _report_dict(before_rep, stages)
    before = scores(base_eval, base_mdl)
    problems = _diagnose(before_rows, thr)
    feasible_before = bool(before.all_feasible[0])
    weak_txt = f"; weak hands {measured.weak_hands}" if measured.weak_hands else ""
    if pre:
        weak_txt += f"; hands {[ids[i] for i in pre]} retracted already (out of contact)"
    meas_txt = ", ".join(f"stage {p.index}: {p.mass_kg:.3f} kg (file {p.file_mass_kg:.3f}), CoG "
                         f"({p.cog_m[0] * 1e3:.1f}, {p.cog_m[1] * 1e3:.1f}) mm "
                         f"(file ({p.file_cog_m[0] * 1e3:.1f}, {p.file_cog_m[1] * 1e3:.1f}))"
                         + ("" if p.source == "measured" else f" [{p.source}]") for p in props)

    outcome = None
    chosen: Optional[Candidate] = None
    if not problems:
        reason = (f"no repair needed: the layout is feasible at stages {s0}..{stages[-1]} under the measured "
                  f"properties{weak_txt}, lowest quality {float(before.quality.min()):.3f} >= min_stage_quality "
                  f"{thr:g} ({meas_txt})")
    else:
        outcome = search_repair(ev, stages, base_eval, base_mdl, weak, cfg, w, seed, progress, should_stop, s0,
                                pre)
        chosen = outcome.best
        if chosen is None and outcome.fallback is not None and not feasible_before:
            chosen = outcome.fallback          # feasible again, if not of the quality asked for
        head = "before the repair: " + "; ".join(problems) + f" ({meas_txt}{weak_txt})"
        if outcome.cancelled:
            chosen = None
            reason = f"cancelled after {outcome.evaluated} candidates; nothing repaired. {head}"
        elif chosen is None:
            reason = (f"no feasible repair within cost {cfg.max_cost:g} (at most {cfg.max_moved_hands} hands moved; "
                      f"{outcome.evaluated} candidates in {len(outcome.tried)} change sets): plan the layout again "
                      f"(fixture-planner plan). {head}"
                      if not feasible_before else
                      f"the layout stays: it is feasible, and no change within cost {cfg.max_cost:g} reaches "
                      f"min_stage_quality {thr:g}. {head}")
        else:
            q = "" if chosen.min_quality >= thr else f" (quality {chosen.min_quality:.3f} stays below {thr:g})"
            reason = (f"repaired ({chosen.change.describe(ids)}; cost {chosen.change.cost:g}): feasible at stages "
                      f"{s0}..{stages[-1]}, lowest quality {chosen.min_quality:.3f}{q}. {head}")

    if chosen is None:
        pos_eval, mdl_out = base_eval, base_mdl
        moved, changed, new_out, cost = [], [], [], 0.0
    else:
        pos_eval, mdl_out = chosen.positions, chosen.models
        moved = [ids[i] for i in chosen.change.move]
        changed = [ids[i] for i in chosen.change.model]
        new_out = list(chosen.change.retract)
        cost = chosen.change.cost
    still_out = [i for i in pre if ids[i] not in moved]       # retracted before and not moved back
    retracted = sorted(ids[i] for i in still_out + new_out)
    success = (chosen is not None) or (not problems) or (feasible_before and outcome is not None
                                                         and not outcome.cancelled)
    rep = report(pos_eval, mdl_out) if chosen is not None else before_rep
    after = scores(pos_eval, mdl_out) if chosen is not None else before
    pos_out = np.asarray(pos_eval, float).copy()
    surf0 = ev.stages[0].surface
    for i in still_out:
        pos_out[i] = base_pos[i]
    for i in new_out:
        pos_out[i] = base_pos[i]
        idx, _ = surf0.map_to_good(base_pos[i, :2][None], np.inf)
        pos_out[i, 2] = float(surf0.g_points[idx[0], 2]) - cfg.retract_drop_m
    names = [ev.models.names[int(m)] for m in mdl_out]
    extra = {k: v for k, v in layout.extra.items()
             if k not in ("stages", "C", "Q_rob", "Q", "J", "all_feasible", "moved_hands", "changed_models",
                          "retracted_hands", "reason", "cost", "repair", "current_stage", "statistics")}
    out = layout_to_dict(np.round(pos_out, 9), names, ids, extra)
    out.update({
        "product": ev.product.name, "weights": w.name, "weight_triplet": [w.w_c, w.w_mean_c, w.w_worst_q],
        "stages": _report_dict(rep, stages),
        "C": float(after.C[0]), "Q_rob": float(after.Q_rob[0]), "Q": float(after.Q[0]), "J": float(after.J[0]),
        "all_feasible": bool(after.all_feasible[0]),
        "current_stage": s0, "moved_hands": moved, "changed_models": changed, "retracted_hands": retracted,
        "reason": reason, "cost": float(cost),
        "repair": {
            "from_stage": s0, "checked_stages": stages, "repaired": chosen is not None, "feasible": bool(success),
            "stage_properties": [p.to_dict() for p in props], "weak_hands": list(measured.weak_hands),
            "retracted_before": [ids[i] for i in pre],
            "weak_hand_model": cfg.weak_hands.model_dump(), "min_stage_quality": thr,
            "before": {"stages": before_rows, "J": float(before.J[0]), "problems": problems},
            "tried": [] if outcome is None else outcome.tried,
            "candidates_evaluated": 0 if outcome is None else outcome.evaluated,
            "seed": int(seed), "time_s": round(time.monotonic() - t0, 3),
        },
    })
    layout_from_dict(out, "<repaired layout>")      # what is written reads back
    return RepairResult(success=bool(success), repaired=chosen is not None, layout=out, moved_hands=moved,
                        changed_models=changed, retracted_hands=retracted, reason=reason, cost=float(cost),
                        cancelled=bool(outcome is not None and outcome.cancelled),
                        seconds=time.monotonic() - t0,
                        evaluated=0 if outcome is None else outcome.evaluated, stage_properties=props)
