"""Exact GP with rank-1 updates against the textbook posterior; marginal-likelihood fitting."""
import numpy as np
import pytest
from scipy.optimize import approx_fprime

from fixture_planner_node.search.surrogate.gp import (GPHyper, IncrementalGP, fit_hyperparameters, log_marginal_likelihood,
                                            standardise)
from fixture_planner_node.search.surrogate.kernels import MixedKernel

R_SUC = np.array([0.005, 0.010, 0.015, 0.020])
KERNEL = MixedKernel(R_SUC, 0.003)


def feats(rng, n):
    return np.concatenate([rng.random((n, 12)), rng.integers(0, 4, (n, 3))], axis=1)


def target(F):
    return np.sin(4 * F[:, 0]) + F[:, 4] - 0.05 * F[:, 12]


def textbook(Ftr, y, Fq, hyper, mean, std):
    """Posterior of the latent f by explicit solves (no Cholesky tricks)."""
    K = hyper.signal_var * KERNEL(Ftr, Ftr, hyper.length_p, hyper.length_d) + (hyper.noise_var + 1e-8) * np.eye(len(Ftr))
    Ks = hyper.signal_var * KERNEL(Ftr, Fq, hyper.length_p, hyper.length_d)
    ys = (y - mean) / std
    mu = Ks.T @ np.linalg.solve(K, ys)
    var = hyper.signal_var - np.einsum("ij,ij->j", Ks, np.linalg.solve(K, Ks))
    return mean + std * mu, std * np.sqrt(np.maximum(var, 1e-12))


def test_incremental_updates_equal_the_textbook_posterior():
    rng = np.random.default_rng(11)
    F = feats(rng, 90)
    y = target(F)
    hyper = GPHyper(0.45, 1.3, 1.1, 1e-3)
    gp = IncrementalGP(KERNEL, hyper, F[:10], y[:10], capacity=12, pool_capacity=80)   # capacity grows
    gp.add_pool(F[10:60])
    truth = {tuple(f): v for f, v in zip(F, y)}
    for step in range(25):
        mean, sd = gp.pool_posterior()
        j = int(np.argmax(sd)) if step % 2 else int(np.argmax(mean))
        gp.observe_pool(j, truth[tuple(gp.PF[j])])
        if step == 10:
            gp.add_pool(F[60:90])
        if step == 15:
            gp.keep_pool(np.arange(0, gp.M, 2))
    mean, sd = gp.pool_posterior()
    ref_mean, ref_sd = textbook(gp.train_F, gp.train_y, gp.PF[:gp.M], hyper, gp.y_mean, gp.y_std)
    assert gp.n == 35
    assert np.allclose(mean, ref_mean, atol=1e-9)
    assert np.allclose(sd, ref_sd, atol=1e-9)
    # an observation not in the pool, and a refit with new hyperparameters
    gp.observe(F[0] + 0.01, 0.3)
    h2 = GPHyper(0.3, 2.0, 0.8, 1e-2)
    gp.refit(h2)
    mean, sd = gp.pool_posterior()
    ref_mean, ref_sd = textbook(gp.train_F, gp.train_y, gp.PF[:gp.M], h2, gp.y_mean, gp.y_std)
    assert np.allclose(mean, ref_mean, atol=1e-9) and np.allclose(sd, ref_sd, atol=1e-9)


def test_constant_prior_mean_is_the_far_away_prediction():
    rng = np.random.default_rng(2)
    F = feats(rng, 30) * np.r_[np.full(12, 0.1), np.ones(3)]        # data in a small corner
    y = 0.9 + 0.01 * rng.random(30)
    far = F[:1].copy()
    far[0, :12] = 5.0
    gp = IncrementalGP(KERNEL, GPHyper(0.2, 0.5, 1.0, 1e-4), F, y, 31, 4, prior_mean=0.1)
    mean, _ = gp.predict(far)
    assert mean[0] == pytest.approx(0.1, abs=1e-6)
    gp2 = IncrementalGP(KERNEL, GPHyper(0.2, 0.5, 1.0, 1e-4), F, y, 31, 4)
    assert gp2.predict(far)[0][0] == pytest.approx(y.mean(), abs=1e-6)


def test_marginal_likelihood_gradient_and_fit():
    rng = np.random.default_rng(4)
    F = feats(rng, 50)
    ys, _, _ = standardise(target(F) + 0.05 * rng.normal(size=50))
    h = GPHyper(0.9, 0.7, 0.6, 0.2)
    val, grad = log_marginal_likelihood(KERNEL, F, ys, h)
    num = approx_fprime(h.as_log(), lambda v: log_marginal_likelihood(KERNEL, F, ys, GPHyper.from_log(v))[0], 1e-6)
    assert np.allclose(grad, num, rtol=1e-4, atol=1e-4)
    bounds = [(0.01, 3.0), (0.05, 20.0), (0.01, 20.0), (1e-6, 1.0)]
    fit = fit_hyperparameters(KERNEL, F, ys, bounds, h, max_iter=60)
    assert log_marginal_likelihood(KERNEL, F, ys, fit)[0] > val + 1.0
    for v, (lo, hi) in zip((fit.length_p, fit.length_d, fit.signal_var, fit.noise_var), bounds):
        assert lo * (1 - 1e-9) <= v <= hi * (1 + 1e-9)
    # noise of about 0.05 on a unit-variance target: the fitted noise variance is small
    assert fit.noise_var < 0.05


def test_a_stop_request_ends_the_fit_after_its_first_iteration():
    """A time budget reaching into a hyperparameter fit ends it at the current L-BFGS-B iterate: one
    iteration is polled, and its result is a valid (worse than converged) fit."""
    rng = np.random.default_rng(4)
    F = feats(rng, 50)
    ys, _, _ = standardise(target(F) + 0.05 * rng.normal(size=50))
    h = GPHyper(0.9, 0.7, 0.6, 0.2)
    bounds = [(0.01, 3.0), (0.05, 20.0), (0.01, 20.0), (1e-6, 1.0)]
    polls = []

    def stop():
        polls.append(1)
        return True

    early = fit_hyperparameters(KERNEL, F, ys, bounds, h, max_iter=60, should_stop=stop)
    full = fit_hyperparameters(KERNEL, F, ys, bounds, h, max_iter=60, should_stop=lambda: False)
    assert len(polls) == 1
    v0 = log_marginal_likelihood(KERNEL, F, ys, h)[0]
    v_early = log_marginal_likelihood(KERNEL, F, ys, early)[0]
    assert v0 <= v_early < log_marginal_likelihood(KERNEL, F, ys, full)[0]
