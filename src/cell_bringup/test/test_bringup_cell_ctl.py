"""cell-ctl asks for a stage and reports the sequencer's answer: accepted, rejected, or none."""
import json
import textwrap

SEQUENCER_STANDIN = textwrap.dedent('''
    # answers like the cell sequencer: stage 2 is accepted, any other rejected; it counts requests
    import json, sys, rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from fixture_msgs.msg import StageRequest, StageStatus
    ignore_first = int(sys.argv[1])
    rclpy.init(); node = rclpy.create_node("stage_listener"); got = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    status = node.create_publisher(StageStatus, "/cell/stage_status", latched)
    def on_request(m):
        got.append([m.object, m.stage])
        if len(got) <= ignore_first:
            return                      # as if the answer were lost
        ok = m.stage == 2
        status.publish(StageStatus(object=m.object, stage=m.stage, state="accepted" if ok else "rejected",
                                   message="" if ok else f"stage {m.stage} does not exist",
                                   request_stamp=m.header.stamp))
        print("GOT " + json.dumps(got), flush=True)
    node.create_subscription(StageRequest, "/cell/stage", on_request,
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    print("LISTENING", flush=True)
    while True: rclpy.spin_once(node, timeout_sec=0.1)
''')


def test_cell_ctl_stage_is_accepted_by_the_sequencer(procs):
    listener = procs.python("-c", SEQUENCER_STANDIN, "0", name="listener")
    listener.wait_for_line("LISTENING", 30)
    ctl = procs.python("-m", "cell_bringup.cell_ctl", "stage", "2", "--object", "shaver", name="cell-ctl")
    assert json.loads(listener.wait_for_line(r"^GOT (.*)$", 30).group(1)) == [["shaver", 2]]
    assert ctl.popen.wait(20) == 0
    assert "accepted" in ctl.output


def test_cell_ctl_repeats_a_request_that_got_no_answer(procs):
    """The first two requests go unanswered (a lost answer, or a subscriber that is not the
    sequencer): cell-ctl publishes again until the answer comes."""
    listener = procs.python("-c", SEQUENCER_STANDIN, "2", name="listener")
    listener.wait_for_line("LISTENING", 30)
    ctl = procs.python("-m", "cell_bringup.cell_ctl", "stage", "2", name="cell-ctl")
    # no --object: the request names no product, so the sequencer takes it for the one it runs
    assert json.loads(listener.wait_for_line(r"^GOT (.*)$", 30).group(1)) == [["", 2]] * 3
    assert ctl.popen.wait(20) == 0


def test_cell_ctl_reports_a_rejection_with_its_reason(procs):
    listener = procs.python("-c", SEQUENCER_STANDIN, "0", name="listener")
    listener.wait_for_line("LISTENING", 30)
    ctl = procs.python("-m", "cell_bringup.cell_ctl", "stage", "7", name="cell-ctl")
    assert ctl.popen.wait(20) == 1
    assert "rejected: stage 7 does not exist" in ctl.output


def test_cell_ctl_fails_when_only_a_silent_subscriber_listens(procs):
    """The reported bug: the recorder's subscription alone made cell-ctl claim success."""
    listener = procs.python("-c", SEQUENCER_STANDIN, "1000", name="recorder-like")
    listener.wait_for_line("LISTENING", 30)
    ctl = procs.python("-m", "cell_bringup.cell_ctl", "stage", "1", "--wait-s", "3", name="cell-ctl")
    assert ctl.popen.wait(20) == 1
    assert "no answer" in ctl.output and "1 subscriber(s)" in ctl.output


def test_cell_ctl_fails_without_a_sequencer(procs):
    ctl = procs.python("-m", "cell_bringup.cell_ctl", "stage", "1", "--wait-s", "1", name="cell-ctl")
    assert ctl.popen.wait(20) == 1
    assert "no answer" in ctl.output and "is the cell sequencer running?" in ctl.output


def test_cell_ctl_stops_on_sigterm_as_on_sigint(procs):
    import signal
    import time
    for sig in (signal.SIGTERM, signal.SIGINT):
        ctl = procs.python("-m", "cell_bringup.cell_ctl", "stage", "1", "--wait-s", "30", name="cell-ctl")
        time.sleep(2.0)
        ctl.popen.send_signal(sig)
        assert ctl.popen.wait(20) == 130
        assert "interrupted" in ctl.output and "Traceback" not in ctl.output


LAYOUT_PUBLISHER = textwrap.dedent('''
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from fixture_msgs.msg import BalloonHand, FixtureLayout
    rclpy.init(); node = rclpy.create_node("layout_publisher")
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = node.create_publisher(FixtureLayout, "/fixture/layout", latched)
    msg = FixtureLayout(product="screwdriver")
    for i, (x, y) in enumerate([(0.02, -0.1), (0.02, 0.0), (0.14, 0.0)], start=1):
        hand = BalloonHand(id=i, model="SGB40"); hand.position.x, hand.position.y, hand.position.z = x, y, 0.0
        msg.hands.append(hand)
    pub.publish(msg)
    print("PUBLISHED", flush=True)
    while True: rclpy.spin_once(node, timeout_sec=0.1)
''')


def test_cell_ctl_fixture_setup_arms_applies_and_grips(procs):
    """The operator's step before the first stage, by hand: with the fixture supervisor (its own
    simulated devices) and a latched layout, `cell-ctl fixture-setup` ends with every hand holding."""
    fixture = procs.python("-m", "balloon_hand_io.balloon_hand_io_node", name="balloon_hand_io")
    fixture.wait_for_line("balloon_hand_io ready", timeout_s=60)
    procs.python("-c", LAYOUT_PUBLISHER, name="layout").wait_for_line("PUBLISHED", timeout_s=30)
    ctl = procs.python("-m", "cell_bringup.cell_ctl", "fixture-setup", "--wait-s", "30", name="cell-ctl")
    assert ctl.popen.wait(90) == 0, ctl.output
    assert "holding [True, True, True]" in ctl.output
    assert "no empty-fixture baseline" in ctl.output        # no sequencer: said, not fatal
    assert "fixture/arm" in fixture.output
