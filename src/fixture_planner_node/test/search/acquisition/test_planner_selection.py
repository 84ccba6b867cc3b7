"""The argmax and the exploration step of Eq. bo_candidate_selection (acquisition/selection.py)."""
import numpy as np
import pytest

from fixture_planner_node.search.acquisition.selection import select


def test_select_argmax_and_exploration_rates():
    acq = np.linspace(0.0, 1.0, 200)
    assert select(acq, np.random.default_rng(1), 0.0, 10, 0.5) == (199, "argmax")
    rng = np.random.default_rng(2)
    picks = [select(acq, rng, 0.2, 10, 0.5) for _ in range(4000)]
    kinds = [k for _, k in picks]
    assert kinds.count("argmax") / 4000 == pytest.approx(0.8, abs=0.03)
    top = [i for i, k in picks if k == "explore-top"]
    rest = [i for i, k in picks if k == "explore-pool"]
    assert len(top) / 4000 == pytest.approx(0.1, abs=0.02) and min(top) >= 190
    assert len(rest) / 4000 == pytest.approx(0.1, abs=0.02) and max(rest) < 190
    # the same generator state gives the same choice
    assert select(acq, np.random.default_rng(9), 0.5, 10, 0.5) == select(acq, np.random.default_rng(9), 0.5, 10, 0.5)
