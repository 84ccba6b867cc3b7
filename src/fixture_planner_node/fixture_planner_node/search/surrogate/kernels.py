"""The geometry-model mixed kernel of the BO surrogates (Eqs. ``mixed_kernel``, ``continuous_kernel``,
``model_kernel``), on the 15-d features of Eq. ``bo_feature_vector``.

A feature row is ``[p_bar_1 (3), p_bar_2 (3), p_bar_3 (3), d_bar_1, d_bar_2, d_bar_3, m_1, m_2, m_3]``
(:meth:`CandidateSpace.features`). Per hand i the continuous distance is
``delta_i = sqrt(|p_bar_i - p_bar'_i|^2 / L_p^2 + (d_bar_i - d_bar'_i)^2 / L_d^2)``; the continuous
kernel is the product of the Matern-5/2 terms ``(1 + sqrt5 delta + 5/3 delta^2) exp(-sqrt5 delta)``
and the model kernel the product of ``exp(-(R_suc(m_i) - R_suc(m'_i))^2 / (2 tau_m^2))``. The
kernel is written out here because no installed library offers this per-hand product structure
(gpytorch / BoTorch are not available); everything is vectorised numpy.

Shapes: F1 (n, 15), F2 (m, 15) -> (n, m).
"""
from __future__ import annotations

from typing import Tuple

import numpy as np

SQRT5 = float(np.sqrt(5.0))


def split_features(F: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(p_bar (n, 3, 3), d_bar (n, 3), m (n, 3) int)`` of feature rows (n, 15)."""
    F = np.asarray(F, float).reshape(-1, 15)
    return F[:, :9].reshape(-1, 3, 3), F[:, 9:12], np.rint(F[:, 12:15]).astype(np.int64)


def hand_sq_distances(F1: np.ndarray, F2: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Per-hand squared distances: ``(P, D)`` each (3, n, m): P = |p_bar_i - p_bar'_i|^2,
    D = (d_bar_i - d_bar'_i)^2."""
    p1, d1, _ = split_features(F1)
    p2, d2, _ = split_features(F2)
    P = np.empty((3, len(p1), len(p2)))
    D = np.empty_like(P)
    for i in range(3):
        a, b = p1[:, i, :], p2[:, i, :]
        P[i] = np.maximum((a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T, 0.0)
        D[i] = (d1[:, i, None] - d2[None, :, i]) ** 2
    return P, D


def matern52(delta: np.ndarray) -> np.ndarray:
    """Matern-5/2 correlation of a (scaled) distance."""
    return (1.0 + SQRT5 * delta + (5.0 / 3.0) * delta * delta) * np.exp(-SQRT5 * delta)


def _scaled_deltas(F1: np.ndarray, F2: np.ndarray, length_p: float, length_d: float) -> np.ndarray:
    """(3, n, m) per-hand distances delta_i: one matrix product per hand on [p_bar / L_p, d_bar / L_d]."""
    p1, d1, _ = split_features(F1)
    p2, d2, _ = split_features(F2)
    out = np.empty((3, len(p1), len(p2)))
    for i in range(3):
        a = np.concatenate([p1[:, i, :] / length_p, d1[:, i, None] / length_d], axis=1)
        b = np.concatenate([p2[:, i, :] / length_p, d2[:, i, None] / length_d], axis=1)
        sq = np.einsum("ij,ij->i", a, a)[:, None] + np.einsum("ij,ij->i", b, b)[None, :]
        sq -= 2.0 * (a @ b.T)
        np.maximum(sq, 0.0, out=sq)
        np.sqrt(sq, out=out[i])
    return out


def _matern_product_log(delta: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Product over hands of the Matern-5/2 polynomials (n, m) and the sum of the deltas (n, m)."""
    poly = 1.0 + SQRT5 * delta[0] + (5.0 / 3.0) * delta[0] * delta[0]
    for i in (1, 2):
        poly *= 1.0 + SQRT5 * delta[i] + (5.0 / 3.0) * delta[i] * delta[i]
    return poly, delta.sum(axis=0)


def continuous_kernel(F1: np.ndarray, F2: np.ndarray, length_p: float, length_d: float) -> np.ndarray:
    """kappa_cont (Eq. continuous_kernel), (n, m)."""
    poly, dsum = _matern_product_log(_scaled_deltas(F1, F2, length_p, length_d))
    return poly * np.exp(-SQRT5 * dsum)


def _model_exponent(F1: np.ndarray, F2: np.ndarray, r_suc: np.ndarray, tau_m: float) -> np.ndarray:
    _, _, m1 = split_features(F1)
    _, _, m2 = split_features(F2)
    r = np.asarray(r_suc, float)
    r1, r2 = r[m1] / tau_m, r[m2] / tau_m
    s = np.zeros((len(r1), len(r2)))
    for i in range(3):
        s += (r1[:, i, None] - r2[None, :, i]) ** 2
    return 0.5 * s


def model_kernel(F1: np.ndarray, F2: np.ndarray, r_suc: np.ndarray, tau_m: float) -> np.ndarray:
    """kappa_model (Eq. model_kernel), (n, m): r_suc (n_models,) [m] is the model table's R_suc and
    tau_m [m] the fixed scale (paper: 3 mm)."""
    return np.exp(-_model_exponent(F1, F2, r_suc, tau_m))


def mixed_kernel(F1: np.ndarray, F2: np.ndarray, length_p: float, length_d: float, r_suc: np.ndarray,
                 tau_m: float) -> np.ndarray:
    """kappa = kappa_cont * kappa_model (Eq. mixed_kernel), (n, m), in [0, 1]."""
    poly, dsum = _matern_product_log(_scaled_deltas(F1, F2, length_p, length_d))
    e = _model_exponent(F1, F2, r_suc, tau_m)
    e += SQRT5 * dsum
    np.exp(-e, out=e)
    return poly * e


class MixedKernel:
    """The mixed kernel with its fixed part (model table, tau_m) bound; callable on feature arrays.

    Example:
        >>> import numpy as np
        >>> k = MixedKernel(np.array([0.005, 0.01, 0.015, 0.02]), 0.003)
        >>> F = np.zeros((2, 15)); F[1, 12] = 1
        >>> round(float(k(F, F, 0.2, 1.0)[0, 1]), 4)   # one hand differs by 5 mm in R_suc
        0.2494
    """

    def __init__(self, r_suc: np.ndarray, tau_m: float):
        self.r_suc = np.asarray(r_suc, float)
        self.tau_m = float(tau_m)

    def __call__(self, F1: np.ndarray, F2: np.ndarray, length_p: float, length_d: float) -> np.ndarray:
        return mixed_kernel(F1, F2, length_p, length_d, self.r_suc, self.tau_m)

    def model_part(self, F1: np.ndarray, F2: np.ndarray) -> np.ndarray:
        return model_kernel(F1, F2, self.r_suc, self.tau_m)

    def fit_cache(self, F: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Hyperparameter-free parts of kappa(F, F) for marginal-likelihood fits: the per-hand squared
        distances ``P``, ``D`` (3, n, n) and the model kernel (n, n)."""
        P, D = hand_sq_distances(F, F)
        return P, D, self.model_part(F, F)

    def with_log_length_grads(self, cache: Tuple[np.ndarray, np.ndarray, np.ndarray], length_p: float,
                              length_d: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(kappa, d kappa / d log L_p, d kappa / d log L_d)``, each (n, n), from :meth:`fit_cache`.

        With a_i = P_i / L_p^2 and b_i = D_i / L_d^2 (delta_i^2 = a_i + b_i), d log k(delta_i) /
        d log L_p = (5/3) a_i (1 + sqrt5 delta_i) / (1 + sqrt5 delta_i + 5/3 delta_i^2) (likewise b_i).
        """
        P, D, Km = cache
        a = P / length_p ** 2
        b = D / length_d ** 2
        delta = np.sqrt(a + b)
        poly = 1.0 + SQRT5 * delta + (5.0 / 3.0) * delta * delta
        K = np.prod(poly, axis=0) * np.exp(-SQRT5 * delta.sum(axis=0)) * Km
        g = (5.0 / 3.0) * (1.0 + SQRT5 * delta) / poly
        return K, K * (g * a).sum(axis=0), K * (g * b).sum(axis=0)
