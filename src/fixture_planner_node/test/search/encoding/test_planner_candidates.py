"""Candidates on G_0 (encoding/candidates.py): the cheap stage-0 geometry equals the evaluator's, features,
order, keys."""
import numpy as np
import pytest

from fixture_planner_node.search.encoding.candidates import CandidateSpace


@pytest.fixture(scope="module")
def space(evaluators):
    return CandidateSpace(evaluators.get("screwdriver"), canonical=True)


def test_stage0_geometry_and_features_equal_the_evaluator(space):
    ev = space.ev
    rng = np.random.default_rng(0)
    idx, models = space.sample(rng, 3000)
    idx2 = space.sample_uniform(rng, 1000)
    idx = np.concatenate([idx, idx2])
    models = np.concatenate([models, rng.integers(0, 4, (1000, 3))])
    res = ev.evaluate_batch(space.positions(idx), models)
    g = space.stage0(idx, models)
    assert g.geometric.any() and not g.geometric.all()
    assert np.array_equal(g.valid, res.valid0)
    assert np.array_equal(g.geometric, res.geometric0)
    assert np.allclose(g.d_edge, res.d_edge0)
    assert np.allclose(g.proxy, res.proxy)
    F = space.features(idx, models)
    lo, hi = ev.domain_bounds
    assert F.shape == (4000, 15)
    assert np.allclose(F[:, :9].reshape(-1, 3, 3), (space.positions(idx) - lo) / (hi - lo))
    assert np.allclose(F[:, 9:12], res.d_edge0 / ev.config.quality.d_norm_m)
    assert np.array_equal(F[:, 12:], models)


def test_canonical_order_keys_and_sampling(space):
    rng = np.random.default_rng(1)
    idx, models = space.sample(rng, 500)
    p = space.positions(idx)
    key = p[..., 0] * 1e3 + p[..., 1] * 1e-3
    assert (np.diff(key, axis=1) >= 0).all()                     # sorted by x, then y
    # structured-random: each hand where its own model is covered at stage 0
    assert space.cov_ok[models, idx].all()
    # any permutation of the hands gives the same canonical candidate and key
    perm = rng.permuted(np.tile(np.arange(3), (500, 1)), axis=1)
    rows = np.arange(500)[:, None]
    i2, m2 = space.order(idx[rows, perm], models[rows, perm])
    assert np.array_equal(space.keys(i2, m2), space.keys(idx, models))
    # keys differ when a model or a position differs
    m3 = models.copy()
    m3[:, 0] = (m3[:, 0] + 1) % 4
    assert not np.any(space.keys(idx, m3) == space.keys(idx, models))
    assert len(np.unique(space.keys(idx, models))) == len(np.unique(np.c_[idx, models], axis=0))


def test_perturbation_stays_on_the_domain_and_near_the_parent(space):
    rng = np.random.default_rng(2)
    idx, models = space.sample(rng, 200)
    ni, nm = space.perturb(rng, idx, models, [0.002], one_hand_prob=0.0, model_change_prob=0.0)
    assert ((ni >= 0) & (ni < space.n)).all()
    assert np.array_equal(np.sort(nm, axis=1), np.sort(models, axis=1))
    # hands move about sigma (2 mm) in XY: compare the sorted x coordinates of parent and child
    px = np.sort(space.positions(idx)[..., 0], axis=1)
    cx = np.sort(space.positions(ni)[..., 0], axis=1)
    assert np.median(np.abs(px - cx)) < 0.004
    _, nm2 = space.perturb(rng, idx, models, [0.002], one_hand_prob=1.0, model_change_prob=1.0)
    changed = (np.sort(nm2, axis=1) != np.sort(models, axis=1)).any(axis=1)
    assert changed.mean() > 0.95
