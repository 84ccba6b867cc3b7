"""One plan of a batch: what a Ray task receives (:class:`Job`) and does (:func:`run_job`).

:func:`run_job` is a plain function (no Ray). It loads the product, applies the scenario, builds
the evaluator with :func:`fixture_planner_node.resolve.load_evaluator` and calls
:func:`fixture_planner_node.search.loop.planner.plan`. It never raises: a bad product file, a
configuration error, an infeasible product or a bug in the planner all come back as a
:class:`JobResult` with a ``status`` and a ``reason``, so one entry cannot end the batch.
"""
from __future__ import annotations

import inspect
import os
import socket
import time
import traceback
from dataclasses import dataclass, field
from typing import Any, Dict, Optional

from ..errors import FixturePlannerError
from .scenarios import Scenario

#: statuses of a row of the summary table
FEASIBLE, INFEASIBLE, FAILED = "feasible", "infeasible", "failed"


@dataclass(frozen=True)
class Job:
    """Everything one plan needs, in plain values (it travels to a Ray worker by pickle).

    ``product`` is a built-in name or an absolute path. ``config`` is a configuration file or None
    (the packaged one). ``search`` holds nested overrides of the ``search:`` section.
    ``time_budget_s`` is the planner's wall-time budget (None: none). ``where`` is how errors
    name the catalogue entry (``catalogue.yaml: entries.2``).
    """

    index: int
    entry: str
    product: str
    scenario: Scenario
    seed: int
    where: str
    config: Optional[str] = None
    search: Dict[str, Any] = field(default_factory=dict)
    init: Optional[str] = None
    seeds: Optional[int] = None
    iterations: Optional[int] = None
    weights: Optional[str] = None
    method: Optional[str] = None
    time_budget_s: Optional[float] = None

    @property
    def label(self) -> str:
        """``entry/scenario/seed``: unique within a catalogue (the layout file's stem)."""
        return f"{self.entry}__{self.scenario.name}__seed{self.seed}"


@dataclass
class JobResult:
    """The outcome of one job. ``layout`` is the layout JSON dict that ``fixture-planner plan``
    writes, with the scenario added; None unless ``status`` is feasible."""

    index: int
    status: str
    reason: str = ""
    J: Optional[float] = None
    time_s: float = 0.0
    #: CPU time of the task's process over the plan (all its threads) [s]: time_s / cpu_s shows contention
    cpu_s: float = 0.0
    layout: Optional[Dict[str, Any]] = None
    host: str = ""
    details: Dict[str, Any] = field(default_factory=dict)


def plan_keywords() -> frozenset:
    """The keyword arguments of :func:`~fixture_planner_node.search.loop.planner.plan` in this
    version (``time_budget_s`` and ``method`` are newer than this module)."""
    from ..search.loop.planner import plan

    return frozenset(inspect.signature(plan).parameters)


def _plan_kwargs(job: Job, keywords: frozenset) -> Dict[str, Any]:
    kw: Dict[str, Any] = dict(seed=job.seed, init=job.init, seeds=job.seeds, iterations=job.iterations,
                              weights=job.weights)
    if job.method is not None:  # the catalogue checked that plan() takes it
        kw["method"] = job.method
    if job.time_budget_s is not None:
        if "time_budget_s" in keywords:
            kw["time_budget_s"] = float(job.time_budget_s)
        else:  # an older plan(): stop it between steps at the deadline; it returns the best so far
            deadline = time.monotonic() + float(job.time_budget_s)
            kw["should_stop"] = lambda: time.monotonic() >= deadline
    return kw


def run_job(job: Job) -> JobResult:
    """Plan ``job``; never raises (see the module docstring)."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = JobResult(job.index, FAILED, host=socket.gethostname())
    try:
        from ..products import load_product
        from ..resolve import load_evaluator
        from ..search.loop.planner import plan
        from .scenarios import apply_scenario

        prod = apply_scenario(load_product(job.product), job.scenario, f"{job.where}: scenario {job.scenario.name!r}")
        ev = load_evaluator(prod, job.config, {"search": job.search} if job.search else None)
        res = plan(ev, **_plan_kwargs(job, plan_keywords()))
    except FixturePlannerError as exc:
        out.reason = str(exc).replace("\n", "; ")
    except Exception as exc:  # noqa: BLE001 - a planner bug in one entry must not end the batch
        last = traceback.extract_tb(exc.__traceback__)[-1]
        out.reason = f"{type(exc).__name__}: {exc} (at {os.path.basename(last.filename)}:{last.lineno})"
    else:
        out.J = float(res.layout["J"]) if res.layout else None
        # plan(time_budget_s=) marks a budget stop with budget_spent; the should_stop fallback
        # of an older plan() with cancelled
        stopped = bool(getattr(res, "budget_spent", False)) or res.cancelled
        out.details = {"timings_s": dict(res.timings_s), "n_evaluations": dict(res.n_evaluations),
                       "cancelled": bool(res.cancelled), "stopped_at_budget": stopped}
        if res.success:
            out.status = FEASIBLE
            out.reason = "stopped at the time budget" if stopped else ""
            out.layout = dict(res.layout)
            out.layout["scenario"] = job.scenario.to_dict()
        else:
            out.status = INFEASIBLE
            out.reason = res.message
    out.time_s = time.perf_counter() - t0
    out.cpu_s = time.process_time() - c0
    return out
