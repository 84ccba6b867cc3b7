"""The smallest change to a layout that makes it acceptable again at the stages still to come.

A change set names, per hand (indices 0..2 in layout order), whether it is retracted (its module
lowered out of contact: a height-only change), moved (to another point of the stage-0 domain G_0)
or given another model, with the configured cost per hand of each (``repair.costs``). Change sets
are tried in increasing cost; within one cost level every candidate is evaluated and the best J
among the acceptable ones wins (acceptable: feasible at every stage still to come, and no such
stage's quality below ``repair.min_stage_quality``). With the packaged costs the order is: one
retraction, one move, a retraction and a move, two moves, then model changes (alone, then with
moves).

Candidates are evaluated by the vectorised evaluator in batches
(:meth:`~fixture_planner_node.physics.evaluator.Evaluator.evaluate_stages`) over the stages still to
come only. A moved hand takes every G_0 point its model covers (one moved hand), or the points of a
coarser lattice (``move_two_pitch_m``; two or more), whose best pairs are then refined at full
resolution within ``refine_radius_m``. A change set with more candidates than its share of
``max_candidates`` is sub-sampled (seeded, so a repair is reproducible).
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..physics import scores
from ..physics.evaluator import Evaluator
from .config import RepairConfig
from .weak import capacity_scale

#: where a retracted hand is evaluated: far off any product, so it maps to no stage point
#: (not mapped = not in contact; nothing else of the hand enters the evaluation)
RETRACTED_XY = (1.0e3, 1.0e3)

Progress = Callable[[str, float, int], None]


@dataclass(frozen=True)
class ChangeSet:
    """Hands (indices 0..2) retracted, moved and given another model, and the total cost."""

    retract: Tuple[int, ...]
    move: Tuple[int, ...]
    model: Tuple[int, ...]
    cost: float

    @property
    def phase(self) -> str:
        if self.model:
            return "model"
        if self.move:
            return f"move{len(self.move)}"
        return "height"

    def describe(self, ids: Sequence[int]) -> str:
        parts = []
        for what, hands in (("retract", self.retract), ("move", self.move), ("model", self.model)):
            if hands:
                parts.append(f"{what} {'+'.join(str(ids[i]) for i in hands)}")
        return ", ".join(parts) or "none"


@dataclass
class Candidate:
    """One evaluated layout: evaluation positions (a retracted hand off the product), models,
    and its scores over the stages still to come."""

    change: ChangeSet
    positions: np.ndarray       # (3, 3) [m]
    models: np.ndarray          # (3,)
    J: float
    feasible: np.ndarray        # (n_remaining,)
    quality: np.ndarray         # (n_remaining,)

    @property
    def all_feasible(self) -> bool:
        return bool(self.feasible.all())

    @property
    def min_quality(self) -> float:
        return float(self.quality.min())


@dataclass
class SearchOutcome:
    best: Optional[Candidate]            # acceptable, at the cheapest cost level that has one
    fallback: Optional[Candidate]        # feasible (quality below the threshold), cheapest level
    evaluated: int
    tried: List[Dict] = field(default_factory=list)
    cancelled: bool = False
    seconds: float = 0.0


def change_sets(cfg: RepairConfig, from_stage: int, min_active_hands: int,
                retracted: Sequence[int] = ()) -> List[ChangeSet]:
    """Every change set within ``cfg.max_cost``, cheapest first (ties: fewer model changes, then
    fewer moves). A retraction is offered only where the stages still to come allow
    ``min_active_hands`` <= 2 (stage 0 needs all three hands) and no hand is retracted already;
    a hand ``retracted`` already can be moved (back into contact elsewhere), not re-modelled."""
    c = cfg.costs
    hands = range(3)
    out_already = set(int(i) for i in retracted)
    retracts = [()]
    if from_stage >= 1 and min_active_hands <= 2 and not out_already:
        retracts += [(i,) for i in hands]
    out = []
    for r in retracts:
        rest = [i for i in hands if i not in r]
        for nm in range(0, min(cfg.max_moved_hands, len(rest)) + 1):
            for mv in itertools.combinations(rest, nm):
                models = [i for i in rest if i not in out_already or i in mv]
                for nc in range(0, len(models) + 1):
                    for md in itertools.combinations(models, nc):
                        if not (r or mv or md):
                            continue
                        cost = c.height_per_hand * len(r) + c.move_per_hand * len(mv) + c.model_per_hand * len(md)
                        if cost <= cfg.max_cost + 1e-12:
                            out.append(ChangeSet(r, mv, md, float(cost)))
    out.sort(key=lambda s: (round(s.cost, 9), len(s.model), len(s.move), len(s.retract), s.retract, s.move, s.model))
    return out


class _Search:
    def __init__(self, ev: Evaluator, stages: Sequence[int], base_pos: np.ndarray, base_mdl: np.ndarray,
                 weak: np.ndarray, cfg: RepairConfig, weights, seed: int, progress: Optional[Progress],
                 should_stop: Optional[Callable[[], bool]]):
        self.ev, self.stages, self.cfg, self.weights = ev, list(stages), cfg, weights
        self.base_pos = np.asarray(base_pos, float).reshape(3, 3)
        self.base_mdl = np.asarray(base_mdl, np.int64).reshape(3)
        self.weak = np.asarray(weak, bool)
        self.rng = np.random.default_rng(seed)
        self.w = ev.config.objective.weights(weights)
        self.progress, self.should_stop = progress, should_stop
        self.evaluated = 0
        self.cancelled = False
        self.g = ev.domain_points
        gi = ev.stages[0].surface.g_index
        k = max(1, int(round(cfg.move_two_pitch_m / ev.grid.pitch)))
        self.lattice = (gi[:, 0] % k == 0) & (gi[:, 1] % k == 0)
        self._covered = {m: ev.covered_domain(m) for m in range(len(ev.models))}

    # -------------------------------------------------------------- candidate points of a moved hand
    def _points(self, hand: int, model: int, coarse: bool) -> np.ndarray:
        idx = self._covered[model]
        if coarse:
            idx = idx[self.lattice[idx]]
        # a "move" that stays where the hand is, is no move
        d = np.hypot(*(self.g[idx, :2] - self.base_pos[hand, :2]).T)
        return idx[d > self.ev.config.surface.d_map_m]

    def _near(self, hand: int, model: int, point: np.ndarray) -> np.ndarray:
        idx = self._covered[model]
        d = np.hypot(*(self.g[idx, :2] - point[:2]).T)
        return idx[(d <= self.cfg.refine_radius_m + 1e-12)
                   & (np.hypot(*(self.g[idx, :2] - self.base_pos[hand, :2]).T) > self.ev.config.surface.d_map_m)]

    def _layouts(self, cs: ChangeSet, mdl: np.ndarray, point_sets: List[np.ndarray]) -> np.ndarray:
        """(n, 3, 3) positions: the base with the retracted hands off the product and the moved
        hands on every combination of their point sets."""
        base = self.base_pos.copy()
        for i in cs.retract:
            base[i, :2] = RETRACTED_XY
        if not cs.move:
            return base[None]
        grids = np.meshgrid(*point_sets, indexing="ij")
        flat = [g.ravel() for g in grids]
        keep = np.ones(len(flat[0]), bool)
        for a, b in itertools.combinations(range(len(flat)), 2):
            keep &= flat[a] != flat[b]
        pos = np.repeat(base[None], int(keep.sum()), axis=0)
        for h, f in zip(cs.move, flat):
            pos[:, h] = self.g[f[keep]]
        return pos

    # -------------------------------------------------------------- evaluation
    def _evaluate(self, pos: np.ndarray, mdl: np.ndarray, phase: str):
        """Scores of the candidates (positions (n, 3, 3), one model triple) in batches."""
        n = len(pos)
        J = np.full(n, -np.inf)
        allf = np.zeros(n, bool)
        minq = np.zeros(n)
        feas = np.zeros((n, len(self.stages)), bool)
        qual = np.zeros((n, len(self.stages)))
        changed = mdl != self.base_mdl
        for a in range(0, n, self.cfg.batch):
            if self.should_stop is not None and self.should_stop():
                self.cancelled = True
                return J[:a], allf[:a], minq[:a], feas[:a], qual[:a]
            b = min(n, a + self.cfg.batch)
            h, q, v = self._screened(pos[a:b], np.broadcast_to(mdl, (b - a, 3)), np.broadcast_to(changed, (b - a, 3)))
            seq = scores.sequence_scores(h, q, v, self.ev.config.objective.beta, self.ev.config.objective.gamma_q,
                                         self.w)
            J[a:b], allf[a:b], minq[a:b] = seq.J, h.all(axis=1), q.min(axis=1)
            feas[a:b], qual[a:b] = h, q
            self.evaluated += b - a
            if self.progress is not None:
                self.progress(phase, min(1.0, self.evaluated / self.cfg.max_candidates), self.evaluated)
        return J, allf, minq, feas, qual

    def _screened(self, pos, mdl, changed):
        """(h, Q, v) per stage still to come, each (n, S). The first stage is evaluated for all,
        the later ones only where every earlier one is feasible (most candidates of a hard repair
        fail the first: this halves its time); a skipped stage counts as infeasible with v = 1, so
        such a candidate's J is a lower bound (only acceptable or feasible candidates are chosen,
        and their J is exact)."""
        n, S = len(pos), len(self.stages)
        h = np.zeros((n, S), bool)
        q = np.zeros((n, S))
        v = np.ones((n, S))
        sc = capacity_scale(self.weak, changed, self.cfg.weak_hands)
        alive = np.arange(n)
        for j, s in enumerate(self.stages):
            if not len(alive):
                break
            r = self.ev.evaluate_stages(pos[alive], mdl[alive], [s], self.w, sc[alive], chunk=self.cfg.batch)
            h[alive, j], q[alive, j], v[alive, j] = r.feasible[:, 0], r.quality[:, 0], r.violation[:, 0]
            alive = alive[r.feasible[:, 0]]
        return h, q, v

    def run_set(self, cs: ChangeSet, budget: int) -> Tuple[Optional[Candidate], Optional[Candidate], int, int]:
        """Evaluate one change set within ``budget`` candidates: (best acceptable, best feasible,
        candidates evaluated, acceptable count)."""
        n_models = len(self.ev.models)
        options = [[m for m in range(n_models) if m != self.base_mdl[i]] for i in cs.model]
        combos = list(itertools.product(*options)) or [()]
        coarse = len(cs.move) >= 2
        jobs = []
        for combo in combos:
            mdl = self.base_mdl.copy()
            for i, m in zip(cs.model, combo):
                mdl[i] = m
            pts = [self._points(h, int(mdl[h]), coarse) for h in cs.move]
            jobs.append((mdl, pts, int(np.prod([len(p) for p in pts])) if pts else 1))
        total = sum(j[2] for j in jobs)
        share = budget if not coarse else max(1, int(budget * 0.8))  # two moves keep a fifth for refinement
        best = fallback = None
        n_eval = n_ok = 0
        tops = []          # (key, mdl, positions) of the best coarse candidates
        for mdl, pts, count in jobs:
            if self.cancelled:
                break
            if pts and total > share:     # sub-sample every moved hand's points alike
                keep = (share / total) ** (1.0 / len(pts))
                pts = [p if len(p) <= 1 else self.rng.choice(p, max(1, int(len(p) * keep)), replace=False)
                       for p in pts]
            if any(len(p) == 0 for p in pts):
                continue
            pos = self._layouts(cs, mdl, pts)
            best, fallback, ok = self._collect(cs, pos, mdl, best, fallback, tops if coarse else None)
            n_eval += len(pos)
            n_ok += ok
        if coarse and not self.cancelled and self.cfg.refine_top > 0 and tops:
            tops.sort(key=lambda t: t[0], reverse=True)
            left = max(0, budget - n_eval)
            per = max(1, left // max(1, min(self.cfg.refine_top, len(tops))))
            for _, mdl, p in tops[:self.cfg.refine_top]:
                if self.cancelled or left <= 0:
                    break
                pts = [self._near(h, int(mdl[h]), p[h]) for h in cs.move]
                if any(len(q) == 0 for q in pts):
                    continue
                count = int(np.prod([len(q) for q in pts]))
                if count > min(per, left):
                    keep = (min(per, left) / count) ** (1.0 / len(pts))
                    pts = [q if len(q) <= 1 else self.rng.choice(q, max(1, int(len(q) * keep)), replace=False)
                           for q in pts]
                pos = self._layouts(cs, mdl, pts)
                best, fallback, ok = self._collect(cs, pos, mdl, best, fallback, None)
                n_eval += len(pos)
                n_ok += ok
                left -= len(pos)
        return best, fallback, n_eval, n_ok

    def _collect(self, cs, pos, mdl, best, fallback, tops):
        thr = self.cfg.min_stage_quality
        pos = pos[:max(0, self.cfg.max_candidates - self.evaluated)]      # the budget is a hard bound
        J, allf, minq, feas, qual = self._evaluate(pos, mdl, cs.phase)
        acc = allf & (minq >= thr)
        n = len(J)
        pos = pos[:n]

        def cand(k):
            return Candidate(cs, pos[k].copy(), mdl.copy(), float(J[k]), feas[k].copy(), qual[k].copy())

        if acc.any():
            k = int(np.argmax(np.where(acc, J, -np.inf)))
            if best is None or J[k] > best.J:
                best = cand(k)
        if allf.any():
            k = int(np.argmax(np.where(allf, J, -np.inf)))
            if fallback is None or J[k] > fallback.J:
                fallback = cand(k)
        if tops is not None and n:
            key = acc * 4.0 + allf * 2.0 + np.clip(J, -1.0, 1.0)
            for k in np.argsort(-key)[:self.cfg.refine_top]:
                tops.append((float(key[k]), mdl.copy(), pos[k].copy()))
        return best, fallback, int(acc.sum())


def search_repair(ev: Evaluator, stages: Sequence[int], positions: np.ndarray, models: np.ndarray,
                  weak: np.ndarray, cfg: RepairConfig, weights=None, seed: int = 0,
                  progress: Optional[Progress] = None, should_stop: Optional[Callable[[], bool]] = None,
                  from_stage: Optional[int] = None, retracted: Sequence[int] = ()) -> SearchOutcome:
    """Search the change sets cheapest first; stop after the first cost level with an acceptable
    candidate (its best J is :attr:`SearchOutcome.best`).

    Args:
        ev: the evaluator under the measured properties. stages: the stages still to come.
        positions: (3, 3) the current layout [m] (a hand retracted already at :data:`RETRACTED_XY`).
        models: (3,) its model indices. retracted: indices of the hands retracted already.
        weak: (3,) the weak hands. cfg: the ``repair:`` configuration. weights: objective preset.
        seed: sub-sampling seed. progress: ``progress(phase, fraction, evaluated)``.
        should_stop: polled between batches; True ends the search (``cancelled``).
    """
    t0 = time.monotonic()
    s0 = min(stages) if from_stage is None else from_stage
    sets = change_sets(cfg, s0, ev.config.geometry.min_active_hands, retracted)
    srch = _Search(ev, stages, positions, models, weak, cfg, weights, seed, progress, should_stop)
    out = SearchOutcome(None, None, 0)
    level_best: Optional[Candidate] = None
    level_cost = None
    for k, cs in enumerate(sets):
        if level_cost is not None and not math.isclose(cs.cost, level_cost) and level_best is not None:
            break                                   # the cheaper level already has an acceptable repair
        level_cost = cs.cost
        left = cfg.max_candidates - srch.evaluated
        if left <= 0:
            break
        # the cheap change sets come first and are small: each may take a third of what is left,
        # so they are searched in full; the many expensive ones share the rest
        budget = max(1, left // (len(sets) - k), left // 3)
        best, fb, n, n_ok = srch.run_set(cs, budget)
        out.tried.append({"change": cs.describe([1, 2, 3]), "phase": cs.phase, "cost": cs.cost, "candidates": n,
                          "acceptable": n_ok})
        if best is not None and (level_best is None or best.J > level_best.J):
            level_best = best
        if fb is not None and (out.fallback is None or (fb.change.cost == out.fallback.change.cost
                                                        and fb.J > out.fallback.J)):
            out.fallback = fb
        if srch.cancelled:
            break
    out.best = level_best
    out.evaluated = srch.evaluated
    out.cancelled = srch.cancelled
    out.seconds = time.monotonic() - t0
    return out
