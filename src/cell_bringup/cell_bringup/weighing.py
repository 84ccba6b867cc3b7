"""The sequencer's weighing of the held product at the start of every stage (no ROS here).

:class:`Weigher` keeps the recent F/T samples (fed by the node's ``ft_sensor/wrench``
subscription) and when the arm last reported an operation (``iiwa/operation_active``), takes the
empty-fixture baseline on request, and weighs a stage: it collects a window of ``window_s``,
estimates mass and CoG with :mod:`cell_analysis.identification`, tries again up to ``attempts``
windows while the window is refused for a reason that may pass (not stationary, a tool touching),
fills in the mass removed since the previous stage, and judges plausibility against the file.
The node publishes the estimate and fails the stage on the fault.

The sensor's measuring range (``sensor_range``, :class:`cell_analysis.identification.SensorRange`)
is what the ``ft_sensor`` node reports in its diagnostics, set by the node as they come; until
then the one it was built with. A window at or near either end is refused ``saturated``.

The baseline is the empty fixture's wrench, and the fixture's own weight and moment move with
its hands: after a repair the cell takes it again while the arm holds the product clear of the
reconfigured fixture (:meth:`Weigher.retake_baseline`). When that one is refused, the old one is
no baseline of this fixture any more: it is dropped, and every later weighing is refused
``no_baseline`` naming why, rather than weighed against the wrong fixture.
"""
from __future__ import annotations

import collections
import math
import threading
import time
from typing import Callable, Deque, Dict, Optional, Tuple

import numpy as np
from cell_analysis.identification import (Baseline, IdentificationConfig, IdentificationError, PayloadEstimate,
                                          SensorRange, estimate_payload, measure_baseline, plausibility_fault,
                                          with_removed)

#: refusals that another window may not show (the product still settling, a passing touch)
RETRY = ("not_stationary", "tool_contact", "tool_active", "too_few_samples")


class WrenchBuffer:
    """The last ``keep_s`` of F/T samples as (receive time [s, monotonic], stamp [ns], wrench (6,)).
    Thread-safe: the subscription adds, the stage thread reads."""

    def __init__(self, keep_s: float = 10.0, clock: Callable[[], float] = time.monotonic):
        self.keep_s = keep_s
        self._clock = clock
        self._lock = threading.Lock()
        self._samples: Deque[Tuple[float, int, Tuple[float, ...]]] = collections.deque()

    def add(self, stamp_ns: int, wrench) -> None:
        now = self._clock()
        with self._lock:
            self._samples.append((now, int(stamp_ns), tuple(float(v) for v in wrench)))
            while self._samples and self._samples[0][0] < now - self.keep_s:
                self._samples.popleft()

    def between(self, t0: float, t1: float) -> Tuple[np.ndarray, np.ndarray]:
        """(stamps ns (n,), samples (n, 6)) received in [t0, t1] (monotonic seconds)."""
        with self._lock:
            rows = [(s, w) for t, s, w in self._samples if t0 <= t <= t1]
        stamps = np.array([s for s, _ in rows], dtype=np.int64)
        return stamps, np.array([w for _, w in rows], dtype=float).reshape(-1, 6)


class Weigher:
    """Weighs the product of each stage; see the module docstring.

    Args:
        product: the loaded product (cell_description Product: its stages' file mass and CoG).
        sensor_T_object: (4, 4) the object frame in the sensor frame; ``up``: the vertical there.
        config: the identification thresholds.
        window_s: the length of one window [s]; ``attempts``: windows tried per stage.
        mass_factor: a mass <= 0 or more than this factor off the file's is a fault.
        sensor_range: the F/T sensor's measuring range (None: saturation not checked).
    """

    def __init__(self, product, sensor_T_object, up, config: IdentificationConfig = IdentificationConfig(),
                 window_s: float = 1.0, attempts: int = 3, mass_factor: float = 10.0,
                 sleep: Callable[[float], None] = time.sleep, clock: Callable[[], float] = time.monotonic,
                 sensor_range: Optional[SensorRange] = None):
        self.product = product
        self.sensor_T_object = np.asarray(sensor_T_object, float)
        self.up = np.asarray(up, float)
        self.config = config
        self.window_s = window_s
        self.attempts = attempts
        self.mass_factor = mass_factor
        self._sleep = sleep
        self._clock = clock
        self.buffer = WrenchBuffer(keep_s=max(10.0, 3 * window_s), clock=clock)
        self.baseline: Optional[Baseline] = None
        #: why there is no baseline although one was taken (the one after a repair was refused)
        self.baseline_dropped = ""
        self.sensor_range = sensor_range
        self.estimates: Dict[int, PayloadEstimate] = {}
        self._arm_active = False
        self._arm_active_s = -math.inf          # when the arm last said an operation runs

    # --- inputs --------------------------------------------------------------------------------
    def arm_status(self, active: bool) -> None:
        self._arm_active = bool(active)
        if active:
            self._arm_active_s = self._clock()

    # --- the two measurements ------------------------------------------------------------------
    def _window(self) -> Tuple[np.ndarray, np.ndarray, bool]:
        t0 = self._clock()
        self._sleep(self.window_s)
        t1 = self._clock()
        stamps, samples = self.buffer.between(t0, t1)
        return stamps, samples, self._arm_active or self._arm_active_s >= t0

    def record_baseline(self) -> Baseline:
        """Take the empty fixture's baseline from one window.

        Raises:
            IdentificationError: the arm was working, or the window was short or not stationary.
        """
        stamps, samples, active = self._window()
        if active:
            raise IdentificationError("empty-fixture baseline refused: tool_active: the arm ran an operation")
        self.baseline = measure_baseline(samples, self.config, int(stamps[-1]) if len(stamps) else 0,
                                         self.sensor_range)
        self.baseline_dropped = ""
        return self.baseline

    def retake_baseline(self, why: str) -> Baseline:
        """Take the baseline again (the fixture changed: ``why``, e.g. "after the repair at stage
        1"), trying up to ``attempts`` windows (the moved hands may still swing). Refused: the old
        baseline is dropped (it is another fixture's) and later weighings are refused
        ``no_baseline`` naming this.

        Raises:
            IdentificationError: every window was refused (the last reason named).
        """
        last = None
        for _ in range(self.attempts):
            try:
                return self.record_baseline()
            except IdentificationError as exc:
                last = exc
                if "too_few_samples: 0 " in str(exc):     # no stream: no use waiting
                    break
        self.baseline = None
        self.baseline_dropped = f"the empty-fixture baseline {why} was refused ({last}); the one before is stale"
        raise IdentificationError(self.baseline_dropped)

    def weigh(self, stage: int) -> Tuple[PayloadEstimate, str]:
        """(the stage's estimate, '' or the ``implausible_mass`` fault). The estimate is kept
        for the next stage's removed mass."""
        st = self.product.stages[stage]
        if self.baseline is None and self.baseline_dropped:
            est = self.refused(stage, f"no_baseline: {self.baseline_dropped}")
            return est, ""
        est = None
        for _ in range(self.attempts):
            stamps, samples, active = self._window()
            est = estimate_payload(
                samples, self.baseline, self.sensor_T_object, stage=stage, up_sensor=self.up,
                file_mass_kg=float(st.mass), file_cog_m=tuple(float(v) for v in st.cog), tool_active=active,
                config=self.config, window_start_ns=int(stamps[0]) if len(stamps) else 0,
                window_end_ns=int(stamps[-1]) if len(stamps) else 0, obj=self.product.name,
                sensor_range=self.sensor_range)
            if est.accepted or est.code not in RETRY or len(samples) == 0:   # no stream: no use waiting
                break
        est = with_removed(est, self.estimates.get(stage - 1))
        self.estimates[stage] = est
        return est, plausibility_fault(est, self.mass_factor)

    def refused(self, stage: int, reason: str) -> PayloadEstimate:
        """A refused estimate for ``stage`` (e.g. its set-up failed), kept like any other."""
        st = self.product.stages[stage]
        est = PayloadEstimate(stage=stage, accepted=False, reason=reason, file_mass_kg=float(st.mass),
                              file_cog_m=tuple(float(v) for v in st.cog), object=self.product.name)
        self.estimates[stage] = est
        return est
