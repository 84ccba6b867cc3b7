"""EI, feasibility gate and blend of Eq. bo_candidate_selection (acquisition/analytic.py)."""
import numpy as np
import pytest

from fixture_planner_node.search.acquisition.analytic import blended_acquisition, expected_improvement, feasibility_gate


def test_expected_improvement_matches_monte_carlo():
    rng = np.random.default_rng(0)
    mean = np.array([0.2, 0.5, 0.8, 0.5])
    sd = np.array([0.1, 0.3, 0.05, 0.0])
    ei = expected_improvement(mean, sd, best=0.6, xi=0.01)
    draws = mean[:, None] + sd[:, None] * rng.standard_normal((4, 400_000))
    mc = np.maximum(draws - 0.61, 0.0).mean(axis=1)
    assert np.allclose(ei, mc, atol=2e-3)
    assert ei[3] == 0.0                          # no spread, below the best: no improvement
    assert expected_improvement(np.array([0.9]), np.array([0.0]), 0.6)[0] == pytest.approx(0.3)


def test_gate_and_blend():
    assert np.allclose(feasibility_gate(np.array([0.0, 0.5, 1.0]), 0.3), [0.3, 0.65, 1.0])
    a = blended_acquisition(np.array([1.0, 0.0]), np.array([0.0, 2.0]), 0.7, np.array([1.0, 0.0]), 0.3)
    assert np.allclose(a, [0.3 * 1.0, 0.7 * 2.0 * 0.3])
