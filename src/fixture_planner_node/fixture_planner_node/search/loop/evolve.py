"""Method ``evolve``: batched evolution over hand-model combinations, grid polish, archive expansion.

Every phase evaluates layouts in large batches (the vectorised evaluator costs tens of microseconds
per layout in a batch of thousands, milliseconds one at a time), all on G_0:

1. **screen** (``screen_fraction``; on to ``screen_max_fraction`` while fewer than
   ``screen_min_feasible`` layouts are all-stage feasible): structured-random layouts (each hand
   where its model is covered). They rank the hand-model combinations and give each its best
   starting layout.
2. **polish** of the screen's best at once (``polish_fraction`` at most): steepest-ascent climbing
   on the G_0 grid from the ``polish_parents`` best distinct all-stage-feasible layouts (the best of
   each model combination first): every single-hand move within ``polish_radius_m``, every model
   change and every two-hand move within ``polish_pair_radius_m``, one batch per step. Climbing the
   best screened basins first puts the best layout near its optimum within seconds.
3. cycles of **cma** (``cycle_fraction`` each) and **polish** (``polish_fraction`` at most), until
   ``1 - expand_fraction`` of the budget is used: ``instances`` CMA-ES runs (the ``cma`` library)
   advanced together, one per model combination (models fixed per hand, the six hand coordinates
   continuous in the G_0 bounding box, snapped to the nearest G_0 point), kept from one cycle to
   the next. One generation of every run is one evaluation batch. A run that stops improving
   (``stall_generations``), or whose step falls below the G_0 pitch, restarts on the next
   combination of the screening ranking, later on the combination whose best layout is best (with
   a smaller step each revisit). The polish after each cycle climbs whatever basin the runs found
   within a cycle of its discovery.
4. **expand** (the last ``expand_fraction``): the grid neighbourhood of all-stage-feasible layouts
   not yet expanded, about ``batch`` new layouts per evaluator call; in each group of parents the
   ``expand_best`` best (a beam: the climb goes on) and the others at random (breadth: see
   :meth:`Evolution.expand`).
   The neighbours of feasible layouts are feasible far more often than random ones, so the archive
   fills with distinct alternatives, which the operator picks from when one placement is blocked.
   Once every feasible layout is expanded (or none was found), the rest of the budget screens on.

No layout is evaluated twice in a run: every evaluated layout's fitness is remembered (by its
canonical key), so grid-snapped CMA-ES samples that repeat, and polish or expansion moves onto known
layouts, cost no evaluation and no budget.

The fitness of a layout is ``J + 1`` when it is all-stage feasible and ``J`` otherwise: feasible
layouts always rank first, and J (soft feasibility included) still orders the infeasible ones.

The archive keeps every all-stage-feasible layout evaluated (deduplicated) and the screening
sample; infeasible layouts of the later phases are evaluated and counted but not stored (a long
time budget evaluates millions).

Budget: ``evaluations`` physics evaluations (deterministic: the same seed and number give the same
layout), or a wall-clock deadline, whichever comes first; the phases split it by the fractions above.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Tuple

import numpy as np

from ...config.search import EvolveConfig
from ..encoding.archive import Archive
from ..encoding.candidates import CandidateSpace


@dataclass
class EvolveRun:
    """Trace of one ``evolve`` search: evaluations per phase, CMA-ES generations and restarts, polish
    steps, and the best all-stage-feasible J after each batch (``trace``: (evaluations so far,
    seconds, best J))."""

    n_evaluated: Dict[str, int] = field(default_factory=lambda: {"screen": 0, "cma": 0, "polish": 0, "expand": 0})
    generations: int = 0
    restarts: int = 0
    polish_steps: int = 0
    expanded: int = 0          # feasible layouts whose grid neighbourhood the expansion phase enumerated
    cycles: int = 0
    #: evaluations the screen took past screen_fraction because too few layouts were all-stage feasible
    screen_extended: int = 0
    trace: List[Tuple[int, float, float]] = field(default_factory=list)
    stopped: str = ""          # "evaluations", "time", "stop" (should_stop) or "" (ran out of work)
    #: x* is on a local grid optimum: every layout of its neighbourhood was evaluated, none is better
    polished: bool = False


class _Meter:
    """The budget: evaluations and/or a deadline; ``used()`` is the larger fraction spent."""

    def __init__(self, evaluations: Optional[int], deadline: Optional[float], t0: float,
                 should_stop: Callable[[], bool]):
        self.evaluations = evaluations
        self.deadline = deadline
        self.t0 = t0
        self.n = 0
        self.should_stop = should_stop
        self.reason = ""

    def used(self) -> float:
        f = 0.0 if self.evaluations is None else self.n / self.evaluations
        if self.deadline is not None:
            f = max(f, (time.perf_counter() - self.t0) / max(self.deadline - self.t0, 1e-9))
        return f

    def left(self) -> Optional[int]:
        return None if self.evaluations is None else self.evaluations - self.n

    def done(self) -> bool:
        if self.reason:
            return True
        if self.evaluations is not None and self.n >= self.evaluations:
            self.reason = "evaluations"
        elif self.deadline is not None and time.perf_counter() >= self.deadline:
            self.reason = "time"
        elif self.should_stop():
            self.reason = "stop"
        return bool(self.reason)


class Evolution:
    """One ``evolve`` search on an archive (see the module docstring).

    Args:
        ev: the evaluator; space: the candidate space; archive: where the records go.
        cfg: the ``search.evolve`` section; weights: objective weights; rng: the run's Generator.
    """

    #: at most this many evaluated layouts are remembered (about 100 bytes each); past it the memory
    #: is cleared and layouts may be evaluated again (only budgets of many minutes get there)
    SEEN_MAX = 5_000_000

    def __init__(self, ev, space: CandidateSpace, archive: Archive, cfg: EvolveConfig, weights,
                 rng: np.random.Generator):
        from scipy.spatial import cKDTree

        self.ev, self.space, self.archive, self.cfg, self.weights, self.rng = ev, space, archive, cfg, weights, rng
        self.xy = space.points[:, :2]
        self.lo = space.lo[:2]
        self.span = space.span[:2]
        self.tree = cKDTree(self.xy)
        self.out = EvolveRun()
        self.best = float("nan")
        self._nbr: Dict[Tuple[int, float], np.ndarray] = {}
        self.combo_best: Dict[Tuple[int, int, int], Tuple[float, np.ndarray]] = {}
        self.combo_visits: Dict[Tuple[int, int, int], int] = {}
        #: key -> fitness of every layout evaluated in this run (a layout is evaluated once)
        self._seen: Dict[int, float] = {}
        #: the CMA-ES runs, kept from one cycle to the next
        self._active: List[dict] = []
        #: archive rows whose grid neighbourhood the expansion phase has enumerated
        self._expanded = np.zeros(0, bool)

    # ------------------------------------------------------------------ evaluation
    def _lookup(self, keys: np.ndarray) -> np.ndarray:
        """(N,) fitness of layouts already evaluated in this run, NaN for the others."""
        seen = self._seen
        return np.fromiter((seen.get(k, np.nan) for k in keys.tolist()), float, count=len(keys))

    def _evaluate(self, idx: np.ndarray, models: np.ndarray, phase: str, meter: _Meter,
                  keep_all: bool = False) -> np.ndarray:
        """Fitness (N,) of candidates (hand order as given); records all-stage-feasible ones (all
        with ``keep_all``) in the archive, deduplicated. A layout is evaluated once per run: one
        already evaluated (feasible or not), or repeated within the batch, gets its known fitness
        (grid-snapped CMA-ES samples repeat often once a run has converged). Truncated to the
        evaluations left (the rest get -inf)."""
        idx = np.asarray(idx, np.int64).reshape(-1, 3)
        models = np.asarray(models, np.int64).reshape(-1, 3)
        left = meter.left()
        ci, cm = self.space.order(idx, models)
        keys = self.space.keys(ci, cm)
        fit = self._lookup(keys)
        todo = np.flatnonzero(np.isnan(fit))
        if len(todo):
            _, first = np.unique(keys[todo], return_index=True)
            todo = todo[np.sort(first)]          # the first of the duplicates within this batch
        if left is not None:
            todo = todo[:max(left, 0)]
        if len(todo) == 0:
            return np.where(np.isnan(fit), -np.inf, fit)
        res = self.ev.evaluate_batch(self.space.positions(ci[todo]), cm[todo], weights=self.weights)
        meter.n += len(todo)
        self.out.n_evaluated[phase] = self.out.n_evaluated.get(phase, 0) + len(todo)
        feas = res.all_feasible
        new_fit = res.J + feas
        if len(self._seen) + len(todo) > self.SEEN_MAX:
            self._seen.clear()                   # memory bound for very long budgets: re-evaluations resume
        self._seen.update(zip(keys[todo].tolist(), new_fit.tolist()))
        fit[todo] = new_fit
        rest = np.isnan(fit)
        if rest.any():                           # duplicates of this batch's new layouts; truncated ones -inf
            fit[rest] = self._lookup(keys[rest])
            fit[np.isnan(fit)] = -np.inf
        a = self.archive
        sel = np.arange(len(todo)) if keep_all else np.nonzero(feas)[0]
        if len(sel):
            sel = sel[~a.contains(keys[todo[sel]])]
            if len(sel):
                a.add(ci[todo[sel]], cm[todo[sel]], res, phase, self.out.generations, rows=sel)
        if feas.any():
            b = float(res.J[feas].max())
            if not b <= self.best:
                self.best = b
        self.out.trace.append((meter.n, time.perf_counter() - meter.t0, self.best))
        # the best layout of each model combination (its hands in the order given)
        order = np.argsort(-fit, kind="stable")
        for r in order[: min(len(order), 64)]:
            if not np.isfinite(fit[r]):
                break
            c = tuple(int(m) for m in models[r])
            cur = self.combo_best.get(c)
            if cur is None or fit[r] > cur[0]:
                self.combo_best[c] = (float(fit[r]), idx[r].copy())
        return fit

    # ------------------------------------------------------------------ phases
    def screen(self, meter: _Meter, share: float, progress, batches: Optional[int] = None,
               keep_all: bool = True) -> None:
        """Structured-random layouts until ``share`` of the budget is used (``batches`` batches at
        most); ``keep_all=False`` archives only the all-stage-feasible ones."""
        cfg = self.cfg
        k = 0
        while not meter.done() and meter.used() < share and (batches is None or k < batches):
            k += 1
            n = cfg.batch if meter.left() is None else min(cfg.batch, meter.left(),
                                                           max(int(share * meter.evaluations) - meter.n, 1))
            idx, models = self.space.sample(self.rng, n)
            fit = self._evaluate(idx, models, "screen", meter, keep_all=keep_all)
            for r in np.argsort(-fit, kind="stable"):   # every combination's best, not only the top 64
                c = tuple(int(m) for m in models[r])
                cur = self.combo_best.get(c)
                if cur is None or fit[r] > cur[0]:
                    self.combo_best[c] = (float(fit[r]), idx[r].copy())
            progress("screen", meter.used(), self.best)

    def _norm(self, idx: np.ndarray) -> np.ndarray:
        return ((self.xy[idx] - self.lo) / self.span).reshape(-1)

    def _new_es(self, combo, x0: np.ndarray, sigma: float):
        import cma

        # no "bounds" option: its boundary handler costs more than the evaluation; samples are
        # clipped to the box here and penalised by their distance outside it
        opts = {"popsize": self.cfg.popsize, "randn": self._randn, "seed": float("nan"),
                "verbose": -9, "verb_log": 0, "verb_disp": 0, "tolfun": 0.0, "tolflatfitness": 10 ** 9,
                "tolx": 0.25 * float(np.min(self.pitch / self.span))}
        es = cma.CMAEvolutionStrategy(np.clip(x0, 0.0, 1.0), sigma, opts)
        return {"es": es, "combo": combo, "best": -np.inf, "stall": 0}

    def _randn(self, *shape):
        return self.rng.standard_normal(shape)

    def _next_start(self, active) -> Optional[Tuple[Tuple[int, int, int], np.ndarray, float]]:
        """The next combination to run and its start: untried combinations by screening rank, then
        the best combination not running (a smaller step each revisit)."""
        running = {r["combo"] for r in active}
        ranked = sorted(self.combo_best.items(), key=lambda kv: (-kv[1][0], kv[0]))
        for c, (f, idx) in ranked:
            if c not in running and self.combo_visits.get(c, 0) == 0:
                self.combo_visits[c] = 1
                return c, self._norm(idx), self.cfg.sigma0
        for c, (f, idx) in ranked:
            if c not in running:
                v = self.combo_visits.get(c, 0)
                self.combo_visits[c] = v + 1
                return c, self._norm(idx), self.cfg.sigma0 * 0.5 ** min(v, 4)
        return None

    def cma(self, meter: _Meter, share: float, progress) -> None:
        """Parallel CMA-ES runs over model combinations until ``share`` of the budget is used."""
        self.pitch = self.ev.config.surface.grid_pitch_m
        active = self._active
        while len(active) < self.cfg.instances:
            nxt = self._next_start(active)
            if nxt is None:
                break
            active.append(self._new_es(*nxt))
        idle = 0
        while active and not meter.done() and meter.used() < share and idle < 50:
            xs = [r["es"].ask() for r in active]
            X = np.asarray([x for xx in xs for x in xx])
            outside = (np.abs(X - np.clip(X, 0.0, 1.0))).sum(axis=1)
            idx = self.space.snap(self.lo + np.clip(X, 0.0, 1.0).reshape(-1, 3, 2) * self.span)
            models = np.repeat(np.asarray([r["combo"] for r in active], np.int64), [len(x) for x in xs], axis=0)
            n_before = meter.n
            fit = self._evaluate(idx, models, "cma", meter)
            idle = idle + 1 if meter.n == n_before else 0     # every sample already known: converged
            self.out.generations += 1
            k = 0
            for j, r in enumerate(active):
                f = fit[k:k + len(xs[j])]
                pen = outside[k:k + len(xs[j])]
                k += len(xs[j])
                if not np.isfinite(f).all():   # truncated by the evaluation budget: the run ends here
                    r["stall"] = 10 ** 9
                    continue
                r["es"].tell(xs[j], list(pen - f))
                fb = float(f.max())
                if fb > r["best"] + 1e-12:
                    r["best"], r["stall"] = fb, 0
                else:
                    r["stall"] += 1
            for j, r in enumerate(active):
                if r["stall"] >= self.cfg.stall_generations or r["es"].stop():
                    nxt = self._next_start(active)
                    if nxt is not None:
                        active[j] = self._new_es(*nxt)
                        self.out.restarts += 1
            progress("cma", meter.used(), self.best)

    def _neighbours(self, point: int, radius: float) -> np.ndarray:
        key = (int(point), float(radius))
        n = self._nbr.get(key)
        if n is None:
            n = np.asarray(self.tree.query_ball_point(self.xy[point], radius + 1e-9), np.int64)
            n = n[n != point]
            self._nbr[key] = n
        return n

    def _moves(self, idx: np.ndarray, models: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """The grid neighbourhood of one layout: single-hand moves, model changes, two-hand moves."""
        cfg = self.cfg
        out_i, out_m = [], []
        for h in range(3):
            nb = self._neighbours(idx[h], cfg.polish_radius_m)
            i = np.repeat(idx[None], len(nb), axis=0)
            i[:, h] = nb
            out_i.append(i)
            out_m.append(np.repeat(models[None], len(nb), axis=0))
            for m in range(self.space.n_models):
                if m != models[h]:
                    mm = models.copy()
                    mm[h] = m
                    out_i.append(idx[None].copy())
                    out_m.append(mm[None])
        if cfg.polish_pair_radius_m > 0:
            for h1, h2 in ((0, 1), (0, 2), (1, 2)):
                n1 = self._neighbours(idx[h1], cfg.polish_pair_radius_m)
                n2 = self._neighbours(idx[h2], cfg.polish_pair_radius_m)
                if len(n1) and len(n2):
                    a, b = np.meshgrid(n1, n2, indexing="ij")
                    i = np.repeat(idx[None], a.size, axis=0)
                    i[:, h1], i[:, h2] = a.ravel(), b.ravel()
                    out_i.append(i)
                    out_m.append(np.repeat(models[None], a.size, axis=0))
        return np.concatenate(out_i), np.concatenate(out_m)

    def _parents(self) -> np.ndarray:
        """The polish's starting layouts: the best all-stage-feasible layout of each hand-model
        combination (as a set of models), best first, then the next best layouts overall."""
        a = self.archive
        n = self.cfg.polish_parents
        feas = np.flatnonzero(a.all_feasible)
        if len(feas) == 0:
            return feas
        order = feas[np.lexsort((feas, -a.J[feas]))]
        combos = np.sort(a.models[order], axis=1) @ np.array([self.space.n_models ** 2, self.space.n_models, 1])
        _, first = np.unique(combos, return_index=True)
        picked = list(order[np.sort(first)][:n])
        for r in order:
            if len(picked) >= n:
                break
            if r not in picked:
                picked.append(r)
        return np.asarray(picked, np.int64)

    def polish(self, meter: _Meter, progress, share: float = 1.0) -> bool:
        """Steepest-ascent grid climbing from the best distinct feasible layouts until ``share`` of the
        budget is used; returns True when every climb reached a local optimum (False: the budget or
        the share ended it; the next polish goes on from the best layouts reached)."""
        par = self._parents()
        if len(par) == 0:
            return True
        a = self.archive
        cur = [(a.idx[r].copy(), a.models[r].copy(), float(a.J[r]) + 1.0) for r in par]
        alive = list(range(len(cur)))
        while alive and not meter.done() and meter.used() < share:
            cand_i, cand_m, owner = [], [], []
            for c in alive:
                i, m = self._moves(cur[c][0], cur[c][1])
                cand_i.append(i)
                cand_m.append(m)
                owner.append(np.full(len(i), c))
            I, M, O = np.concatenate(cand_i), np.concatenate(cand_m), np.concatenate(owner)
            fit = self._evaluate(I, M, "polish", meter)
            self.out.polish_steps += 1
            still = []
            for c in alive:
                sel = np.nonzero(O == c)[0]
                j = sel[np.argmax(fit[sel])]
                if fit[j] > cur[c][2] + 1e-12:
                    cur[c] = (I[j].copy(), M[j].copy(), float(fit[j]))
                    still.append(c)
            alive = still
            progress("polish", meter.used(), self.best)
        return not alive

    def expand(self, meter: _Meter, progress) -> bool:
        """Archive expansion: the grid neighbourhood (:meth:`_moves`) of all-stage-feasible layouts not
        yet expanded, until the budget is spent. Only layouts not evaluated before go to the
        evaluator, about ``batch`` at a time (random search's batch: the same throughput).

        Parents, in groups of ``batch / 256``: the ``expand_best`` best layouts not yet expanded,
        then the rest of the group drawn at random from the others. The best ones are a beam that
        keeps climbing (a better layout found is expanded next, and the beam's runners-up lead out of
        the polish's local optimum). The random ones give breadth: the neighbourhoods of the best
        layouts overlap and lean on the constraint boundary that bounds the optimum, so few of their
        new neighbours are feasible (a third on the ring, best first throughout), while about two
        thirds of a random feasible layout's are (BENCHMARKS.md, "Default method evolve"). The
        archive fills with distinct alternatives spread over the feasible region, which the operator
        picks from when one placement is blocked. Returns False when no feasible layout is left to
        expand."""
        a = self.archive
        group = max(1, self.cfg.batch // 256)
        n_best = min(self.cfg.expand_best, group)
        while not meter.done():
            if len(self._expanded) < len(a):
                self._expanded = np.concatenate([self._expanded, np.zeros(len(a) - len(self._expanded), bool)])
            cand = np.flatnonzero(a.all_feasible & ~self._expanded[:len(a)])
            if len(cand) == 0:
                return False
            cand = cand[self.rng.permutation(len(cand))]
            I, M = [], []
            n_new = 0
            while n_new < self.cfg.batch and len(cand):
                nb = min(n_best, len(cand))
                if nb:
                    best = np.argpartition(-a.J[cand], nb - 1)[:nb] if nb < len(cand) else np.arange(len(cand))
                    best = best[np.argsort(-a.J[cand[best]], kind="stable")]
                    rest = np.ones(len(cand), bool)
                    rest[best] = False
                    cand = np.concatenate([cand[best], cand[rest]])
                par, cand = cand[:group], cand[group:]
                self._expanded[par] = True
                self.out.expanded += len(par)
                for r in par:
                    i, m = self._moves(a.idx[r], a.models[r])
                    ci, cm = self.space.order(i, m)
                    unseen = np.isnan(self._lookup(self.space.keys(ci, cm)))
                    I.append(ci[unseen])
                    M.append(cm[unseen])
                    n_new += int(unseen.sum())
            if n_new:
                self._evaluate(np.concatenate(I), np.concatenate(M), "expand", meter)
            progress("expand", meter.used(), self.best)
        return True

    def _local_optimum(self) -> bool:
        """Every layout of the neighbourhood of the best all-stage-feasible layout was evaluated in this
        run and none is better."""
        a = self.archive
        feas = np.flatnonzero(a.all_feasible)
        if len(feas) == 0:
            return False
        b = feas[np.argmax(a.J[feas])]
        i, m = self._moves(a.idx[b], a.models[b])
        ci, cm = self.space.order(i, m)
        f = self._lookup(self.space.keys(ci, cm))
        return bool(not np.isnan(f).any() and f.max() <= a.J[b] + 1.0 + 1e-12)

    # ------------------------------------------------------------------ the search
    def run(self, meter: _Meter, progress: Callable[[str, float, float], None]) -> EvolveRun:
        """Screen, polish the screen's best, cycles of CMA-ES and polish, then expand the archive until
        the budget is spent (or nothing is left to do); returns the trace."""
        cfg = self.cfg
        self.screen(meter, cfg.screen_fraction, progress)
        # a product whose random layouts are rarely all-stage feasible (one in two thousand, say):
        # screen on, up to screen_max_fraction, until screen_min_feasible are; the polish and the
        # CMA-ES runs start from the screen's best, and a start in a feasible basin is worth more
        # than the cycles it costs
        n0 = meter.n
        while (int(self.archive.all_feasible.sum()) < cfg.screen_min_feasible and not meter.done()
               and meter.used() < cfg.screen_max_fraction):
            self.screen(meter, cfg.screen_max_fraction, progress, batches=1)
        self.out.screen_extended = meter.n - n0
        expand_at = 1.0 - cfg.expand_fraction
        # the screen's best layouts climbed at once (polish_fraction of the budget at most): the best
        # basins are on or near their local optimum early
        self.polish(meter, progress, min(meter.used() + cfg.polish_fraction, expand_at))
        stale = 0
        while not meter.done() and meter.used() < expand_at:
            self.out.cycles += 1
            before = meter.n
            self.cma(meter, min(meter.used() + cfg.cycle_fraction, expand_at), progress)
            # polish after every cycle (polish_fraction at most): a new best basin is climbed within a
            # cycle of being found; a parent already on its optimum costs no evaluation (its moves are
            # all known)
            self.polish(meter, progress, min(meter.used() + cfg.polish_fraction, expand_at))
            stale = stale + 1 if meter.n == before else 0
            if stale >= 3:              # nothing new evaluated (every candidate known): go on to the expansion
                break
        while not meter.done():
            if not self.expand(meter, progress):
                # every feasible layout expanded, or none found: new random layouts (the feasible
                # ones archived, and expanded in turn) until the budget is spent, or until a batch
                # brings nothing new (a small domain evaluated whole)
                before = meter.n
                self.screen(meter, 1.0, progress, batches=1, keep_all=False)
                if meter.n == before:
                    break
        self.out.polished = self._local_optimum()
        self.out.stopped = meter.reason
        return self.out
