"""Two roles for the cross-process smoke test: ``server NONCE`` and ``client TIMEOUT_S``.

The server is the only process that knows NONCE: it publishes a latched FixtureLayout whose
product is NONCE, answers GetLayout with it, and runs a PlanLayout goal with three feedback
messages. The client prints, as one JSON line, what it actually received; so the test sees
the nonce only if all three crossed the process boundary.
"""
import json
import os
import sys
import time

import rclpy
from rclpy.action import ActionServer
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node

from cell_common.action_client import ActionClient

from fixture_msgs.action import PlanLayout
from fixture_msgs.msg import BalloonHand, FixtureLayout
from fixture_msgs.srv import GetLayout
from cell_description.qos import LATCHED


def make_layout(product: str) -> FixtureLayout:
    layout = FixtureLayout(product=product, objective=0.75, weights="J4")
    for i in range(3):
        hand = BalloonHand(id=i + 1, model="SGB30")
        hand.position.x, hand.position.y, hand.position.z = 0.01 * i, -0.02 * i, 0.005
        layout.hands.append(hand)
    layout.stage_quality = [0.9, 0.8, 0.7, 0.6]
    layout.stage_feasible = [True, True, True, False]
    return layout


class SmokeServer(Node):
    def __init__(self, nonce: str):
        super().__init__("smoke_server")
        self.nonce = nonce
        group = ReentrantCallbackGroup()
        self.pub = self.create_publisher(FixtureLayout, "smoke/layout", LATCHED)
        self.pub.publish(make_layout(nonce))
        self.srv = self.create_service(GetLayout, "smoke/get_layout", self.on_get, callback_group=group)
        self.action = ActionServer(self, PlanLayout, "smoke/plan", self.execute, callback_group=group)
        self.get_logger().info(f"smoke server ready pid={os.getpid()}")

    def on_get(self, request, response):
        response.available = True
        response.layout = make_layout(self.nonce)
        response.message = f"for {request.product}"
        return response

    def execute(self, goal_handle):
        for i in range(1, 4):
            goal_handle.publish_feedback(PlanLayout.Feedback(phase="bo", iteration=i, total=3,
                                                             best_objective=0.1 * i))
            time.sleep(0.1)
        goal_handle.succeed()
        return PlanLayout.Result(success=True, layout=make_layout(self.nonce + "-planned"),
                                 message=f"seed {goal_handle.request.seed}")


def run_client(timeout_s: float) -> dict:
    node = Node("smoke_client")
    report = {"pid": os.getpid(), "layout": None, "service": None, "feedback": [], "result": None}
    node.create_subscription(FixtureLayout, "smoke/layout",
                             lambda m: report.__setitem__("layout", m.product), LATCHED)
    deadline = time.monotonic() + timeout_s
    while report["layout"] is None and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)

    client = node.create_client(GetLayout, "smoke/get_layout")
    if client.wait_for_service(timeout_sec=max(0.0, deadline - time.monotonic())):
        future = client.call_async(GetLayout.Request(product="smoke"))
        rclpy.spin_until_future_complete(node, future, timeout_sec=max(0.1, deadline - time.monotonic()))
        if future.done():
            report["service"] = [future.result().layout.product, future.result().message]

    action = ActionClient(node, PlanLayout, "smoke/plan")
    if action.wait_for_server(timeout_sec=max(0.0, deadline - time.monotonic())):
        goal = action.send_goal_async(PlanLayout.Goal(product="smoke", seed=42),
                                      feedback_callback=lambda fb: report["feedback"].append(
                                          fb.feedback.iteration))
        rclpy.spin_until_future_complete(node, goal, timeout_sec=max(0.1, deadline - time.monotonic()))
        if goal.done() and goal.result().accepted:
            result = goal.result().get_result_async()
            rclpy.spin_until_future_complete(node, result, timeout_sec=max(0.1, deadline - time.monotonic()))
            if result.done():
                report["result"] = [result.result().result.layout.product, result.result().result.message]
    node.destroy_node()
    return report


def main() -> int:
    role = sys.argv[1]
    rclpy.init()
    try:
        if role == "server":
            node = SmokeServer(sys.argv[2])
            executor = MultiThreadedExecutor()
            executor.add_node(node)
            try:
                executor.spin()
            finally:
                node.destroy_node()
            return 0
        report = run_client(float(sys.argv[2]))
        print("REPORT " + json.dumps(report), flush=True)
        complete = all(report[k] for k in ("layout", "service", "feedback", "result"))
        return 0 if complete else 1
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
