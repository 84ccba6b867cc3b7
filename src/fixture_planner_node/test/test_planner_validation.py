"""The planner's goal, request and parameter validators (plain library, no rclpy) and the
start-up guard's helpers."""
import math
import shutil

import pytest

from fixture_planner_node.errors import ConfigError, LayoutError, ProductError
from fixture_planner_node.layout_io import layout_from_dict, read_layout
from fixture_planner_node.resolve import load_evaluator
from cell_common.params import one_line
from fixture_planner_node.validation import (MAX_ITERATIONS, MAX_SEEDS, GoalError, RequestError, check_layout_fits,
                                             check_parameters, validate_get_layout, validate_plan_goal)

DEFAULTS = {"product": "shaver", "seeds": 500, "iterations": 1000, "init": "ddpm", "weights": "J4"}
PRESETS = [f"J{i}" for i in range(1, 11)]


def _goal(**fields):
    goal = {"product": "", "seed": 0, "seeds": 0, "iterations": 0, "init": "", "weights": ""}
    goal.update(fields)
    return goal


def test_an_empty_goal_takes_the_node_parameters():
    args = validate_plan_goal(_goal(), DEFAULTS, PRESETS)
    assert args == {"product": "shaver", "seed": 0, "seeds": 500, "iterations": 1000, "init": "ddpm", "weights": "J4",
                    "time_budget_s": 0.0, "method": "default"}
    args = validate_plan_goal(_goal(product="screwdriver", seed=7, seeds=20, iterations=5, init="random",
                                    weights="j9", time_budget_s=2.5, method="paper"), DEFAULTS, PRESETS)
    assert args == {"product": "screwdriver", "seed": 7, "seeds": 20, "iterations": 5, "init": "random",
                    "weights": "J9", "time_budget_s": 2.5, "method": "paper"}
    # 0 / empty: the node's parameters
    args = validate_plan_goal(_goal(), dict(DEFAULTS, time_budget_s=9.0, method="evolve"), PRESETS)
    assert args["time_budget_s"] == 9.0 and args["method"] == "evolve"


@pytest.mark.parametrize("fields, message", [
    ({"seed": -1}, "invalid goal: seed = -1: must be an integer in [0, 9223372036854775807]"),
    ({"seed": 2 ** 63}, "invalid goal: seed = 9223372036854775808: must be an integer"),
    ({"seeds": MAX_SEEDS + 1}, f"invalid goal: seeds = {MAX_SEEDS + 1}: must be a number of BO seeds in [1, {MAX_SEEDS}]"),
    ({"iterations": MAX_ITERATIONS + 1}, f"invalid goal: iterations = {MAX_ITERATIONS + 1}: must be a number of BO"),
    ({"iterations": math.nan}, "invalid goal: iterations = nan: must be a finite integer"),
    ({"seeds": math.inf}, "invalid goal: seeds = inf: must be a finite integer"),
    ({"time_budget_s": -1.0}, "invalid goal: time_budget_s = -1.0: must be a number of seconds in [0, 3600]"),
    ({"time_budget_s": math.nan}, "invalid goal: time_budget_s = nan: must be a number of seconds"),
    ({"time_budget_s": 1e9}, "invalid goal: time_budget_s = 1000000000.0: must be a number of seconds"),
    ({"method": "bogus"}, "invalid goal: method = 'bogus': must be one of default, evolve, paper"),
    ({"init": "bogus"}, "invalid goal: init = 'bogus': must be one of ddpm, random"),
    ({"weights": "J11"}, "invalid goal: weights = 'J11': must be one of the objective presets J1, J2"),
    ({"product": "a\x00b"}, "invalid goal: product = 'a\\x00b': must not contain control characters"),
    ({"product": "x" * 5000}, "invalid goal: product = 'xxxx"),
    ({"product": "shaver "}, "invalid goal: product = 'shaver ': must not start or end with white space"),
    ({"product": 3}, "invalid goal: product = 3: must be a string"),
])
def test_each_bad_goal_field_is_named_with_its_value(fields, message):
    with pytest.raises(GoalError) as err:
        validate_plan_goal(_goal(**fields), DEFAULTS, PRESETS)
    assert str(err.value).startswith(message), str(err.value)
    assert err.value.field == next(iter(fields))


def test_the_product_must_load(make_product, tmp_path):
    def load(product):
        load_evaluator(product)

    with pytest.raises(GoalError, match=r"^invalid goal: product = 'nope': unknown product 'nope'"):
        validate_plan_goal(_goal(product="nope"), DEFAULTS, PRESETS, load)
    folder = tmp_path / "broken"
    folder.mkdir()
    (folder / "product.yaml").write_text("format_version: 1\nname: broken\nunits: SI\nstages: []\n")
    with pytest.raises(GoalError, match=r"product = '.*broken': .*stages"):
        validate_plan_goal(_goal(product=str(folder)), DEFAULTS, PRESETS, load)
    plate = make_product([{}, {}])
    assert validate_plan_goal(_goal(product=str(plate)), DEFAULTS, PRESETS, load)["product"] == str(plate)


def test_get_layout_request():
    assert validate_get_layout("") == "" and validate_get_layout("shaver") == "shaver"
    with pytest.raises(RequestError, match=r"^invalid request: product = 'a\\nb': must not contain control"):
        validate_get_layout("a\nb")


@pytest.mark.parametrize("values, message", [
    ({"seed": -1}, "parameter seed = -1: must be an integer in [0, "),
    ({"seeds": 0}, "parameter seeds = 0: must be an integer in [1, 100000]"),
    ({"iterations": -1}, "parameter iterations = -1: must be an integer in [0, 100000]"),
    ({"init": "x"}, "parameter init = 'x': must be one of ddpm, random"),
    ({"weights": "J0"}, "parameter weights = 'J0': must be one of the objective presets"),
    ({"feedback_period_s": math.nan}, "parameter feedback_period_s = nan: must be a finite number in [0, 60] s"),
    ({"product": ""}, "parameter product = '': must be a non-empty name or path"),
    ({"frame_id": "a\tb"}, "parameter frame_id = 'a\\tb': must be a non-empty name or path"),
])
def test_bad_parameters(values, message):
    with pytest.raises(ConfigError) as err:
        check_parameters(values, PRESETS)
    assert str(err.value).startswith(message), str(err.value)


def test_a_layout_file_must_fit_its_product(tmp_path):
    from pathlib import Path

    ev = load_evaluator("shaver")
    example = read_layout(Path(__file__).parents[1] / "examples" / "shaver_layout.json")
    check_layout_fits(example, ev)                                   # the packaged example fits
    with pytest.raises(LayoutError, match=r"product: the layout is for 'screwdriver', the node's product is 'shaver'"):
        check_layout_fits(read_layout(Path(__file__).parents[1] / "examples" / "screwdriver_layout.json"), ev)
    from cell_description.products import BUILTIN_DIR
    renamed = shutil.copytree(BUILTIN_DIR / "shaver", tmp_path / "my_shaver")   # a folder of another name
    by_folder = layout_from_dict({"hands": example.to_dict()["hands"], "product": str(renamed / "product.yaml")},
                                 "lay.json")
    check_layout_fits(by_folder, load_evaluator(renamed))           # its folder or file names the product
    hands = example.to_dict()["hands"]
    hands[1]["model"] = "SGB77"
    with pytest.raises(LayoutError, match=r"hands.1.model: unknown balloon-hand model 'SGB77'"):
        check_layout_fits(layout_from_dict({"hands": hands}, "lay.json"), ev)
    hands = example.to_dict()["hands"]
    hands[2]["position"] = [1.0, 1.0, 0.0]
    with pytest.raises(LayoutError, match=r"lay.json: hands.2.position: hand 3 is not on the product 'shaver'"):
        check_layout_fits(layout_from_dict({"hands": hands}, "lay.json"), ev)


def test_one_line_joins_multi_problem_messages():
    assert one_line("a.json: x: bad\n a.json: y: worse \n") == "a.json: x: bad; a.json: y: worse"
    with pytest.raises(ProductError):
        load_evaluator("nope")
