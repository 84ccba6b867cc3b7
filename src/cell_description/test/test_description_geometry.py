"""The cell geometry and the URDF: the shipped files load; bad input names file, field and value."""
import math

import numpy as np
import pytest

from cell_description.errors import GeometryError
from cell_description.geometry import (IIWA_URDF, default_cell_geometry_path, inverse, load_cell_geometry,
                                       rpy_matrix, transform)


def test_shipped_cell_geometry_composes_the_frame_tree():
    geo = load_cell_geometry()
    sensor, table, obj = geo.world_T("ft_sensor"), geo.world_T("worktable"), geo.world_T("object")
    # the object sits on the worktable, which sits on the sensor: the chain of the YAML
    np.testing.assert_allclose(table[:3, 3], sensor[:3, 3] + [0, 0, 0.04])
    np.testing.assert_allclose(obj[:3, 3], table[:3, 3] + [0.13, 0, 0.16])
    # horizontal lever from the sensor axis to the object origin: the paper's ~0.13 m
    assert np.linalg.norm((obj[:3, 3] - sensor[:3, 3])[:2]) == pytest.approx(0.13, abs=1e-9)
    np.testing.assert_allclose(geo.base_T("object"), inverse(geo.world_T_base) @ obj)
    assert set(geo.tool_offsets()) == {"tcp_screwdriver", "tcp_gripper"}
    assert geo.tool_offsets()["tcp_screwdriver"][2, 3] == pytest.approx(0.30)
    assert {"iiwa_base", "ft_sensor", "worktable", "object", "place"} <= set(geo.names)
    assert geo.world_T("object") is not geo.world_T("object")       # callers get their own copy


def test_rpy_is_fixed_axes_x_then_y_then_z():
    R = rpy_matrix(0.1, -0.4, 0.7)
    def rx(a): return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    def ry(a): return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    def rz(a): return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    np.testing.assert_allclose(R, rz(0.7) @ ry(-0.4) @ rx(0.1), atol=1e-15)
    T = transform([0.1, 0.2, 0.3], [0.1, -0.4, 0.7])
    np.testing.assert_allclose(inverse(T) @ T, np.eye(4), atol=1e-15)
    assert not np.signbit(rpy_matrix(0.0, 0.0, 0.0)).any()          # no negative zeros


def test_another_file_by_environment(tmp_path, monkeypatch):
    path = tmp_path / "geo.yaml"
    path.write_text("frames:\n  iiwa_base: {}\n  ft_sensor: {xyz: [0.5, 0, 0]}\n  worktable: {parent: ft_sensor}\n"
                    "  object: {parent: worktable, xyz: [0, 0, 0.1], rpy: [0, 0, 1.5707963267948966]}\n")
    monkeypatch.setenv("IIWA_CELL_GEOMETRY", str(path))
    assert default_cell_geometry_path() == path
    geo = load_cell_geometry()
    assert geo.source == str(path) and geo.tools == {}
    np.testing.assert_allclose(geo.world_T("object")[:3, 0], [0, 1, 0], atol=1e-12)   # yawed by 90 deg


@pytest.mark.parametrize("text, expect", [
    ("frames:\n  iiwa_base: {xyz: [0, 0, 0]}\n  ft_sensor: {xyz: [0.4, 0, 0]}\n  worktable: {parent: ft_sensor}\n",
     "frame 'object' is missing"),
    ("frames:\n  iiwa_base: {}\n  ft_sensor: {}\n  worktable: {parent: nowhere}\n  object: {}\n",
     "unknown frame 'nowhere'"),
    ("frames:\n  iiwa_base: {}\n  ft_sensor: {xyz: [0.4, zero, 0]}\n  worktable: {}\n  object: {}\n",
     "field frames.ft_sensor.xyz.1"),
    ("frames:\n  iiwa_base: {}\n  ft_sensor: {}\n  worktable: {parent: object}\n  object: {parent: worktable}\n",
     "parent cycle"),
    ("frames: [\n", "not valid YAML"),
])
def test_bad_geometry_names_file_field_value(tmp_path, text, expect):
    path = tmp_path / "geo.yaml"
    path.write_text(text)
    with pytest.raises(GeometryError) as err:
        load_cell_geometry(path)
    assert str(path) in str(err.value) and expect in str(err.value)


def test_missing_file_and_unknown_frame(tmp_path):
    with pytest.raises(GeometryError, match="file not found"):
        load_cell_geometry(tmp_path / "nope.yaml")
    with pytest.raises(GeometryError, match="no frame 'gantry'"):
        load_cell_geometry().world_T("gantry")


def test_the_urdf_is_the_iiwa14_with_its_tool_frames():
    text = IIWA_URDF.read_text()
    assert IIWA_URDF.parts[-2:] == ("urdf", "iiwa14.urdf")
    for frame in ("iiwa_flange", "tcp_screwdriver", "tcp_gripper"):
        assert f'"{frame}"' in text
    assert text.count("<joint ") >= 7
