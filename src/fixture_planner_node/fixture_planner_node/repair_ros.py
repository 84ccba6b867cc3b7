"""The planner node's ``planner/repair`` action (fixture_msgs/action/RepairLayout): wiring only;
the repair is :func:`fixture_planner_node.repair.repair_layout`.

Goal: ``product`` (empty = the node's), ``layout_json`` (the current layout JSON), ``from_stage``,
``measured_json`` (the ``M.json`` text). Result: ``success`` (the returned layout is feasible at
every stage from ``from_stage`` on), ``layout_json`` (the repaired or unchanged layout JSON, with
``moved_hands``, ``changed_models``, ``retracted_hands``, ``reason``, ``cost``), ``layout`` (the same
as a message), ``moved_hands``, ``reason``. Feedback: ``phase`` (``check``, ``height``, ``move1``,
``move2``, ``model``), ``progress`` (fraction of the candidate budget), ``candidates``.

A bad goal (malformed JSON, a layout for another product, a stage already done, an implausible
measured mass, a weak hand the layout does not have) is accepted and aborted at once with
``invalid goal: ...`` in ``reason``. One repair at a time (a second goal is rejected while one
runs); cancelling ends the search at its next batch and returns nothing repaired. The node does
not publish a repaired layout on ``fixture/layout``: applying it is the cell's decision (the
sequencer's ``auto_repair``).
"""
from __future__ import annotations

import json
import threading
import time
from typing import Callable

from cell_common.params import one_line
from cell_description import topics
from rclpy.action import ActionServer, CancelResponse, GoalResponse

from fixture_msgs.action import RepairLayout

from .conversions import layout_to_msg
from .errors import FixturePlannerError
from .validation import GoalError, check_text


class RepairActionServer:
    """``planner/repair`` on ``node``; ``evaluators`` is the node's EvaluatorCache, ``param(name)``
    reads the node's parameters (``product``, ``frame_id``, ``feedback_period_s``), ``stopping()``
    says the node is going down."""

    def __init__(self, node, evaluators, param: Callable[[str], object], stopping: Callable[[], bool],
                 callback_group):
        self._node, self._evaluators, self._param, self._stopping = node, evaluators, param, stopping
        self._lock = threading.Lock()
        self._busy = False
        self.server = ActionServer(node, RepairLayout, topics.PLANNER_REPAIR, execute_callback=self._execute,
                                   goal_callback=self._on_goal, cancel_callback=lambda _h: CancelResponse.ACCEPT,
                                   callback_group=callback_group)

    def _on_goal(self, goal) -> GoalResponse:
        with self._lock:
            if self._busy:
                self._node.get_logger().warn("planner/repair: a repair is already running; goal rejected")
                return GoalResponse.REJECT
            self._busy = True
        return GoalResponse.ACCEPT

    def _execute(self, goal_handle):
        from .layout_io import layout_from_dict
        from .repair import measured_from_text, repair_layout

        g = goal_handle.request
        result = RepairLayout.Result()
        log = self._node.get_logger()
        try:
            try:
                product = check_text("product", g.product) or str(self._param("product"))
                try:
                    ev = self._evaluators.get(product)
                except FixturePlannerError as exc:
                    raise GoalError("product", product, one_line(exc)) from None
                try:
                    data = json.loads(g.layout_json)
                except json.JSONDecodeError as exc:
                    raise GoalError("layout_json", g.layout_json, f"not valid JSON: {exc}") from None
                layout = layout_from_dict(data, "goal.layout_json")
                measured = measured_from_text(g.measured_json, ev.product, layout.ids, "goal.measured_json")
                period = float(self._param("feedback_period_s"))
                state = {"t": 0.0, "phase": None}

                def feedback(phase, fraction, n):
                    now = time.monotonic()
                    if phase == state["phase"] and now - state["t"] < period:
                        return
                    state["t"], state["phase"] = now, phase
                    goal_handle.publish_feedback(RepairLayout.Feedback(phase=phase, progress=float(fraction),
                                                                       candidates=int(n)))

                res = repair_layout(ev, layout, int(g.from_stage), measured, progress=feedback,
                                    should_stop=lambda: goal_handle.is_cancel_requested or self._stopping())
            except FixturePlannerError as exc:
                result.success = False
                result.reason = exc.args[0] if isinstance(exc, GoalError) else f"invalid goal: {one_line(exc)}"
                log.warn(f"planner/repair: {result.reason}; nothing repaired")
                goal_handle.abort()
                return result
            if self._stopping():
                return result
            result.success = bool(res.success)
            result.reason = res.reason
            result.layout_json = json.dumps(res.layout)
            result.moved_hands = [int(i) for i in res.moved_hands]
            result.layout = layout_to_msg(res.layout, str(self._param("frame_id")),
                                          self._node.get_clock().now().to_msg())
            if res.cancelled and goal_handle.is_cancel_requested:
                goal_handle.canceled()
            elif res.success:
                goal_handle.succeed()
            else:
                goal_handle.abort()
            log.info(f"planner/repair: {res.reason}")
        except Exception as exc:  # noqa: BLE001 - an unexpected error ends the goal, never the node
            result.success = False
            result.reason = f"internal error: {type(exc).__name__}: {exc}"
            log.error(f"planner/repair: {result.reason}")
            goal_handle.abort()
        finally:
            with self._lock:
                self._busy = False
        return result
