"""Exact Gaussian-process surrogate with the mixed kernel, cheap enough for 1000 sequential updates.

The model: y = f(x) + noise, f ~ GP(0, s * kappa(x, x')) on standardised targets, kappa the mixed
kernel (:mod:`.kernels`), hyperparameters theta = (L_p, L_d, s, noise variance) by maximising the
log marginal likelihood (scipy L-BFGS-B on log theta, analytic gradient) on a bounded subset of the
records (:func:`fit_hyperparameters`).

:class:`IncrementalGP` keeps the Cholesky factor L of the training covariance and, for a pool of
candidate features, V = L^-1 K(X, pool), w = L^-1 y. Then the posterior mean is V^T w and the
variance s - colsum(V^2). Observing a pool candidate appends one row to L (its column of V *is*
the new row of L, so no solve is needed), one element to w and one row to V: O(n M) per iteration
instead of O(n^2 M). New pool candidates cost one triangular solve each (batched); a refit of the
hyperparameters rebuilds everything (O(n^3 + n^2 M)).

Shapes: features (n, 15); targets (n,).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional, Sequence, Tuple

import numpy as np
from scipy.linalg import cho_solve, cholesky, solve_triangular
from scipy.optimize import minimize

from .kernels import MixedKernel

LOG2PI = float(np.log(2.0 * np.pi))


@dataclass(frozen=True)
class GPHyper:
    """GP hyperparameters: length scales L_p, L_d of the continuous kernel, signal and noise variance
    (of the standardised targets)."""

    length_p: float
    length_d: float
    signal_var: float
    noise_var: float

    def as_log(self) -> np.ndarray:
        return np.log([self.length_p, self.length_d, self.signal_var, self.noise_var])

    @staticmethod
    def from_log(v: Sequence[float]) -> "GPHyper":
        e = np.exp(np.asarray(v, float))
        return GPHyper(float(e[0]), float(e[1]), float(e[2]), float(e[3]))


def standardise(y: np.ndarray, prior_mean: Optional[float] = None) -> Tuple[np.ndarray, float, float]:
    """``(y_std, mean, std)`` with std floored so a constant target stays finite; ``mean`` is the
    sample mean unless a constant ``prior_mean`` is given."""
    y = np.asarray(y, float)
    mean = float(prior_mean) if prior_mean is not None else (float(y.mean()) if len(y) else 0.0)
    std = float(y.std()) if len(y) > 1 else 1.0
    if not std > 1e-9:
        std = 1.0
    return (y - mean) / std, mean, std


def log_marginal_likelihood(kernel: MixedKernel, F: np.ndarray, y: np.ndarray, hyper: GPHyper,
                            jitter: float = 1e-8, cache=None) -> Tuple[float, np.ndarray]:
    """Log marginal likelihood of standardised targets ``y`` and its gradient with respect to
    log (L_p, L_d, signal_var, noise_var); ``cache`` = ``kernel.fit_cache(F)`` (computed if None)."""
    n = len(y)
    if cache is None:
        cache = kernel.fit_cache(F)
    kap, dkp, dkd = kernel.with_log_length_grads(cache, hyper.length_p, hyper.length_d)
    s, nv = hyper.signal_var, hyper.noise_var
    K = s * kap
    K[np.diag_indices(n)] += nv + jitter
    try:
        L = cholesky(K, lower=True, check_finite=False)
    except np.linalg.LinAlgError:
        return -1e25, np.zeros(4)
    alpha = cho_solve((L, True), y, check_finite=False)
    lml = -0.5 * float(y @ alpha) - float(np.log(np.diag(L)).sum()) - 0.5 * n * LOG2PI
    Kinv = cho_solve((L, True), np.eye(n), check_finite=False)
    W = np.outer(alpha, alpha) - Kinv
    grad = 0.5 * np.array([(W * (s * dkp)).sum(), (W * (s * dkd)).sum(), (W * (s * kap)).sum(), np.trace(W) * nv])
    return lml, grad


def fit_hyperparameters(kernel: MixedKernel, F: np.ndarray, y: np.ndarray, bounds: Sequence[Tuple[float, float]],
                        start: GPHyper, max_iter: int = 80, jitter: float = 1e-8,
                        should_stop: Optional[Callable[[], bool]] = None) -> GPHyper:
    """Maximise the log marginal likelihood of standardised ``y`` over log theta within ``bounds``
    (4 pairs: L_p, L_d, signal_var, noise_var); returns the best point (``start`` if nothing better).
    ``should_stop`` is polled after each L-BFGS-B iteration (a time budget): True ends the fit at
    the current iterate."""
    if max_iter <= 0 or len(y) < 3:
        return start
    lb = np.log([b[0] for b in bounds])
    ub = np.log([b[1] for b in bounds])
    x0 = np.clip(start.as_log(), lb, ub)
    cache = kernel.fit_cache(F)

    def neg(v):
        val, g = log_marginal_likelihood(kernel, F, y, GPHyper.from_log(v), jitter, cache)
        return -val, -g

    f0 = neg(x0)[0]
    try:
        def callback(intermediate_result):
            if should_stop is not None and should_stop():
                raise StopIteration

        res = minimize(neg, x0, jac=True, method="L-BFGS-B", bounds=list(zip(lb, ub)),
                       options={"maxiter": int(max_iter)}, callback=callback)
        if np.isfinite(res.fun) and res.fun <= f0:
            return GPHyper.from_log(np.clip(res.x, lb, ub))
    except (ValueError, np.linalg.LinAlgError):
        pass
    return GPHyper.from_log(x0)


class IncrementalGP:
    """Exact GP posterior with rank-1 Cholesky appends and an incrementally maintained pool posterior.

    Args:
        kernel: the mixed kernel.
        hyper: hyperparameters (fixed until :meth:`refit` / a new object).
        F: (n, 15) training features; y: (n,) targets (original units, standardised inside).
        capacity: initial number of training points the buffers hold (they grow by doubling).
        pool_capacity: maximal pool size.
        jitter: diagonal jitter.
        prior_mean: constant prior mean of f in target units (default: the training targets' mean,
            recomputed at every :meth:`refit`).

    Example:
        >>> import numpy as np
        >>> from fixture_planner_node.search.surrogate.kernels import MixedKernel
        >>> k = MixedKernel(np.array([0.005, 0.01]), 0.003)
        >>> rng = np.random.default_rng(0)
        >>> F = np.concatenate([rng.random((20, 12)), rng.integers(0, 2, (20, 3))], axis=1)
        >>> gp = IncrementalGP(k, GPHyper(0.5, 1.0, 1.0, 1e-4), F, F[:, 0], capacity=30, pool_capacity=10)
        >>> mu, sd = gp.predict(F[:3])
        >>> bool(np.allclose(mu, F[:3, 0], atol=1e-2))
        True
    """

    def __init__(self, kernel: MixedKernel, hyper: GPHyper, F: np.ndarray, y: np.ndarray, capacity: int,
                 pool_capacity: int, jitter: float = 1e-8, prior_mean: Optional[float] = None):
        self.kernel = kernel
        self.prior_mean = prior_mean
        self.jitter = float(jitter)
        F = np.asarray(F, float).reshape(-1, 15)
        y = np.asarray(y, float).reshape(-1)
        n = len(F)
        self.capacity = max(int(capacity), n)
        self.pool_capacity = int(pool_capacity)
        self.F = np.zeros((self.capacity, 15))
        self.y = np.zeros(self.capacity)
        self.F[:n], self.y[:n] = F, y
        self.n = n
        _, self.y_mean, self.y_std = standardise(y, prior_mean)
        self.hyper = hyper
        self.L = np.zeros((self.capacity, self.capacity))
        self.w = np.zeros(self.capacity)
        self.V = np.zeros((self.capacity, self.pool_capacity))
        self.PF = np.zeros((self.pool_capacity, 15))
        self.M = 0
        self.pool_mean = np.zeros(self.pool_capacity)
        self.pool_sumsq = np.zeros(self.pool_capacity)
        self._factorise()

    # ------------------------------------------------------------------ internals
    def _ensure_capacity(self, need: int) -> None:
        if need <= self.capacity:
            return
        cap = max(need, 2 * self.capacity)
        n = self.n
        for name, shape in (("F", (cap, 15)), ("y", (cap,)), ("w", (cap,)), ("L", (cap, cap)), ("V", (cap, self.pool_capacity))):
            old = getattr(self, name)
            new = np.zeros(shape)
            if name == "L":
                new[:n, :n] = old[:n, :n]
            else:
                new[:n] = old[:n]
            setattr(self, name, new)
        self.capacity = cap

    def _k(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        return self.hyper.signal_var * self.kernel(A, B, self.hyper.length_p, self.hyper.length_d)

    def _ys(self, y: np.ndarray) -> np.ndarray:
        return (np.asarray(y, float) - self.y_mean) / self.y_std

    def _factorise(self) -> None:
        n = self.n
        if n == 0:
            return
        K = self._k(self.F[:n], self.F[:n])
        K[np.diag_indices(n)] += self.hyper.noise_var + self.jitter
        self.L[:n, :n] = cholesky(K, lower=True, check_finite=False)
        self.w[:n] = solve_triangular(self.L[:n, :n], self._ys(self.y[:n]), lower=True, check_finite=False)

    def _solve_cols(self, Fc: np.ndarray) -> np.ndarray:
        if self.n == 0:
            return np.zeros((0, len(Fc)))
        return solve_triangular(self.L[:self.n, :self.n], self._k(self.F[:self.n], Fc), lower=True, check_finite=False)

    # ------------------------------------------------------------------ training data
    def refit(self, hyper: GPHyper) -> None:
        """Use new hyperparameters and re-standardise the targets: rebuilds L, w and the pool posterior."""
        self.hyper = hyper
        _, self.y_mean, self.y_std = standardise(self.y[:self.n], self.prior_mean)
        self._factorise()
        if self.M:
            PF = self.PF[:self.M].copy()
            self.M = 0
            self.add_pool(PF)

    def observe_pool(self, j: int, y: float) -> None:
        """Add the pool candidate ``j`` with target ``y`` to the training data (and drop it from the pool)."""
        self._ensure_capacity(self.n + 1)
        n, M = self.n, self.M
        l = self.V[:n, j].copy()
        f = self.PF[j].copy()
        l_nn = float(np.sqrt(max(self.hyper.signal_var + self.hyper.noise_var + self.jitter - l @ l, self.jitter + 1e-12)))
        w_new = (float(self._ys(y)) - l @ self.w[:n]) / l_nn
        k_row = self._k(f[None], self.PF[:M])[0]
        v_row = (k_row - l @ self.V[:n, :M]) / l_nn
        self.V[n, :M] = v_row
        self.pool_mean[:M] += v_row * w_new
        self.pool_sumsq[:M] += v_row * v_row
        self.L[n, :n] = l
        self.L[n, n] = l_nn
        self.w[n] = w_new
        self.F[n], self.y[n] = f, y
        self.n = n + 1
        self.remove_pool(j)

    def observe(self, f: np.ndarray, y: float) -> None:
        """Add a training point that is not in the pool (one triangular solve)."""
        self.add_pool(np.asarray(f, float).reshape(1, 15))
        self.observe_pool(self.M - 1, y)

    # ------------------------------------------------------------------ pool
    def add_pool(self, Fnew: np.ndarray) -> None:
        """Append candidates (k, 15) to the pool."""
        Fnew = np.asarray(Fnew, float).reshape(-1, 15)
        k = len(Fnew)
        if self.M + k > self.pool_capacity:
            raise ValueError(f"pool capacity {self.pool_capacity} exceeded")
        a, b = self.M, self.M + k
        self.PF[a:b] = Fnew
        V = self._solve_cols(Fnew)
        self.V[:self.n, a:b] = V
        self.pool_mean[a:b] = V.T @ self.w[:self.n] if self.n else 0.0
        self.pool_sumsq[a:b] = (V * V).sum(axis=0)
        self.M = b

    def remove_pool(self, j: int) -> None:
        """Drop pool candidate ``j`` (the last candidate takes its place: pool order changes)."""
        last = self.M - 1
        if j != last:
            self.PF[j] = self.PF[last]
            self.V[:self.n, j] = self.V[:self.n, last]
            self.pool_mean[j] = self.pool_mean[last]
            self.pool_sumsq[j] = self.pool_sumsq[last]
        self.M = last

    def keep_pool(self, keep: np.ndarray) -> None:
        """Keep only the pool candidates with indices ``keep`` (in that order)."""
        keep = np.asarray(keep, np.int64)
        k = len(keep)
        self.PF[:k] = self.PF[keep]
        self.V[:self.n, :k] = self.V[:self.n, keep]
        self.pool_mean[:k] = self.pool_mean[keep]
        self.pool_sumsq[:k] = self.pool_sumsq[keep]
        self.M = k

    def clear_pool(self) -> None:
        self.M = 0

    def pool_posterior(self) -> Tuple[np.ndarray, np.ndarray]:
        """``(mean, sd)`` (M,) of the latent f at the pool candidates, original target units."""
        M = self.M
        var = np.maximum(self.hyper.signal_var - self.pool_sumsq[:M], 1e-12)
        return self.y_mean + self.y_std * self.pool_mean[:M], self.y_std * np.sqrt(var)

    def predict(self, Fq: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """``(mean, sd)`` of the latent f at arbitrary features (direct computation)."""
        Fq = np.asarray(Fq, float).reshape(-1, 15)
        V = self._solve_cols(Fq)
        mean = V.T @ self.w[:self.n] if self.n else np.zeros(len(Fq))
        var = np.maximum(self.hyper.signal_var - (V * V).sum(axis=0), 1e-12)
        return self.y_mean + self.y_std * mean, self.y_std * np.sqrt(var)

    @property
    def train_y(self) -> np.ndarray:
        return self.y[:self.n]

    @property
    def train_F(self) -> np.ndarray:
        return self.F[:self.n]
