"""repair.search: the change sets and their order (heights first, then one move, two moves, models)."""
import pytest

from fixture_planner_node.config import load_config
from fixture_planner_node.errors import ConfigError
from fixture_planner_node.repair import repair_config
from fixture_planner_node.repair.search import change_sets


def _cfg(**repair):
    return repair_config(load_config(overrides={"repair": repair} if repair else None))


def test_packaged_costs_try_heights_then_one_move_then_two_then_models():
    sets = change_sets(_cfg(), from_stage=1, min_active_hands=2)
    costs = [s.cost for s in sets]
    assert costs == sorted(costs)
    first = {}
    for k, s in enumerate(sets):
        first.setdefault(s.phase, k)
    assert first["height"] < first["move1"] < first["move2"] < first["model"]
    assert [s.phase for s in sets[:3]] == ["height"] * 3 and all(len(s.retract) == 1 for s in sets[:3])
    assert all(len(s.move) <= 2 for s in sets)          # max_moved_hands: 2 (three would be a re-plan)
    assert all(not (set(s.retract) & (set(s.move) | set(s.model))) for s in sets)


def test_no_retraction_from_stage_0_and_costs_reorder():
    assert all(not s.retract for s in change_sets(_cfg(), from_stage=0, min_active_hands=2))
    assert all(not s.retract for s in change_sets(_cfg(), from_stage=2, min_active_hands=3))
    cheap_models = change_sets(_cfg(costs={"height_per_hand": 9.0, "move_per_hand": 4.0, "model_per_hand": 1.0}),
                               from_stage=1, min_active_hands=2)
    assert cheap_models[0].phase == "model" and cheap_models[0].cost == 1.0
    assert all(s.cost <= 12.0 for s in cheap_models)


def test_a_bad_repair_section_names_the_key_and_value():
    with pytest.raises(ConfigError, match=r"repair.*weak_hands.suction_factor.*got 1.5"):
        _cfg(weak_hands={"suction_factor": 1.5})
    with pytest.raises(ConfigError, match=r"repair.*propagate.*got 'sometimes'"):
        _cfg(propagate="sometimes")
