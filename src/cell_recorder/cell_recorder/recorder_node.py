"""ROS 2 node ``recorder``: records the cell's topics into a rosbag2-compatible MCAP bag.

Wiring only; the file format is :mod:`cell_bag.writer`. Each listed topic is
subscribed as soon as a publisher appears (its type is taken from the graph), with the QoS that
matches all its publishers (reliable / transient-local when they all offer it, keep-last
``qos_depth``), and ``raw=True`` so the CDR bytes go to the bag untouched.

Parameters:
    topics          string list; relative names resolve in the node's namespace
                    (default: ft_sensor/wrench, cell/trial, cell/stage, cell/stage_status,
                    fixture/layout, fixture/state, fixture/fault, joint_states, /diagnostics)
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
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Dict, List, Optional

from cell_common.params import ParameterError, declare_parameters, param, parameter_errors
from cell_description import topics
from rclpy.node import Node

from cell_bag.errors import CellBagError
from cell_bag.writer import BagWriter

from cell_recorder.errors import ConfigError
from cell_recorder.ros_types import message_class, qos_spec, subscription_qos

DEFAULT_TOPICS = [topics.FT_WRENCH, topics.CELL_TRIAL, topics.CELL_STAGE, topics.CELL_STAGE_STATUS,
                  topics.FIXTURE_LAYOUT, topics.FIXTURE_STATE, topics.FIXTURE_FAULT, topics.JOINT_STATES,
                  topics.DIAGNOSTICS, topics.CELL_PAYLOAD_ESTIMATE, topics.CELL_FT_BASELINE]


def _plain_name(name: str) -> Optional[str]:
    if "/" in name or name in (".", ".."):
        return "must be a plain directory name"
    return None


@dataclass(frozen=True)
class RecorderParams:
    """The recorder's parameters (all fixed at start-up)."""

    topics: List[str] = param(DEFAULT_TOPICS, "topics to record; relative names resolve in the "
                              "node's namespace", non_empty=True)
    output_dir: str = param("bags", "directory of the bags; relative to the working directory",
                            non_empty=True)
    bag_name: str = param("", "bag directory name; empty: cell_<YYYYmmdd_HHMMSS>",
                          check=lambda v: _plain_name(v) if v else None,
                          rule="a plain directory name")
    flush_period_s: float = param(0.5, "longest time data stays unflushed", unit="s", gt=0.0, le=1.0)
    chunk_size_kib: int = param(256, "MCAP chunk size limit", unit="KiB", ge=1)
    compression: str = param("none", "chunk compression", choices=("none", "zstd", "lz4"))
    qos_depth: int = param(0, "keep-last depth of the subscriptions; 0: keep all", ge=0)
    discovery_period_s: float = param(0.5, "graph polling period", unit="s", gt=0.0)


class RecorderNode(Node):
    """Subscribes to the configured topics and writes every message to one bag."""

    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        p = declare_parameters(self, RecorderParams)
        self.wanted: List[str] = []
        for t in p.topics:
            try:
                self.wanted.append(self.resolve_topic_name(t))
            except Exception as exc:
                raise ParameterError("topics", p.topics, f"{t!r} is not a valid topic name: {exc}") from None
        name = p.bag_name or datetime.now().strftime("cell_%Y%m%d_%H%M%S")
        out_dir = Path(p.output_dir).expanduser()
        self.bag_dir = (out_dir if out_dir.is_absolute() else Path.cwd() / out_dir) / name
        self.qos_depth = depth = p.qos_depth
        discovery = p.discovery_period_s
        chunk_kib = p.chunk_size_kib
        with parameter_errors("output_dir", p.output_dir, (CellBagError, OSError)):
            self.writer = BagWriter(self.bag_dir, chunk_size=chunk_kib * 1024,
                                    flush_period_s=p.flush_period_s, compression=p.compression).open()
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
            except (ConfigError, CellBagError) as exc:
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
    """``python -m cell_recorder.recorder_node``; the console script is
    :func:`cell_recorder.entry_points.recorder` (stop handlers before this module's imports)."""
    from cell_recorder.entry_points import recorder

    return recorder(args)


if __name__ == "__main__":
    raise SystemExit(main())
