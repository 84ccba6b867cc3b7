"""Salvage a truncated bag (recorder killed, disk full, power cut) into a valid one.

The recorder flushes completed chunks at least every ``flush_period_s``; a file cut anywhere
still holds its header and every chunk written before the cut. :func:`recover_bag` reads those
with ``mcap.stream_reader.StreamReader`` (see :func:`cell_bag.reader.scan_file`:
chunk by chunk, CRC-checked, a damaged tail skipped) and writes them into a new, complete
MCAP file with summary, statistics, the ``rosbag2`` metadata record and ``metadata.yaml``.

In place by default: ``<name>_0.mcap`` is renamed ``<name>_0.mcap.truncated`` (kept, never
deleted) and the recovered file takes its name.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Optional

import yaml
from mcap.writer import CompressionType, Writer

from cell_bag.errors import BagError
from cell_bag.qos import parse_qos_profiles
from cell_bag.reader import bag_info, scan_file
from cell_bag.writer import LIBRARY, ROS_DISTRO, TopicStats, bag_metadata, write_metadata_yaml


@dataclass
class RecoverResult:
    """What was salvaged."""

    source: Path
    output: Path
    backup: Optional[Path]
    was_complete: bool
    messages: int
    chunks_salvaged: int
    chunks_damaged: int
    topics: Dict[str, int] = field(default_factory=dict)
    reason: str = ""           # why the original was incomplete

    def as_dict(self) -> dict:
        return {"source": str(self.source), "output": str(self.output),
                "backup": str(self.backup) if self.backup else None,
                "was_complete": self.was_complete, "messages": self.messages,
                "chunks_salvaged": self.chunks_salvaged, "chunks_damaged": self.chunks_damaged,
                "topics": self.topics, "reason": self.reason}


def _target_file(path: Path) -> Path:
    if path.is_file():
        return path
    if path.is_dir():
        files = sorted(path.glob("*.mcap"))
        if len(files) != 1:
            raise BagError(path, f"expected exactly one .mcap file to recover, found "
                           f"{[f.name for f in files]}")
        return files[0]
    raise BagError(path, "no such file or directory")


def recover_file(src: Path, dst: Path) -> RecoverResult:
    """Write the intact records of ``src`` into a complete MCAP file ``dst`` (must not exist)."""
    scan = scan_file(src)
    if scan.header is None:
        raise BagError(src, f"not an MCAP file, or cut before its header ({scan.error})")
    if scan.header.profile != "ros2":
        raise BagError(src, f"MCAP profile is {scan.header.profile!r}, not 'ros2'")
    topics: Dict[int, TopicStats] = {}
    with open(dst, "xb") as f:
        w = Writer(f, chunk_size=1024 * 1024, compression=CompressionType.NONE)
        w.start(profile="ros2", library=LIBRARY)
        schema_ids: Dict[int, int] = {}
        for sid, schema in sorted(scan.schemas.items()):
            schema_ids[sid] = w.register_schema(schema.name, schema.encoding, schema.data)
        channel_ids: Dict[int, int] = {}
        for cid, ch in sorted(scan.channels.items()):
            if ch.schema_id not in schema_ids:
                continue  # its schema was lost: its messages cannot be decoded by anyone
            channel_ids[cid] = w.register_channel(ch.topic, ch.message_encoding,
                                                  schema_ids[ch.schema_id], dict(ch.metadata))
            schema = scan.schemas[ch.schema_id]
            topics[cid] = TopicStats(ch.topic, schema.name,
                                     parse_qos_profiles(ch.metadata.get("offered_qos_profiles")),
                                     ch.metadata.get("topic_type_hash", ""), channel_ids[cid])
        start = end = None
        for m in sorted(scan.messages, key=lambda m: m.log_time):
            if m.channel_id not in channel_ids:
                continue
            w.add_message(channel_ids[m.channel_id], log_time=m.log_time, data=m.data,
                          publish_time=m.publish_time, sequence=m.sequence)
            t = topics[m.channel_id]
            t.message_count += 1
            start = m.log_time if start is None else min(start, m.log_time)
            end = m.log_time if end is None else max(end, m.log_time)
        info = bag_metadata(dst.name, topics.values(), start, end)
        w.add_metadata("rosbag2", {
            "serialized_metadata": yaml.safe_dump(info, default_flow_style=False, sort_keys=False),
            "ROS_DISTRO": ROS_DISTRO})
        w.finish()
        f.flush()
        os.fsync(f.fileno())
    return RecoverResult(source=src, output=dst, backup=None, was_complete=scan.complete,
                         messages=sum(t.message_count for t in topics.values()),
                         chunks_salvaged=scan.chunks_ok, chunks_damaged=scan.chunks_bad,
                         topics={t.name: t.message_count for t in topics.values()},
                         reason=scan.error)


def recover_bag(path: str | os.PathLike, output: Optional[str | os.PathLike] = None) -> RecoverResult:
    """Recover a bag directory or ``.mcap`` file.

    Args:
        path: the bag (rosbag2 directory with one MCAP file, or the file).
        output: where to write; None recovers in place (original kept as ``*.mcap.truncated``).
            For a directory bag, ``output`` is a new bag directory; for a file, a new file.

    Returns:
        RecoverResult (``was_complete`` tells whether there was anything to recover).
    """
    path = Path(path)
    src = _target_file(path)
    is_dir = path.is_dir()
    if output is None:
        info = bag_info(path)
        if info.complete and (not is_dir or info.has_metadata_yaml):
            # nothing to salvage: leave a good bag untouched
            return RecoverResult(source=src, output=src, backup=None, was_complete=True,
                                 messages=info.message_count, chunks_salvaged=0, chunks_damaged=0,
                                 topics={t.name: t.message_count for t in info.topics})
        tmp = src.with_name(src.name + ".recovering")
        if tmp.exists():
            tmp.unlink()
        result = recover_file(src, tmp)
        backup = src.with_name(src.name + ".truncated")
        n = 1
        while backup.exists():
            backup = src.with_name(f"{src.name}.truncated.{n}")
            n += 1
        os.replace(src, backup)
        os.replace(tmp, src)
        result.output, result.backup = src, backup
        bag_dir = src.parent if is_dir else None
        final_name = src.name
    else:
        out = Path(output)
        if is_dir:
            if out.exists() and any(out.iterdir()):
                raise BagError(out, "exists and is not empty")
            out.mkdir(parents=True, exist_ok=True)
            dst = out / f"{out.name}_0.mcap"
            bag_dir, final_name = out, dst.name
        else:
            if out.exists():
                raise BagError(out, "exists; choose another output")
            dst, bag_dir, final_name = out, None, out.name
        result = recover_file(src, dst)
    if bag_dir is not None:
        # re-read the recovered file's own summary for exact types, QoS and times
        info = bag_info(bag_dir / final_name)
        topics = [TopicStats(t.name, t.type_name, t.offered_qos, t.type_hash, 0, t.message_count)
                  for t in info.topics]
        write_metadata_yaml(bag_dir, bag_metadata(final_name, topics, info.start_ns, info.end_ns))
    return result
