"""DDPM: loss weights of Eq. ddpm_training_loss, training, J-head guidance, model assignment, rounds."""
import numpy as np
import pytest
import torch

from fixture_planner_node.config import load_config
from fixture_planner_node.search.encoding import Archive, CandidateSpace
torch.set_num_threads(1)

from fixture_planner_node.search.initialisation.ddpm import (DenoiserNet, NoiseSchedule, assign_models, ddpm_loss, model_combinations,
                                              run_ddpm, sample, train)


def small_cfg(**kw):
    over = {"hidden": 32, "layers": 2, "diffusion_steps": 30, "beta_end": 0.35, "batch_size": 128, "lr": 3e-3}
    over.update(kw)
    return load_config(overrides={"search": {"ddpm": over}}).search.ddpm


def test_loss_uses_the_quality_weights():
    cfg = small_cfg()
    torch.manual_seed(0)
    net = DenoiserNet(9, 32, 2, 32, cfg.diffusion_steps)
    sched = NoiseSchedule.linear(cfg.diffusion_steps, cfg.beta_start, cfg.beta_end)
    x0 = torch.randn(64, 9)
    # recompute the loss by hand with the same random draws
    for Jval in (0.0, 1.0, 0.3):
        J = torch.full((64,), Jval)
        gen = torch.Generator().manual_seed(5)
        total, l_eps, l_j = ddpm_loss(net, sched, x0, J, cfg, gen)
        gen = torch.Generator().manual_seed(5)
        t = torch.randint(0, cfg.diffusion_steps, (64,), generator=gen)
        eps = torch.randn(x0.shape, generator=gen)
        ab = sched.alpha_bar[t][:, None]
        eh, jh = net(ab.sqrt() * x0 + (1 - ab).sqrt() * eps, t)
        ref_eps = ((0.01 + 0.99 * Jval) * ((eps - eh) ** 2).sum(1)).mean()
        ref_j = ((0.2 + 0.8 * Jval) * (jh - Jval) ** 2).mean()
        assert float(l_eps.detach()) == pytest.approx(float(ref_eps.detach()), rel=1e-5)
        assert float(l_j.detach()) == pytest.approx(float(ref_j.detach()), rel=1e-5)
        assert float(total.detach()) == pytest.approx(float((ref_eps + cfg.lambda_j * ref_j).detach()), rel=1e-5)


def _toy(rng, n, j_neg, j_pos):
    side = rng.integers(0, 2, n)
    X = np.zeros((n, 9))
    X[:, 0] = np.where(side == 1, 0.5, -0.5) + 0.05 * rng.normal(size=n)
    X[:, 1:] = 0.05 * rng.normal(size=(n, 8))
    return X, np.where(side == 1, j_pos, j_neg)


def _fit_toy(J_neg, J_pos, seed):
    cfg = small_cfg()
    torch.manual_seed(seed)
    X, J = _toy(np.random.default_rng(seed), 2000, J_neg, J_pos)
    net = DenoiserNet(9, 64, 2, 32, cfg.diffusion_steps)
    sched = NoiseSchedule.linear(cfg.diffusion_steps, cfg.beta_start, cfg.beta_end)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    losses = train(net, sched, opt, X, J, 600, cfg, torch.Generator().manual_seed(seed))
    return cfg, net, sched, losses


def test_training_learns_the_data_and_weights_favour_high_j():
    """Toy data: two clusters at x_0 = -0.5 (J = 0) and +0.5 (J = 1): w_eps = 0.01 + 0.99 J makes the
    model generate (almost) only the J = 1 cluster."""
    cfg, net, sched, losses = _fit_toy(0.0, 1.0, 1)
    assert np.mean(losses[-50:]) < 0.5 * np.mean(losses[:50])
    x = sample(net, sched, 1000, torch.Generator().manual_seed(2), 0.0, cfg.clip)
    assert (np.abs(x[:, 0] - 0.5) < 0.3).mean() > 0.9
    assert (x[:, 0] < 0).mean() < 0.05


def test_guidance_by_the_j_head_moves_samples_to_high_j():
    """Clusters with J = 0.4 and 0.6: both are generated without guidance; the J-head gradient moves
    samples into the J = 0.6 cluster."""
    cfg, net, sched, _ = _fit_toy(0.4, 0.6, 3)
    plain = sample(net, sched, 1000, torch.Generator().manual_seed(4), 0.0, cfg.clip)
    guided = sample(net, sched, 1000, torch.Generator().manual_seed(4), 30.0, cfg.clip)
    near = np.minimum(np.abs(plain[:, 0] - 0.5), np.abs(plain[:, 0] + 0.5)) < 0.3
    assert near.mean() > 0.5
    assert 0.15 < (plain[:, 0] < 0).mean() < 0.85
    assert (guided[:, 0] > 0).mean() > (plain[:, 0] > 0).mean() + 0.1


def test_model_assignment_finds_the_best_combination(evaluators):
    ev = evaluators.get("shaver")
    space = CandidateSpace(ev)
    rng = np.random.default_rng(3)
    # coordinate sets around the (all-stage-feasible) example layout, half of them far off
    from fixture_planner_node.layout_io import read_layout
    from pathlib import Path

    ex = read_layout(Path(__file__).parents[3] / "examples" / "shaver_layout.json")
    parent = space.snap(ex.positions[None, :, :2])
    near, _ = space.perturb(rng, np.repeat(parent, 20, 0), np.zeros((20, 3), np.int64), [0.003], 0.0, 0.0)
    far, _ = space.sample(rng, 20, np.full((20, 3), 1))
    idx = np.concatenate([near, far])
    a = assign_models(ev, space, idx, "J4", max_combos=64)
    combos = model_combinations(4)
    ii = np.repeat(idx, 64, axis=0)
    full = ev.evaluate_batch(space.positions(ii), np.tile(combos, (40, 1)), "J4").J.reshape(40, 64)
    got = ev.evaluate_batch(space.positions(a.idx), a.models, "J4").J
    assert np.allclose(got, a.res.J[a.rows])
    # combinations failing the stage-0 geometry are never better than J ~ 0.55 (c_0 = exp(-beta));
    # where the best is above that, the assignment finds it
    good = full.max(axis=1) > 0.6
    assert good.sum() >= 5
    assert np.allclose(got[good], full.max(axis=1)[good])
    assert a.n_evaluated < 40 * 64


def test_refinement_rounds_fill_the_archive(evaluators, tiny_search):
    ev = evaluators.get("shaver")
    sc = tiny_search
    space = CandidateSpace(ev)
    arch = Archive(space, ev.n_stages)
    seen = []
    torch.manual_seed(0)
    run = run_ddpm(ev, space, arch, sc.ddpm, "J4", np.random.default_rng(0), torch.Generator().manual_seed(0),
                   progress=lambda i, n: seen.append((i, n)))
    assert run.rounds_done == sc.ddpm.rounds == 2
    assert seen[0] == (0, 2) and seen[-1] == (2, 2)
    names = arch.phase_names()
    assert set(names) == {"random", "R0", "R1"}
    assert len(run.generated) == 2 and run.generated[0].shape == (sc.ddpm.samples_per_round, 3, 3)
    assert len(np.unique(arch.key)) == len(arch)            # deduplicated
    # every record's stored J is the evaluator's J of that record
    J = ev.evaluate_batch(arch.positions(np.arange(len(arch))), arch.models, "J4").J
    assert np.allclose(J, arch.J)
