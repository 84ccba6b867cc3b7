"""Client of the planner node's planner/repair action for test_planner_node_repair.py (run as a
separate process): ``repair_node_peer.py GOALS.json`` sends each goal of the file (a list of dicts
with the RepairLayout goal fields, and ``cancel``: true to cancel it once accepted) one after the
other, and prints ``REPORT <json>`` with, per goal, acceptance, status, the result fields and the
feedback phases."""
import json
import sys
import time

import rclpy
from action_msgs.msg import GoalStatus
from cell_common.action_client import ActionClient
from rclpy.node import Node

from fixture_msgs.action import RepairLayout

STATUS = {GoalStatus.STATUS_SUCCEEDED: "succeeded", GoalStatus.STATUS_ABORTED: "aborted",
          GoalStatus.STATUS_CANCELED: "canceled"}


def spin_until(node, fut, timeout_s):
    deadline = time.monotonic() + timeout_s
    while not fut.done() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    return fut.done()


def main():
    goals = json.loads(open(sys.argv[1]).read())
    rclpy.init()
    node = Node("repair_test_client")
    rep = {"server": False, "goals": []}
    try:
        client = ActionClient(node, RepairLayout, "planner/repair")
        rep["server"] = bool(client.wait_for_server(timeout_sec=60))
        for g in goals:
            out = {"accepted": None, "status": None, "feedback": []}
            rep["goals"].append(out)
            fields = {k: v for k, v in g.items() if k != "cancel"}
            fut = client.send_goal_async(RepairLayout.Goal(**fields), feedback_callback=lambda fb, o=out: o["feedback"].append(
                [fb.feedback.phase, fb.feedback.progress, fb.feedback.candidates]))
            if not spin_until(node, fut, 30):
                continue
            out["accepted"] = bool(fut.result().accepted)
            if not out["accepted"]:
                continue
            if g.get("cancel"):
                cf = fut.result().cancel_goal_async()
                spin_until(node, cf, 30)
            res = fut.result().get_result_async()
            spin_until(node, res, 240)
            if res.done():
                r = res.result()
                out["status"] = STATUS.get(r.status, str(r.status))
                out["success"], out["reason"] = r.result.success, r.result.reason
                out["moved_hands"] = list(r.result.moved_hands)
                out["layout_json"] = json.loads(r.result.layout_json) if r.result.layout_json else None
                out["msg_hands"] = [[h.id, h.model, [h.position.x, h.position.y, h.position.z]]
                                    for h in r.result.layout.hands]
        print("REPORT " + json.dumps(rep), flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
