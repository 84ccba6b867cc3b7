"""Goal and command validation (plain library, no bus, no ROS): every field, its name and value
in the reason, and what a valid goal resolves to."""
import math

import pytest

from balloon_hand_io.errors import BalloonHandIoError, GoalValidationError
from balloon_hand_io.validation import (MAX_TIMEOUT_S, LayoutHand, check_timeout, validate_apply_goal,
                                        validate_grip_goal, validate_hand_command)

NAN, INF = math.nan, math.inf


def _hands(*zs, ids=(1, 2, 3)):
    return [LayoutHand(i, 0.01 * i, 0.0, z) for i, z in zip(ids, zs)]


def test_a_valid_apply_goal_resolves_module_heights(fast_config):
    offset = fast_config.modules.height_offset_m
    heights, timeout = validate_apply_goal(_hands(0.0, 0.01, -0.005), 0.0, fast_config)
    assert heights == pytest.approx({1: offset, 2: offset + 0.01, 3: offset - 0.005})
    assert timeout is None                                       # 0 = the default
    assert validate_apply_goal(_hands(0.0, ids=(2,)), 2.5, fast_config)[1] == 2.5


@pytest.mark.parametrize("hands, timeout, message", [
    (_hands(0.0, 0.0, 0.0), NAN, "invalid goal: timeout_s = nan: must be a finite number >= 0 s"),
    (_hands(0.0, 0.0, 0.0), INF, "invalid goal: timeout_s = inf: must be a finite number >= 0 s"),
    (_hands(0.0, 0.0, 0.0), -1.0, "invalid goal: timeout_s = -1.0: must be a finite number >= 0 s"),
    (_hands(0.0, 0.0, 0.0), MAX_TIMEOUT_S + 1, "invalid goal: timeout_s = 601.0: must be at most 600 s"),
    ([], 0.0, "invalid goal: layout.hands = []: no hand to apply"),
    (_hands(0.0, ids=(7,)), 0.0, "invalid goal: layout.hands[0].id = 7: unknown hand: this fixture has hands [1, 2, 3]"),
    (_hands(0.0, 0.0, ids=(2, 2)), 0.0, "invalid goal: layout.hands[1].id = 2: hand appears twice in the layout"),
    ([LayoutHand(1, NAN, 0.0, 0.0)], 0.0, "invalid goal: layout.hands[0].position.x = nan: must be a finite number [m]"),
    ([LayoutHand(1, 0.0, INF, 0.0)], 0.0, "invalid goal: layout.hands[0].position.y = inf: must be a finite number [m]"),
    ([LayoutHand(1, 0.0, 0.0, -INF)], 0.0, "invalid goal: layout.hands[0].position.z = -inf: must be a finite"),
    ([LayoutHand(1, 12.0, 0.0, 0.0)], 0.0, "invalid goal: layout.hands[0].position.x = 12.0: more than 5 m"),
    (_hands(0.0, 0.5, 0.0), 0.0, "invalid goal: layout.hands[1].position.z = 0.5: hand 2: module height 0.5500 m "
                                 "(z + height_offset_m 0.0500 m) is outside the limits [0.0000, 0.1200] m"),
    (_hands(-0.06), 0.0, "invalid goal: layout.hands[0].position.z = -0.06: hand 1: module height -0.0100 m"),
])
def test_each_bad_apply_goal_field_is_named_with_its_value(fast_config, hands, timeout, message):
    with pytest.raises(GoalValidationError) as err:
        validate_apply_goal(hands, timeout, fast_config)
    assert str(err.value).startswith(message), str(err.value)
    assert isinstance(err.value, BalloonHandIoError)


def test_the_source_of_the_layout_is_named(fast_config):
    with pytest.raises(GoalValidationError, match=r"^invalid goal: fixture/layout.hands\[0\].position.z = nan"):
        validate_apply_goal([LayoutHand(1, 0.0, 0.0, NAN)], 0.0, fast_config, "fixture/layout")


def test_a_valid_grip_goal(fast_config):
    assert validate_grip_goal(True, [], 0.0, 0.0, False, fast_config) == ([1, 2, 3], None, None)
    assert validate_grip_goal(True, [3, 1], 50000.0, 1.5, False, fast_config) == ([3, 1], 50000.0, 1.5)
    assert validate_grip_goal(False, [2], 0.0, 0.0, True, fast_config) == ([2], None, None)


@pytest.mark.parametrize("args, message", [
    ((True, [4], 0.0, 0.0, False), "invalid goal: hand_ids[0] = 4: unknown hand: this fixture has hands [1, 2, 3]"),
    ((True, [0], 0.0, 0.0, False), "invalid goal: hand_ids[0] = 0: unknown hand"),
    ((True, [1, 1], 0.0, 0.0, False), "invalid goal: hand_ids[1] = 1: hand appears twice"),
    ((True, [], NAN, 0.0, False), "invalid goal: threshold_pa = nan: must be a finite number >= 0 Pa"),
    ((True, [], -40000.0, 0.0, False), "invalid goal: threshold_pa = -40000.0: must be a finite number >= 0 Pa"),
    ((True, [], 100.0, 0.0, False), "invalid goal: threshold_pa = 100.0: must be 0 (the default) or in [25000, 101325] Pa"),
    ((True, [], 2e5, 0.0, False), "invalid goal: threshold_pa = 200000.0: must be 0 (the default) or in"),
    ((True, [], 0.0, NAN, False), "invalid goal: timeout_s = nan: must be a finite number >= 0 s"),
    ((False, [], 0.0, -0.5, True), "invalid goal: timeout_s = -0.5: must be a finite number >= 0 s"),
    ((True, [], 0.0, 1e9, False), "invalid goal: timeout_s = 1000000000.0: must be at most 600 s"),
    ((True, [], 0.0, 0.0, True), "invalid goal: release_holding = True: only with grip=false"),
])
def test_each_bad_grip_goal_field_is_named_with_its_value(fast_config, args, message):
    with pytest.raises(GoalValidationError) as err:
        validate_grip_goal(*args, fast_config)
    assert str(err.value).startswith(message), str(err.value)


def test_hand_commands(fast_config):
    assert validate_hand_command(2, True, 0.042, 0, fast_config) == (2, 0.042, None)
    assert validate_hand_command(1, False, NAN, 3, fast_config) == (1, None, 3)    # height unused without move
    for args, message in [
        ((9, False, 0.0, 1), "invalid command: hand_id = 9: unknown hand"),
        ((1, True, NAN, 0), "invalid command: height = nan: must be a finite number [m]"),
        ((1, True, 0.5, 0), "invalid command: height = 0.5: hand 1: module height 0.5000 m is outside the limits"),
        ((1, False, 0.0, 4), "invalid command: valve = 4: must be one of 0 (KEEP), 1 (VACUUM), 2 (RELEASE), 3 (BLOW_OFF)"),
    ]:
        with pytest.raises(GoalValidationError) as err:
            validate_hand_command(*args, fast_config)
        assert str(err.value).startswith(message), str(err.value)


def test_check_timeout():
    assert check_timeout(0.0) is None and check_timeout(3) == 3.0
    with pytest.raises(GoalValidationError, match=r"^invalid goal: timeout_s = True"):
        check_timeout(True)
