"""ROS 2 node ``recorder``: records the cell's topics into a rosbag2-compatible MCAP bag.

Wiring only; the file format is :mod:`cell_recorder.mcap_bag`. Each listed topic is
subscribed as soon as a publisher appears (its type is taken from the graph), with the QoS that
matches all its publishers (reliable / transient-local when they all offer it, keep-last
``qos_depth``), and ``raw=True`` so the CDR bytes go to the bag untouched.

Parameters:
    topics          string list; relative names resolve in the node's namespace
                    (default: ft_sensor/wrench, cell/trial, cell/stage, fixture/layout,
                    fixture/state, fixture/fault, joint_states, /diagnostics)
    output_dir      directory holding the bags; relative paths resolve against the working
                    directory (default ``bags``)
    bag_name        the bag's directory name (default ``cell_<YYYYmmdd_HHMMSS>``)
    flush_period_s  the open chunk is written out at least this often, (0, 1] s (default 0.5)
    chunk_size_kib  chunk size limit, KiB (default 256)
    compression     none | zstd | lz4 (default none, as rosbag2)
    qos_depth       keep-last depth of the subscriptions; 0 (default) keeps all, so no sample
                    is dropped by the recorder's reader
    discovery_period_s  how often the graph is checked for the listed topics (default 0.5)

On shutdown the bag is closed (summary, metadata.yaml) and one line
``RECORDER_SUMMARY {json}`` is logged with the bag path and per-topic counts.
"""
from __future__ import annotations

import json
import time
from datetime import datetime
from pathlib import Path
from typing import Dict, List, Optional

from cell_common.node_main import run_node
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from cell_recorder.errors import CellRecorderError, ConfigError
from cell_recorder.mcap_bag import BagWriter
from cell_recorder.ros_types import message_class, qos_spec, subscription_qos

DEFAULT_TOPICS = ["ft_sensor/wrench", "cell/trial", "cell/stage", "fixture/layout",
                  "fixture/state", "fixture/fault", "joint_states", "/diagnostics"]


def _ro(text: str, number: bool = False) -> ParameterDescriptor:
    # number: "flush_period_s:=1" (an integer) is accepted as 1.0
    return ParameterDescriptor(description=text, read_only=True, dynamic_typing=number)


def _float(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"parameter {name}: expected a number, got {value!r}")
    return float(value)


class RecorderNode(Node):
    """Subscribes to the configured topics and writes every message to one bag."""

    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        self.declare_parameter("topics", DEFAULT_TOPICS, _ro("topics to record"))
        self.declare_parameter("output_dir", "bags", _ro("directory of the bags"))
        self.declare_parameter("bag_name", "", _ro("bag directory name; empty: cell_<time>"))
        self.declare_parameter("flush_period_s", 0.5, _ro("longest time data stays unflushed, s", True))
        self.declare_parameter("chunk_size_kib", 256, _ro("MCAP chunk size limit, KiB"))
        self.declare_parameter("compression", "none", _ro("none | zstd | lz4"))
        self.declare_parameter("qos_depth", 0, _ro("keep-last depth of the subscriptions; 0: keep all"))
        self.declare_parameter("discovery_period_s", 0.5, _ro("graph polling period, s", True))
        g = lambda n: self.get_parameter(n).value  # noqa: E731

        topics = [str(t) for t in (g("topics") or [])]
        if not topics:
            raise ConfigError("parameter topics: empty; give at least one topic to record")
        self.wanted: List[str] = []
        for t in topics:
            try:
                self.wanted.append(self.resolve_topic_name(t))
            except Exception as exc:
                raise ConfigError(f"parameter topics: {t!r} is not a valid topic name: {exc}") from None
        name = str(g("bag_name")) or datetime.now().strftime("cell_%Y%m%d_%H%M%S")
        if "/" in name or name in (".", ".."):
            raise ConfigError(f"parameter bag_name: must be a plain directory name, got {name!r}")
        out_dir = Path(str(g("output_dir")) or "bags").expanduser()
        self.bag_dir = (out_dir if out_dir.is_absolute() else Path.cwd() / out_dir) / name
        depth = int(g("qos_depth"))
        if depth < 0:
            raise ConfigError(f"parameter qos_depth: must be >= 0 (0: keep all), got {depth}")
        self.qos_depth = depth
        discovery = _float("discovery_period_s", g("discovery_period_s"))
        if not discovery > 0:
            raise ConfigError(f"parameter discovery_period_s: must be > 0, got {discovery}")
        chunk_kib = int(g("chunk_size_kib"))
        if chunk_kib < 1:
            raise ConfigError(f"parameter chunk_size_kib: must be >= 1, got {chunk_kib}")
        try:
            self.writer = BagWriter(self.bag_dir, chunk_size=chunk_kib * 1024,
                                    flush_period_s=_float("flush_period_s", g("flush_period_s")),
                                    compression=str(g("compression"))).open()
        except CellRecorderError as exc:
            raise ConfigError(f"recorder: {exc}") from None
        self.subs: Dict[str, object] = {}
        self.counts: Dict[str, int] = {}
        self._warned: Dict[str, str] = {}
        self.discovery_timer = self.create_timer(discovery, self._discover)
        self.flush_timer = self.create_timer(self.writer.flush_period_s / 2.0, self.writer.maybe_flush)
        self.get_logger().info(
            f"recording {self.wanted} into {self.bag_dir} (flush_period_s="
            f"{self.writer.flush_period_s:g}, chunk {chunk_kib} KiB, compression "
            f"{self.writer.compression}, history {'keep_all' if depth == 0 else f'keep_last({depth})'})")
        self._discover()

    def _discover(self) -> None:
        pending = [t for t in self.wanted if t not in self.subs]
        if not pending:
            return
        graph = dict(self.get_topic_names_and_types())
        for topic in pending:
            types = graph.get(topic)
            if not types:
                continue
            type_name = types[0]
            if len(types) > 1 and self._warned.get(topic) != "types":
                self._warned[topic] = "types"
                self.get_logger().warning(f"{topic} has several types {types}; recording {type_name}")
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            offered = [qos_spec(i.qos_profile) for i in infos]
            try:
                msg_type = message_class(type_name)
                self.writer.add_topic(topic, type_name, offered)
            except CellRecorderError as exc:
                if self._warned.get(topic) != str(exc):
                    self._warned[topic] = str(exc)
                    self.get_logger().error(f"cannot record {topic}: {exc}")
                continue
            self.counts[topic] = 0
            self.subs[topic] = self.create_subscription(
                msg_type, topic, self._make_callback(topic),
                subscription_qos(offered, self.qos_depth), raw=True)
            self.get_logger().info(f"recording {topic} [{type_name}] from {len(infos)} publisher(s)")

    def _make_callback(self, topic: str):
        writer, counts = self.writer, self.counts

        def on_message(data: bytes, info: dict) -> None:   # two args: rclpy passes MessageInfo
            now = time.time_ns()
            sent = info.get("source_timestamp") if isinstance(info, dict) else None
            writer.write(topic, data, now, sent or now)
            counts[topic] += 1

        return on_message

    def summary(self) -> dict:
        return {"bag": str(self.bag_dir), "file": str(self.writer.mcap_path),
                "counts": dict(self.counts), "messages": sum(self.counts.values())}

    def close(self) -> dict:
        """Close the bag (idempotent) and return the summary."""
        self.writer.close()
        return self.summary()

    def destroy_node(self):
        summary = self.close()
        try:
            self.get_logger().info("RECORDER_SUMMARY " + json.dumps(summary))
        except Exception:
            print("RECORDER_SUMMARY " + json.dumps(summary), flush=True)
        return super().destroy_node()


def main(args: Optional[List[str]] = None) -> int:
    # SIGINT and SIGTERM both stop the spin without raising inside a callback (a write or a
    # flush half done), and a second signal cannot interrupt the bag's close
    # (cell_common.stop_signals)
    return run_node(RecorderNode, args=args, single_threaded=True, errors={ConfigError: (2, "recorder")})


if __name__ == "__main__":
    raise SystemExit(main())
