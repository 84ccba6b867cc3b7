"""The methods that ``benchmarks/planner_peers.py`` runs against each other, on one evaluator each.

Every method gets the product's :class:`~fixture_planner_node.physics.Evaluator` (the same for all),
a seed and a :class:`Recorder`; it evaluates layouts on the stage-0 candidate domain G_0 until
:meth:`Recorder.done`. The recorder keeps the anytime log (clock seconds, evaluations, best
all-stage-feasible J so far, unique all-stage-feasible layouts so far), so that one run gives both
the equal-time figures (the log cut at T) and the equal-evaluation-count figures (cut at N).
Layouts are identified as the planner does: canonical hand order (``CandidateSpace.order``) and
``CandidateSpace.keys``.

* :func:`random_search`: structured-random layouts (``CandidateSpace.sample``) in batches;
* :func:`cma_es`: ``cma`` on the six hand coordinates (normalised by the G_0 bounds, snapped to
  G_0), one restart per hand-model combination in a seeded order, popsize doubled each lap;
* :func:`optuna_search`: Optuna TPE (multivariate) or GPSampler over x, y of each hand (snapped)
  and a categorical model per hand, with the all-stage feasibility as Optuna's constraint;
* :func:`botorch_search`: BoTorch ``MixedSingleTaskGP`` + ``LogExpectedImprovement``, maximised
  over a candidate pool (optional dependency, imported inside);
* :func:`planner_run`: ``fixture_planner_node.search.plan`` with its progress callback and archive.

The thread variables are set before numpy is imported: one thread per worker.
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_v] = "1"

import inspect  # noqa: E402
import itertools  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from typing import Any, Callable, Dict, List, Optional  # noqa: E402

import numpy as np  # noqa: E402

PEERS = ("random", "cma", "optuna-tpe", "optuna-gp", "botorch")
PLANNERS = ("planner", "planner-paper", "planner-evolve", "planner-random")


class Clock:
    """Seconds since construction: wall (``perf_counter``) or this process's CPU time
    (``process_time``: fair while the machine is shared, since every worker has one thread)."""

    def __init__(self, kind: str = "wall"):
        if kind not in ("wall", "cpu"):
            raise ValueError(f"clock must be 'wall' or 'cpu', got {kind!r}")
        self.kind = kind
        self._f = time.perf_counter if kind == "wall" else time.process_time
        self._t0 = self._f()

    def __call__(self) -> float:
        return self._f() - self._t0


class Recorder:
    """The anytime log of one run and its stopping rule.

    A run stops once the clock has passed ``budget_s`` and either ``n_target`` evaluations are done
    or the clock has passed ``cap_s`` (so one run serves the equal-time cut at ``budget_s`` and the
    equal-evaluation cut at ``n_target``, where that count is reached within ``cap_s``).
    """

    def __init__(self, space, clock: Clock, budget_s: float, n_target: int = 0, cap_s: Optional[float] = None):
        self.space, self.clock = space, clock
        self.budget_s = float(budget_s)
        self.n_target = int(n_target or 0)
        self.cap_s = float(budget_s if cap_s is None else max(cap_s, budget_s))
        self.keys: set = set()
        self.n = 0
        self.best = -math.inf
        self.log: List[tuple] = [(0.0, 0, math.nan, 0)]   # (t, evaluations, best J, unique feasible)

    def add(self, idx: np.ndarray, models: np.ndarray, J: np.ndarray, feasible: np.ndarray) -> None:
        """Record evaluated layouts (canonical ``idx``, ``models``) with their J and all-stage feasibility."""
        feasible = np.asarray(feasible, bool)
        self.n += len(J)
        if feasible.any():
            self.keys.update(self.space.keys(idx[feasible], models[feasible]).tolist())
            self.best = max(self.best, float(np.max(np.asarray(J)[feasible])))
        self.log.append((self.clock(), self.n, self.best if self.best > -math.inf else math.nan, len(self.keys)))

    def done(self) -> bool:
        t = self.clock()
        return t >= self.budget_s and (self.n >= self.n_target or t >= self.cap_s)

    def batch(self, size: int) -> int:
        """A batch size that lands exactly on ``n_target`` (the equal-evaluation cut)."""
        if self.n < self.n_target:
            return max(1, min(size, self.n_target - self.n))
        return size


def cut(log: List[tuple], t_max: Optional[float] = None, n_max: Optional[int] = None) -> Dict[str, Any]:
    """The state of a log at the last entry within ``t_max`` seconds, or at the first entry with at
    least ``n_max`` evaluations (``reached`` false if none has)."""
    if n_max is not None:
        hit = [e for e in log if e[1] >= n_max]
        e, reached = (hit[0], True) if hit else (log[-1], False)
    else:
        within = [e for e in log if e[0] <= t_max + 1e-9]
        e, reached = within[-1], True
    t, n, best, uniq = e
    return {"elapsed_s": float(t), "evaluations": int(n), "best_J": _num(best), "unique_feasible": int(uniq),
            "reached": bool(reached)}


def improvements(log: List[tuple], t_max: float = math.inf) -> List[list]:
    """The anytime trace ``[t, evaluations, best J]``: the entries where the best J rose, and the last."""
    out, best = [], -math.inf
    rows = [e for e in log if e[0] <= t_max + 1e-9]
    for t, n, b, _ in rows:
        if b == b and b > best:
            out.append([round(float(t), 4), n if n == n else None, float(b)])
            best = b
    if rows:
        t, n, b, _ = rows[-1]
        out.append([round(float(t), 4), n if n == n else None, _num(b)])
    return out


def checkpoints(log: List[tuple], every_s: float = 0.25) -> List[list]:
    """The log thinned to one entry per ``every_s`` seconds, plus every improvement and the last:
    enough to cut a run again at a shorter T or another N (``planner_peers.py --reuse-peers``)."""
    out, next_t, best = [], 0.0, -math.inf
    for i, (t, n, b, u) in enumerate(log):
        improved = b == b and b > best
        if t >= next_t or improved or i == len(log) - 1:
            out.append([round(float(t), 4), None if n != n else int(n), _num(b), None if u != u else int(u)])
            next_t = t + every_s
        if improved:
            best = b
    return out


def _num(x):
    return None if x is None or not np.isfinite(x) else float(x)


def _evaluate(ev, space, idx, models, rec: Recorder):
    idx, models = space.order(idx, models)
    r = ev.evaluate_batch(space.positions(idx), models)
    rec.add(idx, models, r.J, r.all_feasible)
    return idx, models, r


# ---------------------------------------------------------------------- peers
def random_search(ev, space, rng: np.random.Generator, rec: Recorder, batch: int = 4096) -> Dict[str, Any]:
    """Structured-random layouts (random models; each hand uniformly on the part of G_0 its model
    covers), evaluated ``batch`` at a time (the evaluator is vectorised)."""
    while not rec.done():
        idx, models = space.sample(rng, rec.batch(batch))
        _evaluate(ev, space, idx, models, rec)
    return {}


def cma_es(ev, space, rng: np.random.Generator, rec: Recorder, seed: int, sigma0: float = 0.15,
           maxiter: int = 150, parallel: Optional[int] = None, init_samples: int = 256) -> Dict[str, Any]:
    """CMA-ES over the six hand coordinates of one hand-model combination per restart.

    The coordinates are normalised to [0, 1] by the G_0 bounding box and snapped to the nearest G_0
    point. Restarts go through the model combinations (multisets: the hands are ordered canonically)
    in a seeded order, each from the best of ``init_samples`` structured-random layouts of that
    combination; the population
    doubles after every full lap (IPOP). ``parallel`` strategies (default: one per combination) run
    in lockstep so that their populations share one evaluator call (one small batch per strategy
    would spend the time in the evaluator's per-call overhead); a stopped one is replaced by the
    next restart. Fitness: J, minus 1 where not all-stage feasible.
    """
    import cma

    combos = list(itertools.combinations_with_replacement(range(space.n_models), 3))
    order = rng.permutation(len(combos))
    lo, span = space.lo[:2], space.span[:2]
    base_pop = 4 + int(3 * math.log(6))
    restarts = [0]

    def start():
        k = restarts[0]
        restarts[0] += 1
        combo = np.array(combos[order[k % len(combos)]], np.int64)
        # start from the best of a few structured-random layouts of this combination: a random
        # start is almost never feasible, and J is flat (its floor) over most infeasible layouts
        idx0, m0, r0 = _evaluate(ev, space, *space.sample(rng, init_samples, models=np.tile(combo, (init_samples, 1))),
                                 rec)
        x0 = np.clip((space.points[idx0[int(np.argmax(r0.J))]][:, :2] - lo) / span, 0.0, 1.0).ravel()
        es = cma.CMAEvolutionStrategy(x0, sigma0, {"bounds": [0.0, 1.0], "popsize": base_pop * 2 ** (k // len(combos)),
                                                   "seed": int(seed) * 100003 + k + 1, "verbose": -9,
                                                   "maxiter": maxiter, "tolx": 1e-4})
        return es, combo

    active = [start() for _ in range(parallel or len(combos))]
    while not rec.done():
        asks = [np.asarray(es.ask()) for es, _ in active]
        X = np.concatenate(asks)
        snapped = space.snap(lo + X.reshape(-1, 3, 2) * span)
        models = np.concatenate([np.broadcast_to(c, (len(a), 3)) for a, (_, c) in zip(asks, active)])
        _, _, r = _evaluate(ev, space, snapped, models, rec)
        fit = -(r.J - (~r.all_feasible))
        at = 0
        for i, (a, (es, _)) in enumerate(zip(asks, active)):
            es.tell(list(a), list(fit[at:at + len(a)]))
            at += len(a)
            if es.stop():
                active[i] = start()
    return {"restarts": restarts[0]}


def optuna_search(ev, space, rec: Recorder, seed: int, sampler: str) -> Dict[str, Any]:
    """Optuna (``sampler`` ``"tpe"`` or ``"gp"``), one trial per layout: x, y of each hand in the G_0
    bounding box (snapped to G_0), a categorical model per hand; objective J (maximised); constraint
    (feasible when <= 0): -1 when all stages are feasible, else 1 + the summed stage violations."""
    import optuna
    from optuna.distributions import CategoricalDistribution, FloatDistribution

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    # constraints_func is deprecated in 5.x (still supported); deterministic_objective is experimental
    warnings.filterwarnings("ignore", category=FutureWarning, module="optuna")
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)

    def constraints(trial):
        return trial.user_attrs["c"]

    if sampler == "tpe":
        s = optuna.samplers.TPESampler(seed=seed, multivariate=True, constraints_func=constraints)
    elif sampler == "gp":
        s = optuna.samplers.GPSampler(seed=seed, deterministic_objective=True, constraints_func=constraints)
    else:
        raise ValueError(f"optuna sampler must be 'tpe' or 'gp', got {sampler!r}")
    study = optuna.create_study(direction="maximize", sampler=s)
    lo, hi = ev.domain_bounds
    dists = {}
    for i in range(3):
        dists[f"x{i}"] = FloatDistribution(float(lo[0]), float(hi[0]))
        dists[f"y{i}"] = FloatDistribution(float(lo[1]), float(hi[1]))
        dists[f"m{i}"] = CategoricalDistribution(list(range(space.n_models)))
    while not rec.done():
        trial = study.ask(dists)
        p = trial.params
        xy = np.array([[[p[f"x{i}"], p[f"y{i}"]] for i in range(3)]])
        models = np.array([[p[f"m{i}"] for i in range(3)]], np.int64)
        _, _, r = _evaluate(ev, space, space.snap(xy), models, rec)
        feas = bool(r.all_feasible[0])
        trial.set_user_attr("c", [-1.0 if feas else 1.0 + float(np.clip(r.violation[0], 0, None).sum())])
        study.tell(trial, float(r.J[0]))
    return {"trials": len(study.trials)}


def botorch_search(ev, space, rng: np.random.Generator, rec: Recorder, seed: int, n_init: int = 20,
                   pool: int = 2048, max_train: int = 1000) -> Dict[str, Any]:
    """BoTorch ``MixedSingleTaskGP`` (six normalised coordinates, three categorical models) with
    ``LogExpectedImprovement``, maximised over a pool of structured-random layouts and perturbations
    of the best ten (enumerating the 64 model combinations with ``optimize_acqf_mixed`` per step
    would spend the budget on the acquisition). Target: J, minus 1 where not all-stage feasible.
    Raises ImportError when BoTorch is not installed (the benchmark then skips it)."""
    import torch
    from botorch.acquisition import LogExpectedImprovement
    from botorch.fit import fit_gpytorch_mll
    from botorch.models import MixedSingleTaskGP
    from gpytorch.mlls import ExactMarginalLogLikelihood

    torch.manual_seed(int(seed))

    def feats(idx, models):
        xy = (space.points[idx][..., :2] - space.lo[:2]) / space.span[:2]
        return np.concatenate([xy.reshape(-1, 6), models.astype(float)], axis=1)

    idx, models = space.sample(rng, n_init)
    idx, models, r = _evaluate(ev, space, idx, models, rec)
    X, Y = [feats(idx, models)], [r.J - (~r.all_feasible)]
    I, M = [idx], [models]
    while not rec.done():
        Xa, Ya = np.concatenate(X), np.concatenate(Y)
        keep = np.argsort(-Ya)[:max_train]
        tx = torch.tensor(Xa[keep], dtype=torch.double)
        ty = torch.tensor(Ya[keep], dtype=torch.double)[:, None]
        gp = MixedSingleTaskGP(tx, ty, cat_dims=[6, 7, 8])
        fit_gpytorch_mll(ExactMarginalLogLikelihood(gp.likelihood, gp))
        Ia, Ma = np.concatenate(I), np.concatenate(M)
        top = np.argsort(-Ya)[:10]
        pi, pm = space.sample(rng, pool // 2)
        par = rng.integers(0, len(top), pool - pool // 2)
        qi, qm = space.perturb(rng, Ia[top][par], Ma[top][par], (0.002, 0.005, 0.012), 0.5, 0.2)
        ci, cm = np.concatenate([pi, qi]), np.concatenate([pm, qm])
        acq = LogExpectedImprovement(gp, best_f=float(Ya.max()))
        with torch.no_grad():
            a = acq(torch.tensor(feats(ci, cm), dtype=torch.double)[:, None, :]).numpy()
        j = int(np.argmax(a))
        idx, models, r = _evaluate(ev, space, ci[j:j + 1], cm[j:j + 1], rec)
        X.append(feats(idx, models)); Y.append(r.J - (~r.all_feasible)); I.append(idx); M.append(models)
    return {}


# ---------------------------------------------------------------------- the planner
def plan_keywords() -> set:
    """The keyword arguments that today's ``plan()`` takes (``method=``, ``time_budget_s=`` are newer)."""
    from fixture_planner_node.search import plan

    return set(inspect.signature(plan).parameters)


def planner_run(ev, seed: int, clock: Clock, method: str, budget_s: Optional[float]) -> Dict[str, Any]:
    """One ``plan()`` with its defaults: ``method`` ``"planner"`` (no ``method=``: whatever is the default),
    ``"planner-paper"`` (``method="paper"`` where ``plan()`` has it) or ``"planner-random"`` (structured-
    random initialisation). With ``budget_s`` the planner gets ``time_budget_s`` where it has it, and
    is stopped through ``should_stop`` on this clock in any case. The trace comes from the progress
    callback, the unique feasible layouts from its archive."""
    from fixture_planner_node.search import plan

    kw = plan_keywords()
    args: Dict[str, Any] = {}
    if method == "planner-paper" and "method" in kw:
        args["method"] = "paper"
    elif method == "planner-evolve":
        args["method"] = "evolve"
    elif method == "planner-random":
        args["init"] = "random"
    # plan()'s time_budget_s is wall time: on the CPU clock the planner is stopped by should_stop only
    if budget_s is not None and "time_budget_s" in kw and clock.kind == "wall":
        args["time_budget_s"] = float(budget_s)
    log: List[tuple] = [(0.0, math.nan, math.nan, math.nan)]
    best = [-math.inf]
    phases: Dict[str, float] = {}

    def progress(phase, i, n, b):
        t = clock()
        phases.setdefault(phase, t)
        if b == b and b > best[0]:
            best[0] = float(b)
            log.append((t, math.nan, best[0], math.nan))

    stop: Callable[[], bool] = (lambda: clock() >= budget_s) if budget_s is not None else (lambda: False)
    res = plan(ev, seed=int(seed), progress=progress, should_stop=stop, **args)
    t = clock()
    a = res.archive
    feas = a.all_feasible
    n_unique = int(len(np.unique(a.key[feas]))) if feas.any() else 0
    n_eval = int(res.n_evaluations.get("init", 0) + res.n_evaluations.get("bo", 0))
    final = float(res.layout["J"]) if res.success else math.nan
    if final == final and final > best[0]:
        best[0] = final
    log.append((t, n_eval, best[0] if best[0] > -math.inf else math.nan, n_unique))
    return {"log": log, "extra": {"plan_kwargs": sorted(args), "cancelled": bool(res.cancelled),
                                  "phase_start_s": {k: round(v, 3) for k, v in phases.items()},
                                  "timings_s": {k: round(float(v), 3) for k, v in res.timings_s.items()},
                                  "n_evaluations": {k: int(v) for k, v in res.n_evaluations.items()}}}


# ---------------------------------------------------------------------- one job
def run_job(job: Dict[str, Any]) -> Dict[str, Any]:
    """Run one method on one product and seed (in its own worker process) and return its figures:
    ``time`` (the log cut at the budget), ``evals`` (cut at the evaluation target) and the trace."""
    import torch

    torch.set_num_threads(1)
    from fixture_planner_node.resolve import load_evaluator
    from fixture_planner_node.search import CandidateSpace

    method, seed = job["method"], int(job["seed"])
    ev = load_evaluator(job["product_ref"], job.get("config"), job.get("overrides"))
    out = {k: job[k] for k in ("method", "product", "seed", "mode")}
    out.update(clock=job["clock"], budget_s=job["budget_s"], n_target=job.get("n_target", 0))
    clock = Clock(job["clock"])
    try:
        if method in PLANNERS:
            r = planner_run(ev, seed, clock, method, job["budget_s"])
            log, extra = r["log"], r["extra"]
            t_end = log[-1][0]
            out["time"] = cut(log, t_max=math.inf)
            out["evals"] = dict(out["time"])
        else:
            space = CandidateSpace(ev)
            rng = np.random.default_rng(seed)
            rec = Recorder(space, clock, job["budget_s"], job.get("n_target", 0), job.get("cap_s"))
            if method == "random":
                extra = random_search(ev, space, rng, rec, job.get("batch", 4096))
            elif method == "cma":
                extra = cma_es(ev, space, rng, rec, seed)
            elif method in ("optuna-tpe", "optuna-gp"):
                extra = optuna_search(ev, space, rec, seed, method.split("-")[1])
            elif method == "botorch":
                extra = botorch_search(ev, space, rng, rec, seed)
            else:
                raise ValueError(f"unknown method {method!r}")
            log = rec.log
            t_end = job["budget_s"]
            out["time"] = cut(log, t_max=job["budget_s"])
            out["evals"] = cut(log, n_max=job["n_target"]) if job.get("n_target") else None
    except ImportError as e:
        out["skipped"] = f"{method} skipped: {e} (optional benchmark dependency, not in requirements.txt)"
        return out
    out["ran_s"] = float(log[-1][0])
    out["extra"] = extra
    out["trace"] = improvements(log, t_end)
    out["log"] = checkpoints(log)
    return out


def recut(run: Dict[str, Any], budget_s: float, n_target: int) -> Dict[str, Any]:
    """A peer run of an earlier benchmark cut again at a budget within its own and another N."""
    log = [tuple(math.nan if v is None else v for v in e) for e in run["log"]]
    out = dict(run, budget_s=float(budget_s), n_target=int(n_target), reused_from_budget_s=run["budget_s"])
    out["time"] = cut(log, t_max=budget_s)
    # the equal-evaluation cut within the new budget (--evals-cap 1)
    out["evals"] = cut([e for e in log if e[0] <= budget_s + 1e-9], n_max=n_target) if n_target else None
    out["trace"] = improvements(log, budget_s)
    return out
