"""The peak responses of one wrench trial: the one definition the analysis and the twin share.

``cell-margins`` (recorded bags) and ``cell_twin.experiments`` (simulated trials) both reduce a
trial to the peaks of Tables ``tab:operational_wrenches`` and ``tab:directional_limits``; the demo
report puts the two side by side, so they must be the same quantity. This module is that
quantity, and nothing else computes it.

What the paper says ("Experimental Setup and Data Processing", "Directional External-Load
Resistance"): the trial is offset-corrected with the stationary signal before loading (the
*median* six-axis wrench, for the directional tests), the resultants are
``|F| = ||(Fx, Fy, Fz)||`` and ``|M| = ||(Mx, My, Mz)||``, the histories are smoothed "using a
0.1 s moving window", and the "pre-termination peaks of all incremental components and
resultants" are extracted. It does not say whether the window is centred or trailing, counted in
samples or in time, or what happens at the ends of the interval. The choices made here:

1. **Centred.** Sample ``i`` averages the samples within ``window_s / 2`` either side of it. A
   trailing window lags the signal by half its width (50 ms), so the peak would be reported
   late, and cut at the termination it would miss up to half a window of the rise. Offline there
   is no reason for a causal filter. (The on-line support-loss detector in ``iiwa_bridge`` must be
   causal, and is a detector, not this extractor.)
2. **A window of time, not of samples.** 0.1 s is 5 samples at the DynPick's 50 Hz and 101 at the
   twin's 1 kHz; counting in time gives the same physical smoothing at any rate and handles the
   irregular stamps of a recording.
3. **Cut at the interval's ends, not padded.** Near the start or the termination the mean is over
   the samples that exist. Padding with copies of the end sample (the twin's earlier rule) gives
   one sample up to half the window's weight exactly where a directional test peaks, at the
   termination, so a spike there became the peak.
4. **Components and resultants smoothed alike.** The signed components and the per-sample
   resultants are smoothed, then their absolute values taken; each column's peak is the maximum
   over the interval at the native samples (resampling to a progress grid first, as the paper's
   figures do, could only miss a peak, never move it).

The caller chooses the interval (``cell-margins``: the trial's markers, both ends included; the
twin: load start to termination, so the peak is pre-termination) and subtracts the offset.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Tuple

import numpy as np

#: Response columns, in the paper's table order: absolute force components, force resultant,
#: absolute moment components, moment resultant (N, N·m).
COLUMNS: Tuple[str, ...] = ("Fx", "Fy", "Fz", "F", "Mx", "My", "Mz", "M")
#: The paper's smoothing window, s.
SMOOTHING_S = 0.1


def moving_average(stamps_ns: np.ndarray, values: np.ndarray, window_s: float) -> np.ndarray:
    """Centred moving average over a window of time, cut at the ends of the series.

    Args:
        stamps_ns: sample times, ns, ascending, shape ``n``.
        values: samples, ``n`` or ``n x k``.
        window_s: full window width, s; sample ``i`` averages the samples within
            ``window_s / 2`` of it, both ends included (fewer at the ends of the series).

    Returns:
        The averages, same shape as ``values``.

    Example:
        >>> t = np.array([0, 40, 80, 120]) * 1_000_000          # 25 Hz, ns
        >>> moving_average(t, np.array([0.0, 3.0, 6.0, 9.0]), 0.1)
        array([1.5, 3. , 6. , 7.5])
    """
    v = np.asarray(values, dtype=np.float64)
    flat = v.ndim == 1
    v2 = v[:, None] if flat else v
    t = np.asarray(stamps_ns, dtype=np.int64)
    half = int(round(window_s * 0.5e9))
    lo = np.searchsorted(t, t - half, side="left")
    hi = np.searchsorted(t, t + half, side="right")
    csum = np.vstack([np.zeros((1, v2.shape[1])), np.cumsum(v2, axis=0)])
    out = (csum[hi] - csum[lo]) / (hi - lo)[:, None]
    return out[:, 0] if flat else out


def responses(corrected: np.ndarray) -> np.ndarray:
    """Signed components and resultants, ``n x 8`` in :data:`COLUMNS` order, from ``n x 6``
    offset-corrected wrenches ``[Fx, Fy, Fz, Mx, My, Mz]`` (N, N·m)."""
    c = np.asarray(corrected, dtype=np.float64)
    f = np.linalg.norm(c[:, :3], axis=1)
    m = np.linalg.norm(c[:, 3:], axis=1)
    return np.column_stack([c[:, 0], c[:, 1], c[:, 2], f, c[:, 3], c[:, 4], c[:, 5], m])


@dataclass(frozen=True)
class Peaks:
    """The peaks of one trial.

    Attributes:
        values: peak of each column of :data:`COLUMNS`, N or N·m.
        index: the sample (0-based, within the interval given) where each peak lies.
        smoothed: the smoothed absolute responses, ``n x 8`` (:data:`COLUMNS`).
    """

    values: Dict[str, float]
    index: Dict[str, int]
    smoothed: np.ndarray


def extract_peaks(stamps_ns: np.ndarray, corrected: np.ndarray,
                  window_s: float = SMOOTHING_S) -> Peaks:
    """Peak responses of one trial's active interval (the definition in the module docstring).

    Args:
        stamps_ns: the interval's sample times, ns, ascending, shape ``n`` (n >= 1).
        corrected: the offset-corrected wrenches at those times, ``n x 6`` (N, N·m).
        window_s: the moving window, s (paper: 0.1 s).

    Returns:
        :class:`Peaks`.

    Raises:
        ValueError: no samples, or shapes that do not match.

    Example:
        >>> t = np.arange(11) * 20_000_000                       # 50 Hz, 0.2 s
        >>> w = np.zeros((11, 6)); w[:, 0] = -np.sin(np.linspace(0, np.pi, 11)) * 10
        >>> round(extract_peaks(t, w).values["Fx"], 3)            # 5 samples averaged at the top
        9.04
    """
    t = np.asarray(stamps_ns, dtype=np.int64)
    c = np.asarray(corrected, dtype=np.float64)
    if t.ndim != 1 or t.size == 0 or c.shape != (t.size, 6):
        raise ValueError(f"peaks need n >= 1 stamps and n x 6 wrenches, got {t.shape} and {c.shape}")
    smoothed = np.abs(moving_average(t, responses(c), window_s))
    imax = np.argmax(smoothed, axis=0)
    return Peaks(values={col: float(smoothed[imax[k], k]) for k, col in enumerate(COLUMNS)},
                 index={col: int(imax[k]) for k, col in enumerate(COLUMNS)}, smoothed=smoothed)
