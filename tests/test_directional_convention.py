"""The directional tests' one axis convention, end to end (cell_description.vocabulary: a, b, c are
rotations about z, y, x, KUKA A, B, C): the a-p test turns the way its name says in the arm bridge's
motion primitive, in the twin's experiment, and the analysis reads the twin's a-p trial as a moment
about z, the resistance it uses for the rotational tests."""
import numpy as np
import pinocchio as pin
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from cell_analysis.margins import direction_group
from cell_analysis.trials import ProcessingConfig, TrialSpec, process_trial
from cell_bringup.protocol import DIRECTIONS as SENT
from cell_description.vocabulary import DIRECTIONAL_TESTS, ROTATION, directional_test
from cell_twin import CellGeometry, CellTwin, HandSpec, StageSpec
from cell_twin.experiments import DIRECTIONS as TWIN_DIRECTIONS
from cell_twin.experiments import directional_load as twin_directional_load
from iiwa_bridge.config import BridgeConfig, load_cell_geometry
from iiwa_bridge.kinematics import IiwaKinematics
from iiwa_bridge.motions.primitives import DIRECTIONS as BRIDGE_DIRECTIONS
from iiwa_bridge.motions.primitives import MotionContext, Observation, ToolState, directional_load


def test_every_package_holds_the_one_table():
    for t in DIRECTIONAL_TESTS:
        unit = np.array(t.unit)
        kind, axis = BRIDGE_DIRECTIONS[t.name]
        assert kind == t.kind and np.array_equal(axis, unit)                    # the bridge
        k, index, sign = TWIN_DIRECTIONS[t.name]
        assert (k == "r") == (t.kind == ROTATION) and unit[index] == sign       # the twin
        assert SENT[t.name] == t.unit                                           # the sequencer's direction
        assert direction_group(t.name) == ("rotational" if t.kind == ROTATION else "translational")
    assert set(BRIDGE_DIRECTIONS) == set(TWIN_DIRECTIONS) == set(SENT) == {t.name for t in DIRECTIONAL_TESTS}


# ------------------------------------------------------------------------------ the bridge
def _run_bridge(name: str, break_at_rad: float = 0.03, stiffness_nm_per_rad: float = 300.0):
    """Drive the bridge's primitive cycle by cycle on a perfectly tracking arm; the fixture resists
    the load in proportion to the TCP's rotation and gives way at ``break_at_rad``. Returns the TCP
    poses (base frame) at the start and the end of the load phase and the object's pose."""
    geo = load_cell_geometry()
    kin = IiwaKinematics(tool_offsets=geo.tool_offsets())
    config = BridgeConfig()
    ctx = MotionContext.from_config(kin, "tcp_gripper", geo.base_T("object"), geo.base_T("place"), config)
    q = np.array(config.motion.home_joint_positions_rad)
    gen = directional_load(ctx, q, (0.0, 0.0, 0.0), name, rate=0.04)
    t, tool, start, load = 0.0, None, None, []
    setpoint = next(gen)
    try:
        for _ in range(200000):
            t += ctx.dt
            if setpoint.tool is not None:
                tool = ToolState(setpoint.tool.seq, setpoint.tool.action, True)
            wrench = np.zeros(6)
            if setpoint.phase == "load":
                pose = kin.fk(setpoint.q, ctx.frame)
                start = pose if start is None else start
                load.append(pose)
                turned = float(np.linalg.norm(pin.log3(pose.rotation @ start.rotation.T)))
                wrench[5] = stiffness_nm_per_rad * turned if turned < break_at_rad else 0.05
            setpoint = gen.send(Observation(t, setpoint.q, setpoint.q, wrench, t, tool))
    except StopIteration as stop:
        outcome = stop.value
    else:
        raise AssertionError("the primitive did not finish")
    assert outcome.success and outcome.data["support_lost"], outcome.reason
    return load[0], load[-1], ctx.base_T_object


@pytest.mark.parametrize("name", ["a-p", "c-n"])
def test_the_bridge_turns_the_tcp_about_the_axis_the_name_says(name):
    start, end, base_T_object = _run_bridge(name)
    turned = base_T_object.rotation.T @ pin.log3(end.rotation @ start.rotation.T)   # object frame
    assert np.linalg.norm(turned) > 0.02
    assert turned @ directional_test(name).unit / np.linalg.norm(turned) > 0.9999   # IK within tolerance
    assert np.linalg.norm(end.translation - start.translation) < 1e-4              # about the TCP


# ------------------------------------------------------------------------------ the twin and the analysis
@pytest.fixture(scope="module")
def twin_a_p():
    """The twin's a-p trial on a 1 kg box (bottom at z = -0.02 m) on three SGB30 hands 0.05 m around
    its CoG, with every tool orientation it commanded."""
    stage = StageSpec("box", trimesh.creation.box((0.20, 0.12, 0.04)), 1.0, (0.0, 0.0, 0.0))
    corners = [(0.05 * np.cos(a), 0.05 * np.sin(a)) for a in (0.0, 2 * np.pi / 3, 4 * np.pi / 3)]
    hands = [HandSpec.from_model(i, "SGB30", (x, y, -0.02)) for i, (x, y) in enumerate(corners)]
    twin = CellTwin(stage, hands, CellGeometry())
    commanded = []
    move = twin.set_tool_pose

    def spy(pos, quat, validate=True):
        commanded.append(np.array(quat, dtype=float))
        move(pos, quat, validate)

    twin.set_tool_pose = spy
    trial = twin_directional_load(twin, "a-p", rate_rad_s=0.2)
    return trial, commanded


def test_the_twin_turns_its_tool_about_z_for_a_p(twin_a_p):
    trial, commanded = twin_a_p
    assert trial.lost, trial.termination
    first, last = (Rotation.from_quat(np.roll(q, -1)) for q in (commanded[0], commanded[-1]))  # w x y z
    turned = (last * first.inv()).as_rotvec()                                          # world = object here
    assert np.linalg.norm(turned) > 0.02
    np.testing.assert_allclose(turned / np.linalg.norm(turned), directional_test("a-p").unit, atol=1e-6)


def test_the_analysis_reads_the_twins_a_p_trial_as_a_moment_about_z(twin_a_p):
    trial, _ = twin_a_p
    stamps = np.round(trial.t * 1e9).astype(np.int64)
    spec = TrialSpec("twin", "box", "directional", "a-p", 0, int(round(trial.load_start_s * 1e9)),
                     int(round(trial.end_s * 1e9)))
    peaks = process_trial(stamps, np.hstack([trial.force, trial.torque]), spec, ProcessingConfig()).peaks
    test = directional_test("a-p")
    assert direction_group(test.name) == "rotational" and test.resistance == "M"
    about = {axis: peaks[f"M{axis}"] for axis in "xyz"}
    assert max(about, key=about.get) == test.axis == "z", peaks
