"""The sequencer's weighing of the held product at the start of every stage (no ROS here).

:class:`Weigher` keeps the recent F/T samples (fed by the node's ``ft_sensor/wrench``
subscription) and when the arm last reported an operation (``iiwa/operation_active``), takes the
empty-fixture baseline on request, and weighs a stage: it collects a window of ``window_s``,
estimates mass and CoG with :mod:`cell_analysis.identification`, tries again up to ``attempts``
windows while the window is refused for a reason that may pass (not stationary, a tool touching),
fills in the mass removed since the previous stage, and judges plausibility against the file.
The node publishes the estimate and fails the stage on the fault.
"""
from __future__ import annotations

import collections
import math
import threading
import time
from typing import Callable, Deque, Dict, Optional, Tuple

import numpy as np
from cell_analysis.identification import (Baseline, IdentificationConfig, IdentificationError, PayloadEstimate,
                                          estimate_payload, measure_baseline, plausibility_fault, with_removed)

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
    """

    def __init__(self, product, sensor_T_object, up, config: IdentificationConfig = IdentificationConfig(),
                 window_s: float = 1.0, attempts: int = 3, mass_factor: float = 10.0,
                 sleep: Callable[[float], None] = time.sleep, clock: Callable[[], float] = time.monotonic):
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
        self.baseline = measure_baseline(samples, self.config, int(stamps[-1]) if len(stamps) else 0)
        return self.baseline

    def weigh(self, stage: int) -> Tuple[PayloadEstimate, str]:
        """(the stage's estimate, '' or the ``implausible_mass`` fault). The estimate is kept
        for the next stage's removed mass."""
        st = self.product.stages[stage]
        est = None
        for _ in range(self.attempts):
            stamps, samples, active = self._window()
            est = estimate_payload(
                samples, self.baseline, self.sensor_T_object, stage=stage, up_sensor=self.up,
                file_mass_kg=float(st.mass), file_cog_m=tuple(float(v) for v in st.cog), tool_active=active,
                config=self.config, window_start_ns=int(stamps[0]) if len(stamps) else 0,
                window_end_ns=int(stamps[-1]) if len(stamps) else 0, obj=self.product.name)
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
