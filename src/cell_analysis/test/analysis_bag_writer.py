"""Test helper: synthetic cell sessions with known peaks, written as rosbag2-style MCAP.

Written independently of ``cell_analysis`` (its own message definitions, its own
timing), with ``mcap_ros2.writer.Writer``, so the analysis is checked against bags
it did not produce.

Each planned trial is: ``rest_before_s`` of stationary signal (offset + noise), then an
active interval of ``duration_s`` whose wrench is ``offset + amplitude * sin(pi * tau)``
(``tau`` = 0..1 progress), then ``rest_after_s`` of stationary signal. The marker
``active=True`` is stamped at the first active instant, ``active=False`` at the last.
So each component's true peak is ``|amplitude|`` and each resultant's the norm of its
amplitude triple, at 50 % progress.

Markers are written as bags recorded before ``TrialMarker.stage`` existed (the definition
without it) unless ``write_bag(..., with_stage=True)``: then with the definition that ends in
``uint8 stage`` and each marker's ``stage`` (its plan's, 0 where the plan has none).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import yaml
from mcap_ros2.writer import Writer

WRENCH_TOPIC = "/ft_sensor/wrench"
TRIAL_TOPIC = "/cell/trial"

_LINE = "=" * 80
#: the std_msgs/Header and builtin_interfaces/Time definitions every stamped message embeds
_HEADER_DEFS = [_LINE, "MSG: std_msgs/Header", "builtin_interfaces/Time stamp", "string frame_id",
                _LINE, "MSG: builtin_interfaces/Time", "int32 sec", "uint32 nanosec"]
WRENCH_STAMPED_DEF = "\n".join([
    "# A wrench with reference coordinate frame and timestamp",
    "std_msgs/Header header",
    "Wrench wrench",
    *_HEADER_DEFS,
    _LINE,
    "MSG: geometry_msgs/Wrench",
    "Vector3  force",
    "Vector3  torque",
    _LINE,
    "MSG: geometry_msgs/Vector3",
    "float64 x",
    "float64 y",
    "float64 z",
]) + "\n"

def _trial_marker_def(with_stage: bool) -> str:
    """TrialMarker's ros2msg text as rosbag2 embeds it: before ``uint8 stage`` was appended, or after."""
    fields = ["std_msgs/Header header", "string object", "string kind", "string name", "uint32 trial",
              "bool active"] + (["uint8 stage"] if with_stage else [])
    return "\n".join(fields + _HEADER_DEFS) + "\n"


TRIAL_MARKER_DEF = _trial_marker_def(with_stage=False)
TRIAL_MARKER_STAGE_DEF = _trial_marker_def(with_stage=True)

_QOS_RELIABLE = yaml.safe_dump([{
    "history": 1, "depth": 1000, "reliability": 1, "durability": 2,
    "deadline": {"sec": 2147483647, "nsec": 4294967295},
    "lifespan": {"sec": 2147483647, "nsec": 4294967295},
    "liveliness": 1, "liveliness_lease_duration": {"sec": 2147483647, "nsec": 4294967295},
    "avoid_ros_namespace_conventions": False,
}])

T0_NS = 1_765_000_000_000_000_000  # an arbitrary epoch stamp, ns


@dataclass
class TrialPlan:
    """One trial: who, what, how long, and its true peak amplitudes (N, N·m, signed)."""

    object: str
    kind: str
    name: str
    trial: int
    force: Tuple[float, float, float]
    moment: Tuple[float, float, float]
    duration_s: float = 2.0
    rest_before_s: float = 1.0
    rest_after_s: float = 0.4
    offset: Optional[Tuple[float, float, float, float, float, float]] = None
    stage: Optional[int] = None

    def true_peaks(self) -> Dict[str, float]:
        f, m = np.abs(self.force), np.abs(self.moment)
        return {"Fx": f[0], "Fy": f[1], "Fz": f[2], "F": float(np.linalg.norm(f)),
                "Mx": m[0], "My": m[1], "Mz": m[2], "M": float(np.linalg.norm(m))}


@dataclass
class Session:
    """Samples and markers of one recording."""

    stamps_ns: np.ndarray
    wrench: np.ndarray
    markers: List[dict] = field(default_factory=list)


def synth_session(plans: Sequence[TrialPlan], *, rate_hz: float = 50.0,
                  offset: Sequence[float] = (1.5, -0.8, -32.0, 0.4, -0.6, 0.05),
                  noise_sd: Tuple[float, float] = (0.05, 0.004), seed: int = 0,
                  t0_ns: int = T0_NS) -> Session:
    """Lay the trials one after another at a fixed sample rate."""
    rng = np.random.default_rng(seed)
    period_ns = int(round(1e9 / rate_hz))
    stamps: List[np.ndarray] = []
    rows: List[np.ndarray] = []
    markers: List[dict] = []
    k = 0
    for plan in plans:
        base = np.asarray(plan.offset if plan.offset is not None else offset, dtype=float)
        amp = np.concatenate([plan.force, plan.moment]).astype(float)
        n_before = int(round(plan.rest_before_s * rate_hz))
        n_active = int(round(plan.duration_s * rate_hz)) + 1
        n_after = int(round(plan.rest_after_s * rate_hz))
        tau = np.concatenate([np.zeros(n_before), np.linspace(0.0, 1.0, n_active), np.zeros(n_after)])
        shape = np.where((np.arange(tau.size) >= n_before) & (np.arange(tau.size) < n_before + n_active),
                         np.sin(np.pi * tau), 0.0)
        w = base + shape[:, None] * amp[None, :]
        noise = rng.normal(size=w.shape) * np.array([noise_sd[0]] * 3 + [noise_sd[1]] * 3)
        rows.append(w + noise)
        idx = k + np.arange(tau.size)
        stamps.append(t0_ns + idx * period_ns)
        start_ns = t0_ns + (k + n_before) * period_ns
        end_ns = t0_ns + (k + n_before + n_active - 1) * period_ns
        for stamp, active in ((start_ns, True), (end_ns, False)):
            markers.append({"stamp_ns": int(stamp), "object": plan.object, "kind": plan.kind,
                            "name": plan.name, "trial": plan.trial, "active": active})
            if plan.stage is not None:
                markers[-1]["stage"] = plan.stage
        k += tau.size
    return Session(np.concatenate(stamps), np.vstack(rows), markers)


def _stamp(ns: int) -> dict:
    return {"sec": int(ns // 1_000_000_000), "nanosec": int(ns % 1_000_000_000)}


def write_bag(path: Path, session: Session, *, wrench_topic: str = WRENCH_TOPIC,
              trial_topic: str = TRIAL_TOPIC, zero_header_stamps: bool = False,
              log_delay_ns: int = 3_000_000, chunk_size: int = 32 * 1024,
              with_markers: bool = True, with_wrench: bool = True,
              markers: Optional[Sequence[dict]] = None,
              sample_slice: slice = slice(None), qos_metadata: bool = True,
              frame_id=lambda k: "ft_sensor", empty_wrench_schema: bool = False,
              log_jitter_ns: int = 0, with_stage: bool = False) -> Path:
    """Write a session as one MCAP file (profile ros2, ros2msg schemas, CDR).

    Log times lag the stamps by ``log_delay_ns``; with ``zero_header_stamps`` the header
    stamps are zero and only the log times carry the time. ``with_stage``: markers with the
    ``stage`` field (otherwise as recorded before it existed).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    marker_list = list(session.markers if markers is None else markers)
    with open(path, "wb") as stream:
        writer = Writer(stream, chunk_size=chunk_size)
        wrench_schema = writer.register_msgdef("geometry_msgs/msg/WrenchStamped", WRENCH_STAMPED_DEF)
        marker_schema = writer.register_msgdef("fixture_msgs/msg/TrialMarker",
                                               TRIAL_MARKER_STAGE_DEF if with_stage else TRIAL_MARKER_DEF)
        if empty_wrench_schema:
            empty_id = writer._writer.register_schema("geometry_msgs/msg/WrenchStamped", "ros2msg", b"")
            writer._channel_ids[wrench_topic] = writer._writer.register_channel(
                topic=wrench_topic, message_encoding="cdr", schema_id=empty_id)
        if qos_metadata:
            # rosbag2 wants offered_qos_profiles on each channel; mcap_ros2's Writer registers
            # channels without metadata, so register them here first.
            for topic, schema in ((wrench_topic, wrench_schema), (trial_topic, marker_schema)):
                if topic in writer._channel_ids:
                    continue
                cid = writer._writer.register_channel(
                    topic=topic, message_encoding="cdr", schema_id=schema.id,
                    metadata={"offered_qos_profiles": _QOS_RELIABLE})
                writer._channel_ids[topic] = cid
        events: List[Tuple[int, int, str, dict]] = []
        jitter = np.random.default_rng(99).integers(0, log_jitter_ns + 1, len(session.stamps_ns))
        if with_wrench:
            for seq, (ns, w) in enumerate(zip(session.stamps_ns[sample_slice], session.wrench[sample_slice])):
                stamp = _stamp(0) if zero_header_stamps else _stamp(int(ns))
                msg = {"header": {"stamp": stamp, "frame_id": frame_id(seq)},
                       "wrench": {"force": {"x": w[0], "y": w[1], "z": w[2]},
                                  "torque": {"x": w[3], "y": w[4], "z": w[5]}}}
                events.append((int(ns) + log_delay_ns + int(jitter[seq]), 0, wrench_topic, msg))
        if with_markers:
            for m in marker_list:
                stamp = _stamp(0) if zero_header_stamps else _stamp(m["stamp_ns"])
                msg = {"header": {"stamp": stamp, "frame_id": ""}, "object": m["object"], "kind": m["kind"],
                       "name": m["name"], "trial": m["trial"], "active": m["active"]}
                if with_stage:
                    msg["stage"] = m.get("stage", 0)
                events.append((m["stamp_ns"] + log_delay_ns, 1, trial_topic, msg))
        events.sort(key=lambda e: (e[0], e[1]))
        for log_time, _, topic, msg in events:
            schema = wrench_schema if topic == wrench_topic else marker_schema
            writer.write_message(topic, schema, msg, log_time=log_time, publish_time=log_time)
        writer.finish()
    return path


def write_rosbag2_folder(folder: Path, session: Session, n_files: int = 2, **kwargs) -> Path:
    """A rosbag2 folder: ``metadata.yaml`` plus the session split into ``n_files`` MCAP files."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    n = len(session.stamps_ns)
    cuts = np.linspace(0, n, n_files + 1).astype(int)
    names = []
    for i in range(n_files):
        lo, hi = cuts[i], cuts[i + 1]
        t_lo = session.stamps_ns[lo]
        t_hi = session.stamps_ns[hi] if hi < n else np.iinfo(np.int64).max
        marks = [m for m in session.markers if t_lo <= m["stamp_ns"] < t_hi]
        name = f"{folder.name}_{i}.mcap"
        write_bag(folder / name, session, sample_slice=slice(lo, hi), markers=marks, **kwargs)
        names.append(name)
    meta = {"rosbag2_bagfile_information": {
        "version": 9, "storage_identifier": "mcap", "relative_file_paths": names,
        "duration": {"nanoseconds": int(session.stamps_ns[-1] - session.stamps_ns[0])},
        "starting_time": {"nanoseconds_since_epoch": int(session.stamps_ns[0])},
        "message_count": int(n + len(session.markers)),
        "topics_with_message_count": [
            {"topic_metadata": {"name": WRENCH_TOPIC, "type": "geometry_msgs/msg/WrenchStamped",
                                "serialization_format": "cdr", "offered_qos_profiles": _QOS_RELIABLE},
             "message_count": int(n)},
            {"topic_metadata": {"name": TRIAL_TOPIC, "type": "fixture_msgs/msg/TrialMarker",
                                "serialization_format": "cdr", "offered_qos_profiles": _QOS_RELIABLE},
             "message_count": len(session.markers)},
        ],
        "compression_format": "", "compression_mode": "",
        "files": [{"path": nm} for nm in names],
    }}
    (folder / "metadata.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
    return folder


def _msg_file(pkg: str, name: str) -> Path:
    import sys

    candidates = [Path(sys.prefix) / "share" / pkg / "msg" / f"{name}.msg"]
    if pkg == "fixture_msgs":
        candidates.insert(0, Path(__file__).resolve().parents[3] / "msgs" / "msg" / f"{name}.msg")
    for c in candidates:
        if c.is_file():
            return c
    raise FileNotFoundError(f"{pkg}/msg/{name}.msg not found in {', '.join(map(str, candidates))}")


def rosbag2_schema_text(top: Tuple[str, str], deps: Sequence[Tuple[str, str]]) -> str:
    """Concatenated ros2msg schema as rosbag2 writes it, from the installed .msg files."""
    parts = [_msg_file(*top).read_text()]
    for pkg, name in deps:
        parts.append(f"{_LINE}\nMSG: {pkg}/{name}\n{_msg_file(pkg, name).read_text()}")
    return "\n".join(parts)


def write_bag_rclpy(path: Path, session: Session) -> Path:
    """Write a session the way a ROS recorder does: rclpy-serialized CDR, mcap's plain Writer,
    schemas from the installed .msg files, QoS metadata on the channels. The markers are the
    installed ``TrialMarker``: with its ``stage`` (the marker's, default 0) where it has one."""
    from builtin_interfaces.msg import Time
    from fixture_msgs.msg import TrialMarker
    from geometry_msgs.msg import WrenchStamped
    from mcap.writer import Writer as McapWriter
    from rclpy.serialization import serialize_message

    wrench_text = rosbag2_schema_text(("geometry_msgs", "WrenchStamped"), [
        ("std_msgs", "Header"), ("builtin_interfaces", "Time"), ("geometry_msgs", "Wrench"),
        ("geometry_msgs", "Vector3")])
    marker_text = rosbag2_schema_text(("fixture_msgs", "TrialMarker"), [
        ("std_msgs", "Header"), ("builtin_interfaces", "Time")])
    path = Path(path)
    with open(path, "wb") as stream:
        w = McapWriter(stream, chunk_size=16 * 1024)
        w.start(profile="ros2", library="test-recorder")
        ws = w.register_schema("geometry_msgs/msg/WrenchStamped", "ros2msg", wrench_text.encode())
        ms = w.register_schema("fixture_msgs/msg/TrialMarker", "ros2msg", marker_text.encode())
        wc = w.register_channel(WRENCH_TOPIC, "cdr", ws, {"offered_qos_profiles": _QOS_RELIABLE})
        mc = w.register_channel(TRIAL_TOPIC, "cdr", ms, {"offered_qos_profiles": _QOS_RELIABLE})
        events = []
        for ns, row in zip(session.stamps_ns, session.wrench):
            msg = WrenchStamped()
            msg.header.stamp = Time(sec=int(ns // 10**9), nanosec=int(ns % 10**9))
            msg.header.frame_id = "ft_sensor"
            (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z,
             msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z) = (float(v) for v in row)
            events.append((int(ns), wc, serialize_message(msg)))
        for m in session.markers:
            msg = TrialMarker(object=m["object"], kind=m["kind"], name=m["name"], trial=m["trial"],
                              active=m["active"])
            if hasattr(msg, "stage"):
                msg.stage = m.get("stage", 0)
            msg.header.stamp = Time(sec=m["stamp_ns"] // 10**9, nanosec=m["stamp_ns"] % 10**9)
            events.append((m["stamp_ns"], mc, serialize_message(msg)))
        events.sort(key=lambda e: e[0])
        for seq, (t, channel, data) in enumerate(events):
            w.add_message(channel_id=channel, log_time=t, publish_time=t, data=data, sequence=seq)
        w.finish()
    return path
