"""The grasp limits on their own (cell_twin.loads.grip_detach_reason): pull-out along -tool z,
force, twist about the tool axis, any moment, in that order."""
import numpy as np
import pytest

from cell_twin.loads import grip_detach_reason
from cell_twin.spec import GripConfig

DOWN = np.array([0.0, 1.0, 0.0, 0.0])          # tool z pointing down (world -z)
GRIP = GripConfig()                             # 30 N pull-out, 200 N, 10 N*m


@pytest.mark.parametrize("force, torque, reason", [
    ((0, 0, -25.0), (0, 0, 0), None),
    ((0, 0, -31.0), (0, 0, 0), None),                  # pushing along tool z is no pull-out
    ((0, 0, 31.0), (0, 0, 0), "pull_out_force_n"),     # the body is pulled out of the tool (along -tool z)
    ((150.0, 150.0, 0), (0, 0, 0), "max_force_n"),
    ((0, 0, 0), (0, 0, 11.0), "twist_torque_nm"),      # about the tool axis: the fingers turn on the body
    ((0, 0, 0), (11.0, 0, 0), "max_torque_nm"),        # tilting the body in the fingers
    ((0, 0, 31.0), (0, 0, 11.0), "pull_out_force_n"),  # pull-out comes first
])
def test_grip_detach_reason(force, torque, reason):
    assert grip_detach_reason(np.array(force, float), np.array(torque, float), DOWN, GRIP) == reason


def test_a_lower_twist_limit_counts_only_the_moment_about_the_tool_axis():
    grip = GripConfig(twist_torque_nm=2.0)
    assert grip_detach_reason(np.zeros(3), np.array([0.0, 0.0, -2.5]), DOWN, grip) == "twist_torque_nm"
    assert grip_detach_reason(np.zeros(3), np.array([0.0, 0.0, 1.9]), DOWN, grip) is None
    assert grip_detach_reason(np.zeros(3), np.array([5.0, 5.0, 1.9]), DOWN, grip) is None   # tilt, under 10 N*m
