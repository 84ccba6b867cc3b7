"""Across-trial statistics, empirical stability margins and the report they make.

Margins (paper, Eq. ``empirical_operational_margin``): for operation ``o`` and measured
direction ``d``,

    xi_{d,o} = 100 * (1 - D_o / R_d)   [%]

with ``D_o`` the operation's mean peak force resultant ``|F|`` and ``R_d`` the direction's
mean peak ``|ΔF|`` for the translational directions (x, y, z), and the moment resultants
``|M|`` against ``|ΔM|`` for the rotational ones (a, b, c). The operation mean is the
equal-weight mean over the measured directions (11 in the paper), and the object mean
the mean of its operation means.

Across-trial statistics (:func:`aggregate_peaks`): each response column is averaged on
its own. Where an operation has at least ``trim_min_trials`` (10) trials, that column's
``trim_count`` (1) highest and lowest values are dropped first, so one trial may be
dropped in one column and kept in another, as the paper's table averages each column
separately. Standard deviations are sample ones (``ddof=1``) of the values averaged.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

import numpy as np
from cell_description.vocabulary import DIRECTIONS as _DIRECTIONS
from cell_description.vocabulary import ROTATION, ROTATIONAL as _ROTATIONAL, TRANSLATION
from cell_description.vocabulary import TRANSLATIONAL as _TRANSLATIONAL, motion_kind

from .errors import CellAnalysisError
from .trials import COLUMNS, ProcessingConfig, TrialResult

#: The paper's translational directions (the one table: :mod:`cell_description.vocabulary`).
TRANSLATIONAL: Tuple[str, ...] = _TRANSLATIONAL
#: The paper's rotational directions (a, b, c about z, y, x: KUKA A, B, C).
ROTATIONAL: Tuple[str, ...] = _ROTATIONAL
#: All 11, in table order.
DIRECTIONS: Tuple[str, ...] = _DIRECTIONS
#: The paper's operations, in table order.
OPERATIONS: Tuple[str, ...] = ("removal", "tightening", "dis-1", "dis-2", "dis-3")


def direction_group(name: str) -> Optional[str]:
    """``"translational"`` for x/y/z directions, ``"rotational"`` for a/b/c, else None.

    Example:
        >>> direction_group("z-p"), direction_group("c-n"), direction_group("tilt")
        ('translational', 'rotational', None)
    """
    return {TRANSLATION: "translational", ROTATION: "rotational"}.get(motion_kind(name))


def ordered(names: Iterable[str], canonical: Sequence[str]) -> List[str]:
    """``names`` with the canonical ones first in canonical order, the rest sorted."""
    names = list(dict.fromkeys(names))
    known = [n for n in canonical if n in names]
    return known + sorted(n for n in names if n not in canonical)


@dataclass
class PeakStats:
    """Mean peak responses of one operation or direction of one object.

    Attributes:
        mean: mean peak per response column (at least ``F`` and ``M``), N or N·m.
        sd: sample standard deviation per column, or None for typed-in peaks.
        n_trials: trials (locations, for location operations) that entered, or None.
        n_used: values averaged per column after trimming, or None.
    """

    mean: Dict[str, float]
    sd: Optional[Dict[str, float]] = None
    n_trials: Optional[int] = None
    n_used: Optional[int] = None

    @property
    def F(self) -> float:  # noqa: N802  (the paper's symbol)
        return self.mean["F"]

    @property
    def M(self) -> float:  # noqa: N802
        return self.mean["M"]

    def to_dict(self) -> Dict[str, object]:
        return {
            "F": self.F,
            "M": self.M,
            "components": {c: self.mean[c] for c in COLUMNS if c not in ("F", "M") and c in self.mean},
            "sd": None if self.sd is None else {c: self.sd[c] for c in COLUMNS if c in self.sd},
            "n_trials": self.n_trials,
            "n_used": self.n_used,
        }


def aggregate_peaks(values: np.ndarray, *, trim: bool, trim_min_trials: int = 10,
                    trim_count: int = 1) -> PeakStats:
    """Mean and sample SD of per-trial peaks, column by column.

    Args:
        values: per-trial peaks, ``n x 8`` in :data:`~cell_analysis.trials.COLUMNS` order.
        trim: whether the trimming rule applies (operations: yes).
        trim_min_trials: trim where ``n >= trim_min_trials``.
        trim_count: values dropped at each end of each column.

    Example:
        >>> v = np.tile(np.arange(10.0)[:, None], (1, 8))
        >>> aggregate_peaks(v, trim=True).F   # 0 and 9 dropped
        4.5
    """
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != len(COLUMNS) or v.shape[0] == 0:
        raise CellAnalysisError(f"peaks must be n x {len(COLUMNS)} with n >= 1, got shape {v.shape}")
    n = v.shape[0]
    kept = v
    if trim and n >= trim_min_trials:
        kept = np.sort(v, axis=0)[trim_count:n - trim_count]
    mean = kept.mean(axis=0)
    sd = kept.std(axis=0, ddof=1) if kept.shape[0] > 1 else np.zeros(len(COLUMNS))
    return PeakStats(mean={c: float(mean[k]) for k, c in enumerate(COLUMNS)},
                     sd={c: float(sd[k]) for k, c in enumerate(COLUMNS)},
                     n_trials=n, n_used=int(kept.shape[0]))


def margin(demand: float, resistance: float) -> float:
    """xi = 100 (1 - demand / resistance), in percent.

    Raises:
        CellAnalysisError: the resistance is not positive.

    Example:
        >>> round(margin(26.24, 37.20), 1)
        29.5
    """
    if not resistance > 0:
        raise CellAnalysisError(f"directional resistance must be positive, got {resistance!r}")
    return 100.0 * (1.0 - demand / resistance)


@dataclass
class History:
    """Mean smoothed response histories over 0..100 % progress.

    Attributes:
        progress: grid, 0..1, shape ``P``.
        mean, sd: across-trial mean and sample SD, ``P x 8`` (:data:`COLUMNS`).
        n_trials: trials averaged.
    """

    progress: np.ndarray
    mean: np.ndarray
    sd: np.ndarray
    n_trials: int

    @classmethod
    def from_trials(cls, trials: Sequence[TrialResult]) -> "History":
        stack = np.stack([t.history for t in trials])
        sd = stack.std(axis=0, ddof=1) if len(trials) > 1 else np.zeros_like(stack[0])
        return cls(progress=trials[0].progress, mean=stack.mean(axis=0), sd=sd, n_trials=len(trials))

    def column(self, name: str) -> Tuple[np.ndarray, np.ndarray]:
        k = COLUMNS.index(name)
        return self.mean[:, k], self.sd[:, k]


@dataclass
class ObjectResult:
    """One object's tables.

    Attributes:
        name: product name.
        operations: mean operational peaks per operation.
        directions: mean directional peaks per direction.
        margins: ``xi[operation][direction]``, %.
        operation_means: mean margin per operation over its directions, %.
        group_means: per operation, the mean over ``translational`` and over ``rotational``
            directions, %.
        mean: object mean margin (mean of operation means), %, or None without margins.
        operation_histories, direction_histories: progress histories (bags only).
    """

    name: str
    operations: Dict[str, PeakStats]
    directions: Dict[str, PeakStats]
    margins: Dict[str, Dict[str, float]] = field(default_factory=dict)
    operation_means: Dict[str, float] = field(default_factory=dict)
    group_means: Dict[str, Dict[str, float]] = field(default_factory=dict)
    mean: Optional[float] = None
    operation_histories: Dict[str, History] = field(default_factory=dict)
    direction_histories: Dict[str, History] = field(default_factory=dict)

    def to_dict(self) -> Dict[str, object]:
        return {
            "operations": {k: v.to_dict() for k, v in self.operations.items()},
            "directions": {k: v.to_dict() for k, v in self.directions.items()},
            "margins": {op: {**dirs, "mean": self.operation_means[op]}
                        for op, dirs in self.margins.items()},
            "margin_groups": self.group_means,
            "mean": self.mean,
        }


def object_result(name: str, operations: Mapping[str, PeakStats], directions: Mapping[str, PeakStats],
                  operation_histories: Optional[Mapping[str, History]] = None,
                  direction_histories: Optional[Mapping[str, History]] = None
                  ) -> Tuple[ObjectResult, List[str]]:
    """Margins and means for one object.

    Returns:
        The result and notes on what was left out (a direction that is neither
        translational nor rotational, a non-positive resistance, no directions or no
        operations at all).
    """
    notes: List[str] = []
    ops = {k: operations[k] for k in ordered(operations, OPERATIONS)}
    dirs = {k: directions[k] for k in ordered(directions, DIRECTIONS)}
    usable: Dict[str, Tuple[str, float]] = {}
    for d, stats in dirs.items():
        group = direction_group(d)
        if group is None:
            notes.append(f"object {name}: direction '{d}' is neither translational (x, y, z) nor "
                         "rotational (a, b, c); left out of the margins")
            continue
        r = stats.F if group == "translational" else stats.M
        if not r > 0:
            notes.append(f"object {name}: direction '{d}' has a non-positive mean peak ({r!r}); "
                         "left out of the margins")
            continue
        usable[d] = (group, r)
    if ops and not usable:
        notes.append(f"object {name}: no directional tests; no margins")
    if usable and not ops:
        notes.append(f"object {name}: no operations; no margins")
    result = ObjectResult(name=name, operations=ops, directions=dirs,
                          operation_histories=dict(operation_histories or {}),
                          direction_histories=dict(direction_histories or {}))
    if not usable:
        return result, notes
    for op, stats in ops.items():
        row: Dict[str, float] = {}
        groups: Dict[str, List[float]] = {"translational": [], "rotational": []}
        for d, (group, r) in usable.items():
            demand = stats.F if group == "translational" else stats.M
            row[d] = margin(demand, r)
            groups[group].append(row[d])
        result.margins[op] = row
        result.operation_means[op] = float(np.mean(list(row.values())))
        result.group_means[op] = {g: float(np.mean(v)) for g, v in groups.items() if v}
    if result.operation_means:
        result.mean = float(np.mean(list(result.operation_means.values())))
    missing = [d for d in DIRECTIONS if d not in usable]
    if missing and ops:
        notes.append(f"object {name}: directions {', '.join(missing)} not measured; "
                     f"margin means are over the {len(usable)} measured ones")
    return result, notes


@dataclass
class MarginReport:
    """Everything ``cell-margins`` prints, plots and writes.

    Attributes:
        objects: per object, in order of appearance.
        trials: processed trials (empty for typed-in peaks).
        warnings: what was skipped or worked around.
        sources: the bags or peaks file read.
        config: processing constants (None for typed-in peaks).
    """

    objects: Dict[str, ObjectResult]
    trials: List[TrialResult] = field(default_factory=list)
    warnings: List[str] = field(default_factory=list)
    sources: List[str] = field(default_factory=list)
    config: Optional[ProcessingConfig] = None

    def to_dict(self) -> Dict[str, object]:
        """The JSON document ``cell-margins --json`` writes (see the README)."""
        return {
            "objects": {k: v.to_dict() for k, v in self.objects.items()},
            "sources": list(self.sources),
            "processing": None if self.config is None else self.config.to_dict(),
            "trials": [
                {
                    "source": t.spec.source, "object": t.spec.object, "stage": t.spec.stage,
                    "kind": t.spec.kind, "name": t.spec.name, "trial": t.spec.trial,
                    "duration_s": t.spec.duration_s,
                    "n_samples": t.n_samples, "n_baseline": t.n_baseline,
                    "offset": [float(x) for x in t.offset], "peaks": dict(t.peaks),
                }
                for t in self.trials
            ],
            "warnings": list(self.warnings),
        }

    def to_json(self, indent: int = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)
