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


def test_every_request_is_answered_with_its_stamp(procs, ros_probe):
    """Accepted or rejected with the reason, carrying the request's stamp; a repeated request
    (same stamp) is answered again and not run twice."""
    seq = procs.python("-m", "cell_bringup.cell_sequencer_node", "--ros-args", "-p", "quick:=true",
                       "-p", "stationary_s:=0.05", "-p", "reposition_timeout_s:=1.0", name="sequencer")
    seq.wait_for_line(r"waiting for StageRequest", timeout_s=60)
    statuses = ros_probe.subscribe(StageStatus, "cell/stage_status",
                                   QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                                              durability=DurabilityPolicy.TRANSIENT_LOCAL))
    pub = ros_probe.node.create_publisher(StageRequest, "cell/stage", RELIABLE)
    deadline = time.monotonic() + 20
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)

    def ask(obj, stage, sec):
        msg = StageRequest(object=obj, stage=stage)
        msg.header.stamp.sec = sec
        pub.publish(msg)
        end = time.monotonic() + 15
        while time.monotonic() < end:
            answers = [m for _, m in ros_probe.snapshot(statuses) if m.request_stamp.sec == sec]
            if answers:
                return answers
            time.sleep(0.05)
        raise AssertionError(f"no answer to stage {stage} request stamped {sec}")

    assert ask("shaver", 0, 11)[0].state == "rejected"
    assert "this cell runs 'screwdriver', not 'shaver'" in ask("shaver", 0, 11)[-1].message
    bad = ask("screwdriver", 9, 12)[0]
    assert bad.state == "rejected" and "9" in bad.message
    from cell_description.products import BUILTIN_DIR
    by_folder = ask(str(BUILTIN_DIR / "screwdriver"), 9, 14)[0]   # the folder names the product too:
    assert by_folder.state == "rejected" and "this cell runs" not in by_folder.message   # only stage 9 is wrong
    unnamed = ask("", 9, 15)[0]                  # no product named (cell-ctl's default): the cell's own
    assert unnamed.state == "rejected" and "this cell runs" not in unnamed.message
    first = ask("screwdriver", 3, 13)            # stage 3 of the quick protocol has no trial
    assert first[0].state == "accepted"
    end = time.monotonic() + 15
    while time.monotonic() < end and not any(m.state == "done" and m.request_stamp.sec == 13
                                             for _, m in ros_probe.snapshot(statuses)):
        time.sleep(0.1)
    time.sleep(0.5)
    before = len([m for _, m in ros_probe.snapshot(statuses) if m.request_stamp.sec == 13])
    again = ask("screwdriver", 3, 13)            # the same request again: answered, not run
    time.sleep(1.0)
    after = [m for _, m in ros_probe.snapshot(statuses) if m.request_stamp.sec == 13]
    assert len(after) == before + 1 and after[-1].state == "done"
    assert "accepted" not in [m.state for m in after[before:]] and again


def test_the_next_stage_requested_on_the_final_status_is_accepted(procs, ros_probe):
    """A client that answers `done` with the next request at once must find the sequencer free
    (the demo crashed on "stage 0 is still running" in that moment)."""
    seq = procs.python("-m", "cell_bringup.cell_sequencer_node", "--ros-args", "-p", "quick:=true",
                       "-p", "identify:=false", name="sequencer")     # no cell to weigh in
    seq.wait_for_line(r"waiting for StageRequest", timeout_s=60)
    pub = ros_probe.node.create_publisher(StageRequest, "cell/stage", RELIABLE)
    answers = []

    def on_status(msg):
        answers.append(msg)
        if msg.state == "done" and msg.request_stamp.sec < 30:    # at once, from the callback
            nxt = StageRequest(object="screwdriver", stage=3)
            nxt.header.stamp.sec = msg.request_stamp.sec + 1
            pub.publish(nxt)
    ros_probe.node.create_subscription(StageStatus, "cell/stage_status", on_status,
                                       QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                                                  durability=DurabilityPolicy.TRANSIENT_LOCAL))
    deadline = time.monotonic() + 20
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    first = StageRequest(object="screwdriver", stage=3)       # no trial in the quick protocol
    first.header.stamp.sec = 21
    pub.publish(first)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and len({m.request_stamp.sec for m in answers if m.state == "done"}) < 5:
        time.sleep(0.05)
    states = [(m.request_stamp.sec, m.state) for m in answers]
    assert "rejected" not in [s for _, s in states], states
    assert {sec for sec, s in states if s == "done"} >= {21, 22, 23, 24, 25}
