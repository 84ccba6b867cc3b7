"""Read bags: a ``.mcap`` file or a rosbag2 folder (``metadata.yaml`` + MCAP files).

The one reader of the cell's bags (the recorder's ``cell-bag``, the player, ``cell-margins``):

- :func:`bag_files`: the MCAP files of a bag. A folder's ``metadata.yaml`` must be valid YAML,
  name MCAP storage (``storage_identifier: mcap``, or none) and list only files that exist; a
  folder without that list is read as all its ``*.mcap`` files, in name order.
- :func:`bag_info`: topics, types, counts, QoS, times, from the MCAP summary when the file is
  complete and by scanning its completed chunks when it is not (a recording still running, or
  one that was killed: :func:`cell_bag.recover.recover_bag` makes it whole).
- :func:`iter_messages`: the serialised messages, in log-time order (files merged) or in file
  order; a file cut off mid-write raises :class:`~cell_bag.errors.TruncatedBagError`, or, with
  ``allow_truncated``, is read up to its last complete chunk with a note in ``problems``.
- :func:`iter_decoded`: the same, decoded with ``mcap_ros2`` from the schemas embedded in the
  bag (no message classes needed).
- :func:`scan_file`: every intact record of one MCAP file, front to back, CRC-checked chunk by
  chunk (a damaged chunk is skipped, not the end of the scan).

Every error is a :class:`~cell_bag.errors.BagError` that names the file: no such path, a
folder with no MCAP file, storage other than MCAP, not an MCAP file (bad magic), corrupt data.
"""
from __future__ import annotations

import heapq
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterator, List, Optional, Sequence, Tuple

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from cell_bag.errors import BagError, TruncatedBagError
from cell_bag.qos import QosSpec, parse_qos_profiles

MAGIC = b"\x89MCAP0\r\n"
"""The first 8 bytes of every MCAP file."""

#: errors the mcap readers raise on damaged or truncated data
_DATA_ERRORS = (McapError, struct.error, EOFError, ValueError, KeyError, IndexError)


def bag_files(path: str | Path) -> List[Path]:
    """The MCAP files that make up a bag (a file, or a rosbag2 folder), in reading order.

    Raises:
        BagError: the path does not exist, its ``metadata.yaml`` is not valid YAML, names
            storage other than MCAP or lists missing files, or the folder holds no MCAP file.
    """
    p = Path(path)
    if not p.exists():
        raise BagError(p, "no such file or directory")
    if p.is_file():
        return [p]
    meta = p / "metadata.yaml"
    if meta.is_file():
        try:
            doc = yaml.safe_load(meta.read_text()) or {}
        except yaml.YAMLError as exc:
            raise BagError(meta, f"not valid YAML: {exc}") from None
        info = doc.get("rosbag2_bagfile_information", {}) if isinstance(doc, dict) else {}
        info = info if isinstance(info, dict) else {}
        storage = info.get("storage_identifier")
        if storage not in (None, "", "mcap"):
            raise BagError(p, f"storage '{storage}' is not supported (only MCAP)")
        rel = info.get("relative_file_paths") or []
        if rel:
            files = [p / str(r) for r in rel]
            missing = [str(f) for f in files if not f.is_file()]
            if missing:
                raise BagError(meta, f"lists files that do not exist: {', '.join(missing)}")
            return files
    files = sorted(p.glob("*.mcap"))
    if not files:
        raise BagError(p, "folder holds no .mcap file")
    return files


def _check_magic(path: Path) -> None:
    """A file that starts with anything but the MCAP magic (or a prefix of it) is not MCAP."""
    try:
        with open(path, "rb") as f:
            head = f.read(len(MAGIC))
    except OSError as exc:
        raise BagError(path, f"cannot read: {exc.strerror or exc}") from None
    if head != MAGIC and not MAGIC.startswith(head):
        raise BagError(path, "not an MCAP file (bad magic)")


@dataclass
class TopicSummary:
    name: str
    type_name: str
    message_count: int
    offered_qos: List[QosSpec]
    type_hash: str = ""


@dataclass
class BagInfo:
    """What :func:`bag_info` found. Times in ns since the epoch, duration in s."""

    path: Path
    files: List[Path]
    complete: bool                      # every file has its summary (closed properly)
    has_metadata_yaml: bool
    message_count: int
    start_ns: Optional[int]
    end_ns: Optional[int]
    topics: List[TopicSummary]
    size_bytes: int
    profile: str = ""
    library: str = ""
    problems: List[str] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        if self.start_ns is None or self.end_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) / 1e9

    def as_dict(self) -> dict:
        return {
            "path": str(self.path), "files": [str(f) for f in self.files],
            "complete": self.complete, "metadata_yaml": self.has_metadata_yaml,
            "profile": self.profile, "library": self.library, "size_bytes": self.size_bytes,
            "message_count": self.message_count, "start_ns": self.start_ns, "end_ns": self.end_ns,
            "duration_s": self.duration_s,
            "topics": [{"name": t.name, "type": t.type_name, "count": t.message_count,
                        "qos": [q.to_dict() for q in t.offered_qos], "type_hash": t.type_hash}
                       for t in self.topics],
            "problems": self.problems,
        }


@dataclass
class ScanResult:
    """Records salvaged from one MCAP file read front to back."""

    header: Optional[Header]
    schemas: Dict[int, Schema]
    channels: Dict[int, Channel]
    messages: List[Message]
    metadata: list
    chunks_ok: int
    chunks_bad: int
    complete: bool          # the footer was reached
    error: str              # why reading stopped early ("" when complete)


def scan_file(path: Path) -> ScanResult:
    """Read every intact record of one MCAP file, tolerating a truncated or damaged tail.

    Chunks are decoded one by one with CRC checks, so a half-written last chunk is skipped
    instead of ending the scan. Messages are in file order.
    """
    schemas: Dict[int, Schema] = {}
    channels: Dict[int, Channel] = {}
    messages: List[Message] = []
    metadata = []
    header = None
    ok = bad = 0
    complete = False
    error = ""

    def take(rec) -> None:
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            channels[rec.id] = rec
        elif isinstance(rec, Message):
            messages.append(rec)

    with open(path, "rb") as f:
        reader = StreamReader(f, emit_chunks=True, record_size_limit=1 << 30)
        try:
            for rec in reader.records:
                if isinstance(rec, Header):
                    header = rec
                elif isinstance(rec, Chunk):
                    try:
                        inner = breakup_chunk(rec, validate_crc=True)
                    except Exception as exc:  # noqa: BLE001  (damaged chunk: skip it, keep going)
                        bad += 1
                        error = f"chunk {ok + bad} unreadable: {exc}"
                        continue
                    ok += 1
                    for r in inner:
                        take(r)
                elif isinstance(rec, Metadata):
                    metadata.append(rec)
                elif isinstance(rec, Footer):
                    complete = True
                else:
                    take(rec)
        except Exception as exc:  # noqa: BLE001  (EOF inside a record, bad magic, garbage)
            error = f"stopped after {ok} chunks: {type(exc).__name__}: {exc}"
    return ScanResult(header, schemas, channels, messages, metadata, ok, bad, complete,
                      "" if complete else (error or "no footer"))


def _file_summary(path: Path):
    """(summary or None, header or None, problem text); a non-MCAP file raises BagError."""
    _check_magic(path)
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            header = reader.get_header()
            summary = reader.get_summary()
    except Exception as exc:  # noqa: BLE001  (truncated files raise McapError, EndOfFile, struct.error...)
        return None, None, f"{path.name}: no summary ({type(exc).__name__}: {exc})"
    if summary is None or summary.statistics is None:
        return None, header, f"{path.name}: no summary statistics"
    return summary, header, ""


def bag_info(path: str | Path) -> BagInfo:
    """Summarise a bag; never raises for a truncated file (see ``complete``/``problems``).

    Raises:
        BagError: what :func:`bag_files` raises, or a file that is not MCAP at all.
    """
    files = bag_files(path)
    p = Path(path)
    counts: Dict[Tuple[str, str], int] = {}
    qos: Dict[str, List[QosSpec]] = {}
    hashes: Dict[str, str] = {}
    start = end = None
    complete = True
    problems: List[str] = []
    profile = library = ""
    for f in files:
        summary, header, problem = _file_summary(f)
        if summary is not None:
            if header is not None:
                profile, library = header.profile, header.library
            st = summary.statistics
            for cid, ch in summary.channels.items():
                schema = summary.schemas.get(ch.schema_id)
                key = (ch.topic, schema.name if schema else "")
                counts[key] = counts.get(key, 0) + st.channel_message_counts.get(cid, 0)
                qos.setdefault(ch.topic, parse_qos_profiles(ch.metadata.get("offered_qos_profiles")))
                hashes.setdefault(ch.topic, ch.metadata.get("topic_type_hash", ""))
            if st.message_count:
                start = st.message_start_time if start is None else min(start, st.message_start_time)
                end = st.message_end_time if end is None else max(end, st.message_end_time)
            continue
        complete = False
        problems.append(problem)
        scan = scan_file(f)
        if scan.header is not None:
            profile, library = scan.header.profile, scan.header.library
        problems.append(f"{f.name}: incomplete ({scan.error}); {scan.chunks_ok} chunks readable, "
                        f"{len(scan.messages)} messages; run 'cell-bag recover {path}'")
        for ch in scan.channels.values():
            schema = scan.schemas.get(ch.schema_id)
            counts.setdefault((ch.topic, schema.name if schema else ""), 0)
            qos.setdefault(ch.topic, parse_qos_profiles(ch.metadata.get("offered_qos_profiles")))
            hashes.setdefault(ch.topic, ch.metadata.get("topic_type_hash", ""))
        for m in scan.messages:
            ch = scan.channels.get(m.channel_id)
            if ch is None:
                continue
            schema = scan.schemas.get(ch.schema_id)
            key = (ch.topic, schema.name if schema else "")
            counts[key] = counts.get(key, 0) + 1
            start = m.log_time if start is None else min(start, m.log_time)
            end = m.log_time if end is None else max(end, m.log_time)
    topics = [TopicSummary(name, tname, n, qos.get(name, []), hashes.get(name, ""))
              for (name, tname), n in sorted(counts.items())]
    return BagInfo(path=p, files=files, complete=complete,
                   has_metadata_yaml=p.is_dir() and (p / "metadata.yaml").is_file(),
                   message_count=sum(t.message_count for t in topics), start_ns=start, end_ns=end,
                   topics=topics, size_bytes=sum(f.stat().st_size for f in files),
                   profile=profile, library=library, problems=problems)


@dataclass(frozen=True)
class RawMessage:
    """One serialised message with its channel's facts.

    Attributes:
        topic, type_name: the channel's topic and its schema's name (``pkg/msg/Type``).
        log_time_ns, publish_time_ns: the record's times, ns.
        data: the serialised (CDR) bytes.
        schema, channel: the MCAP records (schema None where the channel has none).
        file: the MCAP file it was read from (schema and channel ids are per file).
    """

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    schema: Optional[Schema]
    channel: Optional[Channel]
    file: Optional[Path] = None


def _iter_file(path: Path, topics: Optional[Sequence[str]], allow_truncated: bool,
               log_time_order: bool, problems: Optional[List[str]]) -> Iterator[RawMessage]:
    summary, _, problem = _file_summary(path)
    wanted = set(topics) if topics else None
    if summary is not None:
        with open(path, "rb") as f:
            reader = make_reader(f)
            try:
                for schema, channel, message in reader.iter_messages(
                        topics=list(wanted) if wanted else None, log_time_order=log_time_order):
                    yield RawMessage(channel.topic, schema.name if schema else "", message.log_time,
                                     message.publish_time, message.data, schema, channel, path)
            except _DATA_ERRORS as exc:
                raise BagError(path, f"corrupt MCAP data: {type(exc).__name__}: {exc}") from None
        return
    if not allow_truncated:
        raise TruncatedBagError(path, f"{problem}; run 'cell-bag recover' on it first")
    scan = scan_file(path)
    if problems is not None:
        problems.append(f"{path}: file is incomplete ({scan.error}); reading its "
                        f"{scan.chunks_ok} complete chunks only")
    msgs = sorted(scan.messages, key=lambda m: m.log_time) if log_time_order else scan.messages
    for m in msgs:
        ch = scan.channels.get(m.channel_id)
        if ch is None or (wanted and ch.topic not in wanted):
            continue
        schema = scan.schemas.get(ch.schema_id)
        yield RawMessage(ch.topic, schema.name if schema else "", m.log_time, m.publish_time,
                         m.data, schema, ch, path)


def iter_messages(path: str | Path, topics: Optional[Sequence[str]] = None,
                  allow_truncated: bool = False, *, log_time_order: bool = True,
                  problems: Optional[List[str]] = None) -> Iterator[RawMessage]:
    """Serialised messages of a bag.

    Args:
        path: an ``.mcap`` file or a rosbag2 folder.
        topics: only these topics (default: all).
        allow_truncated: read a file with no summary up to its last complete chunk instead of
            raising; a note naming the file goes to ``problems``.
        log_time_order: log-time order, files merged (default); False: file order, file
            after file (faster, and what a recording's own order is).
        problems: where notes about worked-around damage are appended.

    Raises:
        BagError: see :func:`bag_files`; a file that is not MCAP or holds corrupt data.
        TruncatedBagError: a file has no summary and ``allow_truncated`` is False.
    """
    files = bag_files(path)
    streams = [_iter_file(f, topics, allow_truncated, log_time_order, problems) for f in files]
    if len(streams) == 1 or not log_time_order:
        for s in streams:
            yield from s
        return
    yield from heapq.merge(*streams, key=lambda m: m.log_time_ns)


def iter_decoded(path: str | Path, topics: Optional[Sequence[str]] = None,
                 allow_truncated: bool = False, **kwargs) -> Iterator[Tuple[RawMessage, object]]:
    """(raw message, decoded message) pairs; decoding uses the bag's own ros2msg schemas.

    ``kwargs`` go to :func:`iter_messages`.

    Raises:
        BagError: no decoder for a channel, or a message that does not decode (naming file,
            topic and log time).
    """
    from mcap_ros2.decoder import DecoderFactory

    factories: Dict[str, DecoderFactory] = {}     # per file: DecoderFactory caches by schema id
    decoders: Dict[Tuple[str, int], object] = {}
    for raw in iter_messages(path, topics, allow_truncated, **kwargs):
        key = (str(raw.file), raw.schema.id if raw.schema is not None else -1)
        if key not in decoders:
            factory = factories.setdefault(key[0], DecoderFactory())
            decoders[key] = factory.decoder_for(raw.channel.message_encoding, raw.schema)
            if decoders[key] is None:
                raise BagError(raw.file or path, f"no decoder ({raw.channel.message_encoding}, "
                               f"{raw.type_name or 'no schema'})", raw.topic)
        try:
            msg = decoders[key](raw.data)  # type: ignore[operator]
        except Exception as exc:  # noqa: BLE001  (bytes from an unknown writer)
            raise BagError(raw.file or path, f"cannot decode message at log time {raw.log_time_ns} ns: "
                           f"{type(exc).__name__}: {exc}", raw.topic) from None
        yield raw, msg
