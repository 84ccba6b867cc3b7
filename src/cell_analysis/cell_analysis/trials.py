"""Per-trial processing: markers to active intervals, offset correction, smoothing, peaks.

The steps follow the paper's "Experimental Setup and Data Processing" and
"Directional External-Load Resistance" sections, made exact:

1. **Active interval**: from a trial's start marker (``active=True``) to its end marker
   (``active=False``) with the same (object, stage, kind, name, trial); both ends included.
   Markers of bags recorded before ``TrialMarker.stage`` have stage None (unknown).
2. **Offset** (the stationary signal): the per-axis *median* of the wrench samples in
   the ``baseline_s`` before the start marker (strictly before it), not reaching back
   past the end of the bag's previous active interval. Subtracted from every sample.
   The paper names the median for the directional tests and "the initial stationary
   signal" for the operations; the median is used for both.
3. **Responses, smoothing, peaks**: :func:`cell_bag.peaks.extract_peaks`, the one peak
   definition (the twin's experiments use it too; its docstring says why it is this one):
   the corrected components and the resultants ``|F| = ||(Fx, Fy, Fz)||``,
   ``|M| = ||(Mx, My, Mz)||`` per sample; a centred moving average over ``smoothing_s``
   (0.1 s) of time, inside the active interval (windows cut at its ends); the maxima of
   ``|smoothed|``, one per response column (:data:`COLUMNS`), at the native samples.
4. **Progress histories**: the smoothed absolute responses, linearly interpolated on
   ``progress_points`` evenly spaced points of 0..100 % progress, for the figures.

A trial is skipped (with a reason) where it has no end marker, too few stationary
samples, fewer than two samples in its interval, or a hole in its data longer than
``max_gap_s`` (which is how a recording cut off before the end marker shows).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
from cell_description.vocabulary import TRIAL_KINDS

from cell_bag.peaks import COLUMNS, extract_peaks, moving_average, responses

from .bag_reader import TRIAL_TOPIC, Marker
from .errors import CellAnalysisError

__all__ = ["COLUMNS", "UNITS", "KINDS", "ProcessingConfig", "TrialSpec", "TrialResult", "TrialSkipped",
           "pair_markers", "process_trial", "peaks_matrix", "moving_average", "responses"]
#: Units of :data:`COLUMNS`.
UNITS: Dict[str, str] = {c: ("N" if c.startswith("F") else "N·m") for c in COLUMNS}
#: Marker kinds.
KINDS: Tuple[str, ...] = TRIAL_KINDS


class TrialSkipped(CellAnalysisError):
    """One trial cannot be processed; the analysis reports it and goes on."""


@dataclass(frozen=True)
class ProcessingConfig:
    """Every constant of the processing, with its unit. Defaults are the documented ones.

    Attributes:
        baseline_s: length of the stationary window before the active interval, s.
        min_baseline_samples: fewest stationary samples that make an offset.
        smoothing_s: moving-average window, s (paper: 0.1 s).
        progress_points: points of the 0..100 % progress grid for histories.
        max_gap_s: longest hole in the data inside an active interval (including from the
            start marker to the first sample and from the last sample to the end marker), s.
        trim_min_trials: operations with at least this many trials have their
            ``trim_count`` highest and lowest peaks dropped, per response column (paper: 10).
        trim_count: peaks dropped at each end when trimming.
        trim_directional: whether the trimming rule applies to directional tests too
            (the paper runs 5 of each, so it never arises there).
        location_operations: operations whose trial index is a location (screw removal and
            tightening): trials of one location are averaged first, then the locations.
    """

    baseline_s: float = 0.5
    min_baseline_samples: int = 3
    smoothing_s: float = 0.1
    progress_points: int = 101
    max_gap_s: float = 0.2
    trim_min_trials: int = 10
    trim_count: int = 1
    trim_directional: bool = False
    location_operations: Tuple[str, ...] = ("removal", "tightening")

    def __post_init__(self) -> None:
        def bad(name: str, why: str) -> None:
            raise CellAnalysisError(
                f"processing config: field '{name}': value {getattr(self, name)!r}: {why}")

        for name in ("baseline_s", "smoothing_s", "max_gap_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
                bad(name, "must be a positive number of seconds")
        for name, low in (("min_baseline_samples", 1), ("progress_points", 2),
                          ("trim_min_trials", 1), ("trim_count", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                bad(name, f"must be an integer >= {low}")
        if self.trim_min_trials <= 2 * self.trim_count:
            bad("trim_min_trials", f"must exceed 2 * trim_count = {2 * self.trim_count}")
        object.__setattr__(self, "location_operations", tuple(self.location_operations))

    def to_dict(self) -> Dict[str, object]:
        """The configuration as plain JSON-able values."""
        d = asdict(self)
        d["location_operations"] = list(self.location_operations)
        return d

    @classmethod
    def field_names(cls) -> Tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


@dataclass(frozen=True)
class TrialSpec:
    """One trial's active interval, from its markers.

    Attributes:
        source: the bag it came from.
        object, kind, name, trial: as in the markers.
        start_ns, end_ns: marker stamps, ns.
        stage: as in the markers (None: recorded before ``TrialMarker.stage``, unknown).
    """

    source: str
    object: str
    kind: str
    name: str
    trial: int
    start_ns: int
    end_ns: int
    stage: Optional[int] = None

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9

    def describe(self) -> str:
        return _describe(self.object, self.stage, self.kind, self.name, self.trial)


@dataclass
class TrialResult:
    """A processed trial.

    Attributes:
        spec: its interval.
        offset: the subtracted stationary wrench ``[Fx, Fy, Fz, Mx, My, Mz]``, N and N·m.
        peaks: peak of each response column (:data:`COLUMNS`), N or N·m.
        peak_progress: where each peak occurred, 0..1 of the interval.
        progress: the progress grid, 0..1, shape ``P``.
        history: smoothed absolute responses on the grid, ``P x 8`` (columns as :data:`COLUMNS`).
        n_samples: samples in the active interval.
        n_baseline: stationary samples used for the offset.
    """

    spec: TrialSpec
    offset: np.ndarray
    peaks: Dict[str, float]
    peak_progress: Dict[str, float]
    progress: np.ndarray
    history: np.ndarray
    n_samples: int
    n_baseline: int


def _describe(obj: str, stage: Optional[int], kind: str, name: str, trial: int) -> str:
    at = "" if stage is None else f" stage {stage}"
    return f"{obj}{at} {kind} '{name}' trial {trial}"


def _describe_marker(m: Marker) -> str:
    return _describe(m.object, m.stage, m.kind, m.name, m.trial)


def pair_markers(markers: Sequence[Marker], source: str,
                 topic: str = TRIAL_TOPIC) -> Tuple[List[TrialSpec], List[str]]:
    """Pair start and end markers into active intervals.

    Args:
        markers: one bag's markers, in time order.
        source: the bag, for messages.
        topic: the marker topic, for messages.

    Returns:
        The complete intervals (by start time) and one note per marker problem: a start
        with no end (truncated trial), an end with no start, a repeated start (the
        earlier one is dropped), an end not after its start, an unknown kind or an empty
        object or name. Such trials are left out.
    """
    notes: List[str] = []
    where = f"{source}: topic {topic}"
    open_: Dict[Tuple[str, Optional[int], str, str, int], Marker] = {}
    specs: List[TrialSpec] = []
    for m in markers:
        if m.kind not in KINDS:
            notes.append(f"{where}: {_describe_marker(m)}: kind '{m.kind}' is not one of "
                         f"{', '.join(KINDS)}; marker ignored")
            continue
        if not m.object or not m.name:
            notes.append(f"{where}: {_describe_marker(m)}: empty object or name; marker ignored")
            continue
        key = (m.object, m.stage, m.kind, m.name, m.trial)
        if m.active:
            if key in open_:
                notes.append(f"{where}: {_describe_marker(m)}: started again at "
                             f"{m.stamp_ns * 1e-9:.3f} s before ending; the earlier start is dropped")
            open_[key] = m
            continue
        start = open_.pop(key, None)
        if start is None:
            notes.append(f"{where}: {_describe_marker(m)}: end marker at {m.stamp_ns * 1e-9:.3f} s "
                         "has no start marker (truncated trial); skipped")
        elif m.stamp_ns <= start.stamp_ns:
            notes.append(f"{where}: {_describe_marker(m)}: end marker not after its start; skipped")
        else:
            specs.append(TrialSpec(source, m.object, m.kind, m.name, m.trial,
                                   start.stamp_ns, m.stamp_ns, m.stage))
    for m in open_.values():
        notes.append(f"{where}: {_describe_marker(m)}: start marker at {m.stamp_ns * 1e-9:.3f} s "
                     "has no end marker (truncated trial); skipped")
    specs.sort(key=lambda s: (s.start_ns, s.end_ns))
    return specs, notes


def process_trial(stamps_ns: np.ndarray, wrench: np.ndarray, spec: TrialSpec,
                  config: ProcessingConfig, baseline_from_ns: Optional[int] = None) -> TrialResult:
    """Process one trial of one bag.

    Args:
        stamps_ns: the bag's wrench times, ns, ascending, shape ``n``.
        wrench: the bag's wrench samples, ``n x 6`` (N, N·m).
        spec: the trial's active interval.
        config: processing constants.
        baseline_from_ns: end of the bag's previous active interval; stationary samples
            are taken only after it.

    Raises:
        TrialSkipped: too few stationary or active samples, or a data gap / truncation.
    """
    t = stamps_ns
    start, end = spec.start_ns, spec.end_ns
    a0 = int(np.searchsorted(t, start, side="left"))
    a1 = int(np.searchsorted(t, end, side="right"))
    n_active = a1 - a0
    if n_active < 2:
        if a0 >= len(t):
            raise TrialSkipped(f"wrench data ends before the trial starts ({n_active} samples in it)")
        raise TrialSkipped(f"only {n_active} wrench samples in the active interval")
    bounds = np.concatenate([[start], t[a0:a1], [end]])
    gaps = np.diff(bounds)
    worst = int(np.argmax(gaps))
    if gaps[worst] > config.max_gap_s * 1e9:
        gap_s = gaps[worst] * 1e-9
        if worst == len(gaps) - 1 and a1 == len(t):
            raise TrialSkipped(f"wrench data ends {gap_s:.3f} s before the end marker (truncated recording)")
        at_s = (bounds[worst] - start) * 1e-9
        raise TrialSkipped(f"data gap of {gap_s:.3f} s at {at_s:.3f} s into the active interval "
                           f"(limit max_gap_s = {config.max_gap_s} s)")
    b0 = int(np.searchsorted(t, start - int(round(config.baseline_s * 1e9)), side="left"))
    if baseline_from_ns is not None:
        b0 = max(b0, int(np.searchsorted(t, baseline_from_ns, side="right")))
    n_base = a0 - b0
    if n_base < config.min_baseline_samples:
        raise TrialSkipped(f"only {max(n_base, 0)} stationary samples in the {config.baseline_s} s before "
                           f"the active interval (need {config.min_baseline_samples})")
    offset = np.median(wrench[b0:a0], axis=0)
    ts = t[a0:a1]
    pk = extract_peaks(ts, wrench[a0:a1] - offset, config.smoothing_s)
    smoothed = pk.smoothed
    span = float(end - start)
    peaks = pk.values
    peak_progress = {c: float((ts[pk.index[c]] - start) / span) for c in COLUMNS}
    progress = np.linspace(0.0, 1.0, config.progress_points)
    rel = (ts - start) / span
    history = np.column_stack([np.interp(progress, rel, smoothed[:, k]) for k in range(len(COLUMNS))])
    return TrialResult(spec=spec, offset=offset, peaks=peaks, peak_progress=peak_progress,
                       progress=progress, history=history, n_samples=n_active, n_baseline=n_base)


def peaks_matrix(peaks: Sequence[Mapping[str, float]]) -> np.ndarray:
    """Stack per-trial peak dicts to ``n x 8`` in :data:`COLUMNS` order."""
    return np.array([[p[c] for c in COLUMNS] for p in peaks], dtype=np.float64).reshape(-1, len(COLUMNS))
