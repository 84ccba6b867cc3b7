"""Identification from a recorded bag: every stage's weighing again, offline (``cell-identify``).

What a bag gives (all read with :mod:`cell_bag.reader`, decoded from the bag's own schemas):
the wrench (``/ft_sensor/wrench``), the trial markers (``/cell/trial``), the sequencer's stage
statuses (``/cell/stage_status``), its online estimates (``/cell/payload_estimate``), the
empty-fixture baseline (``/cell/ft_baseline``: each window is weighed against the latest one
before it, so a baseline taken again after a repair counts from then on), the fixture's faults
(``/fixture/fault``) and the F/T sensor's measuring range (``/diagnostics``: the ``ft_sensor``
node's ``range_min``, ``range_max``, tare applied; the latest before each window). A bag without
that range (recorded before the node reported it) is checked against the DynPick's range at its
default sensitivities (``ft_sensor_node``'s emulator, no tare), or the range given, and says so in
a note. A window at or near either end of the range is refused ``saturated``.

Windows: where the bag holds the sequencer's estimates, each one's own window (its
``window_start`` .. ``window_end``) is weighed again from the raw samples. Elsewhere (a bag recorded
without them) each stage's window is searched: between the stage's start (its first ``running``
status, else the previous stage's last marker) and its first active marker (else its final
status), windows of ``window_s`` are tried from the latest backwards and the first accepted one is
taken (if none is, the latest refusal is reported). A window that overlaps a marked trial is
refused as ``tool_active``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
from cell_bag import errors as bag_errors
from cell_bag import reader as bag_reader
from cell_description import topics

from .errors import BagError
from .identification import (Baseline, IdentificationConfig, IdentificationError, PayloadEstimate, SensorRange,
                             chain_removed, estimate_payload, repair_input, sensor_T_object, up_in_sensor,
                             weak_hands)

WRENCH = topics.absolute(topics.FT_WRENCH)
TRIAL = topics.absolute(topics.CELL_TRIAL)
STATUS = topics.absolute(topics.CELL_STAGE_STATUS)
ESTIMATE = topics.absolute(topics.CELL_PAYLOAD_ESTIMATE)
BASELINE = topics.absolute(topics.CELL_FT_BASELINE)
FAULT = topics.absolute(topics.FIXTURE_FAULT)
DIAGNOSTICS = topics.absolute(topics.DIAGNOSTICS)
_NS = 1_000_000_000


def _ns(stamp) -> int:
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def _stamp(msg, log_time_ns: int) -> int:
    ns = _ns(msg.header.stamp)
    return ns if ns else int(log_time_ns)


@dataclass
class BagContents:
    """What the identification reads from one bag (times in ns)."""

    source: str
    stamps_ns: np.ndarray
    wrench: np.ndarray                                    # n x 6
    markers: List[Tuple[int, int, str, str, int, bool]]   # (stamp, stage, kind, name, trial, active)
    statuses: List[Tuple[int, int, str]]                  # (stamp, stage, state)
    baselines: List[Tuple[int, np.ndarray]]
    online: List[object]                                  # decoded PayloadEstimate messages
    vacuum_losses: List[Tuple[int, int]]                  # (stamp, hand id)
    objects: List[str]
    ranges: List[Tuple[int, SensorRange]] = field(default_factory=list)   # the sensor's, as reported


def read_contents(path) -> BagContents:
    """Read the topics the identification needs.

    Raises:
        BagError: no such bag, unreadable, no wrench samples, or no stage markers (neither trial
            markers, stage statuses nor estimates).
    """
    source = str(path)
    wanted = (WRENCH, TRIAL, STATUS, ESTIMATE, BASELINE, FAULT, DIAGNOSTICS)
    stamps: List[int] = []
    rows: List[Tuple[float, ...]] = []
    c = BagContents(source, np.zeros(0, np.int64), np.zeros((0, 6)), [], [], [], [], [], [])
    try:
        for raw, msg in bag_reader.iter_decoded(path, wanted, allow_truncated=True, log_time_order=True):
            t = raw.topic
            if t == WRENCH:
                f, m = msg.wrench.force, msg.wrench.torque
                stamps.append(_stamp(msg, raw.log_time_ns))
                rows.append((f.x, f.y, f.z, m.x, m.y, m.z))
            elif t == TRIAL:
                c.markers.append((_stamp(msg, raw.log_time_ns), int(getattr(msg, "stage", 0)), str(msg.kind),
                                  str(msg.name), int(msg.trial), bool(msg.active)))
                c.objects.append(str(msg.object))
            elif t == STATUS:
                c.statuses.append((_stamp(msg, raw.log_time_ns), int(msg.stage), str(msg.state)))
                c.objects.append(str(msg.object))
            elif t == ESTIMATE:
                c.online.append(msg)
                c.objects.append(str(msg.object))
            elif t == BASELINE:
                f, m = msg.wrench.force, msg.wrench.torque
                c.baselines.append((_stamp(msg, raw.log_time_ns), np.array([f.x, f.y, f.z, m.x, m.y, m.z], float)))
            elif t == FAULT:
                if msg.active and str(msg.code) == "vacuum_lost":
                    c.vacuum_losses.append((_stamp(msg, raw.log_time_ns), int(msg.hand_id)))
            elif t == DIAGNOSTICS:
                for status in msg.status:
                    values = {str(kv.key): str(kv.value) for kv in status.values}
                    if values.get("range_min") and values.get("range_max"):
                        try:
                            rng = SensorRange.from_text(values["range_min"], values["range_max"],
                                                        f"{status.name} diagnostics in the bag")
                        except IdentificationError:
                            continue            # a malformed report: the next one will do
                        c.ranges.append((_stamp(msg, raw.log_time_ns), rng))
    except bag_errors.BagError as exc:
        raise BagError(exc.path, exc.reason, exc.topic) from None
    if not rows:
        raise BagError(source, "no wrench samples: the identification weighs the F/T stream", WRENCH)
    if not (c.markers or c.statuses or c.online):
        raise BagError(source, f"no stage markers: neither {TRIAL}, {STATUS} nor {ESTIMATE} holds a "
                       "message, so no stage can be told apart", TRIAL)
    order = np.argsort(np.asarray(stamps, np.int64), kind="stable")
    c.stamps_ns = np.asarray(stamps, np.int64)[order]
    c.wrench = np.asarray(rows, float).reshape(-1, 6)[order]
    c.ranges.sort(key=lambda r: r[0])
    c.markers.sort(key=lambda m: m[0])
    c.statuses.sort(key=lambda s: s[0])
    return c


def trial_intervals(markers, kind: Optional[str] = None) -> List[Tuple[int, int]]:
    """(start, end) ns of every marked trial (of ``kind``); one left open ends at +inf."""
    open_: Dict[Tuple, int] = {}
    out: List[Tuple[int, int]] = []
    for stamp, stage, k, name, trial, active in markers:
        if kind is not None and k != kind:
            continue
        key = (stage, k, name, trial)
        if active:
            open_[key] = stamp
        elif key in open_:
            out.append((open_.pop(key), stamp))
    out += [(s, np.iinfo(np.int64).max) for s in open_.values()]
    return sorted(out)


def stage_spans(c: BagContents) -> Dict[int, Tuple[int, int]]:
    """Per stage, where its weighing window lies: from the stage's start to its first active
    marker (or its final status)."""
    spans: Dict[int, Tuple[int, int]] = {}
    stages = sorted({s for _, s, _ in c.statuses} | {m[1] for m in c.markers})
    first_t = int(c.stamps_ns[0])
    for s in stages:
        running = [t for t, st, state in c.statuses if st == s and state == "running"]
        ends = [t for t, st, state in c.statuses if st == s and state in ("done", "failed")]
        if running:
            start = running[0]
        else:
            before = [m[0] for m in c.markers if m[1] < s]
            start = max(before) if before else first_t
        first_active = [m[0] for m in c.markers if m[1] == s and m[5] and m[0] >= start]
        later_ends = [t for t in ends if t >= start]
        end = first_active[0] if first_active else (later_ends[0] if later_ends else int(c.stamps_ns[-1]))
        spans[s] = (start, end)
    return spans


@dataclass
class BagIdentification:
    """One bag's estimates (offline) beside the sequencer's own (online, as recorded)."""

    source: str
    product: str
    estimates: List[PayloadEstimate]
    online: List[PayloadEstimate] = field(default_factory=list)
    weak_hands: List[int] = field(default_factory=list)
    notes: List[str] = field(default_factory=list)

    def repair_input(self) -> dict:
        return repair_input(self.estimates, self.weak_hands)

    def to_dict(self) -> dict:
        return {"bag": self.source, "product": self.product,
                "estimates": [e.to_dict() for e in self.estimates],
                "online": [e.to_dict() for e in self.online], "weak_hands": self.weak_hands,
                "repair_input": self.repair_input(), "notes": self.notes}


def _from_msg(m) -> PayloadEstimate:
    return PayloadEstimate(stage=int(m.stage), accepted=bool(m.accepted), reason=str(m.reason),
                           mass_kg=float(m.mass_kg), mass_sigma_kg=float(m.mass_sigma_kg),
                           cog_m=(float(m.cog_m.x), float(m.cog_m.y), float(m.cog_m.z)),
                           cog_sigma_m=(float(m.cog_sigma_m.x), float(m.cog_sigma_m.y), float(m.cog_sigma_m.z)),
                           sample_count=int(m.sample_count), file_mass_kg=float(m.file_mass_kg),
                           file_cog_m=(float(m.file_cog_m.x), float(m.file_cog_m.y), float(m.file_cog_m.z)),
                           removed_mass_kg=float(m.removed_mass_kg),
                           removed_mass_sigma_kg=float(m.removed_mass_sigma_kg),
                           window_start_ns=_ns(m.window_start), window_end_ns=_ns(m.window_end),
                           object=str(m.object))


def dynpick_default_range() -> SensorRange:
    """The DynPick's measuring range at the emulator's default sensitivities, no tare (from
    ``ft_sensor_node``, which knows the sensor: 14-bit counts about 8192)."""
    from ft_sensor_node.dynpick_protocol import measuring_range
    from ft_sensor_node.sim.dynpick_emulator import DEFAULT_SENSITIVITIES

    low, high = measuring_range(DEFAULT_SENSITIVITIES)
    return SensorRange(low, high, "the DynPick's default sensitivities, no tare")


def identify_bag(path, *, product=None, cell_geometry=None, baseline: Optional[Sequence[float]] = None,
                 config: IdentificationConfig = IdentificationConfig(), window_s: float = 1.0,
                 sensor_range: Optional[SensorRange] = None) -> BagIdentification:
    """Every stage's mass and CoG from one bag.

    Args:
        path: a bag (``.mcap`` file or rosbag2 folder).
        product: a loaded product, a built-in name or a product folder (default: the product the
            bag names, loaded by name).
        cell_geometry: a ``cell_description`` CellGeometry (default: the package's).
        baseline: the empty fixture's wrench, 6 numbers (default: the bag's ``/cell/ft_baseline``).
        config, window_s: thresholds and the length of a searched window [s].
        sensor_range: the F/T sensor's measuring range (default: the bag's ``/diagnostics``,
            else :func:`dynpick_default_range`, noted).

    Raises:
        BagError: see :func:`read_contents`; no baseline in the bag and none given; a product
            that cannot be found.
    """
    from cell_description.geometry import load_cell_geometry
    from cell_description.products import load_product

    c = read_contents(path)
    notes: List[str] = []
    if product is None or isinstance(product, (str, Path)):
        name = product or next((o for o in c.objects if o), "")
        if not name:
            raise BagError(c.source, "names no product; give --product")
        try:
            product = load_product(name)
        except Exception as exc:  # noqa: BLE001 - a folder product recorded elsewhere
            raise BagError(c.source, f"its product {str(name)!r} does not load ({exc}); give --product") from None
    geo = cell_geometry or load_cell_geometry()
    S_T_O, up = sensor_T_object(geo), up_in_sensor(geo)
    if baseline is not None:
        baselines = [(0, np.asarray(baseline, float))]
    elif c.baselines:
        baselines = c.baselines
    else:
        raise BagError(c.source, "no empty-fixture baseline: the bag has no message on the topic "
                       "(recorded before the cell took one?); give --baseline FX FY FZ MX MY MZ", BASELINE)
    if sensor_range is not None:
        ranges = [(0, sensor_range)]
    elif c.ranges:
        ranges = c.ranges
    else:
        ranges = [(0, dynpick_default_range())]
        notes.append(f"no F/T measuring range in the bag (no range_min/range_max in {DIAGNOSTICS}): "
                     f"saturation checked against {ranges[0][1].source}")
    busy = trial_intervals(c.markers)

    def weigh(stage: int, t0: int, t1: int) -> PayloadEstimate:
        sel = (c.stamps_ns >= t0) & (c.stamps_ns <= t1)
        base = [b for t, b in baselines if t <= t0] or [baselines[0][1]]
        rng = [r for t, r in ranges if t <= t0] or [ranges[0][1]]
        st = product.stages[stage] if 0 <= stage < product.n_stages else None
        return estimate_payload(
            c.wrench[sel], Baseline(base[-1]), S_T_O, stage=stage, up_sensor=up,
            file_mass_kg=float(st.mass) if st else math.nan,
            file_cog_m=tuple(float(v) for v in st.cog) if st else (math.nan,) * 3,
            tool_active=any(a <= t1 and t0 <= b for a, b in busy), config=config,
            window_start_ns=int(c.stamps_ns[sel][0]) if sel.any() else t0,
            window_end_ns=int(c.stamps_ns[sel][-1]) if sel.any() else t1, obj=product.name,
            sensor_range=rng[-1])

    online = [_from_msg(m) for m in c.online]
    estimates: List[PayloadEstimate] = []
    if online:
        for o in online:
            if o.window_start_ns and o.window_end_ns:
                estimates.append(weigh(o.stage, o.window_start_ns, o.window_end_ns))
            else:
                notes.append(f"stage {o.stage}: the recorded estimate has no window ({o.reason}); not weighed again")
    else:
        step = int(window_s * _NS)
        for stage, (start, end) in sorted(stage_spans(c).items()):
            latest = None
            t1 = end - int(0.1 * _NS)
            while t1 - step >= start:
                est = weigh(stage, t1 - step, t1)
                latest = latest or est
                if est.accepted:
                    latest = est
                    break
                t1 -= step // 2
            if latest is None:
                notes.append(f"stage {stage}: no {window_s:g} s window between its start and its first trial")
                continue
            estimates.append(latest)
    # the last estimate per stage, in stage order, with the drops between them
    last = {e.stage: e for e in estimates}
    estimates = chain_removed(last.values())
    weak = weak_hands(c.vacuum_losses, trial_intervals(c.markers, "directional"))
    return BagIdentification(c.source, product.name, estimates, online, weak, notes)


__all__ = ["BagContents", "BagIdentification", "read_contents", "identify_bag", "dynpick_default_range",
           "stage_spans", "trial_intervals"]
