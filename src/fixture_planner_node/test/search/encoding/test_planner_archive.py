"""The archive's key lookup (encoding/archive.py): first record of a key, -1 when absent."""
import numpy as np

from fixture_planner_node.search import Archive, CandidateSpace


def test_first_rows_finds_the_first_record_of_each_key(evaluators):
    ev = evaluators.get("shaver")
    space = CandidateSpace(ev)
    a = Archive(space, ev.n_stages)
    idx, models = space.sample(np.random.default_rng(0), 6)
    res = ev.evaluate_batch(space.positions(idx), models)
    a.add(idx[:4], models[:4], res, "screen", rows=np.arange(4))
    a.add(idx[1:3], models[1:3], res, "cma", rows=np.arange(1, 3))      # duplicates of rows 1, 2
    keys = space.keys(idx, models)
    assert a.first_rows(keys).tolist() == [0, 1, 2, 3, -1, -1]
    assert a.first_rows(keys[[5, 2]]).tolist() == [-1, 2]
