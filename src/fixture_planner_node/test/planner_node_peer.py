"""Client roles for the planner-node tests (run as separate processes):

* ``goal PRODUCT SEED SEEDS ITERATIONS INIT [cancel_after_bo_iteration] [second_goal]``: sends a
  PlanLayout goal, records every feedback message, optionally cancels once BO feedback reaches the
  given iteration and optionally tries a second goal while the first runs; prints
  ``REPORT <json>`` with feedback, status, result.
* ``goals JSON``: sends each goal of the JSON list (dicts of PlanLayout goal fields) one after
  the other and waits for its result; prints ``REPORT <json>`` with, per goal, whether it was
  accepted, its status, success, message, how many feedback messages it produced and the seconds
  from sending the goal to its result (``elapsed_s``); then
  calls planner/get_layout with each product of ``requests`` (a second JSON list, optional).
* ``listen TIMEOUT_S``: subscribes to fixture/layout (latched QoS) as a late joiner and calls
  planner/get_layout; prints ``REPORT <json>``.
"""
import json
import sys
import time

import rclpy
from action_msgs.msg import GoalStatus
from cell_common.action_client import ActionClient
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from fixture_msgs.action import PlanLayout
from fixture_msgs.msg import FixtureLayout
from fixture_msgs.srv import GetLayout

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def layout_json(m):
    return {"product": m.product, "hands": [[h.id, h.model, [h.position.x, h.position.y, h.position.z]] for h in m.hands],
            "stage_feasible": list(m.stage_feasible), "stage_quality": list(m.stage_quality), "J": m.objective,
            "frame_id": m.header.frame_id, "weights": m.weights}


def spin_until(node, fut, timeout_s):
    deadline = time.monotonic() + timeout_s
    while not fut.done() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    return fut.done()


def run_goal(argv):
    product, seed, seeds, iterations, init = argv[:5]
    cancel_at = int(argv[5]) if len(argv) > 5 and argv[5] != "-" else None
    second = len(argv) > 6 and argv[6] == "second"
    node = Node("planner_test_client")
    rep = {"feedback": [], "status": None, "result": None, "second_accepted": None, "cancel_sent": False}
    client = ActionClient(node, PlanLayout, "planner/plan")
    if not client.wait_for_server(timeout_sec=30):
        return rep
    handle = {}

    def on_fb(fb):
        f = fb.feedback
        rep["feedback"].append([f.phase, f.iteration, f.total, f.best_objective])
        if cancel_at is not None and f.phase == "bo" and f.iteration >= cancel_at and not rep["cancel_sent"]:
            rep["cancel_sent"] = True
            handle["h"].cancel_goal_async()

    goal = PlanLayout.Goal(product=product, seed=int(seed), seeds=int(seeds), iterations=int(iterations), init=init)
    fut = client.send_goal_async(goal, feedback_callback=on_fb)
    if not spin_until(node, fut, 30) or not fut.result().accepted:
        return rep
    handle["h"] = fut.result()
    if second:
        f2 = client.send_goal_async(goal)
        if spin_until(node, f2, 30):
            rep["second_accepted"] = bool(f2.result().accepted)
    res_fut = handle["h"].get_result_async()
    spin_until(node, res_fut, 240)
    if res_fut.done():
        r = res_fut.result()
        rep["status"] = {GoalStatus.STATUS_SUCCEEDED: "succeeded", GoalStatus.STATUS_ABORTED: "aborted",
                         GoalStatus.STATUS_CANCELED: "canceled"}.get(r.status, str(r.status))
        rep["result"] = {"success": r.result.success, "message": r.result.message, "layout": layout_json(r.result.layout)}
    node.destroy_node()
    return rep


def run_goals(argv):
    goals = json.loads(argv[0])
    requests = json.loads(argv[1]) if len(argv) > 1 else []
    node = Node("planner_test_goals")
    rep = {"goals": [], "requests": []}
    client = ActionClient(node, PlanLayout, "planner/plan")
    if not client.wait_for_server(timeout_sec=30):
        return rep
    for fields in goals:
        feedback = []
        t0 = time.monotonic()
        fut = client.send_goal_async(PlanLayout.Goal(**fields), feedback_callback=lambda fb: feedback.append(1))
        out = {"goal": fields, "accepted": None, "status": None, "success": None, "message": None}
        rep["goals"].append(out)
        if not spin_until(node, fut, 30):
            continue
        out["accepted"] = bool(fut.result().accepted)
        if not out["accepted"]:
            continue
        res = fut.result().get_result_async()
        spin_until(node, res, 240)
        if res.done():
            r = res.result()
            out["status"] = {GoalStatus.STATUS_SUCCEEDED: "succeeded", GoalStatus.STATUS_ABORTED: "aborted",
                             GoalStatus.STATUS_CANCELED: "canceled"}.get(r.status, str(r.status))
            out["success"], out["message"] = r.result.success, r.result.message
            out["elapsed_s"] = time.monotonic() - t0
            out["hands"] = len(r.result.layout.hands)
        out["feedback"] = len(feedback)
    cli = node.create_client(GetLayout, "planner/get_layout")
    if requests and cli.wait_for_service(timeout_sec=10):
        for prod in requests:
            f = cli.call_async(GetLayout.Request(product=prod))
            if spin_until(node, f, 10):
                rep["requests"].append({"product": prod, "available": f.result().available,
                                        "message": f.result().message})
    node.destroy_node()
    return rep


def run_listen(argv):
    timeout = float(argv[0])
    node = Node("planner_test_listener")
    rep = {"layout": None, "service": None}
    node.create_subscription(FixtureLayout, "fixture/layout", lambda m: rep.__setitem__("layout", layout_json(m)), LATCHED)
    deadline = time.monotonic() + timeout
    while rep["layout"] is None and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    cli = node.create_client(GetLayout, "planner/get_layout")
    if cli.wait_for_service(timeout_sec=max(0.1, deadline - time.monotonic())):
        out = {}
        for prod in ("", "other_product"):
            f = cli.call_async(GetLayout.Request(product=prod))
            if spin_until(node, f, 10):
                out[prod or "current"] = {"available": f.result().available, "message": f.result().message,
                                          "layout": layout_json(f.result().layout)}
        rep["service"] = out
    node.destroy_node()
    return rep


def main():
    role = sys.argv[1]
    rclpy.init()
    try:
        roles = {"goal": run_goal, "goals": run_goals, "listen": run_listen}
        rep = roles[role](sys.argv[2:])
        print("REPORT " + json.dumps(rep), flush=True)
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
