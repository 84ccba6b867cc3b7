"""Bags to a :class:`~cell_analysis.margins.MarginReport`: the whole pipeline in one call.

Example:
    >>> report = analyse_bags(["bags/session_1.mcap"])          # doctest: +SKIP
    >>> report.objects["screwdriver"].mean                      # doctest: +SKIP
    66.9
"""
from __future__ import annotations

import bisect
import warnings
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from .bag_reader import TRIAL_TOPIC, WRENCH_TOPIC, read_bag
from .errors import CellAnalysisError, CellAnalysisWarning
from .margins import History, MarginReport, ObjectResult, PeakStats, aggregate_peaks, object_result
from .trials import COLUMNS, ProcessingConfig, TrialResult, TrialSkipped, pair_markers, peaks_matrix, process_trial

PathLike = Union[str, Path]


def process_bag_trials(paths: Sequence[PathLike], config: ProcessingConfig, *,
                       wrench_topic: str = WRENCH_TOPIC, trial_topic: str = TRIAL_TOPIC
                       ) -> Tuple[List[TrialResult], List[str]]:
    """Read bags and process every complete trial in them.

    Returns:
        Processed trials in bag order, then start time; notes about what was skipped.

    Raises:
        BagError: a bag is unreadable or lacks a topic.
    """
    trials: List[TrialResult] = []
    notes: List[str] = []
    seen = set()
    for path in paths:
        resolved = Path(path).resolve()
        if resolved in seen:
            notes.append(f"{path}: given more than once; read once")
            continue
        seen.add(resolved)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CellAnalysisWarning)
            bag = read_bag(path, wrench_topic=wrench_topic, trial_topic=trial_topic)
        notes.extend(bag.warnings)
        specs, marker_notes = pair_markers(bag.markers, bag.source, trial_topic)
        notes.extend(marker_notes)
        if not specs:
            notes.append(f"{bag.source}: topic {trial_topic}: no complete trial in this bag")
        ends = sorted(s.end_ns for s in specs)
        for spec in specs:
            i = bisect.bisect_right(ends, spec.start_ns)
            prior = ends[i - 1] if i else None
            try:
                trials.append(process_trial(bag.stamps_ns, bag.wrench, spec, config, prior))
            except TrialSkipped as exc:
                notes.append(f"{bag.source}: topic {wrench_topic}: {spec.describe()}: {exc}; skipped")
    return trials, notes


def _location(t: TrialResult) -> Tuple[Optional[int], int]:
    """A trial's place: (stage, trial index); stage None for bags recorded without stages."""
    return t.spec.stage, t.spec.trial


def _location_order(loc: Tuple[Optional[int], int]) -> Tuple[bool, int, int]:
    return loc[0] is not None, loc[0] or 0, loc[1]


def _describe_location(loc: Tuple[Optional[int], int]) -> str:
    return f"trial {loc[1]}" if loc[0] is None else f"stage {loc[0]} trial {loc[1]}"


def _location_means(trials: Sequence[TrialResult]) -> np.ndarray:
    by_loc: Dict[Tuple[Optional[int], int], List[Dict[str, float]]] = {}
    for t in trials:
        by_loc.setdefault(_location(t), []).append(t.peaks)
    return np.array([peaks_matrix(by_loc[k]).mean(axis=0) for k in sorted(by_loc, key=_location_order)])


def summarise_trials(trials: Sequence[TrialResult], config: ProcessingConfig
                     ) -> Tuple[Dict[str, ObjectResult], List[str]]:
    """Group processed trials by object and operation / direction; aggregate; add margins.

    Rules (see the README): location operations (``config.location_operations``) average
    repeated trials of one location (stage and trial index) first, then the locations;
    operations with at least
    ``config.trim_min_trials`` trials (or locations) are trimmed per response column;
    directional tests are trimmed only with ``config.trim_directional``.
    """
    notes: List[str] = []
    groups: Dict[str, Dict[str, Dict[str, List[TrialResult]]]] = {}
    for t in trials:
        kinds = groups.setdefault(t.spec.object, {"operation": {}, "directional": {}})
        kinds[t.spec.kind].setdefault(t.spec.name, []).append(t)
    objects: Dict[str, ObjectResult] = {}
    for obj, kinds in groups.items():
        stats: Dict[str, Dict[str, PeakStats]] = {"operation": {}, "directional": {}}
        hists: Dict[str, Dict[str, History]] = {"operation": {}, "directional": {}}
        for kind, names in kinds.items():
            for name, ts in names.items():
                seen: Dict[Tuple[Optional[int], int], List[str]] = {}
                for t in ts:
                    seen.setdefault(_location(t), []).append(t.spec.source)
                repeated = {k: v for k, v in seen.items() if len(v) > 1}
                if repeated:
                    listing = "; ".join(f"{_describe_location(k)} in {', '.join(repeated[k])}"
                                        for k in sorted(repeated, key=_location_order))
                    notes.append(f"object {obj}: {kind} '{name}': trial indices recorded more than once "
                                 f"({listing}); all recordings kept")
                if kind == "operation" and name in config.location_operations:
                    values = _location_means(ts)
                else:
                    values = peaks_matrix([t.peaks for t in ts])
                trim = kind == "operation" or config.trim_directional
                stats[kind][name] = aggregate_peaks(values, trim=trim, trim_min_trials=config.trim_min_trials,
                                                    trim_count=config.trim_count)
                hists[kind][name] = History.from_trials(ts)
        result, obj_notes = object_result(obj, stats["operation"], stats["directional"],
                                          hists["operation"], hists["directional"])
        objects[obj] = result
        notes.extend(obj_notes)
    return objects, notes


def analyse_bags(paths: Union[PathLike, Sequence[PathLike]], config: Optional[ProcessingConfig] = None, *,
                 wrench_topic: str = WRENCH_TOPIC, trial_topic: str = TRIAL_TOPIC,
                 warn: bool = True) -> MarginReport:
    """The paper's data processing, from recorded bags to the margin tables.

    Args:
        paths: MCAP files and/or rosbag2 folders; trials of all of them are pooled.
        config: processing constants (defaults: :class:`ProcessingConfig`).
        wrench_topic, trial_topic: where the wrenches and markers are.
        warn: issue each note also as a :class:`CellAnalysisWarning`.

    Returns:
        The report; ``report.warnings`` lists skipped trials and other notes.

    Raises:
        BagError: a bag is unreadable or lacks a topic (names file, topic, reason).
        CellAnalysisError: no bag given, or no complete trial in any of them.
    """
    if isinstance(paths, (str, Path)):
        paths = [paths]
    paths = list(paths)
    if not paths:
        raise CellAnalysisError("no bag given")
    config = config or ProcessingConfig()
    trials, notes = process_bag_trials(paths, config, wrench_topic=wrench_topic, trial_topic=trial_topic)
    if not trials:
        detail = "; ".join(notes[:5]) + (f"; ... ({len(notes) - 5} more)" if len(notes) > 5 else "")
        raise CellAnalysisError(f"no complete trial in {', '.join(map(str, paths))}"
                                + (f": {detail}" if detail else ""))
    objects, more = summarise_trials(trials, config)
    notes.extend(more)
    if warn:
        for note in notes:
            warnings.warn(note, CellAnalysisWarning, stacklevel=2)
    return MarginReport(objects=objects, trials=trials, warnings=notes,
                        sources=[str(p) for p in paths], config=config)


__all__ = ["analyse_bags", "process_bag_trials", "summarise_trials", "COLUMNS"]
