"""QoS profiles as rosbag2 stores them (plain library: no rclpy).

rosbag2 keeps, per topic, the QoS its publishers offered (``offered_qos_profiles``): on each MCAP
channel as a YAML string, and in ``metadata.yaml`` as a list. Version 9 (Jazzy) writes policy
names (``reliable``, ``transient_local`` ...) and durations as ``{sec, nsec}``; older bags wrote
integer enums, which :meth:`QosSpec.from_dict` also reads. The recorder converts rclpy's
``QoSProfile`` to and from :class:`QosSpec` at its node boundary (``cell_recorder.ros_types``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Sequence, Union

import yaml

from cell_bag.errors import ConfigError

INFINITE_NS = 9223372036854775807
"""RMW_DURATION_INFINITE, written as sec 9223372036, nsec 854775807."""

_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown",
                4: "best_available"}
_DURABILITY = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown",
               4: "best_available"}
_LIVELINESS = {0: "system_default", 1: "automatic", 2: "manual_by_node", 3: "manual_by_topic",
               4: "unknown", 5: "best_available"}


def _policy(value: Union[int, str], table: Dict[int, str], what: str) -> str:
    if isinstance(value, bool):
        raise ConfigError(f"QoS {what}: expected a name or number, got {value!r}")
    if isinstance(value, int):
        if value not in table:
            raise ConfigError(f"QoS {what}: unknown value {value!r}")
        return table[value]
    name = str(value).strip().lower()
    if name not in table.values():
        raise ConfigError(f"QoS {what}: unknown value {value!r}; expected one of {sorted(table.values())}")
    return name


def _duration(ns: int) -> Dict[str, int]:
    ns = int(ns)
    if ns >= INFINITE_NS or ns < 0:
        return {"sec": 9223372036, "nsec": 854775807}
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _duration_ns(d: Dict[str, int]) -> int:
    sec, nsec = int(d["sec"]), int(d["nsec"])
    if (sec, nsec) in ((9223372036, 854775807), (2147483647, 4294967295), (2147483647, 2147483647)):
        return INFINITE_NS
    return sec * 1_000_000_000 + nsec


@dataclass(frozen=True)
class QosSpec:
    """One publisher's QoS, as rosbag2 stores it (policy names, durations in ns)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def to_dict(self) -> dict:
        """The rosbag2 metadata-version-9 mapping."""
        return {
            "history": self.history, "depth": int(self.depth), "reliability": self.reliability,
            "durability": self.durability, "deadline": _duration(self.deadline_ns),
            "lifespan": _duration(self.lifespan_ns), "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }

    @classmethod
    def from_dict(cls, d: dict) -> "QosSpec":
        """Accepts both the v9 names and the older integer enums."""
        try:
            return cls(
                history=_policy(d["history"], _HISTORY, "history"), depth=int(d["depth"]),
                reliability=_policy(d["reliability"], _RELIABILITY, "reliability"),
                durability=_policy(d["durability"], _DURABILITY, "durability"),
                deadline_ns=_duration_ns(d["deadline"]), lifespan_ns=_duration_ns(d["lifespan"]),
                liveliness=_policy(d["liveliness"], _LIVELINESS, "liveliness"),
                liveliness_lease_duration_ns=_duration_ns(d["liveliness_lease_duration"]),
                avoid_ros_namespace_conventions=bool(d.get("avoid_ros_namespace_conventions", False)))
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"QoS profile {d!r} is incomplete or malformed: {exc}") from None


def qos_profiles_yaml(profiles: Sequence[QosSpec]) -> str:
    """The ``offered_qos_profiles`` channel metadata string (empty for no profiles)."""
    if not profiles:
        return ""
    return yaml.safe_dump([p.to_dict() for p in profiles], default_flow_style=False,
                          sort_keys=False).strip()


def parse_qos_profiles(value: Union[str, list, None]) -> List[QosSpec]:
    """Read ``offered_qos_profiles`` from channel metadata (a YAML string) or metadata.yaml."""
    if value is None or value == "":
        return []
    items = yaml.safe_load(value) if isinstance(value, str) else value
    if not isinstance(items, list):
        raise ConfigError(f"offered_qos_profiles: expected a list, got {items!r}")
    return [QosSpec.from_dict(item) for item in items]
