"""DDPM initialisation (paper section "DDPM-Based Initialization", Eq. ``ddpm_training_loss``).

The model works on the stacked hand coordinates X^(k) in R^9, normalised to [-1, 1] by the G_0
bounds (:meth:`CandidateSpace.normalise`). A shared MLP with a sinusoidal timestep embedding feeds
two heads: the noise eps_theta(X_l, l) in R^9 and the objective J_hat_theta(X_l, l) in [0, 1]
(sigmoid). Training loss::

    L = E[w_eps(J) |eps - eps_theta|^2] + lambda_J E[w_J(J) (J_hat - J)^2],
    w_eps(J) = 0.01 + 0.99 J,  w_J(J) = 0.2 + 0.8 J          (config: search.ddpm.w_eps, w_j)

Sampling is ancestral DDPM denoising; from round ``guidance_rounds_from`` on, the mean of every
step is shifted along the J head's gradient (classifier-guidance style):
``mu += guidance_scale * beta_l * grad_x J_hat(x_l, l)``.

Refinement rounds R0..R5 (:func:`run_ddpm`): R0 trains on physics-evaluated structured-random
coordinates; each round generates coordinates, maps them to G_0, assigns models by physics
(:func:`assign_models`: every model combination that passes the stage-0 geometry is evaluated and
the best J kept), drops duplicates and evaluates them; the next round trains on the best unique
records so far. Everything runs on the CPU with a seeded torch.Generator (deterministic).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import product as iproduct
from typing import Callable, List, Optional, Tuple

import numpy as np
import torch
from torch import nn

from ...config import DDPMConfig
from ...physics.evaluator import Evaluator
from ..encoding.archive import Archive
from ..encoding.candidates import CandidateSpace


# ---------------------------------------------------------------------- network
def timestep_embedding(t: torch.Tensor, dim: int, n_steps: int) -> torch.Tensor:
    """Sinusoidal embedding (B, dim) of integer steps t (B,) in [0, n_steps)."""
    half = dim // 2
    freqs = torch.exp(-math.log(10000.0) * torch.arange(half, dtype=torch.float32) / half)
    ang = t.float()[:, None] * (1000.0 / n_steps) * freqs[None, :]   # steps rescaled to 0..1000
    return torch.cat([torch.sin(ang), torch.cos(ang)], dim=1)


class DenoiserNet(nn.Module):
    """Shared MLP with a timestep embedding and two heads: noise (dim) and J (1, in [0, 1]).

    Args:
        dim: data dimension (9). hidden: width. layers: hidden layers. t_dim: embedding size.
        n_steps: number of diffusion steps (for the embedding scale).
    """

    def __init__(self, dim: int, hidden: int, layers: int, t_dim: int, n_steps: int):
        super().__init__()
        self.dim, self.t_dim, self.n_steps = dim, t_dim, n_steps
        mods: List[nn.Module] = [nn.Linear(dim + t_dim, hidden), nn.SiLU()]
        for _ in range(layers - 1):
            mods += [nn.Linear(hidden, hidden), nn.SiLU()]
        self.trunk = nn.Sequential(*mods)
        self.eps_head = nn.Linear(hidden, dim)
        self.j_head = nn.Linear(hidden, 1)

    def forward(self, x: torch.Tensor, t: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        h = self.trunk(torch.cat([x, timestep_embedding(t, self.t_dim, self.n_steps)], dim=1))
        return self.eps_head(h), torch.sigmoid(self.j_head(h)).squeeze(1)


@dataclass
class NoiseSchedule:
    """Linear beta schedule and its cumulative products (torch float32 tensors of length L)."""

    betas: torch.Tensor
    alphas: torch.Tensor
    alpha_bar: torch.Tensor

    @staticmethod
    def linear(n_steps: int, beta_start: float, beta_end: float) -> "NoiseSchedule":
        b = torch.linspace(beta_start, beta_end, n_steps, dtype=torch.float64)
        a = 1.0 - b
        return NoiseSchedule(b.float(), a.float(), torch.cumprod(a, 0).float())

    def __len__(self) -> int:
        return len(self.betas)


def ddpm_loss(net: DenoiserNet, sched: NoiseSchedule, x0: torch.Tensor, J: torch.Tensor, cfg: DDPMConfig,
              gen: torch.Generator) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Eq. ddpm_training_loss on a mini-batch: returns ``(L_DDPM, L_eps, L_J)``.

    x0 (B, 9) normalised coordinates; J (B,) their physics objective in [0, 1]."""
    B = x0.shape[0]
    t = torch.randint(0, len(sched), (B,), generator=gen)
    eps = torch.randn(x0.shape, generator=gen)
    ab = sched.alpha_bar[t][:, None]
    xt = ab.sqrt() * x0 + (1.0 - ab).sqrt() * eps
    eps_hat, j_hat = net(xt, t)
    w_eps = cfg.w_eps[0] + cfg.w_eps[1] * J
    w_j = cfg.w_j[0] + cfg.w_j[1] * J
    l_eps = (w_eps * ((eps - eps_hat) ** 2).sum(dim=1)).mean()
    l_j = (w_j * (j_hat - J) ** 2).mean()
    return l_eps + cfg.lambda_j * l_j, l_eps, l_j


def train(net: DenoiserNet, sched: NoiseSchedule, opt: torch.optim.Optimizer, X: np.ndarray, J: np.ndarray,
          steps: int, cfg: DDPMConfig, gen: torch.Generator,
          should_stop: Optional[Callable[[], bool]] = None) -> List[float]:
    """``steps`` Adam steps on mini-batches of (X (n, 9), J (n,)); returns the loss per step."""
    Xt = torch.as_tensor(np.asarray(X, np.float32))
    Jt = torch.as_tensor(np.asarray(J, np.float32))
    n = len(Xt)
    losses: List[float] = []
    net.train()
    for s in range(int(steps)):
        if should_stop is not None and s % 50 == 0 and should_stop():
            break
        sel = torch.randint(0, n, (min(cfg.batch_size, n),), generator=gen)
        loss, _, _ = ddpm_loss(net, sched, Xt[sel], Jt[sel], cfg, gen)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    return losses


def sample(net: DenoiserNet, sched: NoiseSchedule, n: int, gen: torch.Generator, guidance_scale: float = 0.0,
           clip: float = 1.1) -> np.ndarray:
    """Ancestral denoising of ``n`` samples (n, dim), guided by grad J_hat when ``guidance_scale`` > 0."""
    net.eval()
    x = torch.randn((n, net.dim), generator=gen)
    for l in range(len(sched) - 1, -1, -1):
        t = torch.full((n,), l, dtype=torch.long)
        if guidance_scale > 0:
            xg = x.detach().requires_grad_(True)
            eps, j = net(xg, t)
            grad = torch.autograd.grad(j.sum(), xg)[0]
            eps = eps.detach()
        else:
            with torch.no_grad():
                eps, _ = net(x, t)
            grad = None
        b, a, ab = sched.betas[l], sched.alphas[l], sched.alpha_bar[l]
        with torch.no_grad():
            mean = (x - b / (1.0 - ab).sqrt() * eps) / a.sqrt()
            if grad is not None:
                mean = mean + guidance_scale * b * grad
            x = mean + b.sqrt() * torch.randn(x.shape, generator=gen) if l > 0 else mean
            x = x.clamp(-clip, clip)
    return x.detach().numpy().astype(np.float64)


# ---------------------------------------------------------------------- physics post-processing
def model_combinations(n_models: int) -> np.ndarray:
    """(n_models^3, 3) every model assignment of three hands."""
    return np.array(list(iproduct(range(n_models), repeat=3)), np.int64)


@dataclass
class Assigned:
    """Coordinate sets with physics-assigned models: ``idx``, ``models`` (n, 3), the evaluation
    ``res`` of the evaluated combinations, ``rows`` (n,) the chosen row of ``res`` per set and
    ``n_evaluated`` (layouts evaluated)."""

    idx: np.ndarray
    models: np.ndarray
    res: object
    rows: np.ndarray
    n_evaluated: int


def assign_models(ev: Evaluator, space: CandidateSpace, idx: np.ndarray, weights, max_combos: int) -> Assigned:
    """Assign models to coordinate sets (n, 3) of G_0 indices by physics: all model combinations are
    checked on the stage-0 geometry (coverage, spacing; cheap), up to ``max_combos`` of those that
    pass are evaluated at every stage (where none passes, the one with the highest stage-0 proxy
    is), and the combination with the highest J is kept."""
    idx = np.asarray(idx, np.int64).reshape(-1, 3)
    n = len(idx)
    combos = model_combinations(space.n_models)
    C = len(combos)
    ii = np.repeat(idx, C, axis=0)
    mm = np.tile(combos, (n, 1))
    g = space.stage0(ii, mm)
    geo = g.geometric.reshape(n, C)
    prox = g.proxy.reshape(n, C)
    # rank inside each set: geometric ones first (then by proxy, then combination order)
    score = geo * 10.0 + prox
    order = np.argsort(-score, axis=1, kind="stable")
    n_geo = geo.sum(axis=1)
    take = np.clip(np.minimum(n_geo, max_combos), 1, None)
    sel_mask = np.arange(C)[None, :] < take[:, None]
    set_id = np.repeat(np.arange(n), C).reshape(n, C)[sel_mask]
    combo_id = order[sel_mask]
    e_idx = idx[set_id]
    e_models = combos[combo_id]
    res = ev.evaluate_batch(space.positions(e_idx), e_models, weights=weights)
    # best J per set (first on ties)
    rows = np.zeros(n, np.int64)
    Jv = res.J
    o = np.lexsort((np.arange(len(set_id)), -Jv, set_id))
    first = np.ones(len(o), bool)
    first[1:] = set_id[o][1:] != set_id[o][:-1]
    rows[set_id[o][first]] = o[first]
    idx_o, models_o = space.order(idx, e_models[rows])
    return Assigned(idx_o, models_o, res, rows, int(len(set_id)))


# ---------------------------------------------------------------------- refinement rounds
@dataclass
class DDPMRun:
    """Outcome of :func:`run_ddpm`: round-by-round generated positions (for Fig. Generation_slices),
    losses, evaluations, and the random-training records."""

    generated: List[np.ndarray] = field(default_factory=list)    # per round (n, 3, 3) [m]
    round_mean_J: List[float] = field(default_factory=list)
    round_feasible: List[float] = field(default_factory=list)
    losses: List[List[float]] = field(default_factory=list)
    n_evaluated: int = 0
    rounds_done: int = 0


def run_ddpm(ev: Evaluator, space: CandidateSpace, archive: Archive, cfg: DDPMConfig, weights, rng: np.random.Generator,
             gen: torch.Generator, progress: Optional[Callable[[int, int], None]] = None,
             should_stop: Optional[Callable[[], bool]] = None) -> DDPMRun:
    """Refinement rounds R0..R{rounds-1}; every evaluated record goes to ``archive`` (phase
    ``"random"`` for the R0 training data, ``"R<r>"`` for generated ones)."""
    out = DDPMRun()
    stop = should_stop or (lambda: False)
    seen_coords = set()

    def fresh(idx: np.ndarray) -> np.ndarray:
        """Keep coordinate sets not seen before (and not repeated inside ``idx``)."""
        idx, _ = space.order(idx, np.zeros_like(idx))
        k = space.keys(idx, np.zeros_like(idx))
        keep = np.zeros(len(idx), bool)
        for i, kk in enumerate(k.tolist()):
            if kk not in seen_coords:
                seen_coords.add(kk)
                keep[i] = True
        return idx[keep]

    # R0 training data: structured-random coordinates with physics-assigned models
    idx0 = fresh(space.sample_uniform(rng, cfg.random_samples))
    a = assign_models(ev, space, idx0, weights, cfg.assign_max_combos)
    archive.add(a.idx, a.models, a.res, "random", 0, rows=a.rows)
    out.n_evaluated += a.n_evaluated
    train_rows = archive.rows_of(["random"])

    sched = NoiseSchedule.linear(cfg.diffusion_steps, cfg.beta_start, cfg.beta_end)
    net = DenoiserNet(9, cfg.hidden, cfg.layers, cfg.time_embedding, cfg.diffusion_steps)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    if progress:
        progress(0, cfg.rounds)
    for r in range(cfg.rounds):
        if stop():
            break
        if r > 0:
            train_rows = archive.best_rows(cfg.train_top)
        X = space.normalise(archive.idx[train_rows])
        J = archive.J[train_rows]
        steps = cfg.train_steps_first if r == 0 else cfg.train_steps_refine
        out.losses.append(train(net, sched, opt, X, J, steps, cfg, gen, stop))
        if stop():
            break
        scale = cfg.guidance_scale if r >= cfg.guidance_rounds_from else 0.0
        Xg = sample(net, sched, cfg.samples_per_round, gen, scale, cfg.clip)
        pos = space.denormalise(Xg)
        out.generated.append(pos)
        idx = fresh(space.snap(pos[..., :2]))
        if len(idx):
            a = assign_models(ev, space, idx, weights, cfg.assign_max_combos)
            new = archive.add(a.idx, a.models, a.res, f"R{r}", r, rows=a.rows)
            out.n_evaluated += a.n_evaluated
            out.round_mean_J.append(float(archive.J[new].mean()))
            out.round_feasible.append(float(archive.all_feasible[new].mean()))
        else:
            out.round_mean_J.append(float("nan"))
            out.round_feasible.append(0.0)
        out.rounds_done = r + 1
        if progress:
            progress(r + 1, cfg.rounds)
    return out
