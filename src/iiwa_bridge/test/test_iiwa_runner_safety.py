"""Every safety stop of the control loop fires and stops motion within one control cycle."""
import time

import numpy as np
import pytest

from iiwa_bridge.command_guard import StopReason
from iiwa_bridge.config import BridgeConfig, LimitsConfig
from iiwa_bridge.errors import InvalidGoalError, MotionError
from iiwa_bridge.runner import OperationGoal
from iiwa_bridge.sim.virtual_screwdriver import VirtualScrewdriver
from iiwa_bridge.tools.adapters import ScrewdriverTool
from iiwa_bridge.tools.onrobot_screwdriver import OnRobotScrewdriver

TRIGGER_CYCLE = 20          # well inside the approach move


@pytest.fixture(scope="module")
def screwdriver():
    with VirtualScrewdriver(feed_rate_m_s=0.01, torque_build_s=0.05) as sim:
        yield sim, ScrewdriverTool(OnRobotScrewdriver(sim.url))


def run_until_stop(h, trigger, wrench_fn=None, cycles=400):
    """Step the approach; call ``trigger(h)`` before cycle TRIGGER_CYCLE; return the stop cycle."""
    dt = h.core.config.control.period_s
    moving_before = None
    for i in range(cycles):
        h.clock.t += dt
        if i == TRIGGER_CYCLE:
            trigger(h)
        w = np.zeros(6) if wrench_fn is None else wrench_fn(h, i)
        if w is not None:
            h.core.on_wrench(w)
        q_before = h.arm.state().q
        stop = h.core.step(dt)
        q_after = h.arm.state().q
        if i == TRIGGER_CYCLE - 1:
            moving_before = float(np.max(np.abs(q_after - q_before)))
        if stop is not None:
            return i, stop, q_before, q_after, moving_before
    raise AssertionError("no stop")


def assert_stopped_in_cycle(h, q_before, q_after, moving_before, extra_cycles=30):
    assert moving_before > 1e-5                          # the arm was really moving
    np.testing.assert_array_equal(q_after, q_before)     # no motion in the stopping cycle
    for _ in range(extra_cycles):                        # and none afterwards
        h.clock.t += 0.01
        h.core.on_wrench(np.zeros(6))
        h.core.step()
    np.testing.assert_array_equal(h.arm.state().q, q_before)
    assert not h.core.running


def start(h, kind="screw_removal"):
    h.core.start(OperationGoal(kind, target=(0.0, 0.0, 0.0), force=18.0))


@pytest.mark.parametrize("reason, wrench", [
    (StopReason.FORCE_LIMIT, [90.0, 90.0, 0, 0, 0, 0]),          # |F| 127 N > 120 N
    (StopReason.TORQUE_LIMIT, [0, 0, 0, 0, 12.5, 0]),            # |M| 12.5 N·m > 12 N·m
])
def test_fixture_wrench_limit_stops_in_the_same_cycle(make_harness, screwdriver, reason, wrench):
    h = make_harness("screwdriver", screwdriver[1])
    start(h)
    big = np.array(wrench, dtype=float)
    i, stop, q0, q1, moving = run_until_stop(
        h, lambda hh: None, lambda hh, k: big if k >= TRIGGER_CYCLE else np.zeros(6))
    assert i == TRIGGER_CYCLE and stop.reason == reason
    assert_stopped_in_cycle(h, q0, q1, moving)
    assert h.core.result.failure_reason.startswith(reason.value)
    assert h.core.result.peak_abs == pytest.approx(np.abs(big))    # the offending sample counts


def test_limit_is_on_the_wrench_minus_the_baseline(make_harness, screwdriver):
    """A 100 N static preload at the start is baseline, not load: no stop for +15 N on top."""
    h = make_harness("screwdriver", screwdriver[1])
    preload = np.array([0, 0, -100.0, 0, 0, 0])
    h.feed_quiet(60, preload)
    start(h)
    h.run(lambda hh: preload + np.array([15.0, 0, 0, 0, 0, 0]))
    assert h.core.result.success, h.core.result.failure_reason
    assert h.core.result.peak_abs[0] == pytest.approx(15.0)


def test_fixture_fault_interlock(make_harness, screwdriver):
    h = make_harness("screwdriver", screwdriver[1])
    start(h)
    i, stop, q0, q1, moving = run_until_stop(h, lambda hh: hh.core.on_fault(True, "vacuum_lost (hand 2)"))
    assert i == TRIGGER_CYCLE and stop.reason == StopReason.FIXTURE_FAULT
    assert "vacuum_lost" in h.core.result.failure_reason
    assert_stopped_in_cycle(h, q0, q1, moving)
    with pytest.raises(MotionError, match="fixture fault active"):
        start(h)                                          # latched: no new motion
    h.core.on_fault(False)
    start(h)
    assert h.core.running


def test_ft_timeout_stops_one_cycle_after_the_deadline(make_harness, screwdriver):
    h = make_harness("screwdriver", screwdriver[1])
    start(h)
    timeout = h.core.config.limits.ft_timeout_s
    i, stop, q0, q1, moving = run_until_stop(
        h, lambda hh: None, lambda hh, k: None if k >= TRIGGER_CYCLE else np.zeros(6))
    assert stop.reason == StopReason.FT_TIMEOUT
    # last sample at cycle TRIGGER_CYCLE - 1; the stop is the first cycle past the timeout
    # (the deadline falls on a cycle boundary: float rounding decides which side)
    n = int(round(timeout / 0.01))
    assert TRIGGER_CYCLE - 1 + n <= i <= TRIGGER_CYCLE - 1 + n + 1
    assert_stopped_in_cycle(h, q0, q1, moving)


def test_a_late_ft_stream_holds_the_motion_and_the_operation_goes_on(make_harness, screwdriver):
    """A 0.2 s gap in the F/T stream (above input_hold_s 0.15 s, below ft_timeout_s 0.25 s): the
    arm rests from the hold on, nothing is commanded while the load is unobserved, and the
    operation continues and succeeds when the samples come back."""
    h = make_harness("screwdriver", screwdriver[1])
    lim = h.core.config.limits
    assert lim.input_hold_s < 0.2 < lim.ft_timeout_s
    start(h)
    gap = range(TRIGGER_CYCLE, TRIGGER_CYCLE + 20)             # 20 cycles of 10 ms: no sample
    seen = []

    def wrench(hh):
        k = len(hh.cycles)
        seen.append(k)
        return None if k in gap else np.zeros(6)
    h.run(wrench)
    assert h.core.result.success, h.core.result.failure_reason
    assert h.core.input_holds == 1
    q = [c.q for c in h.cycles]
    # from one cycle after the hold begins (the last setpoint, one period ahead, is reached)
    # to the end of the gap the arm does not move; before and after it does
    first_held = TRIGGER_CYCLE + int(round(lim.input_hold_s / 0.01)) + 1
    for k in range(first_held + 1, gap.stop):
        np.testing.assert_array_equal(q[k], q[first_held])
    assert np.max(np.abs(q[TRIGGER_CYCLE] - q[TRIGGER_CYCLE - 1])) > 1e-5
    assert np.max(np.abs(q[gap.stop + 2] - q[gap.stop - 1])) > 1e-5
    # the hold is reported in the one cycle it began (the node logs it once), not after it
    assert h.core.just_held is None


def test_the_hold_must_be_below_both_timeouts():
    with pytest.raises(ValueError, match="input_hold_s 0.3 must be below"):
        LimitsConfig(input_hold_s=0.3)
    LimitsConfig(input_hold_s=0.2)


def test_workspace_box(make_harness, screwdriver):
    narrow = BridgeConfig(limits=LimitsConfig(workspace_max_m=(0.9, 0.5, 0.225)))
    h = make_harness("screwdriver", screwdriver[1], narrow)
    tcp_z0 = (h.core.world_T_base * h.tcp(h.arm.state().q)).translation[2]
    assert tcp_z0 < 0.225                                # starts inside; the approach rises
    # a goal whose approach lies outside the box is refused before anything moves ...
    with pytest.raises(InvalidGoalError, match=r"invalid goal: target = \[0.0, 0.0, 0.0\]: the approach"):
        start(h)
    assert not h.core.running and not h.arm.commanded
    # ... so the guard's box stands for motion that leaves it anyway: the box shrinks under a
    # valid goal (settings change only between operations in the node; the core allows it)
    h.core.update_config(BridgeConfig())
    start(h)
    h.core.update_config(narrow)
    _, stop, q0, q1, moving = run_until_stop(h, lambda hh: None, cycles=2000)
    assert stop.reason == StopReason.WORKSPACE
    z = (h.core.world_T_base * h.tcp(q1)).translation[2]
    assert 0.225 < z < 0.225 + 0.1 * 0.01 + 1e-9         # at most one cycle of travel outside
    np.testing.assert_array_equal(q0, q1)


def test_external_wrench_estimate(make_harness, screwdriver):
    h = make_harness("screwdriver", screwdriver[1])
    start(h)

    def trigger(hh):
        hh.arm.external = [0, 0, 70.0, 0, 0, 0]
    i, stop, q0, q1, moving = run_until_stop(h, trigger)
    assert i == TRIGGER_CYCLE and stop.reason == StopReason.EXTERNAL_FORCE_LIMIT
    assert_stopped_in_cycle(h, q0, q1, moving)


def test_disarm_and_cancel(make_harness, screwdriver):
    h = make_harness("screwdriver", screwdriver[1])
    start(h)
    i, stop, q0, q1, moving = run_until_stop(h, lambda hh: hh.arm.arm(False))
    assert i == TRIGGER_CYCLE and stop.reason == StopReason.DISARMED
    np.testing.assert_array_equal(q0, q1)
    with pytest.raises(MotionError, match="disarmed"):
        start(h)
    h.arm.arm(True)
    start(h)
    i, stop, q0, q1, moving = run_until_stop(h, lambda hh: hh.core.cancel())
    assert i == TRIGGER_CYCLE and stop.reason == StopReason.CANCELED
    assert_stopped_in_cycle(h, q0, q1, moving)


def test_stop_during_tool_work_stops_the_tool(make_harness, screwdriver):
    sim, tool = screwdriver
    h = make_harness("screwdriver", tool)
    start(h)
    h.run(lambda hh: np.zeros(6) if hh.core.phase not in ("press", "loosen") or not sim.busy()
          else np.array([0, 0, 0, 0, 0, 20.0]))
    assert h.core.result.failure_reason.startswith("torque_limit")
    deadline = time.monotonic() + 2.0
    while sim.busy() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not sim.busy()                                # sd_stop reached the tool
    assert any(kind == "loosen" for kind, _ in sim.commands)


def test_no_baseline_without_ft_data(make_harness, screwdriver):
    h = make_harness("screwdriver", screwdriver[1])
    h.clock.t += 5.0                                    # the quiet samples are now old
    with pytest.raises(MotionError, match="not enough fresh F/T samples"):
        start(h)
    assert not h.arm.commanded


def test_stale_arm_state_stops(make_harness, screwdriver):
    """A real driver that stops publishing joint states: motion stops once they are too old."""
    from iiwa_bridge.backend.base import ArmState
    h = make_harness("screwdriver", screwdriver[1])
    frozen = {}
    original = type(h.arm).state

    def state(self=h.arm):
        s = original(self)
        if "t" in frozen:
            return ArmState(frozen["t"], s.q, s.dq)
        return s
    h.arm.state = state
    start(h)
    i, stop, q0, q1, moving = run_until_stop(h, lambda hh: frozen.setdefault("t", hh.clock.t))
    assert stop.reason == StopReason.ARM_STATE_TIMEOUT
    assert TRIGGER_CYCLE + 20 <= i <= TRIGGER_CYCLE + 21          # 0.2 s joint_state_timeout_s
    np.testing.assert_array_equal(q0, q1)


def test_result_times_each_phase(make_harness, screwdriver):
    """The result lists the phases in the order they ran, each with the time spent in it."""
    h = make_harness("screwdriver", screwdriver[1])
    start(h)
    seen = []
    h.run(on_cycle=lambda hh, i: seen.append(hh.core.phase) if not seen or seen[-1] != hh.core.phase else None)
    result = h.core.result
    assert result.success, result.failure_reason
    names = [name for name, _ in result.phases]
    assert names[0] == "start" and names[1:] == [p for p in seen if p != "start"][:len(names) - 1]
    assert {"approach", "descend", "retract"} <= set(names)
    assert all(dt >= 0 for _, dt in result.phases)
    assert sum(dt for _, dt in result.phases) == pytest.approx(result.duration_s)



@pytest.mark.parametrize("samples_arrive", [True, False])
def test_a_stalled_loop_rests_until_its_inputs_caught_up(make_harness, screwdriver, samples_arrive):
    """The loop is not run for 0.4 s (longer than the 0.25 s F/T timeout). The samples that queued
    meanwhile are not taken yet, so for ``stall_settle_s`` it neither stops nor moves; then it goes
    on, or, if still no sample came, the F/T timeout stops it."""
    h = make_harness("screwdriver", screwdriver[1])
    start(h)
    ctl = h.core.config.control
    for _ in range(TRIGGER_CYCLE):
        h.clock.t += ctl.period_s
        h.core.on_wrench(np.zeros(6))
        assert h.core.step() is None
    q_rest = h.arm.state().q.copy()
    h.clock.t += 0.4                                        # not scheduled
    resumed = h.clock.t
    held = []
    while h.clock.t - resumed < ctl.stall_settle_s - 1e-9:
        held.append(h.core.step())
        np.testing.assert_array_equal(h.arm.state().q, q_rest)          # resting
        if samples_arrive:
            h.core.on_wrench(np.zeros(6))                   # the queued samples are worked off
        h.clock.t += ctl.period_s
    assert len(held) >= 5 and not any(held) and h.core.stall_guard.stalls == 1
    stop = h.core.step()
    if samples_arrive:
        assert stop is None and h.core.running
        assert not np.array_equal(h.arm.state().q, q_rest)                # moving again
    else:
        assert stop is not None and stop.reason == StopReason.FT_TIMEOUT


def test_limits_still_stop_while_a_stalled_loop_rests(make_harness, screwdriver):
    h = make_harness("screwdriver", screwdriver[1])
    start(h)
    dt = h.core.config.control.period_s
    for _ in range(TRIGGER_CYCLE):
        h.clock.t += dt
        h.core.on_wrench(np.zeros(6))
        h.core.step()
    h.clock.t += 0.4
    assert h.core.step() is None                            # resting after the stall
    h.core.on_wrench(np.array([0, 0, -130.0, 0, 0, 0]))     # a queued sample over the 120 N limit
    h.clock.t += dt
    stop = h.core.step()
    assert stop is not None and stop.reason == StopReason.FORCE_LIMIT
    assert not h.core.stall_guard.may_judge(h.clock.t)      # still inside the hold
