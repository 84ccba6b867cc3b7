"""The ROS 2 node class ``planner`` (:class:`PlannerNode`); the entry point is :mod:`.planner_node`.

This module imports rclpy and the messages at module level, so the console script
(:func:`fixture_planner_node.entry_points.planner`) imports it only after the stop handlers are in
place (see :mod:`cell_common.node_main`). Wiring only (the planning is :func:`fixture_planner_node.search.plan`):

* action ``planner/plan`` (fixture_msgs/action/PlanLayout): goal product / seed / seeds /
  iterations / init / weights / time_budget_s / method (0 or empty = the node's parameter); feedback
  phase (method paper: "ddpm", "init", "bo"; method evolve: "screen", "cma", "polish", "expand"; then
  "verify"), iteration, total, best all-stage-feasible J so far (0 when none); result success,
  layout, message. With a time budget the result is the best layout found within it (anytime). One goal at a time (others are rejected while one runs); cancelling returns the
  best layout so far (success = it is all-stage feasible). The plan runs in the execute callback of
  a reentrant callback group on a multi-threaded executor, so services stay responsive.
* topic ``fixture/layout`` (FixtureLayout, reliable + transient-local, depth 1): published after each
  successful, completed plan (and at start from ``layout_file``); late subscribers receive it.
* service ``planner/get_layout`` (fixture_msgs/srv/GetLayout): the latest layout.
* action ``planner/repair`` (fixture_msgs/action/RepairLayout): :mod:`.repair_ros`.
* the layout JSON is written to ``<output_dir>/<product>_layout.json``.

Parameters: ``product`` (screwdriver), ``seed`` (0), ``seeds`` (500), ``iterations`` (1000),
``init`` (ddpm), ``weights`` (J4), ``method`` (default: the configuration's search.method),
``time_budget_s`` (0 = none), ``output_dir`` (out), ``plan_on_start`` (false),
``layout_file`` ("" = none), ``config_file`` ("" = packaged config/planner.yaml), ``frame_id``
(object), ``feedback_period_s`` (0.1).

Start-up validation (ConfigError, exit code 2, one line): every parameter in range, the
configuration file loads, the product loads (built-in name or folder: YAML, meshes), the
``layout_file`` parses, names only the product's models and lies on the product. Goals and
GetLayout requests are checked field by field first (:mod:`.validation`); an invalid goal is
accepted and aborted at once with ``invalid goal: FIELD = VALUE: REASON`` in ``result.message``.
A stop request (SIGINT/SIGTERM, :func:`cell_common.stop_signals.stop_requested`) ends a running plan at its
next step, so the process never waits for a plan to finish.
"""
from __future__ import annotations

import json
import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, Optional

from cell_common.params import declare_parameters, one_line, param
from cell_common.stop_signals import stop_requested
from cell_description import topics
from cell_description.qos import LATCHED, reliable
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from fixture_msgs.action import PlanLayout
from fixture_msgs.msg import FixtureLayout
from fixture_msgs.srv import GetLayout

from .conversions import layout_to_msg
from .errors import ConfigError, FixturePlannerError
from .validation import (INITS, MAX_ITERATIONS, MAX_SEED, MAX_SEEDS, MAX_TEXT, MAX_TIME_BUDGET_S, METHODS, GoalError,
                         check_layout_fits, check_parameters, validate_get_layout, validate_plan_goal)


def _name_or_path(value: str):
    if not value or len(value) > MAX_TEXT or any(ord(c) < 32 for c in value):
        return "must be a non-empty name or path without control characters"
    return None


@dataclass(frozen=True)
class PlannerParams:
    """The planner node's parameters; ``weights`` is checked against the configuration's
    objective presets once the configuration is loaded."""

    product: str = param("screwdriver", "the product: a built-in name or a product folder",
                         check=_name_or_path, read_only=False)
    seed: int = param(0, "random seed of a plan", ge=0, le=MAX_SEED, read_only=False)
    seeds: int = param(500, "BO seeds", ge=1, le=MAX_SEEDS, read_only=False)
    iterations: int = param(1000, "BO iterations", ge=0, le=MAX_ITERATIONS, read_only=False)
    init: str = param("ddpm", "initial candidates of method paper", choices=INITS, read_only=False)
    method: str = param("default", "planning method (default: the configuration's search.method)", choices=METHODS,
                        read_only=False)
    time_budget_s: float = param(0.0, "wall-clock budget of a plan (anytime: the best layout so far at the budget); "
                                      "0: none", unit="s", ge=0.0, le=MAX_TIME_BUDGET_S, read_only=False)
    weights: str = param("J4", "objective preset of the configuration (J1..J10)", read_only=False)
    output_dir: str = param("out", "where <product>_layout.json is written", check=_name_or_path,
                            read_only=False)
    plan_on_start: bool = param(False, "plan once at start with these parameters", read_only=False)
    layout_file: str = param("", "layout JSON published at start; empty: none", read_only=False)
    config_file: str = param("", "planner configuration YAML; empty: the package's config/planner.yaml",
                             read_only=False)
    frame_id: str = param("object", "header.frame_id of the published layout", check=_name_or_path,
                          read_only=False)
    feedback_period_s: float = param(0.1, "PlanLayout feedback period", unit="s", ge=0.0, le=60.0,
                                     read_only=False)


class PlannerNode(Node):
    """Plans shared fixture layouts on request and latches the latest one on ``fixture/layout``."""

    def __init__(self, **kwargs):
        super().__init__("planner", **kwargs)
        declare_parameters(self, PlannerParams)
        self._evaluators = self._make_evaluators()
        self._presets = tuple(self._evaluators.config.objective.presets)
        check_parameters({"weights": self.get_parameter("weights").value}, self._presets)
        self._evaluator = self._load_product(self.get_parameter("product").value)
        # method evolve's CMA-ES library (with scipy.stats, 1.5 s of CPU) imported now, not inside the
        # first goal's time budget
        import cma  # noqa: F401
        self.add_on_set_parameters_callback(self._validate)
        self._stop = threading.Event()          # set on destroy: a running plan ends at its next step

        self._lock = threading.Lock()
        self._busy = False
        self._latest: Optional[Dict[str, Any]] = None
        group = ReentrantCallbackGroup()
        self.pub = self.create_publisher(FixtureLayout, topics.FIXTURE_LAYOUT, LATCHED)
        self.srv = self.create_service(GetLayout, topics.PLANNER_GET_LAYOUT, self._on_get_layout, callback_group=group)
        self.action = ActionServer(self, PlanLayout, topics.PLANNER_PLAN, execute_callback=self._execute,
                                   goal_callback=self._on_goal, cancel_callback=self._on_cancel, callback_group=group)
        from .repair_ros import RepairActionServer  # planner/repair (issue #17): its own module

        self.repair = RepairActionServer(self, self._evaluators, self._param, self._stopping, group)
        # a repair the cell applied (the sequencer's auto_repair): the layout in force from then on
        self.create_subscription(FixtureLayout, topics.PLANNER_ADOPT_LAYOUT, self._on_adopt, reliable(10),
                                 callback_group=group)
        p = {n: self.get_parameter(n).value for n in ("product", "seed", "seeds", "iterations", "init", "weights",
                                                        "method", "time_budget_s", "output_dir", "plan_on_start", "layout_file", "config_file")}
        self.get_logger().info("planner parameters: " + ", ".join(f"{k}={v!r}" for k, v in p.items()))
        if p["layout_file"]:
            self._publish_file(p["layout_file"])
        self._start_timer = None
        if p["plan_on_start"]:
            self._start_timer = self.create_timer(0.1, self._plan_on_start, callback_group=group)
        self.get_logger().info("planner ready: action planner/plan, service planner/get_layout, topic fixture/layout")

    # ------------------------------------------------------------------ parameters
    def _make_evaluators(self):
        """The node's evaluators under the configuration file (``config_file`` or the packaged one),
        read and validated once, at start-up: an explicit cache owned by this node."""
        from .resolve import EvaluatorCache

        path = self._param("config_file")
        try:
            return EvaluatorCache(path or None)
        except FixturePlannerError as exc:
            raise ConfigError(f"parameter config_file = {path!r}: {one_line(exc)}") from None

    def _load_product(self, product: str):
        """The product's evaluator (YAML, meshes, surface model), kept in the node's cache for the
        plans; a product that does not exist or is broken is a bad configuration, not a plan that
        fails later."""
        try:
            return self._evaluators.get(product)
        except FixturePlannerError as exc:
            raise ConfigError(f"parameter product = {product!r}: {one_line(exc)}") from None

    def _validate(self, params) -> SetParametersResult:
        try:
            values = {p.name: p.value for p in params if p.name == "weights"}
            check_parameters(values, self._presets)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _param(self, name: str):
        return self.get_parameter(name).value

    # ------------------------------------------------------------------ layout I/O
    def _publish(self, layout: Dict[str, Any]) -> None:
        self._latest = layout
        self.pub.publish(layout_to_msg(layout, self._param("frame_id"), self.get_clock().now().to_msg()))

    def _on_adopt(self, msg: FixtureLayout) -> None:
        """Publish a layout the cell adopted (``planner/adopt_layout``: a repair being applied) on
        ``fixture/layout``. One that does not fit the node's product is logged with its reason and
        dropped, and the layout in force stays: another product's, not three hands with ids 1..3,
        a position that is not finite or not on the product (its stage-0 candidate grid), a model
        the product's table does not have (the checks of a ``layout_file``)."""
        from .conversions import msg_to_layout
        from .layout_io import layout_from_dict
        from .validation import check_layout_fits

        try:
            data = msg_to_layout(msg)
            data["product"] = data.get("product") or self._evaluator.product.name
            lay = layout_from_dict(data, topics.PLANNER_ADOPT_LAYOUT)
            check_layout_fits(lay, self._evaluator)
            data["hands"] = lay.to_dict()["hands"]
        except (FixturePlannerError, ValueError, KeyError) as exc:
            self.get_logger().error(f"{topics.PLANNER_ADOPT_LAYOUT}: layout dropped, the layout in force kept: "
                                    f"{one_line(exc)}")
            return
        data["product"] = self._evaluator.product.name
        data["adopted"] = True
        self._publish(data)
        self.get_logger().info(f"published the adopted layout: " + ", ".join(
            f"hand {h['id']} {h['model']} at {[round(1000 * v, 1) for v in h['position']]} mm" for h in data["hands"]))

    def _publish_file(self, path: str) -> None:
        """Publish ``layout_file`` at start; a file that does not parse or does not fit the product
        ends the node (ConfigError): a cell started on it would otherwise apply nothing, or another
        product's layout."""
        from .layout_io import read_layout

        try:
            lay = read_layout(path)  # validates hands; keeps the planner's extra keys
            check_layout_fits(lay, self._evaluator)
            data = json.loads(Path(path).read_text())
            data["hands"] = lay.to_dict()["hands"]
        except (FixturePlannerError, OSError, ValueError) as exc:
            raise ConfigError(f"parameter layout_file = {path!r}: {one_line(exc)}") from None
        data.setdefault("product", self._evaluator.product.name)
        self._publish(data)
        self.get_logger().info(f"published layout from {path} (product {data.get('product', '?')})")

    def _write(self, layout: Dict[str, Any]) -> Optional[Path]:
        out_dir = Path(self._param("output_dir"))
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
            path = out_dir / f"{Path(str(layout.get('product', 'layout'))).name}_layout.json"
            path.write_text(json.dumps(layout, indent=2) + "\n")
            return path
        except OSError as exc:
            self.get_logger().error(f"output_dir {out_dir}: cannot write the layout JSON ({exc})")
            return None

    # ------------------------------------------------------------------ planning
    def _stopping(self) -> bool:
        """The node is being destroyed or the process was asked to stop."""
        return self._stop.is_set() or stop_requested()

    def _run_plan(self, product: str, seed: int, seeds: int, iterations: int, init: str, weights: str,
                  method: str = "default", time_budget_s: float = 0.0, feedback=None, should_stop=None):
        from .search import plan

        def stop() -> bool:
            return self._stopping() or (should_stop is not None and should_stop())

        return plan(self._evaluators.get(product), seed=seed, method=None if method == "default" else method,
                    init=init, seeds=seeds, iterations=iterations, time_budget_s=time_budget_s or None,
                    weights=weights, progress=feedback, should_stop=stop)

    def _goal_defaults(self) -> Dict[str, Any]:
        return {n: self._param(n) for n in ("product", "seeds", "iterations", "init", "weights", "method",
                                            "time_budget_s")}

    def _check_product(self, product: str) -> None:
        self._evaluators.get(product)

    def _finish(self, res) -> Optional[Path]:
        """Publish and write a completed successful plan."""
        if res.success and not res.cancelled and res.layout is not None:
            self._publish(res.layout)
            return self._write(res.layout)
        return None

    def _plan_on_start(self) -> None:
        self._start_timer.cancel()
        with self._lock:
            if self._busy:
                return
            self._busy = True
        try:
            p = {n: self._param(n) for n in ("product", "seed", "seeds", "iterations", "init", "weights", "method",
                                             "time_budget_s")}
            self.get_logger().info(f"planning on start: {p}")
            res = self._run_plan(**p)
            if self._stopping():
                return
            path = self._finish(res)
            self.get_logger().info(f"plan on start: {res.message}" + (f"; wrote {path}" if path else ""))
        except FixturePlannerError as exc:
            self.get_logger().error(f"plan on start failed: {exc}")
        finally:
            with self._lock:
                self._busy = False

    def _on_goal(self, goal) -> GoalResponse:
        with self._lock:
            if self._busy:
                self.get_logger().warn("planner/plan: a plan is already running; goal rejected")
                return GoalResponse.REJECT
            self._busy = True
        return GoalResponse.ACCEPT

    def _on_cancel(self, goal_handle) -> CancelResponse:
        self.get_logger().info("planner/plan: cancel requested; returning the best layout so far")
        return CancelResponse.ACCEPT

    def _execute(self, goal_handle):
        g = goal_handle.request
        result = PlanLayout.Result()
        try:
            try:
                args = validate_plan_goal(
                    dict(product=g.product, seed=g.seed, seeds=g.seeds, iterations=g.iterations, init=g.init,
                         weights=g.weights, time_budget_s=g.time_budget_s, method=g.method), self._goal_defaults(),
                    self._presets, self._check_product)
            except GoalError as exc:
                result.success, result.message = False, str(exc)
                self.get_logger().warn(f"planner/plan: {exc}; nothing planned")
                goal_handle.abort()
                return result
            self.get_logger().info(f"planner/plan: {args}")
            period = float(self._param("feedback_period_s"))
            state = {"t": 0.0, "phase": None}

            def feedback(phase, i, total, best):
                now = time.monotonic()
                if phase == state["phase"] and i < total and now - state["t"] < period:
                    return
                state["t"], state["phase"] = now, phase
                goal_handle.publish_feedback(PlanLayout.Feedback(
                    phase=phase, iteration=int(i), total=int(total),
                    best_objective=float(best) if math.isfinite(best) else 0.0))

            res = self._run_plan(**args, feedback=feedback, should_stop=lambda: goal_handle.is_cancel_requested)
            if self._stopping():
                return result                   # the node is going down: publish nothing
            result.success = bool(res.success)
            result.message = res.message
            if res.layout is not None:
                result.layout = layout_to_msg(res.layout, self._param("frame_id"), self.get_clock().now().to_msg())
            if res.budget_spent:
                self.get_logger().info(f"planner/plan: time budget {args['time_budget_s']:g} s spent")
            if res.cancelled and goal_handle.is_cancel_requested:
                goal_handle.canceled()
            else:
                path = self._finish(res)
                if path:
                    result.message += f"; wrote {path}"
                goal_handle.succeed() if res.success else goal_handle.abort()
            self.get_logger().info(f"planner/plan: {result.message}")
        except FixturePlannerError as exc:
            result.success = False
            result.message = f"fixture-planner: error: {exc}"
            self.get_logger().error(result.message)
            goal_handle.abort()
        finally:
            with self._lock:
                self._busy = False
        return result

    def _on_get_layout(self, request, response):
        lay = self._latest
        try:
            validate_get_layout(request.product)
        except GoalError as exc:
            response.available, response.message = False, str(exc)
            self.get_logger().warn(f"planner/get_layout: {exc}")
            return response
        if lay is None:
            response.available = False
            response.message = "no layout has been planned yet"
        elif request.product and not self._layout_is_for(lay, request.product):
            response.available = False
            response.message = f"the latest layout is for {lay.get('product')!r}, not {request.product!r}"
        else:
            response.available = True
            response.layout = layout_to_msg(lay, self._param("frame_id"), self.get_clock().now().to_msg())
            response.message = "latest planned layout"
        return response


    def _layout_is_for(self, layout: Dict[str, Any], ref: str) -> bool:
        """Whether ``ref`` (a GetLayout request's product) names the layout's product: the same
        text, the product's name, or a folder or file resolving to the same product file."""
        held = str(layout.get("product", ""))
        if ref == held:
            return True
        try:
            return bool(held) and self._evaluators.get(held).product.refers_to(ref)
        except Exception:  # noqa: BLE001 - a product that no longer loads names nothing
            return False

    def destroy_node(self):
        self._stop.set()
        return super().destroy_node()
