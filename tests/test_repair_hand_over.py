"""A repair applied on the simulated cell as a real cell would (cell_bringup.repair_procedure over
the real nodes: the planner, the twin, balloon_hand_io, iiwa_bridge, ft_sensor; the test's node
stands in for the sequencer): the Hand-E holds the screwdriver, the fixture lets go,
the arm lifts it, hand 3 moves 12 mm on the worktable (the twin moves it only now, under the held
product, once the planner adopted the repaired layout), the arm lowers it until the pads take it, the fixture grips, the Hand-E lets go; the
product is held by all three hands again and the twin never lost it."""
import copy
import json
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYOUT = json.loads((ROOT / "src/fixture_planner_node/examples/screwdriver_layout.json").read_text())


@pytest.fixture
def cell(tmp_path):
    from cell_bringup.bringup import CellBringup
    from cell_bringup.demo import CellClient
    from cell_bringup.node_specs import SIM_BRIDGE_PARAMS

    # this machine runs other jobs: a fixture state or F/T sample may pause longer than the
    # simulated cell's 0.5 s without the fixture having stopped (a timing stop is not the subject)
    bridge = {**SIM_BRIDGE_PARAMS, "limits.fixture_state_timeout_s": 2.0, "limits.ft_timeout_s": 2.0}
    bringup = CellBringup("screwdriver", tmp_path / "cell", ROOT / "src/fixture_planner_node/examples/screwdriver_layout.json",
                          bag_name="b", bags_dir=tmp_path / "bags", exclude=("cell_sequencer", "recorder"),
                          bridge_params=bridge)
    client = None
    try:
        bringup.start()
        client = CellClient()
        yield bringup, client
    finally:
        if client is not None:
            client.close()
        bringup.stop()


def test_the_hand_over_moves_a_hand_under_the_held_product(cell, tmp_path):
    from cell_common.action_client import ActionClient
    from cell_common.futures import wait_for_future
    from cell_description import topics
    from cell_description.products import load_product
    from cell_description.qos import LATCHED
    from fixture_msgs.action import RunOperation
    from rclpy.callback_groups import ReentrantCallbackGroup

    from cell_bringup.repair_procedure import apply_repair
    from cell_bringup.repair_step import RepairStep
    from cell_bringup.stage_runner import OperationOutcome

    bringup, client = cell
    node = client.node
    client.wait_for(lambda: client.layout is not None, 60, "the layout")
    client.fixture_ready(60.0)
    client.arm_fixture()
    client.apply_layout()
    assert all(client.grip_all().holding)

    group = ReentrantCallbackGroup()
    arm = ActionClient(node, RunOperation, topics.IIWA_RUN_OPERATION, callback_group=group)

    def run_arm(goal):
        assert arm.wait_for_server(timeout_sec=30.0)
        handle = wait_for_future(arm.send_goal_async(goal), 30.0, goal.name)
        assert handle.accepted
        result = wait_for_future(handle.get_result_async(), 120.0, goal.name).result
        return OperationOutcome(bool(result.success), result.failure_reason)

    repaired = copy.deepcopy(LAYOUT)
    next(h for h in repaired["hands"] if h["id"] == 3)["position"][0] += 0.012

    hooks = RepairStep(node, load_product("screwdriver"), run_arm, group, auto_repair=True, lift_m=0.02)
    outcome = apply_repair(hooks, load_product("screwdriver"), 0, repaired, lift_m=0.02)
    assert outcome.success, outcome.summary()
    twin_log = (tmp_path / "cell" / "logs" / "cell_twin.log").read_text()
    assert "hands [3] moved under the held product" in twin_log, twin_log[-3000:]
    assert "published the adopted layout" in (tmp_path / "cell" / "logs" / "planner.log").read_text()
    # held by all three again, support intact (the twin's own judgement)
    time.sleep(1.0)
    import json as _json
    from std_msgs.msg import String
    got, ev = [], threading.Event()
    node.create_subscription(String, topics.TWIN_SUPPORT, lambda m: (got.append(_json.loads(m.data)), ev.set()),
                             LATCHED)
    assert ev.wait(10.0)
    state = got[-1]
    assert state["sealed"] == [True, True, True] and not state["lost"], state
    assert [e for e in client.support_log if e["lost"]] == [], client.support_log
