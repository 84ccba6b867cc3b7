"""Typed errors of iiwa_bridge: one root, ``IiwaBridgeError``; subclasses end in ``Error``.

Tool errors carry the device's own code (OnRobot command result / error bits, Robotiq gFLT) so
callers can react to them and the node can report them verbatim as a failure reason.
"""
from __future__ import annotations


class IiwaBridgeError(Exception):
    """Root of every error raised by iiwa_bridge."""


class ConfigError(IiwaBridgeError, ValueError):
    """A configuration file or parameter is invalid; the message names file, field and value."""


class KinematicsError(IiwaBridgeError):
    """The robot model cannot be loaded or a frame does not exist."""


class IkError(KinematicsError):
    """Inverse kinematics did not converge within tolerance (carries the residual)."""

    def __init__(self, message: str, position_error_m: float = float("nan"),
                 rotation_error_rad: float = float("nan")):
        super().__init__(message)
        self.position_error_m = position_error_m
        self.rotation_error_rad = rotation_error_rad


class MotionError(IiwaBridgeError):
    """A motion could not be planned (unreachable, limits) or an operation failed."""


class BackendError(IiwaBridgeError):
    """The arm backend refused a command (not armed, no state yet, stopped)."""


class ToolError(IiwaBridgeError):
    """Root of tool (screwdriver / gripper) errors."""


class ToolCommunicationError(ToolError):
    """No or malformed answer from a tool controller (XML-RPC fault, Modbus timeout)."""


class ToolTimeoutError(ToolError, TimeoutError):
    """A tool stayed busy longer than the caller allowed."""


class InvalidGoalError(MotionError):
    """A goal field is not a number, out of its range, or names an unknown kind or test.

    ``str()`` is the goal's ``failure_reason``: ``invalid goal: <field> = <value>: <rule>``
    (``invalid goal: force = nan: must be a finite number >= 0 N``)."""

    def __init__(self, field: str, value: str, rule: str):
        super().__init__(f"invalid goal: {field} = {value}: {rule}")
        self.field = field
        self.value = value
        self.rule = rule
