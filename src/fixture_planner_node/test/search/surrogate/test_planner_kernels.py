"""Mixed kernel (Eqs. mixed_kernel, continuous_kernel, model_kernel) against element-wise formulas."""
import math

import numpy as np
import pytest

from fixture_planner_node.search.surrogate.kernels import MixedKernel, continuous_kernel, mixed_kernel, model_kernel

R_SUC = np.array([0.005, 0.010, 0.015, 0.020])


def feats(rng, n):
    return np.concatenate([rng.random((n, 9)), rng.random((n, 3)) * 2.0, rng.integers(0, 4, (n, 3))], axis=1)


def kernel_by_hand(f, g, lp, ld, tau):
    """The paper's equations for one pair, written out with scalars."""
    prod_poly, dsum, model = 1.0, 0.0, 1.0
    for i in range(3):
        dp2 = sum((f[3 * i + c] - g[3 * i + c]) ** 2 for c in range(3))
        dd2 = (f[9 + i] - g[9 + i]) ** 2
        delta = math.sqrt(dp2 / lp ** 2 + dd2 / ld ** 2)
        prod_poly *= 1 + math.sqrt(5) * delta + 5.0 / 3.0 * delta ** 2
        dsum += delta
        dr = R_SUC[int(f[12 + i])] - R_SUC[int(g[12 + i])]
        model *= math.exp(-dr ** 2 / (2 * tau ** 2))
    return prod_poly * math.exp(-math.sqrt(5) * dsum), model


def test_kernels_match_the_equations_element_by_element():
    rng = np.random.default_rng(3)
    A, B = feats(rng, 7), feats(rng, 5)
    lp, ld, tau = 0.3, 0.8, 0.003
    Kc = continuous_kernel(A, B, lp, ld)
    Km = model_kernel(A, B, R_SUC, tau)
    K = mixed_kernel(A, B, lp, ld, R_SUC, tau)
    for a in range(len(A)):
        for b in range(len(B)):
            c, m = kernel_by_hand(A[a], B[b], lp, ld, tau)
            assert Kc[a, b] == pytest.approx(c, rel=1e-9, abs=1e-14)
            assert Km[a, b] == pytest.approx(m, rel=1e-12)
            assert K[a, b] == pytest.approx(c * m, rel=1e-9, abs=1e-14)


def test_model_kernel_uses_suction_radius_differences_with_tau_3mm():
    F = np.zeros((3, 15))
    F[1, 12] = 1                     # hand 1: SGB10 -> SGB20, dR = 5 mm
    F[2, 12:15] = [3, 3, 3]          # all hands: SGB10 -> SGB40, dR = 15 mm each
    K = model_kernel(F, F, R_SUC, 0.003)
    assert K[0, 1] == pytest.approx(math.exp(-25.0 / 18.0))
    assert K[0, 2] == pytest.approx(math.exp(-3 * 225.0 / 18.0))
    # positions and margins do not enter the model kernel, models do not enter the continuous one
    G = F.copy()
    G[:, :12] = np.random.default_rng(0).random((3, 12))
    assert np.allclose(model_kernel(G, G, R_SUC, 0.003), K)
    assert np.allclose(continuous_kernel(F, F, 0.2, 1.0), 1.0)


def test_mixed_kernel_is_a_valid_covariance():
    rng = np.random.default_rng(5)
    F = feats(rng, 60)
    K = mixed_kernel(F, F, 0.25, 1.5, R_SUC, 0.003)
    assert np.allclose(K, K.T)
    assert np.allclose(np.diag(K), 1.0)
    assert np.linalg.eigvalsh(K).min() > -1e-10
    assert (K <= 1.0 + 1e-12).all() and (K >= 0).all()


def test_length_scale_gradients_match_finite_differences():
    rng = np.random.default_rng(7)
    F = feats(rng, 12)
    k = MixedKernel(R_SUC, 0.003)
    lp, ld, h = 0.4, 1.2, 1e-6
    _, dp, dd = k.with_log_length_grads(k.fit_cache(F), lp, ld)
    num_p = (k(F, F, lp * math.exp(h), ld) - k(F, F, lp * math.exp(-h), ld)) / (2 * h)
    num_d = (k(F, F, lp, ld * math.exp(h)) - k(F, F, lp, ld * math.exp(-h))) / (2 * h)
    assert np.allclose(dp, num_p, atol=1e-7)
    assert np.allclose(dd, num_d, atol=1e-7)
