"""Bayesian optimisation over the shared layout (paper section "Bayesian Optimization").

Two exact GPs with the mixed kernel model Q_{k,0} and J_k on the 15-d features; each iteration
scores the candidate pool K_t with one batched posterior per GP, selects by Eq.
``bo_candidate_selection`` (blended EI, feasibility gate, exploration step), evaluates the chosen
candidate at every stage and adds it to both GPs by a rank-1 update. Hyperparameters are refitted
by marginal likelihood every ``refit_every`` iterations (on at most ``fit_max_points`` records,
warm-started), when the pool is also rebuilt; every ``pool_refill_every`` iterations new local
candidates around the current best are added and the pool is trimmed back by acquisition.

Pool candidates: perturbations of the best archive records (all-stage-feasible first) and fresh
structured-random candidates, all on G_0, never already evaluated, never duplicated.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, List, Optional, Tuple

import numpy as np

from ...config import SearchConfig
from ...physics.evaluator import Evaluator
from ..acquisition import blended_acquisition, expected_improvement, select
from ..encoding.archive import Archive
from ..encoding.candidates import CandidateSpace
from ..surrogate.gp import GPHyper, IncrementalGP, fit_hyperparameters, standardise
from ..surrogate.kernels import MixedKernel


@dataclass
class BORun:
    """Trace of one BO run."""

    rows: List[int] = field(default_factory=list)          # archive record of each iteration
    how: List[str] = field(default_factory=list)           # argmax / explore-top / explore-pool
    origin: List[str] = field(default_factory=list)        # local (perturbed best) / fresh (domain sample)
    best_j: List[float] = field(default_factory=list)      # best all-stage-feasible J after each iteration (nan if none)
    hyper_q: List[GPHyper] = field(default_factory=list)
    hyper_j: List[GPHyper] = field(default_factory=list)
    iterations_done: int = 0


class _Pool:
    """Candidate pool K_t mirrored in the same column order as both GPs' pools."""

    def __init__(self):
        self.idx = np.zeros((0, 3), np.int64)
        self.models = np.zeros((0, 3), np.int64)
        self.keys = np.zeros(0, np.int64)
        self.proxy = np.zeros(0)
        self.fresh = np.zeros(0, bool)

    def __len__(self) -> int:
        return len(self.keys)

    def extend(self, idx, models, keys, proxy, fresh) -> None:
        self.fresh = np.concatenate([self.fresh, fresh])
        self.idx = np.concatenate([self.idx, idx])
        self.models = np.concatenate([self.models, models])
        self.keys = np.concatenate([self.keys, keys])
        self.proxy = np.concatenate([self.proxy, proxy])

    def remove(self, j: int) -> None:  # same swap-with-last as IncrementalGP.remove_pool
        last = len(self.keys) - 1
        for a in ("idx", "models", "keys", "proxy", "fresh"):
            arr = getattr(self, a)
            if j != last:
                arr[j] = arr[last]
            setattr(self, a, arr[:last])

    def keep(self, keep: np.ndarray) -> None:
        for a in ("idx", "models", "keys", "proxy", "fresh"):
            setattr(self, a, getattr(self, a)[keep])

    def clear(self) -> None:
        self.__init__()


class BayesianOptimiser:
    """The BO loop on one archive.

    Args:
        ev: evaluator; space: candidate space; archive: records so far (the seeds among them).
        cfg: the search configuration; weights: objective weights of the run.
        rng: the run's numpy Generator.
    """

    def __init__(self, ev: Evaluator, space: CandidateSpace, archive: Archive, cfg: SearchConfig, weights,
                 rng: np.random.Generator):
        self.ev, self.space, self.archive, self.cfg, self.weights, self.rng = ev, space, archive, cfg, weights, rng
        self.kernel = MixedKernel(space.r_suc, cfg.gp.tau_m_m)
        g = cfg.gp
        self.bounds = [tuple(g.length_p_bounds), tuple(g.length_d_bounds), tuple(g.signal_var_bounds),
                       tuple(g.noise_var_bounds)]
        self.pool = _Pool()
        self.gp_q: Optional[IncrementalGP] = None
        self.gp_j: Optional[IncrementalGP] = None
        #: constant GP prior means (Q_0, J); None = the training targets' mean
        self.prior_means: Tuple[Optional[float], Optional[float]] = (None, None)
        #: polled after each iteration of the hyperparameter fits (the planner sets it to its time
        #: budget's deadline: a long fit ends early when the budget is spent)
        self.fit_should_stop: Callable[[], bool] = lambda: False

    # ------------------------------------------------------------------ GP fitting
    def _fit(self, F: np.ndarray, y: np.ndarray, J: np.ndarray, start: GPHyper, prior_mean=None) -> GPHyper:
        g = self.cfg.gp
        n = len(y)
        if n > g.fit_max_points:
            half = g.fit_max_points // 2
            order = np.lexsort((np.arange(n), -J))
            best = order[:half]
            rest = np.setdiff1d(np.arange(n), best)
            pick = np.sort(np.concatenate([best, self.rng.choice(rest, g.fit_max_points - half, replace=False)]))
        else:
            pick = np.arange(n)
        ys, _, _ = standardise(y[pick], prior_mean)
        return fit_hyperparameters(self.kernel, F[pick], ys, self.bounds, start, g.max_fit_iterations, g.jitter,
                                   should_stop=self.fit_should_stop)

    def _build_gps(self, rows: np.ndarray, capacity: int) -> None:
        a = self.archive
        F = self.space.features(a.idx[rows], a.models[rows])
        yq, yj = a.quality[rows, 0], a.J[rows]
        start = GPHyper(*self.cfg.gp.init)
        pq, pj = self.prior_means
        hq = self._fit(F, yq, yj, start, pq)
        hj = self._fit(F, yj, yj, start, pj)
        cap_pool = self.cfg.bo.pool_size + self.cfg.bo.pool_refill + 1
        self.gp_q = IncrementalGP(self.kernel, hq, F, yq, capacity, cap_pool, self.cfg.gp.jitter, pq)
        self.gp_j = IncrementalGP(self.kernel, hj, F, yj, capacity, cap_pool, self.cfg.gp.jitter, pj)

    def _refit(self) -> None:
        gq, gj = self.gp_q, self.gp_j
        F, yq, yj = gq.train_F, gq.train_y, gj.train_y
        hq = self._fit(F, yq, yj, gq.hyper, gq.prior_mean)
        hj = self._fit(F, yj, yj, gj.hyper, gj.prior_mean)
        gq.clear_pool()
        gj.clear_pool()
        self.pool.clear()
        gq.refit(hq)
        gj.refit(hj)

    # ------------------------------------------------------------------ pool
    def _parents(self) -> np.ndarray:
        return self.archive.best_rows(self.cfg.bo.parents_top)

    def _new_candidates(self, n_local: int, n_fresh: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Up to ``n_local`` perturbations of the best records and ``n_fresh`` structured-random
        candidates, none evaluated or pooled already; returns ``(idx, models, fresh)``."""
        b = self.cfg.bo
        par = self._parents() if n_local > 0 else np.zeros(0, np.int64)
        if n_local > 0 and len(par) == 0:
            n_fresh, n_local = n_fresh + n_local, 0
        parts = []  # (idx, models, fresh flag, quota)
        if n_local > 0:
            pick = par[self.rng.integers(0, len(par), 2 * n_local)]
            i, m = self.space.perturb(self.rng, self.archive.idx[pick], self.archive.models[pick],
                                      b.perturb_sigma_m, b.perturb_one_hand_prob, b.model_change_prob)
            parts.append((i, m, False, n_local))
        if n_fresh > 0:
            i, m = self.space.sample(self.rng, 2 * n_fresh)
            parts.append((i, m, True, n_fresh))
        out_i, out_m, out_f = [np.zeros((0, 3), np.int64)], [np.zeros((0, 3), np.int64)], [np.zeros(0, bool)]
        taken = set(self.pool.keys.tolist())
        for i, m, fresh, quota in parts:
            keys = self.space.keys(i, m)
            new = ~self.archive.contains(keys)
            sel = []
            for r, k in enumerate(keys.tolist()):
                if len(sel) >= quota:
                    break
                if new[r] and k not in taken:
                    taken.add(k)
                    sel.append(r)
            out_i.append(i[sel])
            out_m.append(m[sel])
            out_f.append(np.full(len(sel), fresh))
        return np.concatenate(out_i), np.concatenate(out_m), np.concatenate(out_f)

    def _add_to_pool(self, idx: np.ndarray, models: np.ndarray, fresh: np.ndarray) -> None:
        if len(idx) == 0:
            return
        g0 = self.space.stage0(idx, models)
        F = self.space.features(idx, models)
        self.gp_q.add_pool(F)
        self.gp_j.add_pool(F)
        self.pool.extend(idx, models, self.space.keys(idx, models), g0.proxy, fresh)

    def _rebuild_pool(self) -> None:
        b = self.cfg.bo
        n_fresh = int(round(b.pool_size * b.pool_fresh_fraction))
        self._add_to_pool(*self._new_candidates(b.pool_size - n_fresh, n_fresh))

    def _acquisition(self) -> np.ndarray:
        b = self.cfg.bo
        mq, sq = self.gp_q.pool_posterior()
        mj, sj = self.gp_j.pool_posterior()
        ei_q = expected_improvement(mq, sq, float(self.gp_q.train_y.max()), b.ei_xi)
        ei_j = expected_improvement(mj, sj, float(self.gp_j.train_y.max()), b.ei_xi)
        return blended_acquisition(ei_q, ei_j, b.alpha_acq, self.pool.proxy, b.gate_floor)

    def _refill(self) -> None:
        b = self.cfg.bo
        self._add_to_pool(*self._new_candidates(b.pool_refill, 0))
        if len(self.pool) > b.pool_size:
            acq = self._acquisition()
            keep = np.sort(np.argsort(-acq, kind="stable")[:b.pool_size])
            self.pool.keep(keep)
            self.gp_q.keep_pool(keep)
            self.gp_j.keep_pool(keep)

    # ------------------------------------------------------------------ loop
    def run(self, seed_rows: np.ndarray, iterations: int, progress: Optional[Callable[[int, int, float], None]] = None,
            should_stop: Optional[Callable[[], bool]] = None, context_rows: Optional[np.ndarray] = None) -> BORun:
        """Run ``iterations`` BO iterations from the seed records ``seed_rows``; ``context_rows``
        (other evaluated records, e.g. a sample of the DDPM phase's) join the surrogates' training
        data without being seeds."""
        out = BORun()
        stop = should_stop or (lambda: False)
        seed_rows = np.asarray(seed_rows, np.int64)
        a = self.archive
        best = float(np.max(a.J[seed_rows][a.all_feasible[seed_rows]])) if a.all_feasible[seed_rows].any() else float("nan")
        if iterations <= 0:
            return out
        train = seed_rows if context_rows is None else np.concatenate([seed_rows, np.asarray(context_rows, np.int64)])
        self._build_gps(train, len(train) + min(iterations, 2000) + 1)
        out.hyper_q.append(self.gp_q.hyper)
        out.hyper_j.append(self.gp_j.hyper)
        self._rebuild_pool()
        b = self.cfg.bo
        for t in range(iterations):
            if stop():
                break
            if t > 0 and t % self.cfg.gp.refit_every == 0:
                self._refit()
                out.hyper_q.append(self.gp_q.hyper)
                out.hyper_j.append(self.gp_j.hyper)
                self._rebuild_pool()
            elif t > 0 and t % b.pool_refill_every == 0:
                self._refill()
            if len(self.pool) == 0:
                self._rebuild_pool()
                if len(self.pool) == 0:
                    break
            acq = self._acquisition()
            j, how = select(acq, self.rng, b.explore_prob, b.explore_top, b.explore_top_prob)
            idx, models = self.pool.idx[j:j + 1], self.pool.models[j:j + 1]
            out.origin.append("fresh" if self.pool.fresh[j] else "local")
            res = self.ev.evaluate_batch(self.space.positions(idx), models, weights=self.weights)
            row = int(a.add(idx, models, res, "bo", t)[0])
            self.gp_q.observe_pool(j, float(res.quality[0, 0]))
            self.gp_j.observe_pool(j, float(res.J[0]))
            self.pool.remove(j)
            if res.all_feasible[0] and not (res.J[0] <= best):
                best = float(res.J[0])
            out.rows.append(row)
            out.how.append(how)
            out.best_j.append(best)
            out.iterations_done = t + 1
            if progress:
                progress(t + 1, iterations, best)
        return out
