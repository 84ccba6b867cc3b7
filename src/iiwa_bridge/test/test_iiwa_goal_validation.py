"""Goal validation (goal_validation.py) and the runner's robustness, without ROS: every field's
rules with the reason naming the field and the value; a refused goal moves nothing and calls no
tool; an unexpected exception inside a cycle ends that operation with internal_error, holds the
arm, and the next goal runs; long tool waits are reported by what they wait for."""
import math
import re

import numpy as np
import pinocchio as pin
import pytest

from iiwa_bridge import runner
from iiwa_bridge.command_guard import StopReason
from iiwa_bridge.config import BridgeConfig, LimitsConfig, load_cell_geometry
from iiwa_bridge.errors import InvalidGoalError, MotionError
from iiwa_bridge.goal_validation import GoalValidator, validate_goal
from iiwa_bridge.motions.cartesian import plan_cartesian_move
from iiwa_bridge.motions.primitives import MotionContext
from iiwa_bridge.runner import OperationGoal
from iiwa_bridge.sim.virtual_screwdriver import VirtualScrewdriver
from iiwa_bridge.tools.adapters import ScrewdriverTool
from iiwa_bridge.tools.onrobot_screwdriver import OnRobotScrewdriver

NAN, INF = math.nan, math.inf
GEO = load_cell_geometry()


def reason_of(goal: OperationGoal, config: BridgeConfig | None = None) -> InvalidGoalError:
    with pytest.raises(InvalidGoalError) as info:
        validate_goal(goal, config or BridgeConfig(), GEO)
    return info.value


# (field, goal, the reason's exact text after "invalid goal: ")
CASES = [
    ("kind", OperationGoal("drill"),
     "kind = 'drill': must be one of ['screw_removal', 'tightening', 'component_removal', 'directional', "
     "'product_hold', 'product_lift', 'product_place', 'product_release']"),
    ("max_displacement", OperationGoal("product_lift", direction=(0, 0, 1), max_displacement=0.0),
     "max_displacement = 0.0: the lift must be > 0 and at most the bridge's handling.max_lift_m 0.05 m"),
    ("max_displacement", OperationGoal("product_lift", direction=(0, 0, 1), max_displacement=0.2),
     "max_displacement = 0.2: the lift must be > 0 and at most the bridge's handling.max_lift_m 0.05 m"),
    ("max_displacement", OperationGoal("product_place", max_displacement=0.5),
     "max_displacement = 0.5: the descent must be at most 0.08 m (handling.max_lift_m + default_place_travel_m)"),
    ("target", OperationGoal("product_hold", target=(0.0, 0.0, 1.0)),
     "target = [0.0, 0.0, 1.0]: the target is at [0.55, 0.0, 1.2] m (world), outside the workspace "
     "box [0.15, -0.5, 0.02]..[0.9, 0.5, 0.9] m"),
    ("name", OperationGoal("directional", name="up"), "name = 'up': must be a directional test, one of "
     "['a-n', 'a-p', 'b-n', 'b-p', 'c-n', 'c-p', 'x-n', 'x-p', 'y-n', 'y-p', 'z-p']"),
    ("name", OperationGoal("directional", name="z-n"),
     "name = 'z-n': z-n is excluded: it only compresses the balloon hands and their linear modules"),
    ("target", OperationGoal("screw_removal", target=(NAN, 0.0, 0.0)),
     "target = [nan, 0.0, 0.0]: must be three finite numbers [m, object frame]"),
    ("target", OperationGoal("tightening", target=(0.0, -INF, 0.0)),
     "target = [0.0, -inf, 0.0]: must be three finite numbers [m, object frame]"),
    ("target", OperationGoal("screw_removal", target=(0.0, 0.0, 1.0)),
     "target = [0.0, 0.0, 1.0]: the target is at [0.55, 0.0, 1.2] m (world), outside the workspace "
     "box [0.15, -0.5, 0.02]..[0.9, 0.5, 0.9] m"),
    ("target", OperationGoal("directional", name="x-p", target=(0.0, 0.0, 0.68)),
     "target = [0.0, 0.0, 0.68]: the approach above it is at [0.55, 0.0, 0.93] m (world), outside "
     "the workspace box [0.15, -0.5, 0.02]..[0.9, 0.5, 0.9] m"),
    ("target", OperationGoal("component_removal", target=(0.0, 0.0, -0.17), direction=(0, 0, 1)),
     "target = [0.0, 0.0, -0.17]: the target is 0.010 m below the worktable surface"),
    ("direction", OperationGoal("component_removal", direction=(NAN, 0.0, 1.0)),
     "direction = [nan, 0.0, 1.0]: must be three finite numbers [m, object frame]"),
    ("direction", OperationGoal("screw_removal", direction=(0.0, 0.0, -INF)),
     "direction = [0.0, 0.0, -inf]: must be three finite numbers [m, object frame]"),
    ("direction", OperationGoal("component_removal", direction=(0.0, 0.0, 0.0)),
     "direction = [0.0, 0.0, 0.0]: must be a non-zero pull direction (|d| >= 1e-06) for component_removal"),
    ("direction", OperationGoal("component_removal", target=(0.33, 0.0, 0.0), direction=(1.0, 0.0, 0.0)),
     "direction = [1.0, 0.0, 0.0]: the end of the pull is at [0.91, 0.0, 0.2] m (world), outside ..."),
    ("force", OperationGoal("screw_removal", force=NAN), "force = nan: must be a finite number >= 0 N"),
    ("force", OperationGoal("component_removal", direction=(0, 0, 1), force=INF),
     "force = inf: must be a finite number >= 0 N"),
    ("force", OperationGoal("directional", name="x-p", force=-1.0), "force = -1.0: must be a finite number >= 0 N"),
    ("force", OperationGoal("screw_removal", force=50.0),
     "force = 50.0: must be 0 (default 18.0 N) or within the screwdriver's 18..30 N"),
    ("force", OperationGoal("tightening", force=10.0),
     "force = 10.0: must be 0 (default 18.0 N) or within the screwdriver's 18..30 N"),
    ("force", OperationGoal("component_removal", direction=(0, 0, 1), force=500.0),
     "force = 500.0: pull force limit must be at most the bridge's limits.max_force_n 120.0 N"),
    ("torque", OperationGoal("tightening", torque=NAN), "torque = nan: must be a finite number >= 0 N·m (0 = default)"),
    ("torque", OperationGoal("tightening", torque=-0.5), "torque = -0.5: must be a finite number >= 0 N·m (0 = default)"),
    ("torque", OperationGoal("tightening", torque=8.0),
     "torque = 8.0: must be 0 (default 0.5 N·m) or at most 5 N·m (the screwdriver's 5 N·m, the "
     "bridge's limits.max_torque_nm 12.0 N·m)"),
    ("torque", OperationGoal("screw_removal", torque=INF),
     "torque = inf: must be a finite number (N·m; ignored by screw_removal)"),
    ("rate", OperationGoal("directional", name="x-p", rate=NAN),
     "rate = nan: must be a finite number >= 0 m/s (0 = default)"),
    ("rate", OperationGoal("directional", name="a-p", rate=INF),
     "rate = inf: must be a finite number >= 0 rad/s (0 = default)"),
    ("rate", OperationGoal("screw_removal", rate=-0.1),
     "rate = -0.1: must be a finite number >= 0 m/s or rad/s (ignored by screw_removal)"),
    ("rate", OperationGoal("directional", name="x-p", rate=0.5),
     "rate = 0.5: must be at most the bridge's motion.max_linear_speed_m_s 0.1 m/s (0 = default)"),
    ("rate", OperationGoal("directional", name="c-n", rate=0.6),
     "rate = 0.6: must be at most the bridge's motion.max_angular_speed_rad_s 0.5 rad/s (0 = default)"),
    ("max_displacement", OperationGoal("directional", name="x-p", max_displacement=NAN),
     "max_displacement = nan: must be a finite number >= 0 m (0 = default)"),
    ("max_displacement", OperationGoal("directional", name="b-p", max_displacement=-0.1),
     "max_displacement = -0.1: must be a finite number >= 0 rad (0 = default)"),
    ("max_displacement", OperationGoal("directional", name="x-p", max_displacement=0.5),
     "max_displacement = 0.5: must be at most the bridge's directional.max_translation_bound_m 0.1 m "
     "(0 = default)"),
    ("max_displacement", OperationGoal("directional", name="a-n", max_displacement=2.0),
     "max_displacement = 2.0: must be at most the bridge's directional.max_rotation_bound_rad 1.0 rad "
     "(0 = default)"),
    ("max_displacement", OperationGoal("directional", name="x-p", target=(0.3, 0.0, 0.0),
                                       max_displacement=0.06),
     "max_displacement = 0.06: the end of the x-p load is at [0.91, 0.0, 0.2] m (world), outside ..."),
]


@pytest.mark.parametrize("field, goal, reason", CASES, ids=[f"{c[0]}-{i}" for i, c in enumerate(CASES)])
def test_each_rule_names_the_field_and_the_value(field, goal, reason):
    err = reason_of(goal)
    assert err.field == field
    text = str(err)
    if reason.endswith("..."):       # the box in the tail is the same as in the cases above
        assert text.startswith("invalid goal: " + reason[:-4].rstrip()), text
    else:
        assert text == "invalid goal: " + reason


def test_the_first_broken_rule_is_the_reason():
    """Ordered like the guard: kind, name, target, direction, force, torque, rate, max_displacement."""
    everything_wrong = OperationGoal("directional", name="up", target=(NAN, 0, 0), direction=(NAN, 0, 0),
                                     force=NAN, torque=NAN, rate=NAN, max_displacement=NAN)
    assert reason_of(everything_wrong).field == "name"
    for field in ("target", "direction", "force", "torque", "rate", "max_displacement"):
        goal = OperationGoal("directional", name="x-p", target=(0, 0, 0), direction=(0, 0, 0))
        for later in ("target", "direction", "force", "torque", "rate", "max_displacement")[
                ("target", "direction", "force", "torque", "rate", "max_displacement").index(field):]:
            setattr(goal, later, (NAN, 0.0, 0.0) if later in ("target", "direction") else NAN)
        assert reason_of(goal).field == field


@pytest.mark.parametrize("goal", [
    # what the cell_sequencer sends: screw ops carry direction (0, 0, -1), the product's |force|
    # and |torque| and the sequencer's directional rate; components a unit pull and the table's
    # torque; directional tests the test's axis
    OperationGoal("screw_removal", "removal", (0.01, -0.02, 0.0), (0, 0, -1), 18.0, 0.5, 0.004),
    OperationGoal("tightening", "tightening", (0.0, 0.0, 0.0), (0, 0, -1), 18.0, 0.5),
    OperationGoal("tightening", torque=0.0, force=0.0),                      # 0 = the defaults
    OperationGoal("component_removal", "dis-1", (0.0, 0.02, 0.0), (0.1, 0.2, 0.97), 0.0, -0.3),
    OperationGoal("component_removal", direction=(0, 0, 1e-3), force=120.0),  # normalised; at the limit
    OperationGoal("directional", "x-p", (0.0, 0.0, 0.0), (1, 0, 0), rate=0.004, max_displacement=0.1),
    OperationGoal("directional", " C-N ", rate=0.5, max_displacement=1.0),   # as direction_of reads it
    OperationGoal("directional", "z-p"),
])
def test_valid_goals_pass(goal):
    validate_goal(goal, BridgeConfig(), GEO)


def test_the_limits_are_the_bridges_settings():
    """A lower fixture force limit lowers the pull limit a goal may ask; another box moves the
    reachable targets; a wider translation bound allows a longer load."""
    goal = OperationGoal("component_removal", direction=(0, 0, 1), force=60.0)
    validate_goal(goal, BridgeConfig(), GEO)
    assert "limits.max_force_n 50.0 N" in str(reason_of(goal, BridgeConfig(limits=LimitsConfig(max_force_n=50.0))))
    low = BridgeConfig(limits=LimitsConfig(workspace_max_m=(0.9, 0.5, 0.22)))
    assert reason_of(OperationGoal("screw_removal"), low).field == "target"
    longer = OperationGoal("directional", name="y-p", max_displacement=0.2)
    assert reason_of(longer).field == "max_displacement"
    from iiwa_bridge.config import DirectionalConfig
    GoalValidator(BridgeConfig(directional=DirectionalConfig(max_translation_bound_m=0.3)), GEO).validate(longer)


@pytest.fixture(scope="module")
def screwdriver():
    # a slow feed: loosening 8 mm takes 1 s (the long-wait test watches it)
    with VirtualScrewdriver(feed_rate_m_s=0.008, torque_build_s=0.05) as sim:
        yield sim, ScrewdriverTool(OnRobotScrewdriver(sim.url))


def screw_fixture(sim):
    return lambda h: np.array([0.0, 0.0, -sim.axial_force_n(), 0.0, 0.0, 0.0])


def test_a_refused_goal_moves_nothing_and_calls_no_tool(make_harness, screwdriver):
    sim, tool = screwdriver
    sim.commands.clear()
    h = make_harness("screwdriver", tool)
    q0 = h.arm.state().q
    for goal in (OperationGoal("screw_removal", target=(NAN, 0, 0)),
                 OperationGoal("screw_removal", force=NAN), OperationGoal("tightening", torque=9.0)):
        with pytest.raises(InvalidGoalError):
            h.core.start(goal)
        assert not h.core.running
        for _ in range(20):
            h.clock.t += 0.01
            h.core.on_wrench(np.zeros(6))
            assert h.core.step() is None
    assert not h.arm.commanded and h.core.tools.request is None and not sim.commands
    np.testing.assert_array_equal(h.arm.state().q, q0)
    h.core.start(OperationGoal("screw_removal", target=(0.0, 0.0, 0.0), force=18.0))
    h.run(screw_fixture(sim))
    assert h.core.result.success, h.core.result.failure_reason


class FaultyArm:
    """Makes a real simulated arm's ``command`` raise an untyped error once, at a chosen cycle:
    what a driver bug looks like to the runner."""

    def __init__(self, arm, at_command: int, error: Exception):
        self.arm, self.at, self.error = arm, at_command, error
        self.commands = 0
        self._command = arm.command
        arm.command = self.command

    def command(self, q, dq=None):
        self.commands += 1
        if self.commands == self.at:
            raise self.error
        return self._command(q, dq)


def test_an_unexpected_exception_ends_that_operation_only(make_harness, screwdriver):
    """A ValueError out of the backend mid-motion (the class of error a NaN target once raised
    in the planner): the cycle does not raise, the operation ends with internal_error naming
    where and what, the arm holds in that cycle, and the next goal succeeds."""
    sim, tool = screwdriver
    h = make_harness("screwdriver", tool)
    FaultyArm(h.arm, at_command=30, error=ValueError("cannot convert float NaN to integer"))
    h.core.start(OperationGoal("screw_removal", target=(0.0, 0.0, 0.0), force=18.0))
    stops = []
    for _ in range(200):
        h.clock.t += 0.01
        h.core.on_wrench(np.zeros(6))
        q_before = h.arm.state().q
        stop = h.core.step()
        if stop is not None:
            stops.append(stop)
            np.testing.assert_array_equal(h.arm.state().q, q_before)     # held in that cycle
            break
    assert stops and stops[0].reason == StopReason.INTERNAL_ERROR
    res = h.core.result
    assert not res.success and not h.core.running
    assert res.failure_reason == ("internal_error: control cycle: ValueError: cannot convert float "
                                  "NaN to integer")
    assert h.core.last_error.startswith("control cycle: ValueError")
    q_held = h.arm.state().q
    for _ in range(20):
        h.clock.t += 0.01
        h.core.on_wrench(np.zeros(6))
        h.core.step()
    np.testing.assert_array_equal(h.arm.state().q, q_held)
    h.core.start(OperationGoal("screw_removal", target=(0.0, 0.0, 0.0), force=18.0))
    h.run(screw_fixture(sim))
    assert h.core.result.success, h.core.result.failure_reason


def test_abort_ends_a_running_operation_and_holds(make_harness, screwdriver):
    """What the node's execute loop does when the control loop stops cycling."""
    _, tool = screwdriver
    h = make_harness("screwdriver", tool)
    assert h.core.abort("nothing runs") is None
    h.core.start(OperationGoal("screw_removal", target=(0.0, 0.0, 0.0)))
    for _ in range(30):
        h.clock.t += 0.01
        h.core.on_wrench(np.zeros(6))
        h.core.step()
    stop = h.core.abort("removal: waited 3 s for the control loop to run a cycle (phase approach)")
    assert stop.reason == StopReason.INTERNAL_ERROR and not h.core.running
    assert h.core.result.failure_reason.startswith("internal_error: removal: waited 3 s for the control loop")
    q = h.arm.state().q
    h.arm.tick(0.01)
    np.testing.assert_array_equal(h.arm.state().q, q)


def test_a_non_finite_target_pose_is_a_motion_error_in_the_planner(make_harness):
    """Defence in depth below the validator: the planner names the bad pose instead of raising
    math.ceil's ValueError."""
    h = make_harness("screwdriver")
    ctx = MotionContext.from_config(h.kin, h.core.frame, h.core.base_T_object, h.core.base_T_place,
                                    h.core.config)
    bad = pin.SE3(np.eye(3), np.array([NAN, 0.0, 0.5]))
    with pytest.raises(MotionError, match="target pose is not finite"):
        plan_cartesian_move(h.kin, h.core.frame, h.arm.state().q, bad, ctx.cart, ctx.joints, ctx.dt, ctx.path)


def test_a_long_tool_wait_is_reported_by_what_it_waits_for(make_harness, screwdriver, monkeypatch):
    sim, tool = screwdriver
    monkeypatch.setattr(runner, "LONG_WAIT_S", 0.3)      # the cell's 10 s, scaled to the 1 s loosen
    h = make_harness("screwdriver", tool)
    h.core.start(OperationGoal("screw_removal", name="removal", target=(0.0, 0.0, 0.0), force=18.0))
    reports = []
    h.run(screw_fixture(sim), on_cycle=lambda hh, i: reports.append(hh.core.long_wait()))
    assert h.core.result.success, h.core.result.failure_reason
    said = [r for r in reports if r]
    assert said, "no long wait reported"
    assert re.fullmatch(r"removal: waiting \d+(\.\d)? s for the screwdriver's loosen to finish "
                        r"\(phase (press|loosen); bound 30 s\)", said[0]), said[0]
    assert len(said) <= 5                                   # once per period, not every cycle
