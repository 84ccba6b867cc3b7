"""Recorded sessions to what the analysis needs: wrench time series and trial markers.

Files are found, checked and read by the cell's one bag reader, :mod:`cell_bag.reader` (no
ROS): a *bag* is one ``.mcap`` file or a rosbag2 folder (``metadata.yaml`` naming MCAP storage
and listing its ``.mcap`` files; without a list, every ``*.mcap`` in the folder, by name). A file
cut off mid-write (no summary, a partial last chunk) is read up to its last complete chunk, with
a warning. This module decodes the two topics the analysis reads from the schemas embedded in
the bag (``mcap_ros2``: no generated message classes needed). Where a bag carries no usable
schema for one of the two topics, the definitions this module knows (:data:`BUILTIN_DEFINITIONS`)
are used instead and a warning says so.

Times: the ``header.stamp`` of each message, in integer nanoseconds; a zero stamp falls back to
the record's log time.

Stages: ``TrialMarker.stage`` (the disassembly stage, 0 = intact) was appended to the message
after bags had been recorded. A bag written before it embeds the old definition, so its markers
decode without the field: :attr:`Marker.stage` is then ``None`` (stage unknown), and such trials
are keyed with stage unknown, which keeps their tables exactly what they were.
"""
from __future__ import annotations

import struct
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
from cell_bag import errors as bag_errors
from cell_bag import reader as bag_reader
from cell_description import topics
from mcap.records import Channel, Schema
from mcap_ros2.decoder import DecoderFactory

from .errors import BagError, CellAnalysisWarning

WRENCH_TOPIC = topics.absolute(topics.FT_WRENCH)
TRIAL_TOPIC = topics.absolute(topics.CELL_TRIAL)
WRENCH_TYPE = "geometry_msgs/msg/WrenchStamped"
TRIAL_TYPE = "fixture_msgs/msg/TrialMarker"

_SEP = "=" * 80 + "\n"
_HEADER_DEPS = (_SEP + "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
                + _SEP + "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")
_MARKER_FIELDS = "std_msgs/Header header\nstring object\nstring kind\nstring name\nuint32 trial\nbool active\n"
#: ros2msg definitions (dependencies concatenated as rosbag2 writes them) used when a bag
#: has no usable schema for a topic.
BUILTIN_DEFINITIONS: Dict[str, str] = {
    WRENCH_TYPE: (
        "std_msgs/Header header\nWrench wrench\n" + _HEADER_DEPS
        + _SEP + "MSG: geometry_msgs/Wrench\nVector3 force\nVector3 torque\n"
        + _SEP + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
    ),
    TRIAL_TYPE: _MARKER_FIELDS + "uint8 stage\n" + _HEADER_DEPS,
}
#: Earlier definitions tried, in order, where the built-in one does not decode a message
#: (a schema-less bag recorded before ``TrialMarker.stage``).
LEGACY_DEFINITIONS: Dict[str, Tuple[str, ...]] = {
    TRIAL_TYPE: (_MARKER_FIELDS + _HEADER_DEPS,),
}


@dataclass(frozen=True)
class Marker:
    """One ``fixture_msgs/msg/TrialMarker``.

    Attributes:
        stamp_ns: header stamp (log time where the stamp is zero), ns.
        object: product name.
        kind: ``"operation"`` or ``"directional"``.
        name: operation or direction name.
        trial: 0-based trial index within (object, name).
        active: True at the start of the active interval, False at its end.
        stage: disassembly stage (0 = intact), or None where the bag's marker definition has
            no ``stage`` field (recorded before it existed).
    """

    stamp_ns: int
    object: str
    kind: str
    name: str
    trial: int
    active: bool
    stage: Optional[int] = None


@dataclass
class BagData:
    """What one bag holds for the analysis.

    Attributes:
        source: the bag as given (file or folder).
        files: the MCAP files read, in order.
        stamps_ns: wrench sample times, ns, ascending, shape ``n``.
        wrench: wrench samples ``[Fx, Fy, Fz, Mx, My, Mz]`` in N and N·m (sensor frame), ``n x 6``.
        markers: trial markers in time order (ties keep recording order).
        warnings: what was worked around while reading.
    """

    source: str
    files: Tuple[str, ...]
    stamps_ns: np.ndarray
    wrench: np.ndarray
    markers: List[Marker]
    warnings: List[str] = field(default_factory=list)


def _analysis_error(exc: bag_errors.BagError) -> BagError:
    return exc if isinstance(exc, BagError) else BagError(exc.path, exc.reason, exc.topic)


def bag_files(path: str | Path) -> List[Path]:
    """The MCAP files that make up a bag (a file, or a rosbag2 folder): :func:`cell_bag.reader.bag_files`.

    Raises:
        BagError: the path does not exist, is not MCAP storage, or holds no MCAP file.
    """
    try:
        return bag_reader.bag_files(path)
    except bag_errors.BagError as exc:
        raise _analysis_error(exc) from None


def _normalise_type(name: str) -> str:
    parts = name.split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return name


def _first_that_decodes(decoders: Sequence[Callable[[bytes], object]]) -> Callable[[bytes], object]:
    def decode(data: bytes) -> object:
        for dec in decoders[:-1]:
            try:
                return dec(data)
            except Exception:  # noqa: BLE001  (not this layout: try the next definition)
                continue
        return decoders[-1](data)
    return decode


class _TopicDecoder:
    """Decodes one topic's messages, checking the type, with the built-in definition as fallback."""

    def __init__(self, source: str, topic: str, expected_type: str, notes: List[str]):
        self._source = source
        self._topic = topic
        self._expected = expected_type
        self._notes = notes
        self._factories: Dict[str, DecoderFactory] = {}     # per file: schema ids are per file
        self._decoders: Dict[Tuple[str, int], Callable[[bytes], object]] = {}
        self._builtin: Optional[Callable[[bytes], object]] = None

    def _builtin_decoder(self) -> Callable[[bytes], object]:
        if self._builtin is None:
            texts = (BUILTIN_DEFINITIONS[self._expected],) + LEGACY_DEFINITIONS.get(self._expected, ())
            decoders = [DecoderFactory().decoder_for("cdr", Schema(id=-1, name=self._expected,
                                                                   encoding="ros2msg", data=t.encode()))
                        for t in texts]
            self._builtin = decoders[0] if len(decoders) == 1 else _first_that_decodes(decoders)
        return self._builtin

    def decoder(self, file: Path, schema: Optional[Schema], channel: Channel) -> Callable[[bytes], object]:
        key = (str(file), channel.id)
        dec = self._decoders.get(key)
        if dec is not None:
            return dec
        if channel.message_encoding != "cdr":
            raise BagError(str(file), f"message encoding '{channel.message_encoding}' is not CDR",
                           self._topic)
        if schema is not None and schema.name and _normalise_type(schema.name) != self._expected:
            raise BagError(str(file), f"has type '{schema.name}', expected '{self._expected}'",
                           self._topic)
        dec = None
        if schema is not None and schema.encoding == "ros2msg" and schema.data:
            try:
                dec = self._factories.setdefault(str(file), DecoderFactory()).decoder_for("cdr", schema)
            except Exception as exc:  # noqa: BLE001  (schema text from an unknown writer)
                self._notes.append(f"{file}: topic {self._topic}: embedded schema unusable ({exc}); "
                                   f"using the built-in {self._expected} definition")
        if dec is None:
            if schema is None or not schema.data or schema.encoding != "ros2msg":
                self._notes.append(f"{file}: topic {self._topic}: no ros2msg schema in the bag; "
                                   f"using the built-in {self._expected} definition")
            dec = self._builtin_decoder()
        self._decoders[key] = dec
        return dec


def _fast_wrench(data: bytes) -> Tuple[int, Tuple[float, ...]]:
    """``(stamp_ns, (Fx, Fy, Fz, Mx, My, Mz))`` straight from the CDR bytes of a WrenchStamped.

    Plain CDR: 4-byte encapsulation header (byte 1 odd = little-endian), then int32 sec,
    uint32 nanosec, the frame_id string (uint32 length incl. NUL, bytes), padding to 8
    (counted from the end of the encapsulation header) and six float64. Used only after it
    agreed with the schema-driven decoder on a channel's first message.
    """
    if data[0] != 0 or data[1] > 1:
        raise ValueError("not plain CDR")
    endian = "<" if data[1] == 1 else ">"
    sec, nanosec, length = struct.unpack_from(endian + "iII", data, 4)
    body = 12 + length
    body = (body + 7) & ~7
    values = struct.unpack_from(endian + "6d", data, 4 + body)
    return sec * 1_000_000_000 + nanosec, values


def _stamp_ns(msg: object, log_time: int) -> int:
    stamp = msg.header.stamp  # type: ignore[attr-defined]
    ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    return ns if ns != 0 else int(log_time)


def read_bag(path: str | Path, *, wrench_topic: str = WRENCH_TOPIC,
             trial_topic: str = TRIAL_TOPIC) -> BagData:
    """Read one bag's wrench samples and trial markers.

    Args:
        path: an ``.mcap`` file or a rosbag2 folder.
        wrench_topic: topic of the ``geometry_msgs/msg/WrenchStamped`` samples.
        trial_topic: topic of the ``fixture_msgs/msg/TrialMarker`` messages.

    Returns:
        The bag's samples (sorted by stamp) and markers (sorted by stamp). Notes about
        worked-around problems are in ``warnings`` and also issued as
        :class:`CellAnalysisWarning`.

    Raises:
        BagError: naming file, topic and reason: missing path, not MCAP, a topic absent
            or empty, a wrong message type, an undecodable message.
    """
    source = str(path)
    files = bag_files(path)
    notes: List[str] = []
    decoders = {
        wrench_topic: _TopicDecoder(source, wrench_topic, WRENCH_TYPE, notes),
        trial_topic: _TopicDecoder(source, trial_topic, TRIAL_TYPE, notes),
    }
    seen_topics: Dict[str, int] = {}
    stamps: List[int] = []
    values: List[Tuple[float, float, float, float, float, float]] = []
    markers: List[Tuple[int, int, Marker]] = []
    order = 0
    fast_ok: Dict[Tuple[str, int], bool] = {}
    messages = bag_reader.iter_messages(path, (wrench_topic, trial_topic), allow_truncated=True,
                                        log_time_order=False, problems=notes)
    try:
        for raw in messages:
            topic, channel, file, data = raw.topic, raw.channel, raw.file, raw.data
            seen_topics[topic] = seen_topics.get(topic, 0) + 1
            key = (str(file), channel.id)
            if topic == wrench_topic and fast_ok.get(key):
                try:
                    stamp, row = _fast_wrench(data)
                    stamps.append(stamp if stamp != 0 else int(raw.log_time_ns))
                    values.append(row)
                    continue
                except (struct.error, ValueError):
                    pass  # this message is not laid out as expected: decode it the general way
            dec = decoders[topic].decoder(file, raw.schema, channel)
            try:
                msg = dec(data)
                stamp = _stamp_ns(msg, raw.log_time_ns)
                if topic == wrench_topic:
                    f = msg.wrench.force  # type: ignore[attr-defined]
                    m = msg.wrench.torque  # type: ignore[attr-defined]
                    row = (float(f.x), float(f.y), float(f.z), float(m.x), float(m.y), float(m.z))
                    stamps.append(stamp)
                    values.append(row)
                    if key not in fast_ok:
                        try:
                            f_stamp, f_row = _fast_wrench(data)
                            fast_ok[key] = (f_stamp or int(raw.log_time_ns)) == stamp and f_row == row
                        except (struct.error, ValueError):
                            fast_ok[key] = False
                else:
                    stage = getattr(msg, "stage", None)
                    mk = Marker(stamp, str(msg.object), str(msg.kind), str(msg.name),  # type: ignore[attr-defined]
                                int(msg.trial), bool(msg.active),  # type: ignore[attr-defined]
                                None if stage is None else int(stage))
                    markers.append((stamp, order, mk))
                    order += 1
            except BagError:
                raise
            except Exception as exc:  # noqa: BLE001  (bytes from an unknown writer)
                raise BagError(str(file), f"cannot decode message at log time {raw.log_time_ns} ns: "
                               f"{type(exc).__name__}: {exc}", topic) from None
    except bag_errors.BagError as exc:
        raise _analysis_error(exc) from None
    for topic in (wrench_topic, trial_topic):
        if topic not in seen_topics:
            try:
                all_topics = {t.name for t in bag_reader.bag_info(path).topics}
            except bag_errors.BagError as exc:
                raise _analysis_error(exc) from None
            if topic in all_topics:
                raise BagError(source, "topic has no messages", topic)
            present = ", ".join(sorted(all_topics)) or "none"
            raise BagError(source, f"topic not in bag (topics present: {present})", topic)
    stamps_arr = np.asarray(stamps, dtype=np.int64)
    values_arr = np.asarray(values, dtype=np.float64).reshape(-1, 6)
    finite = np.isfinite(values_arr).all(axis=1)
    if not finite.all():
        notes.append(f"{source}: topic {wrench_topic}: dropped {int(np.count_nonzero(~finite))} "
                     "samples holding NaN or infinite values")
        stamps_arr, values_arr = stamps_arr[finite], values_arr[finite]
    order_idx = np.argsort(stamps_arr, kind="stable")
    for note in notes:
        warnings.warn(note, CellAnalysisWarning, stacklevel=2)
    markers.sort(key=lambda t: (t[0], t[1]))
    return BagData(source=source, files=tuple(str(f) for f in files),
                   stamps_ns=stamps_arr[order_idx], wrench=values_arr[order_idx],
                   markers=[m for _, _, m in markers], warnings=notes)
