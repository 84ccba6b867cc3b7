"""Method evolve (loop/evolve.py through plan()): budgets, determinism, the archive, the grid polish."""
import numpy as np
import pytest

from fixture_planner_node.search import plan


def _plan(ev, search, **kw):
    kw.setdefault("seed", 0)
    return plan(ev, search=search, method="evolve", **kw)


def test_evolve_finds_a_verified_layout_within_its_evaluation_budget(evaluators, tiny_search):
    ev = evaluators.get("shaver")
    res = _plan(ev, tiny_search, evaluations=8000)
    assert res.success and res.method == "evolve" and res.layout["method"] == "evolve"
    tr = res.evolve
    # the budget is the number of physics evaluations of the search, exactly (no over-spending)
    assert sum(tr.n_evaluated.values()) == 8000 == res.layout["evaluations"] and tr.stopped == "evaluations"
    assert tr.n_evaluated["screen"] == int(tiny_search.evolve.screen_fraction * 8000)
    assert tr.n_evaluated["cma"] > 0 and tr.generations > 0
    # x* re-evaluates to its J and is the best all-stage-feasible record of the archive
    rep = ev.evaluate_layout(np.asarray([h["position"] for h in res.layout["hands"]]),
                             [ev.models.names.index(h["model"]) for h in res.layout["hands"]])
    assert rep.all_feasible and rep.J == pytest.approx(res.layout["J"])
    a = res.archive
    assert res.layout["J"] == pytest.approx(a.J[a.all_feasible].max())
    # the archive: the screening sample, then only all-stage-feasible layouts, each once
    later = np.isin(a.phase_names(), ("cma", "polish"))
    assert later.any() and a.all_feasible[later].all()
    assert len(np.unique(a.key)) == len(a)
    assert res.statistics["unique_all_feasible_archive"] == int(a.all_feasible.sum())


def test_evolve_is_deterministic_for_the_same_seed_and_evaluations(evaluators, tiny_search):
    ev = evaluators.get("shaver")
    a = _plan(ev, tiny_search, seed=3, evaluations=5000)
    b = _plan(ev, tiny_search, seed=3, evaluations=5000)
    assert a.layout["hands"] == b.layout["hands"] and a.layout["J"] == b.layout["J"]
    assert np.array_equal(a.archive.key, b.archive.key)
    c = _plan(ev, tiny_search, seed=4, evaluations=5000)
    assert not np.array_equal(a.archive.key[:100], c.archive.key[:100])   # another seed, another screening sample


def test_polish_leaves_x_star_on_a_local_grid_optimum(evaluators, tiny_search):
    """With budget to spare the polish converges: no single-hand move within polish_radius_m and no
    model change of x* gives a better all-stage-feasible layout (independent enumeration)."""
    ev = evaluators.get("shaver")
    res = _plan(ev, tiny_search, seed=1, evaluations=40000)
    assert res.success and res.evolve.polished
    a = res.archive
    best = int(np.flatnonzero(a.all_feasible)[np.argmax(a.J[a.all_feasible])])
    idx, models = a.idx[best], a.models[best]
    pts = a.space.points
    r = tiny_search.evolve.polish_radius_m
    cand_i, cand_m = [], []
    for h in range(3):
        near = np.flatnonzero(np.hypot(*(pts[:, :2] - pts[idx[h], :2]).T) <= r + 1e-9)
        for p in near:
            i = idx.copy()
            i[h] = p
            cand_i.append(i)
            cand_m.append(models)
        for m in range(len(ev.models)):
            mm = models.copy()
            mm[h] = m
            cand_i.append(idx)
            cand_m.append(mm)
    res_n = ev.evaluate_batch(pts[np.asarray(cand_i)], np.asarray(cand_m))
    better = res_n.all_feasible & (res_n.J > res.layout["J"] + 1e-12)
    assert not better.any()


def test_evolve_time_budget_and_stop(evaluators, tiny_search):
    ev = evaluators.get("shaver")
    res = _plan(ev, tiny_search, time_budget_s=1.5)
    # the time alone bounds it (no evaluations given): it ran to the deadline, not beyond it by much
    assert res.budget_spent and res.evolve.stopped == "time" and not res.cancelled
    assert res.timings_s["search"] < 1.5 + 10.0
    assert res.layout is not None and "time budget of 1.5 s spent; best so far" in res.message
    calls = {"n": 0}

    def stop():
        calls["n"] += 1
        return calls["n"] > 3

    res = _plan(ev, tiny_search, should_stop=stop)
    assert res.cancelled and not res.budget_spent and res.message.startswith("cancelled; best so far")
    assert sum(res.evolve.n_evaluated.values()) < tiny_search.evolve.evaluations
