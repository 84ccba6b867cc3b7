"""Candidates on the stage-0 candidate domain G_0, their stage-0 geometry and BO features.

Every candidate the search proposes lies on G_0: a hand is a G_0 point index (its position is that
point, [m], object frame) and a model index into the product's model table. Candidates are
therefore ``idx`` (N, 3) int and ``models`` (N, 3) int arrays; their positions are
``space.points[idx]`` (N, 3, 3). Mapping a G_0 point at stage 0 returns the point itself, so the
stage-0 geometry below (coverage, spacing, boundary margin) is the evaluator's exactly, at a small
fraction of its cost (no load cases): it gives the BO features (Eq. ``bo_feature_vector``) and the
feasibility proxy f_proxy of Eq. ``bo_candidate_selection`` for unevaluated pool candidates.

With ``canonical`` ordering the three hands of a candidate are sorted by (x, y): the modules differ
only by their model, so every physical layout has one representation (deduplication, per-hand
kernel terms).
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import Optional, Sequence, Tuple

import numpy as np

from ...physics.evaluator import Evaluator

PAIRS = tuple(combinations(range(3), 2))


@dataclass
class Stage0Geometry:
    """Stage-0 geometry of N candidates (same definitions as :class:`BatchEvaluation`'s stage-0 fields).

    ``valid`` (N, 3) hand covered (active) at stage 0; ``geometric`` (N,) enough active hands, no
    collision, boundary-margin minimum met; ``d_edge`` (N, 3) [m]; ``min_margin_norm`` (N,) min_i
    clip(d_edge / d_norm, 0, 1); ``proxy`` (N,) = mean(valid fraction, geometric, min_margin_norm).
    """

    valid: np.ndarray
    geometric: np.ndarray
    d_edge: np.ndarray
    min_margin_norm: np.ndarray
    proxy: np.ndarray


class CandidateSpace:
    """The stage-0 candidate domain of one evaluator: sampling, snapping, perturbing, keys, features.

    Args:
        ev: the product's :class:`Evaluator`.
        canonical: sort each candidate's hands by (x, y).
    """

    def __init__(self, ev: Evaluator, canonical: bool = True):
        self.ev = ev
        self.canonical = bool(canonical)
        surf = ev.stages[0].surface
        self.surface = surf
        self.points = surf.g_points                   # (nG, 3) [m]
        self.n = len(self.points)
        self.n_models = len(ev.models)
        lo, hi = ev.domain_bounds
        self.lo = lo
        self.span = np.where(hi - lo > 1e-12, hi - lo, 1.0)
        cfg = ev.config
        self.cov_ok = surf.cov[:, :-1] >= cfg.surface.cov_min   # (n_models, nG)
        d_edge = surf.d_edge[:-1].copy()
        fin = np.isfinite(d_edge)
        d_edge[~fin] = d_edge[fin].max() if fin.any() else 0.0
        self.d_edge = d_edge                          # (nG,) [m]
        self.d_norm = cfg.quality.d_norm_m
        self.r_suc = np.asarray(ev.models.r_suc, float)
        self.r_phy = np.asarray(ev.models.r_phy, float)
        self.d_gap = cfg.geometry.d_gap_m
        self.d_edge_min = cfg.geometry.d_edge_min_m
        self.min_active = cfg.geometry.min_active_hands_stage0
        self._covered = [np.nonzero(self.cov_ok[m])[0] for m in range(self.n_models)]
        self._key_base = (self.n, self.n_models)
        if float(self.n) ** 3 * float(self.n_models) ** 3 >= 2.0 ** 62:
            raise ValueError(f"stage-0 domain too large for 64-bit candidate keys ({self.n} points)")

    # ------------------------------------------------------------------ basic conversions
    def positions(self, idx: np.ndarray) -> np.ndarray:
        """(N, 3, 3) positions [m] of (N, 3) G_0 indices."""
        return self.points[np.asarray(idx, np.int64)]

    def snap(self, xy: np.ndarray) -> np.ndarray:
        """G_0 indices (...) of the nearest G_0 point (in XY, no distance limit) to xy (..., 2) [m]."""
        idx, _ = self.surface.map_to_good(np.asarray(xy, float)[..., :2], np.inf)
        return idx

    def order(self, idx: np.ndarray, models: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """Canonical hand order (by x, then y) when enabled; copies otherwise."""
        idx = np.array(idx, np.int64, copy=True).reshape(-1, 3)
        models = np.array(models, np.int64, copy=True).reshape(-1, 3)
        if not self.canonical or len(idx) == 0:
            return idx, models
        p = self.points[idx]
        # per row: sort the hands by x, then y, then model (G_0 points lie on a grid: compare in um)
        kx = np.rint(p[..., 0] * 1e6).astype(np.int64)
        ky = np.rint(p[..., 1] * 1e6).astype(np.int64)
        order = np.lexsort((models, ky, kx), axis=-1)
        rows = np.arange(len(idx))[:, None]
        return idx[rows, order], models[rows, order]

    def keys(self, idx: np.ndarray, models: np.ndarray) -> np.ndarray:
        """(N,) int64 identity of each candidate (hand order as given)."""
        idx = np.asarray(idx, np.int64).reshape(-1, 3)
        models = np.asarray(models, np.int64).reshape(-1, 3)
        n, nm = self._key_base
        k = (idx[:, 0] * n + idx[:, 1]) * n + idx[:, 2]
        return (k * nm + models[:, 0]) * nm * nm + models[:, 1] * nm + models[:, 2]

    # ------------------------------------------------------------------ generation
    def sample(self, rng: np.random.Generator, n: int, models: Optional[np.ndarray] = None) -> Tuple[np.ndarray, np.ndarray]:
        """Structured-random candidates: random models (unless given) and each hand drawn uniformly
        from the part of G_0 its model covers (as :meth:`Evaluator.sample_domain`). Returns
        ``(idx, models)`` in canonical order."""
        if models is None:
            models = rng.integers(0, self.n_models, size=(n, 3))
        models = np.asarray(models, np.int64).reshape(n, 3)
        idx = np.empty((n, 3), np.int64)
        for m in range(self.n_models):
            sel = models == m
            cand = self._covered[m] if len(self._covered[m]) else np.arange(self.n)
            idx[sel] = cand[rng.integers(0, len(cand), int(sel.sum()))]
        return self.order(idx, models)

    def sample_uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """(n, 3) G_0 indices drawn uniformly (no model)."""
        return rng.integers(0, self.n, size=(n, 3))

    def perturb(self, rng: np.random.Generator, idx: np.ndarray, models: np.ndarray, sigmas: Sequence[float],
                one_hand_prob: float, model_change_prob: float) -> Tuple[np.ndarray, np.ndarray]:
        """Local candidates around parents (N, 3): each moves all hands (or, with ``one_hand_prob``,
        one) by a normal XY step with a sigma drawn from ``sigmas`` [m], snaps them to G_0 and, with
        ``model_change_prob``, gives one hand another model. Returns canonical ``(idx, models)``."""
        idx = np.asarray(idx, np.int64).reshape(-1, 3)
        models = np.array(models, np.int64, copy=True).reshape(-1, 3)
        n = len(idx)
        sig = np.asarray(sigmas, float)[rng.integers(0, len(sigmas), n)]
        step = rng.normal(size=(n, 3, 2)) * sig[:, None, None]
        one = rng.random(n) < one_hand_prob
        which = rng.integers(0, 3, n)
        mask = np.ones((n, 3), bool)
        mask[one] = False
        mask[one, which[one]] = True
        xy = self.points[idx][..., :2] + step * mask[..., None]
        new_idx = self.snap(xy)
        chg = rng.random(n) < model_change_prob
        if chg.any() and self.n_models > 1:
            h = rng.integers(0, 3, n)
            rows = np.nonzero(chg)[0]
            shift = rng.integers(1, self.n_models, len(rows))
            models[rows, h[rows]] = (models[rows, h[rows]] + shift) % self.n_models
        return self.order(new_idx, models)

    # ------------------------------------------------------------------ stage-0 geometry and features
    def stage0(self, idx: np.ndarray, models: np.ndarray) -> Stage0Geometry:
        """Stage-0 geometry of candidates on G_0 (no load cases): see :class:`Stage0Geometry`."""
        idx = np.asarray(idx, np.int64).reshape(-1, 3)
        models = np.asarray(models, np.int64).reshape(-1, 3)
        valid = self.cov_ok[models, idx]
        p = self.points[idx]
        rp = self.r_phy[models]
        collide = np.zeros(len(idx), bool)
        for i, j in PAIRS:
            dij = np.sqrt(((p[:, i] - p[:, j]) ** 2).sum(axis=1))
            collide |= valid[:, i] & valid[:, j] & (dij < rp[:, i] + rp[:, j] + self.d_gap)
        d_edge = self.d_edge[idx]
        edge_ok = (~valid | (d_edge >= self.d_edge_min)).all(axis=1)
        geometric = (valid.sum(axis=1) >= self.min_active) & ~collide & edge_ok
        mnorm = np.clip(d_edge / self.d_norm, 0.0, 1.0).min(axis=1)
        proxy = (valid.mean(axis=1) + geometric + mnorm) / 3.0
        return Stage0Geometry(valid, geometric, d_edge, mnorm, proxy)

    def features(self, idx: np.ndarray, models: np.ndarray) -> np.ndarray:
        """(N, 15) BO features phi(x_k) (Eq. bo_feature_vector): [p_bar_1, p_bar_2, p_bar_3 (normalised
        by the G_0 bounds), d_bar_1..3 = d_edge,0 / d_norm, m_1..3 (model indices)]."""
        idx = np.asarray(idx, np.int64).reshape(-1, 3)
        models = np.asarray(models, np.int64).reshape(-1, 3)
        pbar = (self.points[idx] - self.lo) / self.span          # (N, 3, 3)
        dbar = self.d_edge[idx] / self.d_norm
        return np.concatenate([pbar.reshape(-1, 9), dbar, models.astype(float)], axis=1)

    def normalise(self, idx: np.ndarray) -> np.ndarray:
        """(N, 9) coordinates of the hands scaled to [-1, 1] by the G_0 bounds (the DDPM's X^(k))."""
        p = self.points[np.asarray(idx, np.int64)]
        return (2.0 * (p - self.lo) / self.span - 1.0).reshape(-1, 9)

    def denormalise(self, x: np.ndarray) -> np.ndarray:
        """(N, 3, 3) positions [m] of normalised (N, 9) coordinates."""
        x = np.asarray(x, float).reshape(-1, 3, 3)
        return self.lo + (x + 1.0) * 0.5 * self.span
