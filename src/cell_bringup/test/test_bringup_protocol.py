"""The stage protocol produces the paper's trial counts and the marker names cell-margins reads."""
from collections import Counter

import pytest

from cell_bringup.protocol import DIRECTIONS, ProtocolConfig, stage_trials
from cell_description.products import load_product
from cell_description.vocabulary import directional_test


@pytest.fixture(scope="module")
def screwdriver():
    return load_product("screwdriver")


def test_stage0_of_the_screwdriver_has_7_removals_7_tightenings_and_55_directional(screwdriver):
    trials = stage_trials(screwdriver, 0)
    counts = Counter((t.kind, t.name) for t in trials)
    assert counts[("operation", "removal")] == 7
    assert counts[("operation", "tightening")] == 7
    assert all(counts[("directional", d)] == 5 for d in DIRECTIONS)
    assert len(DIRECTIONS) == 11 and "z-n" not in DIRECTIONS
    # removal of every location before any tightening; trial index = location
    names = [t.name for t in trials if t.kind == "operation" and t.operation != "component_removal"]
    assert names == ["removal"] * 7 + ["tightening"] * 7
    assert [t.trial for t in trials if t.name == "removal"] == list(range(7))


def test_component_removals_get_ten_repositioned_trials(screwdriver):
    names = {op.name for s in screwdriver.stages for op in s.operations if op.kind == "component_removal"}
    assert names == {"dis-1", "dis-2", "dis-3"}
    for stage in range(screwdriver.n_stages):
        for t in stage_trials(screwdriver, stage):
            if t.operation == "component_removal":
                assert t.reposition and t.direction[2] > 0  # pulled away from the fixture
    per_name = Counter(t.name for s in range(screwdriver.n_stages) for t in stage_trials(screwdriver, s)
                       if t.operation == "component_removal")
    assert per_name == {"dis-1": 10, "dis-2": 10, "dis-3": 10}


def test_quick_protocol_keeps_every_kind_with_fewer_trials(screwdriver):
    trials = stage_trials(screwdriver, 0, ProtocolConfig.quick())
    kinds = Counter(t.name for t in trials)
    assert kinds["removal"] == 1 and kinds["tightening"] == 1 and kinds["dis-1"] == 1
    directional = [t for t in trials if t.kind == "directional"]
    assert {t.name for t in directional} & {"x-p", "y-n", "z-p"} and {t.name for t in directional} & {"a-p", "b-n", "c-p"}
    assert all(kinds[t.name] == 1 for t in directional)


def test_bad_stage_and_bad_config_are_named(screwdriver):
    with pytest.raises(ValueError, match="stage 9 does not exist"):
        stage_trials(screwdriver, 9)
    with pytest.raises(ValueError, match="unknown directions"):
        ProtocolConfig(directions=("z-n",))


def test_directional_trials_send_the_direction_their_name_says(screwdriver):
    # RunOperation.direction is the table's: a translation's direction, a rotation's axis
    # (a-p about +z, c-n about -x: KUKA A, B, C), object frame
    sent = {t.name: tuple(t.direction) for t in stage_trials(screwdriver, 0) if t.kind == "directional"}
    assert sent["a-p"] == (0.0, 0.0, 1.0) and sent["c-n"] == (-1.0, 0.0, 0.0) and sent["b-p"] == (0.0, 1.0, 0.0)
    assert all(sent[name] == directional_test(name).unit for name in sent)
