"""Run statistics of Table tab:jk_preset_results on records with known values."""
import numpy as np
import pytest

from fixture_planner_node.physics.evaluator import BatchEvaluation
from fixture_planner_node.config import ObjectiveWeights
from fixture_planner_node.search.encoding.archive import Archive
from fixture_planner_node.search.reporting.statistics import cumulative_unique_feasible, run_statistics


class _Space:
    """Minimal stand-in for CandidateSpace.keys (the archive only needs keys)."""

    def keys(self, idx, models):
        return idx[:, 0] * 1000 + idx[:, 1] * 10 + models[:, 0]


def _batch(J, Q, h, v):
    n, S = Q.shape
    z = np.zeros(n)
    return BatchEvaluation(["a"] * S, ObjectiveWeights("J4", 0.8, 0.7, 0.6), Q, h, v, np.ones((n, S)),
                           np.full((n, S), 3), z.reshape(-1, 1).repeat(S, 1), z.reshape(-1, 1).repeat(S, 1),
                           z, z, z, J, np.zeros((n, 3)), np.zeros((n, 3, 3)), np.zeros((n, 3), bool), z.astype(bool), z, z)


def test_statistics_by_hand():
    n, S = 20, 2
    J = np.arange(n, dtype=float) / 20.0                 # 0.00, 0.05, ..., 0.95
    Q = np.stack([J, 1.0 - J], axis=1)
    h = np.zeros((n, S), bool)
    h[::2, 0] = True                                      # every other record feasible at stage 0
    h[10:, 1] = True
    v = np.where(h, 0.0, 0.5)
    idx = np.stack([np.arange(n) % 15, np.zeros(n, int), np.zeros(n, int)], axis=1)   # records 15..19 repeat 0..4
    arch = Archive(_Space(), S)
    arch.add(idx, np.zeros((n, 3), int), _batch(J, Q, h, v), "bo", 0)
    st = run_statistics(arch, np.arange(n), trim=0.10, top_n=5)
    # 10 % trimmed: drop the 2 lowest and 2 highest of 20 values
    assert st["Q_trimmed"][0] == pytest.approx(np.sort(J)[2:18].mean())
    assert st["J_trimmed"] == pytest.approx(np.mean(J[2:18]))
    allf = h.all(axis=1)                                  # records 10, 12, 14, 16, 18
    assert st["r44_percent"] == pytest.approx(100 * 5 / 20)
    assert st["n_all_feasible"] == 5
    # feasible records 10, 12, 14, 16, 18 have idx 10, 12, 14, 1, 3: all distinct
    assert st["unique_all_feasible"] == 5
    ratio = h.mean(axis=1)
    assert st["r_feas_trimmed"] == pytest.approx(np.sort(ratio)[2:18].mean())
    assert st["v_trimmed"] == pytest.approx(np.sort(v.mean(axis=1))[2:18].mean())
    assert st["J_top"] == pytest.approx(np.mean([0.95, 0.9, 0.85, 0.8, 0.75]))
    assert st["best_new"]["record"] == 18 and st["best_new"]["Q_mean"] == pytest.approx((0.9 + 0.1) / 2)
    cum = cumulative_unique_feasible(arch, np.arange(n))
    assert list(cum[[9, 10, 12, 14, 16, 18, 19]]) == [0, 1, 2, 3, 4, 5, 5]
    assert allf.sum() == 5


def test_unique_count_ignores_repeated_evaluations():
    S = 2
    arch = Archive(_Space(), S)
    idx = np.array([[1, 0, 0], [2, 0, 0], [1, 0, 0], [3, 0, 0]])
    h = np.array([[True, True], [True, True], [True, True], [True, False]])
    J = np.array([0.9, 0.95, 0.9, 0.5])
    arch.add(idx, np.zeros((4, 3), int), _batch(J, np.full((4, S), 0.5), h, np.zeros((4, S))), "bo", 0)
    st = run_statistics(arch, np.arange(4), trim=0.0, top_n=2)
    assert st["n_all_feasible"] == 3 and st["unique_all_feasible"] == 2
    assert st["r44_percent"] == pytest.approx(75.0)
    assert st["best_new"]["record"] == 1
    assert st["J_top"] == pytest.approx((0.95 + 0.9) / 2)
