"""What the bridge relies on going quiet or stale stops motion: the fixture supervisor's state
stream, the F/T samples' own age (not only their arrival), the client's lease and its feedback
subscription. Cycle by cycle on a fake clock (the node tests show the same across processes)."""
import numpy as np
import pytest

from iiwa_bridge.command_guard import StopReason
from iiwa_bridge.conversions import stamp_age_s
from iiwa_bridge.errors import IiwaBridgeError, MotionError
from iiwa_bridge.runner import OperationGoal
from iiwa_bridge.sim.virtual_screwdriver import VirtualScrewdriver
from iiwa_bridge.tools.adapters import ScrewdriverTool
from iiwa_bridge.tools.onrobot_screwdriver import OnRobotScrewdriver

TRIGGER_CYCLE = 20
DT = 0.01


@pytest.fixture(scope="module")
def screwdriver():
    with VirtualScrewdriver(feed_rate_m_s=0.01, torque_build_s=0.05) as sim:
        yield ScrewdriverTool(OnRobotScrewdriver(sim.url))


def start(h):
    h.core.start(OperationGoal("screw_removal", target=(0.0, 0.0, 0.0), force=18.0))


def step_until_stop(h, inputs, cycles=300):
    """Each cycle: advance the clock, ``inputs(h, i)`` feeds what arrives, step. Returns
    ``(cycle index, stop, q before the stopping cycle, q after it)``."""
    for i in range(cycles):
        h.clock.t += DT
        inputs(h, i)
        q_before = h.arm.state().q
        stop = h.core.step(DT)
        if stop is not None:
            return i, stop, q_before, h.arm.state().q
    raise AssertionError("no stop")


def all_inputs(h, i, fixture=True, lease=None, wrench_age_s=0.0):
    h.core.on_wrench(np.zeros(6), age_s=wrench_age_s)
    if fixture:
        h.core.on_fixture_state()
    if lease:
        h.core.on_lease(lease)


# ------------------------------------------------------------------ fixture supervisor liveness
def test_fixture_state_silence_stops_one_cycle_after_the_timeout(make_harness, screwdriver):
    """The fault campaign's case: the fixture supervisor is kill -9'd, its latched fault never
    comes; the silence of its >= 10 Hz state stream stops the arm."""
    h = make_harness("screwdriver", screwdriver, require_fixture_state=True)
    h.core.on_fixture_state()
    start(h)
    timeout = h.core.config.limits.fixture_state_timeout_s
    i, stop, q0, q1 = step_until_stop(
        h, lambda hh, k: all_inputs(hh, k, fixture=k < TRIGGER_CYCLE))
    assert stop.reason == StopReason.FIXTURE_STATE_TIMEOUT, stop
    n = int(round(timeout / DT))
    assert TRIGGER_CYCLE - 1 + n <= i <= TRIGGER_CYCLE - 1 + n + 1
    np.testing.assert_array_equal(q0, q1)                 # no motion in the stopping cycle
    assert h.core.result.failure_reason.startswith("fixture_state_timeout")


def test_no_operation_without_a_fresh_fixture_state(make_harness, screwdriver):
    h = make_harness("screwdriver", screwdriver, require_fixture_state=True)
    with pytest.raises(MotionError, match="no fixture state received"):
        start(h)
    h.core.on_fixture_state()
    h.clock.t += 1.0
    h.feed_quiet()
    with pytest.raises(MotionError, match="fixture state stale"):
        start(h)
    assert not h.arm.commanded
    h.core.on_fixture_state()
    start(h)
    assert h.core.running


def test_fixture_state_silence_is_not_judged_while_a_stalled_loop_settles(make_harness, screwdriver):
    """After the bridge's own 0.4 s stall the queued states are not taken yet: no stop in the
    settle window; the states that then arrive keep the operation going."""
    h = make_harness("screwdriver", screwdriver, require_fixture_state=True)
    h.core.on_fixture_state()
    start(h)
    for i in range(TRIGGER_CYCLE):
        h.clock.t += DT
        all_inputs(h, i)
        assert h.core.step() is None
    h.clock.t += 0.4                                      # not scheduled, > 0.3 s timeout
    settle = h.core.config.control.stall_settle_s
    resumed = h.clock.t
    while h.clock.t - resumed < settle - 1e-9:
        assert h.core.step() is None
        all_inputs(h, 0)                                  # the backlog is worked off
        h.clock.t += DT
    assert h.core.step() is None and h.core.running


# ------------------------------------------------------------------ F/T sample age
def test_conversions_stamp_age():
    class Stamp:
        def __init__(self, sec, nanosec):
            self.sec, self.nanosec = sec, nanosec
    now = 1_000 * 1_000_000_000
    assert stamp_age_s(Stamp(999, 300_000_000), now) == pytest.approx(0.7)
    assert stamp_age_s(Stamp(1_001, 0), now) == 0.0              # from the future: fresh
    assert stamp_age_s(Stamp(0, 0), now) == 0.0                  # unstamped: arrival only


def test_promptly_arriving_but_old_samples_stop_with_ft_timeout(make_harness, screwdriver):
    """Samples keep arriving every cycle, but each is stamped 0.7 s before it arrived (a lagging
    sensor node): the load is unobserved, the F/T timeout (0.25 s) stops at once."""
    h = make_harness("screwdriver", screwdriver)
    start(h)
    i, stop, q0, q1 = step_until_stop(
        h, lambda hh, k: all_inputs(hh, k, wrench_age_s=0.7 if k >= TRIGGER_CYCLE else 0.0))
    assert i == TRIGGER_CYCLE and stop.reason == StopReason.FT_TIMEOUT, stop
    assert "0.7" in stop.message
    np.testing.assert_array_equal(q0, q1)


def test_baseline_needs_fresh_samples_by_their_stamps(make_harness, screwdriver):
    h = make_harness("screwdriver", screwdriver)
    for _ in range(30):
        h.clock.t += DT
        h.core.on_wrench(np.zeros(6), age_s=0.7)
    with pytest.raises(MotionError, match="not enough fresh F/T samples"):
        start(h)
    h.feed_quiet()
    start(h)
    assert h.core.running


# ------------------------------------------------------------------ the client
def test_lease_silence_stops_with_client_lost(make_harness, screwdriver):
    h = make_harness("screwdriver", screwdriver)
    h.core.on_lease("cell_sequencer")
    start(h)
    assert h.core.lease_holders == ("cell_sequencer",)
    timeout = h.core.client_lease_timeout_s
    i, stop, q0, q1 = step_until_stop(
        h, lambda hh, k: all_inputs(hh, k, lease="cell_sequencer" if k < TRIGGER_CYCLE else None))
    assert stop.reason == StopReason.CLIENT_LOST, stop
    n = int(round(timeout / DT))
    assert TRIGGER_CYCLE - 1 + n <= i <= TRIGGER_CYCLE - 1 + n + 1
    np.testing.assert_array_equal(q0, q1)
    assert h.core.result.failure_reason.startswith("client_lost")
    assert h.core.lease_holders == ()


def test_a_lease_that_starts_later_does_not_hold_an_orphaned_operation(make_harness, screwdriver):
    """A restarted client leasing under a new name does not keep the dead one's goal going."""
    h = make_harness("screwdriver", screwdriver)
    h.core.on_lease("cell_sequencer")
    start(h)
    _, stop, _, _ = step_until_stop(
        h, lambda hh, k: all_inputs(hh, k, lease="cell_sequencer" if k < TRIGGER_CYCLE else "other"))
    assert stop.reason == StopReason.CLIENT_LOST


def test_unleased_operation_and_lease_off(make_harness, screwdriver):
    """No lease fresh at the start: not leased (a client without a lease is watched by its
    feedback subscription only); timeout 0: leases are ignored."""
    h = make_harness("screwdriver", screwdriver)
    h.core.on_lease("cell_sequencer")
    h.clock.t += 1.0
    h.feed_quiet()
    start(h)
    assert h.core.lease_holders == ()
    h.run(lambda hh: np.zeros(6))
    assert h.core.result.success, h.core.result.failure_reason
    off = make_harness("screwdriver", screwdriver, client_lease_timeout_s=0.0)
    off.core.on_lease("cell_sequencer")
    start(off)
    assert off.core.lease_holders == ()
    with pytest.raises(IiwaBridgeError, match="client_lease_timeout_s"):
        make_harness("screwdriver", screwdriver, client_lease_timeout_s=-1.0)


def test_lease_is_not_judged_while_a_stalled_loop_settles(make_harness, screwdriver):
    h = make_harness("screwdriver", screwdriver)
    h.core.on_lease("cell_sequencer")
    start(h)
    for i in range(TRIGGER_CYCLE):
        h.clock.t += DT
        all_inputs(h, i, lease="cell_sequencer")
        assert h.core.step() is None
    h.clock.t += 0.7                                      # the bridge stalled, > 0.5 s lease
    settle = h.core.config.control.stall_settle_s
    resumed = h.clock.t
    while h.clock.t - resumed < settle - 1e-9:
        assert h.core.step() is None
        all_inputs(h, 0, lease="cell_sequencer")          # the queued renewals arrive
        h.clock.t += DT
    assert h.core.step() is None and h.core.running


def test_client_gone_stops_in_the_next_cycle_even_while_settling(make_harness, screwdriver):
    h = make_harness("screwdriver", screwdriver)
    h.core.client_gone("ignored while idle")
    start(h)
    i, stop, q0, q1 = step_until_stop(
        h, lambda hh, k: (all_inputs(hh, k),
                          hh.core.client_gone("feedback subscriber gone") if k == TRIGGER_CYCLE else None))
    assert i == TRIGGER_CYCLE and stop.reason == StopReason.CLIENT_LOST
    assert stop.message == "feedback subscriber gone"
    np.testing.assert_array_equal(q0, q1)
    start(h)                                              # the next operation starts clean
    h.clock.t += DT
    all_inputs(h, 0)
    assert h.core.step() is None and h.core.running
