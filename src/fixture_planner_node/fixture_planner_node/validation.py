"""What the planner node is asked, checked before anything runs. Plain Python, no rclpy.

Why: a PlanLayout goal with a negative seed used to crash the plan inside numpy, a typo in
``weights`` or a product that does not exist was only noticed after the node had accepted the
goal and started a plan, and a node started with a product or a ``layout_file`` that does not
exist came up "ready" and served nothing. Every field is checked here, first; the errors carry
the field and its value so the node can answer with one line:

* goals: ``invalid goal: FIELD = VALUE: REASON`` (:class:`GoalError`);
* GetLayout requests: ``invalid request: FIELD = VALUE: REASON`` (:class:`RequestError`);
* start-up: ``parameter NAME = VALUE: REASON`` or ``FILE: FIELD: REASON (got VALUE)``
  (:class:`~fixture_planner_node.errors.ConfigError`, ``ProductError``, ``LayoutError``).

A ROS 2 goal response carries no reason, so the node accepts a goal and aborts it at once with
the reason in ``result.message``; nothing is planned.

Rules of the PlanLayout goal (0 / "" = the node's parameter):

* ``product``: a built-in name or an existing product folder/file that loads (mesh, YAML);
  at most :data:`MAX_TEXT` characters, no control characters;
* ``seed``: an integer in [0, 2**63 - 1] (numpy's generator refuses negative seeds);
* ``seeds``: BO seeds in [1, :data:`MAX_SEEDS`]; ``iterations``: BO iterations in
  [0, :data:`MAX_ITERATIONS`] (a goal's 0 means the parameter);
* ``init``: ``ddpm`` or ``random``; ``weights``: a preset of the configuration (J1..J10).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, Optional, Sequence

from .errors import ConfigError, FixturePlannerError, LayoutError

__all__ = ["GoalError", "RequestError", "INITS", "METHODS", "MAX_TIME_BUDGET_S", "MAX_SEEDS", "MAX_ITERATIONS", "MAX_SEED", "MAX_TEXT",
           "check_text", "check_plan_budget", "validate_plan_goal", "validate_get_layout",
           "check_parameters", "check_layout_fits"]

INITS = ("ddpm", "random")
#: planning methods a goal or parameter may name ("default": the configuration's search.method)
METHODS = ("default", "evolve", "paper")
#: a goal's time budget [s]: an hour at most, so a goal stays finite
MAX_TIME_BUDGET_S = 3600.0
#: BO seeds (paper: 500); more than this only fills memory (the GP grows with the seeds)
MAX_SEEDS = 100_000
#: BO iterations (paper: 1000); one exact GP append per iteration, so a bound keeps a goal finite
MAX_ITERATIONS = 100_000
MAX_SEED = 2 ** 63 - 1
#: longest product name or path accepted [characters]
MAX_TEXT = 4096


class GoalError(FixturePlannerError, ValueError):
    """A PlanLayout goal field is invalid: ``invalid goal: FIELD = VALUE: REASON``."""

    kind = "goal"

    def __init__(self, field: str, value: Any, reason: str):
        self.field, self.value, self.reason = field, value, reason
        shown = repr(value)
        if len(shown) > 80:
            shown = shown[:77] + "..."
        super().__init__(f"invalid {self.kind}: {field} = {shown}: {reason}")


class RequestError(GoalError):
    """A service request field is invalid: ``invalid request: FIELD = VALUE: REASON``."""

    kind = "request"


def check_text(field: str, value: Any, error=GoalError, allow_empty: bool = True) -> str:
    """A name or path: a string, at most :data:`MAX_TEXT` characters, no control characters."""
    if not isinstance(value, str):
        raise error(field, value, "must be a string")
    if not value and not allow_empty:
        raise error(field, value, "must not be empty")
    if len(value) > MAX_TEXT:
        raise error(field, value, f"must be at most {MAX_TEXT} characters (got {len(value)})")
    if any(ord(c) < 32 or ord(c) == 127 for c in value):
        raise error(field, value, "must not contain control characters")
    return value


def _int(field: str, value: Any, lo: int, hi: int, error=GoalError, what: str = "an integer") -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise error(field, value, f"must be {what} in [{lo}, {hi}]")
    if isinstance(value, float) and (not math.isfinite(value) or value != int(value)):
        raise error(field, value, f"must be {what} in [{lo}, {hi}]")
    if not lo <= int(value) <= hi:
        raise error(field, value, f"must be {what} in [{lo}, {hi}]")
    return int(value)


def check_plan_budget(seed: Any, seeds: Any, iterations: Any, error=GoalError, prefix: str = "") -> tuple:
    """(seed, seeds, iterations) as ints, each within its range."""
    return (_int(prefix + "seed", seed, 0, MAX_SEED, error),
            _int(prefix + "seeds", seeds, 1, MAX_SEEDS, error, "a number of BO seeds"),
            _int(prefix + "iterations", iterations, 0, MAX_ITERATIONS, error, "a number of BO iterations"))


def _check_weights(field: str, value: str, presets: Sequence[str], error=GoalError) -> str:
    key = value.strip().upper()
    if key not in [p.upper() for p in presets]:
        raise error(field, value, f"must be one of the objective presets {', '.join(presets)}")
    return key


def validate_plan_goal(goal: Dict[str, Any], defaults: Dict[str, Any], presets: Sequence[str],
                       load_product=None) -> Dict[str, Any]:
    """The effective plan arguments of a PlanLayout goal, or :class:`GoalError` for the first bad field.

    Args:
        goal: the goal's fields (``product``, ``seed``, ``seeds``, ``iterations``, ``init``, ``weights``,
            ``time_budget_s``, ``method``).
        defaults: the node's parameters of the same names (used for 0 / "").
        presets: the configuration's objective preset names.
        load_product: ``load_product(name_or_path)`` loading (and caching) the product; any
            :class:`FixturePlannerError` it raises becomes the ``product`` field's reason.
    """
    product = check_text("product", goal.get("product", ""))
    if len(product) != len(product.strip()):
        raise GoalError("product", product, "must not start or end with white space")
    product = product or defaults["product"]
    for field in ("seeds", "iterations"):
        value = goal.get(field, 0)
        if isinstance(value, float) and not math.isfinite(value):
            raise GoalError(field, value, "must be a finite integer")
    seed, seeds, iterations = check_plan_budget(goal.get("seed", 0), goal.get("seeds", 0) or defaults["seeds"],
                                                goal.get("iterations", 0) or defaults["iterations"])
    init = check_text("init", goal.get("init", "")) or defaults["init"]
    if init not in INITS:
        raise GoalError("init", init, f"must be one of {', '.join(INITS)} (or empty: the node's init)")
    weights = check_text("weights", goal.get("weights", "")) or defaults["weights"]
    weights = _check_weights("weights", weights, presets)
    budget = goal.get("time_budget_s", 0.0) or defaults.get("time_budget_s", 0.0)
    if isinstance(budget, bool) or not isinstance(budget, (int, float)) or not math.isfinite(budget) \
            or not 0.0 <= budget <= MAX_TIME_BUDGET_S:
        raise GoalError("time_budget_s", budget, f"must be a number of seconds in [0, {MAX_TIME_BUDGET_S:g}] (0: none)")
    method = check_text("method", goal.get("method", "")) or defaults.get("method", "default")
    if method not in METHODS:
        raise GoalError("method", method, f"must be one of {', '.join(METHODS)} (or empty: the node's method)")
    if load_product is not None:
        try:
            load_product(product)
        except FixturePlannerError as exc:
            raise GoalError("product", product, " ".join(str(exc).split())) from None
    return dict(product=product, seed=seed, seeds=seeds, iterations=iterations, init=init, weights=weights,
                time_budget_s=float(budget), method=method)


def validate_get_layout(product: Any) -> str:
    """The GetLayout request's ``product``: "" (the current one) or a product name/path."""
    return check_text("product", product, RequestError)


def check_parameters(values: Dict[str, Any], presets: Optional[Sequence[str]] = None) -> None:
    """The planner node's numeric and choice parameters; raises ConfigError
    ``parameter NAME = VALUE: REASON`` for the first bad one (only the names present are checked)."""

    def bad(name, reason):
        raise ConfigError(f"parameter {name} = {values[name]!r}: {reason}")

    for name, lo, hi in (("seed", 0, MAX_SEED), ("seeds", 1, MAX_SEEDS), ("iterations", 0, MAX_ITERATIONS)):
        if name in values:
            v = values[name]
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                bad(name, f"must be an integer in [{lo}, {hi}]")
    if "init" in values and values["init"] not in INITS:
        bad("init", f"must be one of {', '.join(INITS)}")
    if "weights" in values and presets is not None:
        if not isinstance(values["weights"], str) or values["weights"].strip().upper() not in [p.upper() for p in presets]:
            bad("weights", f"must be one of the objective presets {', '.join(presets)}")
    if "feedback_period_s" in values:
        v = values["feedback_period_s"]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not 0 <= v <= 60:
            bad("feedback_period_s", "must be a finite number in [0, 60] s")
    for name in ("product", "frame_id", "output_dir"):
        if name in values:
            v = values[name]
            if not isinstance(v, str) or not v or len(v) > MAX_TEXT or any(ord(c) < 32 for c in v):
                bad(name, "must be a non-empty name or path without control characters")


def check_layout_fits(layout, evaluator) -> None:
    """A layout file (already parsed and validated by :mod:`layout_io`) fits the node's product:
    its ``product`` key (if any) names it, every model is in its model table, and every hand lies
    on the product (a stage-0 candidate point within ``d_map``). Raises LayoutError naming the
    file, the field and the value."""
    src = layout.source
    name = layout.extra.get("product")
    product = evaluator.product
    if name is not None and str(name) != product.name and Path(str(name)).name != product.name \
            and not product.refers_to(str(name)):          # the product's folder or file names it too
        raise LayoutError(f"{src}: product: the layout is for {name!r}, the node's product is {product.name!r}")
    models = layout.model_indices(evaluator.models.names)
    report = evaluator.evaluate_layout(layout.positions, models, hand_ids=layout.ids)
    for i, hand in enumerate(report.stages[0].hands):
        if not hand.mapped:
            raise LayoutError(f"{src}: hands.{i}.position: hand {layout.ids[i]} is not on the product "
                              f"{product.name!r} at stage 0 (nearest candidate point "
                              f"{hand.nearest_candidate_m * 1000:.1f} mm away; got "
                              f"{[round(float(v), 6) for v in layout.positions[i]]})")
