"""The shared vocabulary: one table of the 11 directional tests, one axis convention (KUKA A, B, C)."""
import pytest

from cell_description import vocabulary as v
from cell_description.errors import VocabularyError


def test_the_11_tests_in_table_order_without_z_n():
    assert v.DIRECTIONS == ("x-p", "x-n", "y-p", "y-n", "z-p", "a-p", "a-n", "b-p", "b-n", "c-p", "c-n")
    assert v.TRANSLATIONAL == v.DIRECTIONS[:5] and v.ROTATIONAL == v.DIRECTIONS[5:]
    assert "z-n" not in v.DIRECTIONS and "z-n" in v.EXCLUDED


@pytest.mark.parametrize("name, kind, unit", [
    ("x-p", "translation", (1.0, 0.0, 0.0)), ("y-n", "translation", (0.0, -1.0, 0.0)),
    ("z-p", "translation", (0.0, 0.0, 1.0)),
    # KUKA A, B, C: a about z, b about y, c about x (object frame, right-hand rule)
    ("a-p", "rotation", (0.0, 0.0, 1.0)), ("a-n", "rotation", (0.0, 0.0, -1.0)),
    ("b-p", "rotation", (0.0, 1.0, 0.0)), ("c-p", "rotation", (1.0, 0.0, 0.0)),
    ("c-n", "rotation", (-1.0, 0.0, 0.0)),
])
def test_each_test_moves_the_way_its_name_says(name, kind, unit):
    t = v.directional_test(name)
    assert (t.kind, t.unit) == (kind, unit)
    assert t.resistance == ("F" if kind == "translation" else "M")
    assert v.motion_kind(name) == kind


def test_lookup_is_forgiving_about_case_and_strict_about_names():
    assert v.directional_test(" A-P ").name == "a-p"
    with pytest.raises(VocabularyError, match="z-n is excluded: it only compresses"):
        v.directional_test("z-n")
    with pytest.raises(VocabularyError, match="unknown directional test 'up'"):
        v.directional_test("up")
    assert v.motion_kind("tilt") is None and v.motion_kind("x-n") == "translation"


def test_operation_kinds_map_product_operations_to_arm_goals_and_markers():
    assert set(v.ARM_KIND) == set(v.PRODUCT_OPERATION_TYPES)
    assert set(v.ARM_KIND.values()) | {v.ARM_DIRECTIONAL} | set(v.ARM_HANDLING_KINDS) == set(v.ARM_OPERATION_KINDS)
    assert v.SCREW_MARKER == {"screw_removal": "removal", "screw_tightening": "tightening"}
    assert v.TRIAL_KINDS == ("operation", "directional")
