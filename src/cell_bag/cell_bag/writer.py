"""Write rosbag2-compatible MCAP bags (plain library: no rclpy, no message classes).

A bag is a rosbag2 directory, as ``ros2 bag record -s mcap`` makes it::

    bags/<name>/
        metadata.yaml        rosbag2 bag information, version 9 (Jazzy), written on close
        <name>_0.mcap        the data

The MCAP file follows what rosbag2's MCAP storage plugin writes, so ``ros2 bag info``,
``ros2 bag play``, ``mcap_ros2`` and ``rosbags`` accept it:

- header profile ``ros2``; library ``cell_bag/<version>; mcap-python/<version>``;
- one schema per type, named ``pkg/msg/Type``, encoding ``ros2msg``, the full definition with
  dependencies (:mod:`cell_bag.msg_definitions`);
- one channel per topic, message encoding ``cdr``, metadata ``offered_qos_profiles`` (YAML of
  the publishers' QoS, rosbag2 v9 style) and ``topic_type_hash`` when known;
- messages with ``log_time`` = receive time and ``publish_time`` = the publisher's source time;
- on close, a ``rosbag2`` metadata record (``serialized_metadata``, ``ROS_DISTRO``) and the
  summary: schemas, channels, statistics, chunk and message indexes.

Crash safety: messages go into chunks of at most ``chunk_size`` bytes, and :meth:`BagWriter.flush`
(called at least every ``flush_period_s``, by the writer itself on each write and by the
recorder's timer) closes the open chunk and hands it to the OS. A ``kill -9`` therefore loses
at most the last ``flush_period_s`` of data; the completed chunks are salvaged by
:func:`cell_bag.recover.recover_bag`.
"""
from __future__ import annotations

import io
import os
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence, Union

import yaml
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from cell_bag.errors import BagError, ConfigError
from cell_bag.msg_definitions import MessageDefinitions
from cell_bag.qos import QosSpec, qos_profiles_yaml

__version__ = "0.1.0"
LIBRARY = f"cell_bag/{__version__}; {LIBRARY_IDENTIFIER}"
METADATA_VERSION = 9
ROS_DISTRO = "jazzy"


@dataclass
class TopicStats:
    """One recorded topic and what was written on it."""

    name: str
    type_name: str
    offered_qos: List[QosSpec]
    type_hash: str = ""
    channel_id: int = 0
    message_count: int = 0
    first_ns: Optional[int] = None
    last_ns: Optional[int] = None


def bag_metadata(file_name: str, topics: Iterable[TopicStats], start_ns: Optional[int],
                 end_ns: Optional[int], ros_distro: str = ROS_DISTRO) -> dict:
    """The ``rosbag2_bagfile_information`` mapping (version 9) for a one-file MCAP bag."""
    topics = list(topics)
    count = sum(t.message_count for t in topics)
    start = int(start_ns) if start_ns is not None else 0
    duration = max(0, int(end_ns) - start) if end_ns is not None and start_ns is not None else 0
    return {
        "version": METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type_name,
                                "serialization_format": "cdr",
                                "offered_qos_profiles": [q.to_dict() for q in t.offered_qos],
                                "type_description_hash": t.type_hash or ""},
             "message_count": t.message_count} for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
        "custom_data": None,
        "ros_distro": ros_distro,
    }


def write_metadata_yaml(bag_dir: Path, info: dict) -> Path:
    """Write ``metadata.yaml`` atomically (temp file, then rename)."""
    path = Path(bag_dir) / "metadata.yaml"
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, default_flow_style=False,
                                  sort_keys=False))
    os.replace(tmp, path)
    return path


_COMPRESSION = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}


class BagWriter:
    """Writes one rosbag2 directory with one MCAP file. Thread-safe.

    Args:
        bag_dir: the directory to create (must not exist, or be empty).
        chunk_size: a chunk is closed once it holds this many bytes [bytes].
        flush_period_s: a chunk is also closed, and the file flushed, when the last flush is
            this old; at most this much data is lost on a crash [s].
        compression: ``none`` (rosbag2's default for MCAP), ``zstd`` or ``lz4``, per chunk.
        definitions: where message definitions come from (default: the .msg files on disk).
        fsync: also ``os.fsync`` on each flush (survives power loss, not only process death).
    """

    def __init__(self, bag_dir: Union[str, os.PathLike], *, chunk_size: int = 256 * 1024,
                 flush_period_s: float = 0.5, compression: str = "none",
                 definitions: Optional[MessageDefinitions] = None, fsync: bool = False):
        if not chunk_size > 0:
            raise ConfigError(f"chunk_size must be > 0 bytes, got {chunk_size!r}")
        if not 0 < flush_period_s <= 1.0:
            raise ConfigError(f"flush_period_s must be in (0, 1] s so a crash loses at most 1 s, "
                              f"got {flush_period_s!r}")
        if compression not in _COMPRESSION:
            raise ConfigError(f"compression must be one of {sorted(_COMPRESSION)}, got {compression!r}")
        self.bag_dir = Path(bag_dir)
        self.name = self.bag_dir.name
        self.mcap_path = self.bag_dir / f"{self.name}_0.mcap"
        self.chunk_size = int(chunk_size)
        self.flush_period_s = float(flush_period_s)
        self.compression = compression
        self.definitions = definitions or MessageDefinitions()
        self.fsync = bool(fsync)
        self.topics: Dict[str, TopicStats] = {}
        self._schemas: Dict[str, int] = {}
        self._lock = threading.RLock()
        self._file: Optional[io.BufferedWriter] = None
        self._writer: Optional[Writer] = None
        self._last_flush = time.monotonic()
        self._start_ns: Optional[int] = None
        self._end_ns: Optional[int] = None
        self.closed = False

    # ---------------------------------------------------------------- lifecycle
    def open(self) -> "BagWriter":
        if self.bag_dir.exists() and (not self.bag_dir.is_dir() or any(self.bag_dir.iterdir())):
            raise BagError(self.bag_dir, "exists and is not an empty directory; "
                           "choose another bag_name")
        try:
            self.bag_dir.mkdir(parents=True, exist_ok=True)
            self._file = open(self.mcap_path, "xb")
        except OSError as exc:
            raise BagError(self.bag_dir, f"cannot create the bag: {exc}") from exc
        self._writer = Writer(self._file, chunk_size=self.chunk_size,
                              compression=_COMPRESSION[self.compression])
        self._writer.start(profile="ros2", library=LIBRARY)
        self._file.flush()
        self._last_flush = time.monotonic()
        return self

    def __enter__(self) -> "BagWriter":
        return self.open() if self._writer is None else self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def message_count(self) -> int:
        with self._lock:
            return sum(t.message_count for t in self.topics.values())

    # ---------------------------------------------------------------- topics and messages
    def add_topic(self, topic: str, type_name: str, offered_qos: Sequence[QosSpec] = (),
                  definition: Optional[str] = None, type_hash: Optional[str] = None) -> TopicStats:
        """Register a topic (once). The definition and hash are looked up when not given.

        Raises:
            DefinitionNotFoundError: no .msg file for the type or a dependency.
        """
        with self._lock:
            w = self._require()
            if topic in self.topics:
                existing = self.topics[topic]
                if existing.type_name != type_name:
                    raise BagError(self.bag_dir, f"already recorded as {existing.type_name}, "
                                   f"not {type_name}", topic)
                return existing
            if type_name not in self._schemas:
                text = definition if definition is not None else self.definitions.full_text(type_name)
                self._schemas[type_name] = w.register_schema(type_name, "ros2msg", text.encode())
            if type_hash is None:
                type_hash = self.definitions.type_hash(type_name) or ""
            meta = {"offered_qos_profiles": qos_profiles_yaml(list(offered_qos))}
            if type_hash:
                meta["topic_type_hash"] = type_hash
            cid = w.register_channel(topic, "cdr", self._schemas[type_name], meta)
            stats = TopicStats(topic, type_name, list(offered_qos), type_hash, cid)
            self.topics[topic] = stats
            return stats

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: Optional[int] = None) -> None:
        """Append one CDR-serialised message to a registered topic."""
        with self._lock:
            w = self._require()
            t = self.topics.get(topic)
            if t is None:
                raise BagError(self.bag_dir, "was not added before writing", topic)
            t.message_count += 1
            w.add_message(t.channel_id, log_time=int(log_time_ns), data=bytes(data),
                          publish_time=int(publish_time_ns if publish_time_ns else log_time_ns),
                          sequence=t.message_count)
            if t.first_ns is None:
                t.first_ns = log_time_ns
            t.last_ns = log_time_ns
            self._start_ns = log_time_ns if self._start_ns is None else min(self._start_ns, log_time_ns)
            self._end_ns = log_time_ns if self._end_ns is None else max(self._end_ns, log_time_ns)
            if time.monotonic() - self._last_flush >= self.flush_period_s:
                self.flush()

    def flush(self) -> None:
        """Close the open chunk and push everything to the OS (fsync too if asked)."""
        with self._lock:
            if self._writer is None or self.closed:
                return
            self._writer.flush()
            if self.fsync and self._file is not None:
                os.fsync(self._file.fileno())
            self._last_flush = time.monotonic()

    def maybe_flush(self) -> None:
        """Flush when the last flush is at least ``flush_period_s`` old (timer hook)."""
        with self._lock:
            if time.monotonic() - self._last_flush >= self.flush_period_s:
                self.flush()

    def close(self) -> dict:
        """Finish the MCAP file (summary, statistics, indexes) and write metadata.yaml.

        Returns the rosbag2 bag information written (also when already closed).
        """
        with self._lock:
            info = bag_metadata(self.mcap_path.name, self.topics.values(), self._start_ns,
                                self._end_ns)
            if self.closed or self._writer is None:
                return info
            self._writer.add_metadata("rosbag2", {
                "serialized_metadata": yaml.safe_dump(info, default_flow_style=False, sort_keys=False),
                "ROS_DISTRO": ROS_DISTRO})
            self._writer.finish()
            assert self._file is not None
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            self.closed = True
            write_metadata_yaml(self.bag_dir, info)
            return info

    def _require(self) -> Writer:
        if self._writer is None or self.closed:
            raise BagError(self.bag_dir, "bag is not open")
        return self._writer
