"""The safety guard: each rule fires on its own and not otherwise."""
import numpy as np
import pytest

from iiwa_bridge.command_guard import CommandGuard, GuardState, StopReason
from iiwa_bridge.config import LimitsConfig

LIMITS = LimitsConfig(max_force_n=50.0, max_torque_nm=5.0, max_external_force_n=30.0,
                      max_external_torque_nm=8.0, ft_timeout_s=0.2,
                      workspace_min_m=(0.2, -0.4, 0.05), workspace_max_m=(0.8, 0.4, 0.8))


def ok_state(**kw):
    base = dict(now_s=10.0, wrench=np.zeros(6), wrench_time_s=9.99, fault_active=False,
                tcp_position_world=np.array([0.5, 0.0, 0.3]), external_wrench=np.zeros(6),
                fixture_state_time_s=9.95)
    base.update(kw)
    return GuardState(**base)


@pytest.fixture
def guard():
    return CommandGuard(LIMITS)


def test_nominal_state_passes(guard):
    assert guard.check(ok_state()) is None
    assert guard.check(ok_state(wrench=np.array([30, 30, 0, 2, 2, 2.0]))) is None   # |F| 42.4 < 50


@pytest.mark.parametrize("override, reason", [
    ({"wrench": np.array([40.0, 30.0, 10.0, 0, 0, 0])}, StopReason.FORCE_LIMIT),   # |F| 51 N
    ({"wrench": np.array([0, 0, 0, 3.0, 3.0, 3.0])}, StopReason.TORQUE_LIMIT),     # |M| 5.2 N·m
    ({"fault_active": True, "fault_description": "vacuum_lost (hand 2)"}, StopReason.FIXTURE_FAULT),
    ({"wrench_time_s": 9.7}, StopReason.FT_TIMEOUT),                               # 0.3 s old
    ({"wrench_time_s": None, "wrench": None}, StopReason.FT_TIMEOUT),
    ({"fixture_state_time_s": 9.6}, StopReason.FIXTURE_STATE_TIMEOUT),             # 0.4 s > 0.3 s
    ({"fixture_state_time_s": None}, StopReason.FIXTURE_STATE_TIMEOUT),
    ({"lease_time_s": 9.4}, StopReason.CLIENT_LOST),                               # 0.6 s > 0.5 s
    ({"client_gone": "feedback subscriber gone"}, StopReason.CLIENT_LOST),
    ({"tcp_position_world": np.array([0.5, 0.0, 0.04])}, StopReason.WORKSPACE),
    ({"tcp_position_world": np.array([0.81, 0.0, 0.3])}, StopReason.WORKSPACE),
    ({"external_wrench": np.array([0, 0, 31.0, 0, 0, 0])}, StopReason.EXTERNAL_FORCE_LIMIT),
    ({"external_wrench": np.array([0, 0, 0, 0, 8.5, 0])}, StopReason.EXTERNAL_TORQUE_LIMIT),
])
def test_each_rule_stops(guard, override, reason):
    stop = guard.check(ok_state(**override))
    assert stop is not None and stop.reason == reason
    assert reason.value in str(stop)


def test_fault_has_priority_and_messages_carry_values(guard):
    stop = guard.check(ok_state(fault_active=True, wrench=np.array([100.0, 0, 0, 0, 0, 0])))
    assert stop.reason == StopReason.FIXTURE_FAULT
    stop = guard.check(ok_state(wrench=np.array([60.0, 0, 0, 0, 0, 0])))
    assert "60.00 N" in stop.message and "50.0 N" in stop.message


def test_ft_timeout_can_be_disabled_for_sensorless_simulation():
    guard = CommandGuard(LIMITS, require_ft=False)
    assert guard.check(ok_state(wrench=None, wrench_time_s=None)) is None


def test_timeouts_are_not_judged_while_the_loop_catches_up(guard):
    """After the bridge's own stall the inputs are still queued: no timeout may fire, while a
    state that is not a timeout (a vanished client, a limit) still stops."""
    stale = ok_state(wrench_time_s=9.0, fixture_state_time_s=9.0, lease_time_s=9.0)
    assert guard.check(stale, judge_timeouts=False) is None
    gone = ok_state(client_gone="feedback subscriber gone")
    assert guard.check(gone, judge_timeouts=False).reason == StopReason.CLIENT_LOST


def test_order_fixture_silence_before_ft_and_client():
    """A dead fixture supervisor is named before the F/T timeout and a lost client."""
    guard = CommandGuard(LIMITS)
    stop = guard.check(ok_state(fixture_state_time_s=9.0, wrench_time_s=9.0, lease_time_s=9.0))
    assert stop.reason == StopReason.FIXTURE_STATE_TIMEOUT
    stop = guard.check(ok_state(wrench_time_s=9.0, lease_time_s=9.0))
    assert stop.reason == StopReason.FT_TIMEOUT


def test_fixture_state_and_lease_checks_can_be_disabled():
    guard = CommandGuard(LIMITS, require_fixture_state=False, client_lease_timeout_s=0.0)
    assert guard.check(ok_state(fixture_state_time_s=None, lease_time_s=1.0)) is None
    assert CommandGuard(LIMITS).check(ok_state(lease_time_s=None)) is None   # not leased
