"""The cell_sequencer node as its own process: what it does when a peer it relies on is missing."""
import time

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from fixture_msgs.msg import StageRequest, StageStatus

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def test_a_trial_without_the_fixture_supervisor_fails_naming_it(procs, ros_probe):
    """No fixture/reset_faults service means nobody watches the vacuum: the trial fails with that
    reason instead of going on as if there were no fault."""
    seq = procs.python("-m", "cell_bringup.cell_sequencer_node", "--ros-args", "-p", "quick:=true",
                       "-p", "stationary_s:=0.05", "-p", "reposition_timeout_s:=1.0", name="sequencer")
    seq.wait_for_line(r"waiting for StageRequest", timeout_s=60)
    statuses = ros_probe.subscribe(StageStatus, "cell/stage_status", LATCHED)
    pub = ros_probe.node.create_publisher(StageRequest, "cell/stage", RELIABLE)
    deadline = time.monotonic() + 20
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    pub.publish(StageRequest(object="screwdriver", stage=0))
    deadline = time.monotonic() + 60
    first_trial = None
    while time.monotonic() < deadline and first_trial is None:
        first_trial = next((m for _, m in ros_probe.snapshot(statuses) if m.trials_done == 1), None)
        time.sleep(0.1)
    assert first_trial is not None, [m.message for _, m in ros_probe.snapshot(statuses)]
    assert first_trial.trials_failed == 1
    assert "removal #0: failed" in first_trial.message
    assert "fixture supervisor is not running" in first_trial.message
