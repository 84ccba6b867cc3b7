"""Glue between rclpy's objects and the recorder's plain ones (the only rclpy-aware helpers
besides the nodes): message classes from type names, QoS profiles to and from QosSpec."""
from __future__ import annotations

import importlib
from typing import List, Sequence

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

from cell_bag.msg_definitions import split_type_name
from cell_bag.qos import INFINITE_NS, QosSpec

from cell_recorder.errors import ConfigError


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Type`` (imports ``pkg.msg``)."""
    pkg, kind, name = split_type_name(type_name)
    try:
        module = importlib.import_module(f"{pkg}.{kind}")
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"message type {type_name!r} cannot be imported: {exc}") from None


def _ns(d) -> int:
    ns = d.nanoseconds if hasattr(d, "nanoseconds") else int(d)
    return INFINITE_NS if ns >= INFINITE_NS or ns < 0 else ns


def qos_spec(profile: QoSProfile) -> QosSpec:
    """rclpy QoSProfile -> QosSpec (for the bag's ``offered_qos_profiles``)."""
    return QosSpec(
        history=HistoryPolicy(profile.history).name.lower(), depth=int(profile.depth),
        reliability=ReliabilityPolicy(profile.reliability).name.lower(),
        durability=DurabilityPolicy(profile.durability).name.lower(),
        deadline_ns=_ns(profile.deadline), lifespan_ns=_ns(profile.lifespan),
        liveliness=LivelinessPolicy(profile.liveliness).name.lower(),
        liveliness_lease_duration_ns=_ns(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def subscription_qos(offered: Sequence[QosSpec], depth: int) -> QoSProfile:
    """What to request so every publisher matches (rosbag2's rule): reliable only if all offer
    it, transient-local only if all offer it; keep-last ``depth``, or keep-all for depth 0
    (nothing dropped on the reader side, even when a transient-local history arrives as a
    burst on late joining)."""
    reliable = bool(offered) and all(q.reliability == "reliable" for q in offered)
    latched = bool(offered) and all(q.durability == "transient_local" for q in offered)
    keep_all = int(depth) <= 0
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if keep_all else HistoryPolicy.KEEP_LAST,
        depth=1 if keep_all else int(depth),
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def publisher_qos(recorded: Sequence[QosSpec], min_depth: int = 10) -> QoSProfile:
    """What to offer when replaying: the recorded publishers' reliability and durability (when
    they agree), keep-last at least ``min_depth``."""
    if not recorded:
        return QoSProfile(depth=min_depth)
    first = recorded[0]
    same = all(q.reliability == first.reliability and q.durability == first.durability
               for q in recorded)
    reliability = ReliabilityPolicy.BEST_EFFORT if (same and first.reliability == "best_effort") \
        else ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.TRANSIENT_LOCAL if (same and first.durability == "transient_local") \
        else DurabilityPolicy.VOLATILE
    depth = max([min_depth] + [q.depth for q in recorded if q.history == "keep_last"])
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=durability)


__all__: List[str] = ["message_class", "qos_spec", "subscription_qos", "publisher_qos"]
