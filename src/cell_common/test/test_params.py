"""cell_common.params: parameters declared from a typed model, validated, described, and
checked again on every later set."""
from dataclasses import dataclass
from typing import List

import pytest

from cell_common.params import (ParameterError, check_value, declare_parameters, describe_values, param,
                                parameter_errors)


@dataclass(frozen=True)
class Model:
    rate_hz: float = param(50.0, "polling rate", unit="Hz", gt=0.0, le=1000.0)
    depth: int = param(10, "queue depth", ge=1)
    mode: str = param("sim", "backend", choices=("sim", "real"))
    name: str = param("cell", "a name", non_empty=True)
    enabled: bool = param(True, "on or off")
    wrench: List[float] = param([0.0] * 6, "a wrench", length=6)
    topics: List[str] = param(["a", "b"], "topics", non_empty=True)
    sens: List[float] = param([], "empty or 6 values", gt=0.0,
                              check=lambda v: None if len(v) in (0, 6) else "must be empty or 6 values")
    gain: float = param(0.5, "a tunable", ge=0.0, read_only=False)


@pytest.fixture
def make_node():
    import rclpy
    from rclpy.node import Node

    context = rclpy.Context()
    rclpy.init(context=context)
    nodes = []

    def make(**overrides):
        from rclpy.parameter import Parameter

        node = Node(f"params_{len(nodes)}", context=context,
                    parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
        nodes.append(node)
        return node

    yield make
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown(context=context)


def test_defaults_and_conversions(make_node):
    p = declare_parameters(make_node(rate_hz=200, sens=[1, 2, 3, 4, 5, 6]), Model)
    assert p == Model(rate_hz=200.0, sens=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    assert isinstance(p.rate_hz, float) and all(isinstance(v, float) for v in p.sens)
    assert "rate_hz=200.0" in describe_values(p)


@pytest.mark.parametrize("name,value,reason", [
    ("rate_hz", 0.0, "must be a finite number in (0, 1000] Hz"),
    ("rate_hz", 5000.0, "must be a finite number in (0, 1000] Hz"),
    ("rate_hz", float("nan"), "must be a finite number in (0, 1000] Hz"),
    ("rate_hz", float("inf"), "must be a finite number in (0, 1000] Hz"),
    ("rate_hz", "fast", "must be a finite number in (0, 1000] Hz"),
    ("rate_hz", True, "must be a finite number in (0, 1000] Hz"),
    ("depth", 0, "must be an integer >= 1"),
    ("depth", 2.5, "must be an integer >= 1"),
    ("mode", "pcan", "must be one of sim, real"),
    ("name", "", "must be a non-empty string"),
    ("name", 12, "must be a non-empty string"),
    ("enabled", 1, "must be true or false"),
    ("wrench", [1.0, 2.0], "must be a list of 6 finite numbers"),
    ("wrench", [0.0] * 5 + [float("nan")], "must be a list of 6 finite numbers"),
    ("topics", [], "must be a non-empty list of strings"),
    ("sens", [1.0, 2.0], "must be empty or 6 values"),
    ("sens", [1.0] * 5 + [-1.0], "must be a list of finite numbers, each > 0"),
])
def test_a_bad_value_is_one_line_naming_parameter_and_value(make_node, name, value, reason):
    with pytest.raises(ParameterError) as err:
        declare_parameters(make_node(**{name: value}), Model)
    assert str(err.value) == f"parameter {name} = {value!r}: {reason}"
    assert err.value.name == name and "\n" not in str(err.value)


def test_an_empty_list_from_a_parameter_file_is_an_empty_list(make_node):
    from rclpy.parameter import Parameter

    node = make_node()
    node._parameter_overrides["sens"] = Parameter("sens", Parameter.Type.NOT_SET)   # "sens: []"
    assert declare_parameters(node, Model).sens == []


def test_ros2_param_describe_shows_description_unit_and_rules(make_node):
    node = make_node()
    declare_parameters(node, Model)
    d = node.describe_parameter("rate_hz")
    assert d.description == "polling rate [Hz]" and d.read_only
    assert d.additional_constraints == "a finite number in (0, 1000] Hz"
    assert node.describe_parameter("mode").additional_constraints == "one of sim, real"
    assert not node.describe_parameter("gain").read_only


def test_later_sets_are_checked_by_the_same_rules(make_node):
    from rclpy.parameter import Parameter

    node = make_node()
    declare_parameters(node, Model)
    bad, = node.set_parameters([Parameter("gain", value=-1.0)])
    assert not bad.successful and bad.reason == "parameter gain = -1.0: must be a finite number >= 0"
    good, = node.set_parameters([Parameter("gain", value=2)])
    assert good.successful and check_value(Model, "gain", node.get_parameter("gain").value) == 2.0
    fixed, = node.set_parameters([Parameter("rate_hz", value=10.0)])
    assert not fixed.successful and "read-only" in fixed.reason


def test_parameter_errors_names_the_parameter_of_a_loader_error():
    with pytest.raises(ParameterError) as err:
        with parameter_errors("config_file", "/nope.yaml"):
            raise FileNotFoundError("/nope.yaml: no such file\nsecond line")
    assert str(err.value) == "parameter config_file = '/nope.yaml': /nope.yaml: no such file; second line"
    with pytest.raises(KeyError):
        with parameter_errors("config_file", "x", (ValueError,)):
            raise KeyError("not a loader error")
