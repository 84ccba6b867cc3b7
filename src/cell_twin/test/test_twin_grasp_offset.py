"""A component pull does not depend on how exactly the gripper sits on the component.

Guards the refuted hypothesis of the open dis-2 stall case (BENCHMARKS.md, stall tolerance): after
a cell_twin pause in stage 0 the arm reaches stage 1 with a joint configuration a few mrad off.
The twin sees only the TCP pose (the 7-DOF arm's null space does not reach it), and even a TCP a
few mm / tens of mrad off the grasp point grasps with a weld anchored at the current relative pose,
so the pull separates the component at its attach strength, as with an exact grasp.
"""
import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from cell_twin import RemovableComponent, StageSpec
from twin_test_products import BOX, G


def _lidded(strength_n=14.0):
    body = trimesh.creation.box(BOX)
    lid = trimesh.creation.box((0.04, 0.04, 0.01))
    lid.apply_translation((0.05, 0.0, BOX[2] / 2 + 0.005))
    lid_cog = np.array([0.05, 0.0, BOX[2] / 2 + 0.005])
    comp = RemovableComponent("lid", 0.15, lid_cog, lid_cog + [0, 0, 0.005], strength_n, mesh=lid)
    return StageSpec("with lid", trimesh.util.concatenate([body, lid]), 1.15, 0.15 * lid_cog / 1.15,
                     component=comp)


def _quat_wxyz(R):
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


def _pull(make_twin, pos_err=(0.0, 0.0, 0.0), rotvec_err=(0.0, 0.0, 0.0), rate_m_s=0.01):
    stage = _lidded()
    twin = make_twin("SGB30", mass=stage.mass_kg, cog=stage.cog_obj, mesh=stage.mesh, component=stage.component)
    p0 = twin.point_world(stage.component.grasp_point_obj) + np.asarray(pos_err)
    q0 = _quat_wxyz(Rotation.from_rotvec(rotvec_err).as_matrix() @ np.diag([-1.0, 1.0, -1.0]))
    twin.set_tool_pose(p0, q0)
    twin.step(5)
    twin.grasp("component")
    twin.step(20)
    f0 = twin.sensor_wrench()[0].copy()
    t0, peak = twin.time, np.zeros(3)
    while twin.component_attached and twin.time - t0 < 0.5:
        twin.set_tool_pose(p0 + [0.0, 0.0, rate_m_s * (twin.time - t0)], q0)
        twin.step(1)
        peak = np.maximum(peak, np.abs(twin.sensor_wrench()[0] - f0))
    breaks = [e for e in twin.events if e.kind == "attach-break"]
    return twin, twin.time - t0, peak, breaks


@pytest.mark.parametrize("pos_err, rotvec_err", [
    ((0.003, 0.0, 0.0), (0.0, 0.0, 0.0)),
    ((0.0, 0.003, -0.002), (0.0, 0.0, 0.0)),
    ((0.0, 0.0, 0.0), (0.003, -0.003, 0.003)),
    ((0.002, -0.002, 0.0), (0.05, 0.0, 0.02)),
])
def test_a_gripper_slightly_off_the_grasp_point_separates_the_component_like_an_exact_grasp(
        make_twin, pos_err, rotvec_err):
    _, t_ref, peak_ref, breaks_ref = _pull(make_twin)
    twin, t_off, peak_off, breaks_off = _pull(make_twin, pos_err, rotvec_err)
    assert len(breaks_ref) == 1 and len(breaks_off) == 1
    assert not twin.component_attached and twin.grasped == "component"
    assert np.linalg.norm(breaks_off[0].wrench[:3]) == pytest.approx(14.0, rel=0.1)
    assert t_off == pytest.approx(t_ref, abs=0.01)           # no jam: the same lift separates it
    assert peak_off[1] < 2.0 and peak_off[1] == pytest.approx(peak_ref[1], abs=0.5)   # no lateral F_y build-up
    assert not twin.support_state().lost
