"""Plausibility checks for DynPick samples: what a frame without a checksum cannot tell itself.

A DynPick frame carries no checksum, so a hex digit corrupted into another hex digit decodes as
a valid frame. Two physical facts catch part of such corruption (plain Python, no ROS):

- **range**: the ADC has 14 bits, so a count above ``COUNT_MAX`` (0x3FFF) cannot be measured;
  a corrupted first digit of 4..F (12 of the 15 wrong values of that digit) is always caught.
- **rate**: a force (torque) cannot change faster than ``max_force_rate_n_s``
  (``max_torque_rate_nm_s``) between two samples, taken over at least ``min_dt_s``. The norm of
  the change of the force vector (torque vector) is compared with ``rate * dt``.

A sample that jumps beyond the rate is *held*, not published at once. If the next sample agrees
with the held one (within the rate from it), the step was real (an object dropped, a tool
released): the held sample is released and then the next one, so a genuine step is delayed by
one sample and nothing is lost. If the next sample agrees with the sample before the jump
instead, the held one was corruption: it is dropped and counted. What is *not* caught: a
corrupted lower digit whose change stays within ``rate * dt`` (at the defaults and 50 Hz up to
100 N and 10 N·m, i.e. only force jumps beyond 100 N; at 1 kHz 5 N and 0.5 N·m), and a
corruption that repeats identically in two consecutive frames.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional

from ft_sensor_node import dynpick_protocol as proto
from ft_sensor_node.dynpick_driver import Sample
from ft_sensor_node.errors import ConfigError

DEFAULT_MAX_FORCE_RATE_N_S = 5000.0
"""Default force rate limit [N/s]. The cell's loads ramp at well under 1000 N/s (screw pushes
~18 N, directional loads up to ~90 N over seconds); a product that breaks away lets go of up to
~90 N within one 20 ms sample at 50 Hz (4500 N/s), which must not trip at the cell's rate."""
DEFAULT_MAX_TORQUE_RATE_NM_S = 500.0
"""Default torque rate limit [N·m/s]: a break-away steps the moment by up to the sensor's
±5 N·m range within one 20 ms sample (250 N·m/s), with a factor of two to spare."""
MIN_DT_S = 0.001
"""Shortest interval the rate is taken over [s]: the DynPick's fastest output period (1 kHz)."""


def validate_rate(name: str, value) -> float:
    """A finite rate limit > 0, or a ConfigError naming ``name`` and the value."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name}: expected a number, got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{name}: must be finite and > 0, got {value!r}")
    return float(value)


@dataclass
class PlausibilityStats:
    """Counters since construction."""

    out_of_range: int = 0     # samples dropped: a count outside 0..COUNT_MAX
    jumps: int = 0            # samples dropped: a jump beyond the rate limit, not confirmed
    steps_confirmed: int = 0  # jumps the next sample confirmed (held one sample, then published)


class PlausibilityFilter:
    """Drops samples that cannot be measurements (range) or real motion (rate; see module doc).

    Args:
        max_force_rate_n_s: largest plausible rate of change of the force vector [N/s].
        max_torque_rate_nm_s: the same for the torque vector [N·m/s].
        min_dt_s: the rate is taken over at least this interval [s].

    Not thread-safe: the reader thread owns it.
    """

    def __init__(self, max_force_rate_n_s: float = DEFAULT_MAX_FORCE_RATE_N_S,
                 max_torque_rate_nm_s: float = DEFAULT_MAX_TORQUE_RATE_NM_S,
                 min_dt_s: float = MIN_DT_S):
        self.max_force_rate_n_s = validate_rate("max_force_rate_n_s", max_force_rate_n_s)
        self.max_torque_rate_nm_s = validate_rate("max_torque_rate_nm_s", max_torque_rate_nm_s)
        self.min_dt_s = float(min_dt_s)
        self.stats = PlausibilityStats()
        self._reference: Optional[Sample] = None   # the last sample let through
        self._held: Optional[Sample] = None         # a jump waiting for confirmation

    def reset(self) -> None:
        """Forget the reference (after a reconnect or a hardware offset reset, a step is expected)."""
        self._reference = None
        self._held = None

    def _agrees(self, a: Sample, b: Sample) -> bool:
        dt = max(self.min_dt_s, abs(b.stamp_ns - a.stamp_ns) / 1e9)
        df = math.dist(a.wrench[:3], b.wrench[:3])
        dm = math.dist(a.wrench[3:], b.wrench[3:])
        return df <= self.max_force_rate_n_s * dt and dm <= self.max_torque_rate_nm_s * dt

    def push(self, sample: Sample) -> List[Sample]:
        """The samples to publish now, oldest first: none, this one, or a held one and this one."""
        if not proto.counts_in_range(sample.counts):
            self.stats.out_of_range += 1
            return []
        ref, held = self._reference, self._held
        if ref is None or self._agrees(ref, sample):
            if held is not None:          # the held jump was not confirmed: corruption
                self.stats.jumps += 1
                self._held = None
            self._reference = sample
            return [sample]
        if held is not None:
            if self._agrees(held, sample):     # the step is real: release both
                self.stats.steps_confirmed += 1
                self._held = None
                self._reference = sample
                return [held, sample]
            self.stats.jumps += 1              # the held one led nowhere: drop it, hold this one
        self._held = sample
        return []
