"""Each primitive on the simulated arm with the simulated tools: targets reached within
tolerance, every limit respected, F/T-driven endings (press, separation, support loss)."""
import numpy as np
import pinocchio as pin
import pytest

from iiwa_bridge.motions.primitives import DIRECTIONS, TOOL_DOWN
from iiwa_bridge.runner import OperationGoal
from iiwa_bridge.sim.virtual_hande import VirtualHandE
from iiwa_bridge.sim.virtual_screwdriver import VirtualScrewdriver
from iiwa_bridge.tools.adapters import GripperTool, ScrewdriverTool
from iiwa_bridge.tools.onrobot_screwdriver import OnRobotScrewdriver
from iiwa_bridge.tools.robotiq_hande import RobotiqHandE

POS_TOL = 1e-4      # m
ROT_TOL = 1e-3      # rad


@pytest.fixture(scope="module")
def screwdriver():
    with VirtualScrewdriver(feed_rate_m_s=0.1, torque_build_s=0.05) as sim:
        yield sim, ScrewdriverTool(OnRobotScrewdriver(sim.url))


@pytest.fixture(scope="module")
def gripper():
    with VirtualHandE(object_width_m=0.02, activation_time_s=0.05) as sim:
        driver = RobotiqHandE(sim.port).connect()
        yield sim, GripperTool(driver)
        driver.close()


def expected_pose(h, p_obj, height=0.0):
    return h.core.base_T_object * pin.SE3(TOOL_DOWN.rotation, np.asarray(p_obj) + [0, 0, height])


def assert_pose(h, q, target):
    pose = h.tcp(q)
    assert np.linalg.norm(pose.translation - target.translation) < POS_TOL
    assert np.linalg.norm(pin.log3(pose.rotation.T @ target.rotation)) < ROT_TOL


def assert_limits_respected(h):
    """Joint positions, velocities and accelerations of the integrated motion; TCP speed; box."""
    cfg = h.core.config
    dt = cfg.control.period_s
    q = np.array(h.arm.positions)
    vmax = h.kin.velocity_limits * cfg.motion.joint_velocity_scale
    amax = np.asarray(cfg.motion.joint_acceleration_limits_rad_s2)
    assert np.all(q >= h.kin.lower) and np.all(q <= h.kin.upper)
    v = np.diff(q, axis=0) / dt
    assert np.all(np.abs(v) <= vmax * 1.001), np.abs(v).max(axis=0) / vmax
    a = np.diff(v, axis=0) / dt
    assert np.all(np.abs(a) <= amax * 1.05), np.abs(a).max(axis=0) / amax
    tcp = np.array([h.tcp(qi).translation for qi in q[::2]])
    speed = np.linalg.norm(np.diff(tcp, axis=0), axis=1) / (2 * dt)
    assert speed.max() <= cfg.motion.max_linear_speed_m_s * 1.02
    world = np.array([(h.core.world_T_base * h.tcp(qi)).translation for qi in q[::5]])
    assert np.all(world >= np.array(cfg.limits.workspace_min_m))
    assert np.all(world <= np.array(cfg.limits.workspace_max_m))


# ---------------------------------------------------------------------------- screws
def screw_fixture(sim, gain=1.0):
    """The fixture feels the shank's axial push (sensor z up: the push is -z)."""
    return lambda h: np.array([0.0, 0.0, -gain * sim.axial_force_n(), 0.0, 0.0, 0.0])


def test_screw_removal_reaches_targets_and_presses_with_the_force(make_harness, screwdriver):
    sim, tool = screwdriver
    sim.commands.clear()
    h = make_harness("screwdriver", tool)
    target = (0.02, -0.01, 0.0)
    h.core.start(OperationGoal("screw_removal", target=target, force=18.0))
    h.run(screw_fixture(sim))
    res = h.core.result
    assert res.success, res.failure_reason
    assert h.phases()[:4] == ["approach", "descend", "press", "loosen"]
    cfg = h.core.config.screw
    assert_pose(h, h.phase_end("approach"), expected_pose(h, target, cfg.approach_height_m))
    assert_pose(h, h.phase_end("descend"), expected_pose(h, target, cfg.standoff_m))
    assert_pose(h, h.arm.positions[-1], expected_pose(h, target, cfg.approach_height_m))   # retracted
    loosen = [args for kind, args in sim.commands if kind == "loosen"]
    assert loosen == [{"force": 18, "screw_length_mm": 8.0}]
    assert ("move_shank", {"position_mm": 0.0}) in sim.commands
    assert res.data["press_confirmed"] is True
    assert res.peak_abs[2] == pytest.approx(18.0)
    assert_limits_respected(h)


def test_screw_press_above_the_force_tolerance_aborts(make_harness, screwdriver):
    sim, tool = screwdriver
    h = make_harness("screwdriver", tool)
    h.core.start(OperationGoal("screw_removal", target=(0, 0, 0), force=20.0))
    h.run(screw_fixture(sim, gain=1.6))            # 32 N seen > 20 N * 1.5
    assert not h.core.result.success
    assert "exceeds the commanded axial force 20.0 N" in h.core.result.failure_reason
    q_end = h.arm.positions[-1]
    assert_pose(h, q_end, expected_pose(h, (0, 0, 0), h.core.config.screw.standoff_m))  # held in place


def test_tightening_to_torque_and_its_failure_code(make_harness, screwdriver):
    sim, tool = screwdriver
    sim.commands.clear()
    h = make_harness("screwdriver", tool)
    h.core.start(OperationGoal("tightening", target=(0, 0.01, 0), torque=0.5))
    h.run(screw_fixture(sim))
    res = h.core.result
    assert res.success, res.failure_reason
    assert res.data["achieved_torque_nm"] == pytest.approx(0.5)
    assert [a for k, a in sim.commands if k == "tighten"] == [
        {"force": 18, "screw_length_mm": 8.0, "torque": 0.5}]
    assert_limits_respected(h)

    sim.set_next_result(3)
    h = make_harness("screwdriver", tool)
    h.core.start(OperationGoal("tightening", target=(0, 0.01, 0), torque=0.5))
    h.run(screw_fixture(sim))
    assert not h.core.result.success
    assert "timeout waiting for torque" in h.core.result.failure_reason


# ---------------------------------------------------------------------------- component removal
def displacement_fixture(h, phase, stiffness, break_at, residual=0.3, kind="translation", axis=0):
    """Resisting wrench proportional to the TCP displacement during ``phase``, collapsing to
    ``residual`` N beyond ``break_at`` (m or rad): the shape the sensor under the fixture sees."""
    state = {"start": None}

    def wrench(hh):
        q = hh.arm.state().q
        if hh.core.phase != phase:
            state["start"] = None
            return np.zeros(6)
        pose = hh.tcp(q)
        if state["start"] is None:
            state["start"] = pose
        if kind == "translation":
            d = float(np.linalg.norm(pose.translation - state["start"].translation))
        else:
            d = float(np.linalg.norm(pin.log3(pose.rotation @ state["start"].rotation.T)))
        f = stiffness * d if d < break_at else residual
        w = np.zeros(6)
        w[axis] = f
        w[4] = 0.13 * f
        return w
    return wrench


def test_component_removal_pulls_until_separation_and_places(make_harness, gripper):
    sim, tool = gripper
    h = make_harness("gripper", tool)
    target, direction = (0.0, 0.02, 0.0), (0.0, 0.0, 1.0)
    h.core.start(OperationGoal("component_removal", target=target, direction=direction, force=40.0))
    h.run(displacement_fixture(h, "pull", stiffness=2500.0, break_at=0.004, axis=2))
    res = h.core.result
    assert res.success, res.failure_reason
    assert h.phases() == ["open", "approach", "descend", "grasp", "pull", "lift", "place", "retract", "done"]
    cc = h.core.config.component
    assert_pose(h, h.phase_end("descend"), expected_pose(h, target))
    assert res.data["separation_detected"] is True
    assert res.data["peak_pull_force_n"] == pytest.approx(10.0, rel=0.15)    # 2500 N/m * 4 mm
    pulled = h.tcp(h.phase_end("pull")).translation - expected_pose(h, target).translation
    assert 0.004 <= pulled[2] <= 0.0075 and np.linalg.norm(pulled[:2]) < POS_TOL   # stopped soon after
    place = h.core.base_T_place * pin.SE3(TOOL_DOWN.rotation, np.array([0, 0, cc.approach_height_m]))
    assert_pose(h, h.arm.positions[-1], place)
    assert sim.opening_m() == pytest.approx(cc.open_width_m, abs=5e-4)           # released
    assert_limits_respected(h)


def test_component_pull_force_limit_stops(make_harness, gripper):
    _, tool = gripper
    h = make_harness("gripper", tool)
    h.core.start(OperationGoal("component_removal", target=(0, 0, 0), direction=(1, 0, 1), force=15.0))
    h.run(displacement_fixture(h, "pull", stiffness=5000.0, break_at=1.0, axis=0))
    assert not h.core.result.success
    assert "pull force" in h.core.result.failure_reason and "15.0 N" in h.core.result.failure_reason


# ---------------------------------------------------------------------------- directional load
@pytest.mark.parametrize("code", sorted(DIRECTIONS))
def test_directional_load_in_each_direction(make_harness, gripper, code):
    sim, tool = gripper
    kind, axis = DIRECTIONS[code]
    h = make_harness("gripper", tool)
    rate, break_at = (0.004, 0.003) if kind == "translation" else (0.04, 0.03)
    stiffness = 3000.0 if kind == "translation" else 300.0
    h.core.start(OperationGoal("directional", name=code, target=(0.0, 0.0, 0.0), rate=rate))
    h.run(displacement_fixture(h, "load", stiffness, break_at, kind=kind, axis=int(np.argmax(np.abs(axis)))))
    res = h.core.result
    assert res.success, res.failure_reason
    assert h.phases() == ["open", "approach", "descend", "grasp", "settle", "load", "back_off",
                          "retract", "done"]
    assert res.data["support_lost"] is True
    # stopped shortly after the collapse: smoothing (0.1 s) + 3 confirmations at the rate
    assert break_at <= res.data["displacement"] <= break_at + rate * 0.25
    start, end = h.tcp(h.phase_end("settle")), h.tcp(h.phase_end("load"))
    axis_base = h.core.base_T_object.rotation @ axis
    if kind == "translation":
        moved = end.translation - start.translation
        assert moved @ axis_base / np.linalg.norm(moved) > 0.9999                  # along +axis
        assert np.linalg.norm(pin.log3(end.rotation.T @ start.rotation)) < ROT_TOL
    else:
        turned = pin.log3(end.rotation @ start.rotation.T)                         # base axes
        assert turned @ axis_base / np.linalg.norm(turned) > 0.9999
        assert np.linalg.norm(end.translation - start.translation) < POS_TOL       # about the TCP
    backed = h.tcp(h.phase_end("back_off"))
    back = h.core.config.directional.back_off_m if kind == "translation" else h.core.config.directional.back_off_rad
    back = min(back, res.data["displacement"])                                      # never past the start
    if kind == "translation":
        assert (end.translation - backed.translation) @ axis_base == pytest.approx(back, abs=1e-4)
    else:
        assert pin.log3(end.rotation @ backed.rotation.T) @ axis_base == pytest.approx(back, abs=1e-3)
    peak_expected = stiffness * break_at
    assert res.data["peak_force_n"] == pytest.approx(peak_expected, rel=0.15)
    assert sim.opening_m() == pytest.approx(h.core.config.component.open_width_m, abs=5e-4)
    assert_limits_respected(h)


def test_directional_bound_reached_without_loss(make_harness, gripper):
    _, tool = gripper
    h = make_harness("gripper", tool)
    h.core.start(OperationGoal("directional", name="y-n", target=(0, 0, 0), rate=0.01,
                               max_displacement=0.01))
    h.run(displacement_fixture(h, "load", 500.0, break_at=1.0, axis=1))
    res = h.core.result
    assert not res.success
    assert res.failure_reason.startswith("bound_reached")
    assert res.data["displacement"] == pytest.approx(0.01, abs=1e-5)
    assert res.peak_abs[1] == pytest.approx(5.0, rel=0.02)          # 500 N/m * 10 mm


def test_bad_directional_goals_are_refused(make_harness, gripper):
    _, tool = gripper
    h = make_harness("gripper", tool)
    from iiwa_bridge.errors import MotionError
    with pytest.raises(MotionError, match="invalid goal: name = 'up': must be a directional test"):
        h.core.start(OperationGoal("directional", name="up"))
    with pytest.raises(MotionError, match="invalid goal: name = 'z-n': z-n is excluded"):
        h.core.start(OperationGoal("directional", name="z-n"))
    with pytest.raises(MotionError, match="needs the screwdriver"):
        h.core.start(OperationGoal("screw_removal"))
    assert not h.core.running and not h.arm.commanded


def test_tool_changer_uses_the_tcp_of_each_operation(make_harness, screwdriver, gripper):
    (sd_sim, sd_tool), (_, gr_tool) = screwdriver, gripper
    h = make_harness("both", {"screwdriver": sd_tool, "gripper": gr_tool})
    h.core.start(OperationGoal("screw_removal", target=(0.0, 0.0, 0.0)))
    assert h.core.frame == "tcp_screwdriver"
    h.run(screw_fixture(sd_sim))
    assert h.core.result.success, h.core.result.failure_reason
    assert_pose(h, h.arm.positions[-1], expected_pose(h, (0, 0, 0), h.core.config.screw.approach_height_m))
    h.cycles.clear()
    h.core.start(OperationGoal("component_removal", target=(0.0, 0.0, 0.0),
                               direction=(0.0, 0.0, 1.0)))
    assert h.core.frame == "tcp_gripper"
    h.run()
    assert h.core.result.success, h.core.result.failure_reason
    assert_pose(h, h.phase_end("descend"), expected_pose(h, (0, 0, 0)))     # the gripper TCP this time


# ---------------------------------------------------------------------------- a repair's hand-over
def test_product_hand_over_holds_lifts_places_on_contact_and_releases(make_harness, gripper):
    """The arm's part of a layout repair, one operation per step on one arm: close on the product,
    lift it 20 mm, lower it until the pads (15 N/mm, 5 mm under where it was) take 1 N at the
    fixture sensor, let go and retract."""
    sim, tool = gripper
    h = make_harness("gripper", tool)
    target = (0.05, -0.03, 0.04)
    h.core.start(OperationGoal("product_hold", target=target))
    h.run()
    assert h.core.result.success, h.core.result.failure_reason
    assert h.phases()[-2:] == ["grasp", "done"]
    assert_pose(h, h.arm.positions[-1], expected_pose(h, target))
    assert sim.opening_m() < 0.03                                        # closed on it
    h.cycles.clear()

    h.core.start(OperationGoal("product_lift", target=target, direction=(0, 0, 1), max_displacement=0.02))
    h.run()
    assert h.core.result.success, h.core.result.failure_reason
    assert_pose(h, h.arm.positions[-1], expected_pose(h, target, 0.02))
    h.cycles.clear()

    pads_z = expected_pose(h, target, -0.005).translation[2]

    def pads(hh):
        z = hh.tcp(hh.arm.state().q).translation[2]
        return np.array([0.0, 0.0, 15000.0 * max(0.0, pads_z - z), 0.0, 0.0, 0.0])

    h.core.start(OperationGoal("product_place", target=target))
    h.run(pads)
    assert h.core.result.success, h.core.result.failure_reason
    end = h.tcp(h.arm.positions[-1]).translation[2]
    cfg = h.core.config.handling
    # stopped on the contact: about 1 N in, i.e. within a fraction of a millimetre of the pads
    assert pads_z - 0.0005 < end < pads_z, (end, pads_z)
    assert h.core.result.peak_abs[2] < 5 * cfg.place_contact_force_n
    h.cycles.clear()

    h.core.start(OperationGoal("product_release", target=target))
    h.run(pads)
    assert h.core.result.success, h.core.result.failure_reason
    assert sim.opening_m() == pytest.approx(h.core.config.component.open_width_m, abs=5e-4)
    assert h.phases()[-2:] == ["retract", "done"]
    assert_limits_respected(h)


def test_product_place_with_nothing_underneath_fails(make_harness, gripper):
    _, tool = gripper
    h = make_harness("gripper", tool)
    h.core.start(OperationGoal("product_place", target=(0, 0, 0.04), max_displacement=0.01))
    h.run()
    assert not h.core.result.success
    assert "the fixture took no load within 0.01 m of descent" in h.core.result.failure_reason
