"""A node's ROS parameters declared from a typed model, validated, and one line on a bad value.

Every cell node describes its parameters once, as a dataclass whose fields carry the type (the
annotation), the default, a description, the unit and the rules (range, choices, non-empty,
list length, a custom check)::

    @dataclass(frozen=True)
    class RecorderParams:
        topics: List[str] = param(DEFAULT_TOPICS, "topics to record", non_empty=True)
        flush_period_s: float = param(0.5, "longest time data stays unflushed", unit="s", gt=0, le=1)
        compression: str = param("none", "chunk compression", choices=("none", "zstd", "lz4"))

    p = declare_parameters(node, RecorderParams)      # in the node's __init__
    p.flush_period_s                                   # 0.5, a float even for "flush_period_s:=1"

:func:`declare_parameters` declares every field up front with a ``ParameterDescriptor``
(description, unit, read-only, and the rules as "additional constraints", so
``ros2 param describe`` shows them), reads the values (overrides from ``--ros-args`` and
parameter files), validates them, and returns an instance of the model. A bad value raises
:class:`ParameterError` (``parameter NAME = VALUE: REASON``); ``cell_common.node_main.run_node``
turns it into one line ``NODE: invalid configuration: parameter NAME = VALUE: REASON`` and exit
code 2. The same rules check every later ``ros2 param set`` (an on-set callback answers
``successful=False`` with that reason); read-only fields are refused by rclpy itself.

Types: ``bool``, ``int``, ``float``, ``str`` and ``List[...]`` of them. Numbers must be finite;
an integer is accepted for a float (``rate_hz:=200``), never a bool for a number. Parameters are
declared with ``dynamic_typing`` so that a value of the wrong type reaches this validation (and
its one line) instead of failing inside rclpy's declaration with a traceback; the descriptor
still names the type.

What stays elsewhere: rules about a file or a product a parameter names belong to the plain
Python module that loads it (``balloon_hand_io.config``, ``iiwa_bridge.config``, the product
loader); wrap the load in :func:`parameter_errors` so its error becomes a
:class:`ParameterError` naming the parameter (or hand the library's error type to ``run_node``
as a ``config_errors`` entry). Cross-field rules go in the model's ``__post_init__`` and raise
:class:`ParameterError` too.

No rclpy import at module level (``node_main`` imports this module before the node's imports).
"""
from __future__ import annotations

import dataclasses
import math
import typing
from contextlib import contextmanager
from typing import Any, Callable, Dict, Iterator, Optional, Sequence, Tuple, Type, TypeVar

__all__ = ["param", "ParamSpec", "ParameterError", "declare_parameters", "declare_value",
           "check_value", "parameter_errors", "describe_values", "one_line"]

T = TypeVar("T")
_META = "cell_common.param"
#: longest value shown in a message [characters]
MAX_SHOWN = 80


def one_line(text: object) -> str:
    """A message as one line (multi-problem validation messages are joined with '; ')."""
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip())


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= MAX_SHOWN else text[:MAX_SHOWN - 3] + "..."


class ParameterError(ValueError):
    """A parameter has a bad value: ``parameter NAME = VALUE: REASON`` (one line)."""

    def __init__(self, name: str, value: Any, reason: str):
        self.name, self.value, self.reason = name, value, one_line(reason)
        super().__init__(f"parameter {name} = {_shown(value)}: {self.reason}")


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """What one field of a parameter model declares and checks (see :func:`param`)."""

    default: Any
    description: str
    unit: str = ""
    ge: Optional[float] = None
    gt: Optional[float] = None
    le: Optional[float] = None
    lt: Optional[float] = None
    choices: Optional[Tuple[Any, ...]] = None
    non_empty: bool = False
    length: Optional[int] = None
    read_only: bool = True
    check: Optional[Callable[[Any], Optional[str]]] = None
    rule: str = ""


def param(default: Any, description: str, *, unit: str = "", ge: float | None = None,
          gt: float | None = None, le: float | None = None, lt: float | None = None,
          choices: Sequence[Any] | None = None, non_empty: bool = False, length: int | None = None,
          read_only: bool = True, check: Callable[[Any], Optional[str]] | None = None,
          rule: str = "") -> Any:
    """A dataclass field that is a ROS parameter.

    Args:
        default: the value when none is given (a list is copied per instance).
        description: what it is, for ``ros2 param describe``.
        unit: shown after the description and in range messages (``"s"``, ``"Hz"``, ``"N"``).
        ge, gt, le, lt: bounds of a number (of each item of a number list).
        choices: the allowed values (of each item of a list).
        non_empty: a string or list must not be empty.
        length: a list must have exactly this many items.
        read_only: fixed at start-up (rclpy refuses ``ros2 param set``); False for tunables.
        check: an extra rule: called with the converted value, returns the reason it is bad,
            or None.
        rule: how ``check``'s rule reads in the descriptor's constraints.
    """
    spec = ParamSpec(default, description, unit, ge, gt, le, lt,
                     tuple(choices) if choices is not None else None, non_empty, length,
                     read_only, check, rule)
    if isinstance(default, (list, tuple)):
        items = list(default)
        return dataclasses.field(default_factory=lambda: list(items), metadata={_META: spec})
    return dataclasses.field(default=default, metadata={_META: spec})


# ------------------------------------------------------------------------------ the rules
_KINDS = {bool: "bool", int: "int", float: "float", str: "str"}


def _kind(annotation) -> Tuple[str, bool]:
    """(``"bool" | "int" | "float" | "str"``, is a list) of a field's annotation."""
    origin = typing.get_origin(annotation)
    if origin is list:
        (item,) = typing.get_args(annotation)[:1] or (str,)
        if item not in _KINDS:
            raise TypeError(f"unsupported parameter list item type {item!r}")
        return _KINDS[item], True
    if annotation not in _KINDS:
        raise TypeError(f"unsupported parameter type {annotation!r}")
    return _KINDS[annotation], False


def _fmt(x: float) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _range_text(spec: ParamSpec) -> str:
    lo = (f"[{_fmt(spec.ge)}" if spec.ge is not None else f"({_fmt(spec.gt)}" if spec.gt is not None else None)
    hi = (f"{_fmt(spec.le)}]" if spec.le is not None else f"{_fmt(spec.lt)})" if spec.lt is not None else None)
    unit = f" {spec.unit}" if spec.unit else ""
    if lo and hi:
        return f" in {lo}, {hi}{unit}"
    if lo:
        return f" {'>=' if spec.ge is not None else '>'} {lo[1:]}{unit}"
    if hi:
        return f" {'<=' if spec.le is not None else '<'} {hi[:-1]}{unit}"
    return ""


_NOUN = {"bool": "true or false", "int": "an integer", "float": "a finite number", "str": "a string"}
_PLURAL = {"bool": "booleans", "int": "integers", "float": "finite numbers", "str": "strings"}


def _rule_text(spec: ParamSpec, kind: str, is_list: bool) -> str:
    """The rule as a message reads: ``a finite number in (0, 1000] Hz``."""
    if spec.choices is not None:
        text = "one of " + ", ".join(str(c) for c in spec.choices)
        return f"a list of {text}" if is_list else text
    noun = _PLURAL[kind] if is_list else _NOUN[kind]
    if kind == "str" and spec.non_empty and not is_list:
        noun = "a non-empty string"
    rng = _range_text(spec) if kind in ("int", "float") else ""
    if not is_list:
        return noun + rng
    count = f"{spec.length} " if spec.length is not None else ""
    empty = "a non-empty " if spec.non_empty and spec.length is None else "a "
    return f"{empty}list of {count}{noun}" + (f", each{rng}" if rng else "")


def _scalar(kind: str, value: Any, spec: ParamSpec) -> Tuple[bool, Any]:
    """(ok, converted value) of one scalar against the type, range and choices."""
    if kind == "bool":
        ok = isinstance(value, bool)
    elif kind == "str":
        ok = isinstance(value, str)
    elif isinstance(value, bool) or not isinstance(value, (int, float)):
        ok = False
    elif kind == "int":
        ok = isinstance(value, int)
    else:
        value = float(value)
        ok = math.isfinite(value)
    if ok and kind in ("int", "float"):
        ok = ((spec.ge is None or value >= spec.ge) and (spec.gt is None or value > spec.gt)
              and (spec.le is None or value <= spec.le) and (spec.lt is None or value < spec.lt))
    if ok and spec.choices is not None:
        ok = value in spec.choices
    return ok, value


def _convert(spec: ParamSpec, kind: str, is_list: bool, value: Any) -> Tuple[Optional[str], Any]:
    """(reason or None, converted value)."""
    if is_list:
        if value is None:                     # "x: []" in a parameter file is typeless (NOT_SET)
            value = []
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            return "must be " + _rule_text(spec, kind, True), value
        out = []
        for item in value:
            ok, item = _scalar(kind, item, spec)
            if not ok:
                return "must be " + _rule_text(spec, kind, True), value
            out.append(item)
        if (spec.length is not None and len(out) != spec.length) or (spec.non_empty and not out):
            return "must be " + _rule_text(spec, kind, True), value
        value = out
    else:
        ok, value = _scalar(kind, value, spec)
        if not ok or (spec.non_empty and kind == "str" and not value):
            return "must be " + _rule_text(spec, kind, False), value
    if spec.check is not None:
        reason = spec.check(value)
        if reason:
            return reason, value
    return None, value


def _fields(model: type) -> Dict[str, Tuple[ParamSpec, str, bool]]:
    hints = typing.get_type_hints(model)
    out = {}
    for f in dataclasses.fields(model):
        spec = f.metadata.get(_META)
        if spec is not None:
            out[f.name] = (spec, *_kind(hints[f.name]))
    return out


def check_value(model: type, name: str, value: Any) -> Any:
    """``value`` of ``model``'s parameter ``name`` checked and converted (an int for a float
    becomes a float); raises :class:`ParameterError`."""
    spec, kind, is_list = _fields(model)[name]
    reason, converted = _convert(spec, kind, is_list, value)
    if reason:
        raise ParameterError(name, value, reason)
    return converted


# ------------------------------------------------------------------------------ ROS side
def _descriptor(name: str, spec: ParamSpec, kind: str, is_list: bool):
    from rcl_interfaces.msg import ParameterDescriptor

    description = spec.description + (f" [{spec.unit}]" if spec.unit else "")
    constraints = _rule_text(spec, kind, is_list)
    if spec.rule:
        constraints += f"; {spec.rule}"
    return ParameterDescriptor(name=name, description=description, read_only=spec.read_only,
                               dynamic_typing=True, additional_constraints=constraints)


def _value(node, name: str) -> Any:
    from rclpy.exceptions import ParameterUninitializedException

    try:
        return node.get_parameter(name).value
    except ParameterUninitializedException:     # declared from "x: []" in a parameter file
        return None


def declare_value(node, name: str, default: Any, description: str = "", *,
                  read_only: bool = True, constraints: str = "") -> Any:
    """Declare one parameter outside a model (a key of a library's own configuration model,
    checked there) with ``dynamic_typing``: a value of the wrong type is that model's to refuse
    with its message, not rclpy's declaration's traceback. Returns the value (None when unset)."""
    from rcl_interfaces.msg import ParameterDescriptor

    node.declare_parameter(name, default, ParameterDescriptor(
        name=name, description=description, read_only=read_only, dynamic_typing=True,
        additional_constraints=constraints))
    return _value(node, name)


def declare_parameters(node, model: Type[T]) -> T:
    """Declare every parameter of the dataclass ``model`` on ``node``, validate the values,
    and return them as a ``model`` instance; later ``ros2 param set`` calls are checked by the
    same rules. Raises :class:`ParameterError` for the first bad value."""
    fields = _fields(model)
    for name, (spec, kind, is_list) in fields.items():
        default = list(spec.default) if is_list else spec.default
        node.declare_parameter(name, default, _descriptor(name, spec, kind, is_list))
    values = {}
    for name, (spec, kind, is_list) in fields.items():
        value = _value(node, name)
        reason, values[name] = _convert(spec, kind, is_list, value)
        if reason:
            raise ParameterError(name, value, reason)

    def on_set(params):
        from rcl_interfaces.msg import SetParametersResult

        for p in params:
            if p.name in fields:
                spec, kind, is_list = fields[p.name]
                reason, _ = _convert(spec, kind, is_list, p.value)
                if reason:
                    return SetParametersResult(successful=False,
                                               reason=str(ParameterError(p.name, p.value, reason)))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return model(**values)


def describe_values(values: Any) -> str:
    """``name=value`` pairs of a model instance, for the node's start-up log line."""
    return " ".join(f"{f.name}={getattr(values, f.name)!r}" for f in dataclasses.fields(values))


@contextmanager
def parameter_errors(name: str, value: Any,
                     errors: Tuple[Type[BaseException], ...] = (ValueError, OSError)) -> Iterator[None]:
    """Inside the block, an error of ``errors`` (a loader's: the file or product the parameter
    names is missing or bad) becomes :class:`ParameterError` ``(name, value, its message)``."""
    try:
        yield
    except ParameterError:
        raise
    except errors as exc:
        raise ParameterError(name, value, str(exc)) from None
