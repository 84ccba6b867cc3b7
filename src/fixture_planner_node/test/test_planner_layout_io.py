"""Layout JSON reading, writing and validation."""
import json

import numpy as np
import pytest

from fixture_planner_node.errors import LayoutError
from fixture_planner_node.layout_io import layout_from_dict, read_layout, write_layout

GOOD = {"product": "x", "hands": [{"id": 3, "model": "SGB30", "position": [0.03, 0.0, 0.0]},
                                  {"id": 1, "model": "sgb20", "position": [0.01, 0.0, 0.0]},
                                  {"id": 2, "model": "SGB40", "position": [0.02, 0.0, 0.001]}]}


def test_round_trip_sorted_by_id(tmp_path):
    lay = layout_from_dict(GOOD)
    assert lay.ids == [1, 2, 3] and lay.models == ["sgb20", "SGB40", "SGB30"]
    assert lay.positions[:, 0].tolist() == [0.01, 0.02, 0.03]
    assert lay.extra == {"product": "x"}
    assert lay.model_indices(["SGB10", "SGB20", "SGB30", "SGB40"]).tolist() == [1, 3, 2]
    f = tmp_path / "l.json"
    write_layout(f, lay.positions, lay.models, extra={"J": 0.9})
    back = read_layout(f)
    assert np.array_equal(back.positions, lay.positions) and back.extra == {"J": 0.9}


@pytest.mark.parametrize("data, needle", [
    ({"hands": GOOD["hands"][:2]}, "at least 3"),
    ({"hands": [dict(h, id=1) for h in GOOD["hands"]]}, "ids must be 1, 2 and 3"),
    ({"hands": [dict(GOOD["hands"][0], position=[0, 0])] + GOOD["hands"][1:]}, "hands.0.position"),
    ({"hands": [dict(GOOD["hands"][0], position=[0, 0, 80])] + GOOD["hands"][1:]}, "metres"),
    ({"hands": [dict(GOOD["hands"][0], id=4)] + GOOD["hands"][1:]}, "hands.0.id"),
    ({"hands": [dict(GOOD["hands"][0], colour=1)] + GOOD["hands"][1:]}, "hands.0.colour"),
    ([1, 2, 3], "JSON object"),
    # JSON's true and a quoted number are not coordinates, nor a quoted id an id
    ({"hands": [dict(GOOD["hands"][0], position=[True, 0.0, 0.0])] + GOOD["hands"][1:]}, r"hands.0.position.0.*True"),
    ({"hands": [dict(GOOD["hands"][0], position=["0.143", 0.0, 0.0])] + GOOD["hands"][1:]}, r"hands.0.position.0.*'0.143'"),
    ({"hands": [dict(GOOD["hands"][0], id="1")] + GOOD["hands"][1:]}, r"hands.0.id.*'1'"),
])
def test_bad_layouts_name_the_field(data, needle):
    with pytest.raises(LayoutError, match=needle):
        layout_from_dict(data, "f.json")


def test_bad_files_and_unknown_model(tmp_path):
    with pytest.raises(LayoutError, match="cannot read"):
        read_layout(tmp_path / "none.json")
    f = tmp_path / "x.json"
    f.write_text("{")
    with pytest.raises(LayoutError, match="not valid JSON"):
        read_layout(f)
    f.write_text(json.dumps(GOOD))
    with pytest.raises(LayoutError, match=r"x.json: hands.2.model: unknown balloon-hand model 'SGB30'"):
        read_layout(f).model_indices(["SGB10", "SGB20", "SGB40"])
