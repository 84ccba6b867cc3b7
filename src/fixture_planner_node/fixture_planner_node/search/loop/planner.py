"""One planning run by one of the methods :data:`METHODS`, final verification, and x* = the
all-stage-feasible layout with the highest J.

* ``"paper"``: the paper's planner: initialisation (DDPM refinement rounds or structured-random),
  BO with the mixed kernel, verification of the deduplicated archive.
* ``"evolve"``: batched evolution over hand-model combinations and a grid polish
  (:mod:`.evolve`), verification of its best records.

Either runs to its evaluation budget or to a wall-clock budget (``time_budget_s``, anytime: the best
layout so far is returned when it is spent).

:func:`plan` takes objects: the :class:`~fixture_planner_node.physics.Evaluator` of the product
(built at the edge, :func:`fixture_planner_node.resolve.load_evaluator`) and the search
configuration (default: the evaluator's ``config.search``). Its steps are separate functions over
one :class:`_Run`: :func:`_budget`, :func:`_initialise`, :func:`_optimise`, :func:`_verify`,
:func:`_outcome`.

Example:
    >>> from fixture_planner_node.resolve import load_evaluator
    >>> from fixture_planner_node.search import plan
    >>> ev = load_evaluator("shaver", overrides={"search": {"bo": {"pool_size": 64, "pool_refill": 16}}})
    >>> res = plan(ev, seed=1, seeds=20, iterations=10, init="random", method="paper")  # doctest: +SKIP
    >>> res = plan(ev, seed=1, time_budget_s=10.0)                                      # doctest: +SKIP
    >>> res.success, res.layout["J"]                                               # doctest: +SKIP
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Optional, Tuple, Union

import numpy as np

from ...config import ObjectiveWeights, SearchConfig
from ...errors import FixturePlannerError
from ...physics.evaluator import Evaluator, LayoutReport
from ..encoding.archive import Archive
from ..encoding.candidates import CandidateSpace
from ..initialisation.ddpm import DDPMRun, run_ddpm
from ..initialisation.structured_random import random_seeds
from ..reporting.diagnosis import diagnose
from ..reporting.statistics import run_statistics
from .bo import BayesianOptimiser, BORun
from .evolve import EvolveRun, Evolution, _Meter

#: progress(phase, iteration, total, best_J) with phase in "ddpm", "init", "bo", "verify" (method
#: paper) or "screen", "cma", "polish", "expand", "verify" (method evolve: iteration / total = the share of the
#: budget spent, in thousandths)
ProgressFn = Callable[[str, int, int, float], None]

#: the planning methods (``search.method`` names the default)
METHODS = ("evolve", "paper")


@dataclass
class InitialData:
    """The initialisation of a run, reusable by another run (ablations: same seeds for every weight
    setting): record rows of ``archive`` for the BO seeds, the GP context records and the
    structured-random reference records (prior mean)."""

    archive: Archive
    seeds: np.ndarray
    context: np.ndarray
    reference: np.ndarray
    init: str


@dataclass
class PlanResult:
    """Outcome of :func:`plan`.

    ``success``: an all-stage-feasible layout was found. ``layout``: the layout JSON dict (hands,
    per-stage quality and feasibility, C, Q, J, weights, seed, statistics, ...) of x*, or of the
    best record when none is all-stage feasible (then ``success`` is false and ``message`` says
    which stage and check blocked it). ``report``: the evaluator's detailed report of that layout.
    """

    success: bool
    message: str
    cancelled: bool
    layout: Optional[Dict[str, Any]]
    report: Optional[LayoutReport]
    statistics: Dict[str, Any]
    evaluator: Evaluator
    archive: Archive
    seed_rows: np.ndarray
    bo_rows: np.ndarray
    ddpm: Optional[DDPMRun]
    bo: Optional[BORun]
    n_evaluations: Dict[str, int]
    timings_s: Dict[str, float] = field(default_factory=dict)
    diagnosis: Optional[Dict[str, Any]] = None
    initial: Optional[InitialData] = None
    method: str = "paper"
    evolve: Optional[EvolveRun] = None
    #: the time budget ended the search (the layout is the best found within it)
    budget_spent: bool = False


def plan(evaluator: Evaluator, *, search: Optional[SearchConfig] = None, seed: int = 0, method: Optional[str] = None,
         init: Optional[str] = None, seeds: Optional[int] = None, iterations: Optional[int] = None,
         evaluations: Optional[int] = None, time_budget_s: Optional[float] = None,
         weights: Union[None, str, tuple, ObjectiveWeights] = None, progress: Optional[ProgressFn] = None,
         should_stop: Optional[Callable[[], bool]] = None, initial: Optional[InitialData] = None) -> PlanResult:
    """Plan one shared layout over every stage of the evaluator's product.

    Determinism: the same seed and the same evaluation budget (``seeds``/``iterations`` for
    ``"paper"``, ``evaluations`` for ``"evolve"``) give the same layout. With ``time_budget_s`` the
    search stops at the deadline instead, so its result depends on the machine's speed and load.

    Args:
        evaluator: the product's :class:`Evaluator` (built at the edge: :func:`load_evaluator`).
        search: the search configuration (default ``evaluator.config.search``).
        seed: random seed (numpy Generator and torch).
        method: one of :data:`METHODS`, or ``"default"`` / None: ``search.method``.
        init: method paper: ``"ddpm"`` or ``"random"`` (default ``search.init``).
        seeds: method paper: number of BO seeds (default ``search.seeds``: 500).
        iterations: method paper: BO iterations (default ``search.iterations``: 1000).
        evaluations: method evolve: physics evaluations (default ``search.evolve.evaluations``; with
            ``time_budget_s`` and no ``evaluations`` the time alone bounds the search).
        time_budget_s: wall-clock budget [s] of the search (None or 0: none). At the budget the run
            stops at its next step and returns the best layout so far (``budget_spent`` set); the
            final verification and report (a fraction of a second) come after it.
        weights: objective preset ``"J1"``..``"J10"`` or a triplet (default: the configured J4).
        progress: called as ``progress(phase, iteration, total, best_J)``.
        should_stop: polled between steps; when it returns True the run stops early and returns
            the best layout so far (``cancelled`` is set).
        initial: method paper: the :attr:`PlanResult.initial` of an earlier run to reuse instead of a
            new initialisation (ablations: the same seeds for every weight setting); its records are
            re-evaluated under ``weights``. ``init`` and ``seeds`` are then taken from it.

    Returns:
        :class:`PlanResult`.

    Raises:
        TypeError: ``evaluator`` or ``search`` is not the object (a product name, a path, a dict).
        FixturePlannerError: ``method``, ``init``, ``seeds``, ``iterations``, ``evaluations`` or
            ``time_budget_s`` is out of range.
    """
    t_start = time.perf_counter()
    if not isinstance(evaluator, Evaluator):
        raise TypeError(f"plan() takes an Evaluator, got {type(evaluator).__name__} {evaluator!r}; "
                        "build it with fixture_planner_node.resolve.load_evaluator")
    search = evaluator.config.search if search is None else search
    if not isinstance(search, SearchConfig):
        raise TypeError(f"plan(search=...) takes a SearchConfig (PlannerConfig.search), got {type(search).__name__}")
    method = search.method if method in (None, "default") else method
    if method not in METHODS:
        raise FixturePlannerError(f"method must be one of {', '.join(METHODS)} or 'default', got {method!r}")
    deadline = _deadline(t_start, time_budget_s)
    init, n_seeds, n_iter = _budget(search, init, seeds, iterations)   # checked for either method: a bad value is an error
    if method == "evolve":
        if initial is not None:
            raise FixturePlannerError("initial= (reused initial data) is for method 'paper' only")
        return _plan_evolve(evaluator, search, seed, evaluations, deadline, weights, progress, should_stop, t_start)
    run = _Run.start(evaluator, search, seed, weights, progress, should_stop, deadline)

    t0 = time.perf_counter()
    start, n_seeds, ddpm_run, cancelled = _initialise(run, init, n_seeds, initial)
    run.timings["init"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    bo_run, cancelled = _optimise(run, start, n_iter, cancelled)
    run.timings["bo"] = time.perf_counter() - t0
    bo_rows = np.asarray(bo_run.rows if bo_run else [], np.int64)

    t0 = time.perf_counter()
    ver = _verify(run, bo_rows)
    run.timings["verify"] = time.perf_counter() - t0
    run.report("verify", 1, 1, _best_feasible(run.archive))

    spent = run.stopped_by == "time"
    cancelled = cancelled and run.stopped_by == "stop"
    rep, layout, message = _outcome(run, ver, start.init, n_seeds, n_iter, cancelled, spent, time_budget_s)
    if layout is not None:
        layout.update(method="paper", time_budget_s=float(time_budget_s or 0.0))
    run.timings["total"] = time.perf_counter() - t_start
    return PlanResult(success=ver.success, message=message, cancelled=cancelled, layout=layout, report=rep,
                      statistics=ver.statistics, evaluator=evaluator, archive=run.archive,
                      seed_rows=np.asarray(start.seeds, np.int64), bo_rows=bo_rows, ddpm=ddpm_run, bo=bo_run,
                      n_evaluations=run.n_eval, timings_s=run.timings, diagnosis=ver.diagnosis, initial=start,
                      method="paper", budget_spent=spent)


def _deadline(t_start: float, time_budget_s: Optional[float]) -> Optional[float]:
    """``perf_counter`` time at which the budget is spent (None: no budget)."""
    if time_budget_s is None or time_budget_s == 0:
        return None
    b = float(time_budget_s)
    if not np.isfinite(b) or b < 0:
        raise FixturePlannerError(f"time_budget_s must be a finite number of seconds >= 0 (0: none), got {time_budget_s!r}")
    return t_start + b


def _plan_evolve(ev: Evaluator, search: SearchConfig, seed: int, evaluations: Optional[int],
                 deadline: Optional[float], weights, progress: Optional[ProgressFn],
                 should_stop: Optional[Callable[[], bool]], t_start: float) -> PlanResult:
    """Method evolve: :class:`.evolve.Evolution`, then verification of its best records."""
    if evaluations is None and deadline is None:
        evaluations = search.evolve.evaluations
    if evaluations is not None and int(evaluations) < 1:
        raise FixturePlannerError(f"evaluations must be >= 1, got {evaluations}")
    run = _Run.start(ev, search, seed, weights, progress, should_stop, deadline, with_torch=False)
    meter = _Meter(None if evaluations is None else int(evaluations), deadline, t_start, run.stop_requested)
    evo = Evolution(ev, run.space, run.archive, search.evolve, run.weights, run.rng)

    def report(phase: str, used: float, best: float) -> None:
        run.report(phase, min(int(1000 * used), 1000), 1000, best)

    t0 = time.perf_counter()
    trace = evo.run(meter, report)
    run.timings["search"] = time.perf_counter() - t0
    run.timings["init"] = 0.0
    run.timings["bo"] = run.timings["search"]
    run.n_eval = {"init": trace.n_evaluated["screen"], "bo": trace.n_evaluated["cma"] + trace.n_evaluated["polish"] + trace.n_evaluated["expand"],
                  "verify": 0, **trace.n_evaluated}
    rows = np.nonzero(np.isin(run.archive.phase_names(), ("cma", "polish", "expand")))[0] if len(run.archive) else np.zeros(0, np.int64)
    t0 = time.perf_counter()
    ver = _verify(run, rows, top=1000)
    run.timings["verify"] = time.perf_counter() - t0
    run.report("verify", 1, 1, _best_feasible(run.archive))
    spent, cancelled = trace.stopped == "time", trace.stopped == "stop"
    budget = sum(trace.n_evaluated.values())
    rep, layout, message = _outcome(run, ver, "screen", 0, 0, cancelled, spent,
                                    (deadline - t_start) if deadline is not None else None, n_distinct=budget)
    if layout is not None:
        layout.update(method="evolve", evaluations=int(budget), time_budget_s=float(deadline - t_start) if deadline else 0.0)
        for k in ("init", "seeds", "iterations"):
            layout.pop(k, None)
    run.timings["total"] = time.perf_counter() - t_start
    return PlanResult(success=ver.success, message=message, cancelled=cancelled, layout=layout, report=rep,
                      statistics=ver.statistics, evaluator=ev, archive=run.archive, seed_rows=np.zeros(0, np.int64),
                      bo_rows=rows, ddpm=None, bo=None, n_evaluations=run.n_eval, timings_s=run.timings,
                      diagnosis=ver.diagnosis, initial=None, method="evolve", evolve=trace, budget_spent=spent)


# ---------------------------------------------------------------------- the steps
@dataclass
class _Run:
    """What the steps of one run share: the objects, the random streams, the archive, the callbacks
    and the counters."""

    ev: Evaluator
    search: SearchConfig
    weights: ObjectiveWeights
    seed: int
    rng: np.random.Generator
    gen: Any  # torch.Generator
    space: CandidateSpace
    archive: Archive
    report: ProgressFn
    should_stop: Callable[[], bool]
    deadline: Optional[float] = None
    stopped_by: str = ""     # "stop" (should_stop) or "time" (the budget), once either ended the run
    n_eval: Dict[str, int] = field(default_factory=lambda: {"init": 0, "bo": 0, "verify": 0})
    timings: Dict[str, float] = field(default_factory=dict)

    @classmethod
    def start(cls, ev: Evaluator, search: SearchConfig, seed: int, weights, progress: Optional[ProgressFn],
              should_stop: Optional[Callable[[], bool]], deadline: Optional[float] = None,
              with_torch: bool = True) -> "_Run":
        """Resolve the weights, seed numpy (and torch), and create the candidate space and the archive."""
        w = ev.config.objective.weights(weights)
        rng = np.random.default_rng(int(seed))
        gen = None
        if with_torch:
            import torch

            torch.set_num_threads(search.torch_threads)
            gen = torch.Generator().manual_seed(int(seed) & 0xFFFFFFFFFFFF)
        space = CandidateSpace(ev, search.canonical_hand_order)
        return cls(ev, search, w, int(seed), rng, gen, space, Archive(space, ev.n_stages),
                   progress or (lambda *a: None), should_stop or (lambda: False), deadline)

    def stop_requested(self) -> bool:
        """``should_stop()`` only (the evolve method's meter checks the deadline itself)."""
        if self.should_stop():
            self.stopped_by = self.stopped_by or "stop"
            return True
        return False

    def stop(self) -> bool:
        """The run is to end now: ``should_stop()``, or the time budget is spent."""
        if self.stopped_by:
            return True
        if self.stop_requested():
            return True
        if self.deadline is not None and time.perf_counter() >= self.deadline:
            self.stopped_by = "time"
            return True
        return False


def _budget(search: SearchConfig, init: Optional[str], seeds: Optional[int],
            iterations: Optional[int]) -> Tuple[str, int, int]:
    """``(init, seeds, iterations)``: the arguments, or the configuration where they are not given."""
    init = init or search.init
    if init not in ("ddpm", "random"):
        raise FixturePlannerError(f"init must be 'ddpm' or 'random', got {init!r}")
    n_seeds = int(seeds if seeds else search.seeds)
    n_iter = int(search.iterations if iterations is None else iterations)
    if n_seeds < 1 or n_iter < 0:
        raise FixturePlannerError(f"seeds must be >= 1 and iterations >= 0, got seeds={n_seeds}, iterations={n_iter}")
    return init, n_seeds, n_iter


def _initialise(run: _Run, init: str, n_seeds: int,
                initial: Optional[InitialData]) -> Tuple[InitialData, int, Optional[DDPMRun], bool]:
    """The BO's initial data: reused (``initial``), DDPM rounds, or structured-random seeds.

    Returns ``(initial data, number of seeds, the DDPM run or None, cancelled)``."""
    if initial is not None:
        start = _reuse_initial(run, initial)
        return start, len(start.seeds), None, False
    if init == "ddpm":
        start, ddpm_run = _ddpm_initial(run, n_seeds)
        return start, n_seeds, ddpm_run, ddpm_run.rounds_done < run.search.ddpm.rounds
    return _random_initial(run, n_seeds), n_seeds, None, False


def _reuse_initial(run: _Run, initial: InitialData) -> InitialData:
    """Re-evaluate an earlier run's seed, context and reference records under this run's weights."""
    parts = {}
    for name, rows in (("seed", initial.seeds), ("context", initial.context), ("random", initial.reference)):
        rows = np.asarray(rows, np.int64)
        if len(rows) == 0:
            parts[name] = np.zeros(0, np.int64)
            continue
        src = initial.archive
        res = run.ev.evaluate_batch(run.space.positions(src.idx[rows]), src.models[rows], weights=run.weights)
        parts[name] = run.archive.add(src.idx[rows], src.models[rows], res, name, 0)
        run.n_eval["init"] += len(rows)
    seed_rows, context, reference = parts["seed"], parts["context"], parts["random"]
    if initial.init == "random":
        reference = seed_rows
    run.report("init", 1, 1, _best_feasible(run.archive, seed_rows))
    return InitialData(run.archive, np.asarray(seed_rows, np.int64), context, reference, initial.init)


def _ddpm_initial(run: _Run, n_seeds: int) -> Tuple[InitialData, DDPMRun]:
    """DDPM refinement rounds; the seeds are the best unique records, plus a random sample of the
    other records as GP context."""
    import torch

    sc, archive = run.search, run.archive
    with torch.random.fork_rng():
        torch.manual_seed(run.seed & 0xFFFFFFFFFFFF)
        ddpm_run = run_ddpm(run.ev, run.space, archive, sc.ddpm, run.weights, run.rng, run.gen,
                            progress=lambda i, n: run.report("ddpm", i, n, _best_feasible(archive)),
                            should_stop=run.stop)
    run.n_eval["init"] += ddpm_run.n_evaluated
    seed_rows = archive.best_rows(n_seeds)
    reference = archive.rows_of(["random"])
    context = np.zeros(0, np.int64)
    rest = np.setdiff1d(archive.unique_rows(), seed_rows)
    if sc.gp.context_records > 0 and len(rest):
        context = np.sort(run.rng.choice(rest, min(sc.gp.context_records, len(rest)), replace=False))
    return InitialData(archive, np.asarray(seed_rows, np.int64), context, reference, "ddpm"), ddpm_run


def _random_initial(run: _Run, n_seeds: int) -> InitialData:
    """Structured-random seeds (they are also the reference records of the prior mean)."""
    seed_rows = random_seeds(run.ev, run.space, run.archive, n_seeds, run.weights, run.rng)
    run.n_eval["init"] += len(seed_rows)
    run.report("init", 1, 1, _best_feasible(run.archive, seed_rows))
    seed_rows = np.asarray(seed_rows, np.int64)
    return InitialData(run.archive, seed_rows, np.zeros(0, np.int64), seed_rows, "random")


def _optimise(run: _Run, start: InitialData, n_iter: int, cancelled: bool) -> Tuple[Optional[BORun], bool]:
    """``n_iter`` BO iterations from the initial data (none when the initialisation was cancelled).

    Returns ``(the BO run or None, cancelled)``."""
    bo_run = None
    if not cancelled and not run.stop() and n_iter > 0:
        archive, reference, context = run.archive, start.reference, start.context
        bo = BayesianOptimiser(run.ev, run.space, archive, run.search, run.weights, run.rng)
        if run.deadline is not None:
            bo.fit_should_stop = lambda: time.perf_counter() >= run.deadline
        if run.search.gp.prior_mean == "random_records" and len(reference):
            # the expected target of a structured-random candidate: the DDPM's R0 training data, or
            # the structured-random seeds themselves
            bo.prior_means = (float(archive.quality[reference, 0].mean()), float(archive.J[reference].mean()))
        run.report("bo", 0, n_iter, _best_feasible(archive))
        bo_run = bo.run(start.seeds, n_iter, progress=lambda i, n, b: run.report("bo", i, n, b),
                        should_stop=run.stop, context_rows=context if len(context) else None)
        run.n_eval["bo"] = bo_run.iterations_done
        cancelled = bo_run.iterations_done < n_iter
    return bo_run, cancelled or run.stop()


@dataclass
class _Verified:
    """The final verification: x*'s archive row (-1 when nothing was evaluated), whether it is all-stage
    feasible, the run statistics and, without success, the diagnosis."""

    best: int
    success: bool
    statistics: Dict[str, Any]
    diagnosis: Optional[Dict[str, Any]]
    n_unique: int


def _verify(run: _Run, bo_rows: np.ndarray, top: Optional[int] = None) -> _Verified:
    """Re-evaluate every unique record of the archive (the ``top`` best only, when given) and pick x*
    (highest J among the all-stage feasible, else the highest J); statistics over the BO rows."""
    archive, ev, w = run.archive, run.ev, run.weights
    run.report("verify", 0, 1, _best_feasible(archive))
    all_uniq = archive.unique_rows()
    uniq = all_uniq if top is None else np.sort(archive.best_rows(top))
    ver = ev.evaluate_batch(archive.positions(uniq), archive.models[uniq], weights=w)
    run.n_eval["verify"] = len(uniq)
    feas = ver.all_feasible
    stats = run_statistics(archive, bo_rows, run.search.statistics.trim_fraction, run.search.statistics.top_n)
    stats["n_evaluations"] = dict(run.n_eval)
    stats["unique_records"] = int(len(all_uniq))
    stats["unique_all_feasible_archive"] = int(feas.sum() if top is None else archive.all_feasible[all_uniq].sum())
    diag = None
    if feas.any():
        order = np.lexsort((np.arange(len(uniq)), -ver.J, ~feas))
        best, success = int(uniq[order[0]]), True
    elif len(uniq):
        best, success = int(uniq[np.lexsort((np.arange(len(uniq)), -ver.J))[0]]), False
        diag = diagnose(ev, archive, w, run.search.diagnosis.top_reports)
    else:
        best, success = -1, False
    return _Verified(best, success, stats, diag, int(len(uniq)))


def _outcome(run: _Run, ver: _Verified, init: str, n_seeds: int, n_iter: int, cancelled: bool,
             spent: bool = False, budget_s: Optional[float] = None, n_distinct: Optional[int] = None
             ) -> Tuple[Optional[LayoutReport], Optional[Dict[str, Any]], str]:
    """x*'s detailed report, its layout JSON and the run's message. ``n_distinct``: the distinct
    layouts the search evaluated (default: those the verification re-evaluated, every unique record
    for method paper; method evolve verifies only its best and archives only feasible layouts)."""
    rep = layout = None
    if ver.best >= 0:
        a = run.archive
        rep = run.ev.evaluate_layout(a.positions([ver.best])[0], a.models[ver.best], weights=run.weights)
        layout = layout_dict(rep, run.ev, seed=run.seed, init=init, seeds=n_seeds, iterations=n_iter,
                             statistics=ver.statistics, source_phase=a.phase_names()[ver.best])
    if ver.success:
        message = (f"all-stage-feasible layout found: J = {rep.J:.4f} (C = {rep.C:.3f}, Q = {rep.Q:.3f}); "
                   f"{ver.statistics['unique_all_feasible_archive']} unique all-stage-feasible layouts in "
                   f"{ver.n_unique if n_distinct is None else n_distinct} evaluated")
    elif ver.diagnosis is not None:
        message = ver.diagnosis["message"]
    else:
        message = "no layout was evaluated"
    if cancelled:
        message = "cancelled; best so far: " + message
    elif spent:
        message = f"time budget of {budget_s:g} s spent; best so far: " + message
    if layout is not None:
        layout["success"] = bool(ver.success)
        layout["message"] = message
    return rep, layout, message


# ---------------------------------------------------------------------- helpers
def _best_feasible(archive: Archive, rows: Optional[np.ndarray] = None) -> float:
    if len(archive) == 0:
        return float("nan")
    rows = np.arange(len(archive)) if rows is None else np.asarray(rows, np.int64)
    f = archive.all_feasible[rows]
    return float(archive.J[rows][f].max()) if f.any() else float("nan")


def layout_dict(rep: LayoutReport, ev: Evaluator, seed: int, init: str, seeds: int, iterations: int,
                statistics: Dict[str, Any], source_phase: str = "") -> Dict[str, Any]:
    """The layout JSON of a planned layout (readable by :func:`layout_io.read_layout`)."""
    def num(x):
        return None if x is None or not np.isfinite(x) else float(x)

    return {
        "product": ev.product.name,
        "weights": rep.weights,
        "weight_triplet": [float(x) for x in rep.weight_triplet],
        "hands": [{"id": h.id, "model": h.model, "position": [round(float(v), 9) for v in h.position]} for h in rep.hands],
        "stages": [{"index": st.index, "name": st.name, "feasible": bool(st.feasible), "quality": float(st.quality),
                    "violation": float(st.violation), "soft_feasibility": float(st.soft_feasibility),
                    "active_hands": list(st.active_hands), "tipping_margin_m": num(st.tipping_margin_m),
                    "failed_checks": list(st.failed_checks)} for st in rep.stages],
        "C": float(rep.C), "Q_rob": float(rep.Q_rob), "Q": float(rep.Q), "J": float(rep.J),
        "all_feasible": bool(rep.all_feasible),
        "seed": int(seed), "init": init, "seeds": int(seeds), "iterations": int(iterations),
        "found_in": str(source_phase),
        "statistics": statistics,
    }
