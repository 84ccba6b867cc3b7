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
    # the screen: its share, and on (up to its maximum share) while too few layouts are feasible
    cfg = tiny_search.evolve
    assert tr.n_evaluated["screen"] >= int(cfg.screen_fraction * 8000) + tr.screen_extended
    assert int(cfg.screen_fraction * 8000) + tr.screen_extended <= int(cfg.screen_max_fraction * 8000)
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
    # the message counts what the search evaluated, not the 1000 best that the verification re-checked
    assert res.message.endswith(f"{int(a.all_feasible.sum())} unique all-stage-feasible layouts in 8000 evaluated")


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


def _recording(ev, monkeypatch):
    """Record every layout the evaluator is given outside verification, as (positions, models) rows
    in canonical form (hands sorted), and the phase it was evaluated in."""
    seen = []
    phase = {"now": None}
    real = ev.evaluate_batch

    def evaluate_batch(positions, models, *a, **kw):
        if phase["now"] != "verify":
            p = np.rint(np.asarray(positions, float)[..., :2] * 1e6).astype(np.int64)
            m = np.asarray(models, np.int64)[..., None]
            rows = np.concatenate([p, m], axis=-1).reshape(-1, 3, 3)
            for r in rows:
                seen.append((phase["now"], tuple(sorted(map(tuple, r.tolist())))))
        return real(positions, models, *a, **kw)

    def progress(ph, i, n, best):
        phase["now"] = ph

    monkeypatch.setattr(ev, "evaluate_batch", evaluate_batch)
    return seen, progress


def test_evolve_evaluates_no_layout_twice(evaluators, tiny_search, monkeypatch):
    """Grid-snapped CMA-ES samples repeat once a run converges, and a polish or an expansion meets
    layouts evaluated before: none of them reaches the evaluator a second time (the verification of
    x* excepted)."""
    ev = evaluators.get("shaver")
    seen, progress = _recording(ev, monkeypatch)
    res = _plan(ev, tiny_search, seed=2, evaluations=12000, progress=progress)
    assert res.success
    tr = res.evolve
    assert tr.n_evaluated["cma"] > 0 and tr.generations > 20 and tr.n_evaluated["expand"] > 0
    layouts = [lay for _, lay in seen]
    # every evaluation of the search is counted, and each is of a distinct layout
    assert len(layouts) == sum(tr.n_evaluated.values()) == 12000
    assert len(set(layouts)) == len(layouts)
    assert {ph for ph, _ in seen} >= {"cma", "polish", "expand"}


def test_expansion_adds_only_distinct_feasible_neighbours_of_feasible_layouts(evaluators, tiny_search):
    ev = evaluators.get("shaver")
    res = _plan(ev, tiny_search, seed=0, evaluations=10000)
    a = res.archive
    tr = res.evolve
    exp = np.flatnonzero(a.phase_names() == "expand")
    # the expansion phase ran and archived what it found feasible; the whole budget was spent (once
    # every feasible layout is expanded, the rest screens on)
    assert tr.n_evaluated["expand"] > 0 and len(exp) > 0 and sum(tr.n_evaluated.values()) == 10000
    assert a.all_feasible[exp].all()
    assert len(np.unique(a.key[exp])) == len(exp) and not np.isin(a.key[exp], a.key[:exp[0]]).any()
    # each is one move of an earlier all-stage-feasible layout: it differs from one in one or two
    # hands by at most polish_radius_m, or in one hand's model
    r = tiny_search.evolve.polish_radius_m
    pts = a.space.points[:, :2]
    earlier = np.flatnonzero(a.all_feasible[:exp[0]])
    for row in exp[:: max(1, len(exp) // 40)]:
        prior = np.concatenate([earlier, exp[exp < row]])
        d = np.hypot(*(pts[a.idx[prior]] - pts[a.idx[row]]).transpose(2, 0, 1))     # (n, 3) per hand
        moved = (a.idx[prior] != a.idx[row]).sum(axis=1)
        changed = (a.models[prior] != a.models[row]).sum(axis=1)
        one_move = ((moved >= 1) & (moved <= 2) & (changed == 0) & (d.max(axis=1) <= r + 1e-9)) | (
            (moved == 0) & (changed == 1))
        # hand order is canonical (by x, y): a move can re-order the hands, so compare as sets too
        assert one_move.any() or _one_move_unordered(a, prior, row, r), row


def _one_move_unordered(a, prior, row, r):
    pts = a.space.points[:, :2]
    target = list(zip(a.idx[row].tolist(), a.models[row].tolist()))
    for p in prior:
        src = list(zip(a.idx[p].tolist(), a.models[p].tolist()))
        left = [h for h in src if h not in target]
        new = [h for h in target if h not in src]
        if 1 <= len(new) <= 2 and len(left) == len(new):
            import itertools

            for perm in itertools.permutations(left):
                if all((o[1] == n[1] and np.hypot(*(pts[o[0]] - pts[n[0]])) <= r + 1e-9) or
                       (o[0] == n[0] and len(new) == 1) for o, n in zip(perm, new)):
                    return True
    return False


def test_expansion_respects_a_time_budget(evaluators, tiny_search):
    """A plan under a time budget alone reaches the expansion phase and stops at the deadline."""
    ev = evaluators.get("shaver")
    search = tiny_search.model_copy(update={"evolve": tiny_search.evolve.model_copy(update={"evaluations": 100})})
    res = plan(ev, search=search, method="evolve", seed=0, time_budget_s=4.0)
    tr = res.evolve
    assert res.budget_spent and tr.stopped == "time"
    assert tr.n_evaluated["expand"] > 0 and tr.expanded > 0
    assert res.timings_s["search"] < 4.0 + 10.0
    exp = np.flatnonzero(res.archive.phase_names() == "expand")
    assert res.archive.all_feasible[exp].all()


def test_expansion_groups_lead_with_the_best_then_draw_the_rest_at_random(evaluators, tiny_search):
    """Each group of expanded parents starts with the ``expand_best`` best layouts not yet expanded (the
    beam) and fills up with others drawn at random (breadth), not with the runners-up."""
    import time

    from fixture_planner_node.search import CandidateSpace
    from fixture_planner_node.search.encoding.archive import Archive
    from fixture_planner_node.search.loop.evolve import Evolution, _Meter

    ev = evaluators.get("shaver")
    cfg = tiny_search.evolve.model_copy(update={"expand_best": 2})
    group = cfg.batch // 256
    assert group >= 4
    space = CandidateSpace(ev, True)
    evo = Evolution(ev, space, Archive(space, ev.n_stages), cfg, None, np.random.default_rng(0))
    meter = _Meter(8000, None, time.perf_counter(), lambda: False)
    evo.screen(meter, 0.5, lambda *a: None)
    evo.polish(meter, lambda *a: None)
    a = evo.archive
    feasible = np.flatnonzero(a.all_feasible)
    assert len(feasible) > 20 * group
    ranked = feasible[np.lexsort((feasible, -a.J[feasible]))]
    parents = []
    moves = evo._moves

    def recording_moves(idx, models):
        parents.append(int(np.flatnonzero((a.idx == idx).all(1) & (a.models == models).all(1))[0]))
        return moves(idx, models)

    evo._moves = recording_moves
    evo.expand(_Meter(1, None, time.perf_counter(), lambda: False), lambda *a: None)   # one batch
    assert len(parents) >= 2 * group and len(set(parents)) == len(parents)
    assert a.all_feasible[parents].all()
    for g in range(len(parents) // group):
        left = [r for r in ranked if r not in parents[:g * group]]
        grp = parents[g * group:(g + 1) * group]
        # the beam: the best layouts not yet expanded, best first
        assert grp[:2] == left[:2]
        # the rest: not the runners-up by J, but drawn from all the feasible layouts
        assert set(grp[2:]) != set(left[2:group])
    assert max(ranked.tolist().index(r) for r in parents) > 4 * group


def test_a_product_whose_random_layouts_are_rarely_feasible_gets_a_longer_screen(tmp_path, tiny_search):
    """The tee handle (1 random layout in about 2,000 all-stage feasible): the screen goes on past
    screen_fraction until screen_min_feasible layouts are feasible (or its maximum share is used),
    and the plan ends with a verified feasible layout; the ring (1 in 12) keeps its share."""
    from cell_description.products.testing import write_ring_product, write_tee_product
    from fixture_planner_node.resolve import load_evaluator

    cfg = tiny_search.evolve
    share, most = int(cfg.screen_fraction * 8000), int(cfg.screen_max_fraction * 8000)
    ev = load_evaluator(write_tee_product(tmp_path / "tee"))
    for seed in (0, 1):
        res = _plan(ev, tiny_search, seed=seed, evaluations=8000)
        tr, a = res.evolve, res.archive
        assert tr.screen_extended > 0 and share + tr.screen_extended <= most
        first = np.flatnonzero(a.phase_names() == "screen")[:share + tr.screen_extended]
        feasible = a.all_feasible[first]
        # it stopped at the first batch that brought the feasible count to the minimum, or at its maximum
        assert (feasible.sum() >= cfg.screen_min_feasible and feasible[:-cfg.batch].sum() < cfg.screen_min_feasible) \
            or share + tr.screen_extended >= most - 1
        assert res.success and res.layout["J"] > 0.9
    ring = load_evaluator(write_ring_product(tmp_path / "ring"))
    res = _plan(ring, tiny_search, seed=0, evaluations=8000)
    assert res.evolve.screen_extended == 0 and res.success
