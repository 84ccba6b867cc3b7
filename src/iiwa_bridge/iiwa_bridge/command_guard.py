"""The bridge's safety guard: decides, once per control cycle, whether motion must stop now.

``CommandGuard.check(state)`` returns a :class:`Stop` (first violated rule, in this order) or
``None``:

1. ``fixture_fault``: the balloon-hand watchdog's latched ``/fixture/fault`` is active.
2. ``fixture_state_timeout``: no ``/fixture/state`` for ``fixture_state_timeout_s``. The latched
   fault only reports what a *running* fixture supervisor saw; a supervisor that died
   (``kill -9``) publishes nothing, so its silence itself must stop the load.
3. ``ft_timeout``: the newest F/T *sample* is older than ``ft_timeout_s`` (the fixture load is
   unobserved). Judged on the sample's time (arrival minus the age its stamp shows), not on
   its arrival: a lagging sensor node that delivers old samples promptly is as blind as a
   silent one.
4. ``force_limit`` / ``torque_limit``: ``|F|`` / ``|M|`` of the fixture wrench minus the baseline
   taken when the operation started exceeds ``max_force_n`` / ``max_torque_nm``.
5. ``external_force_limit`` / ``external_torque_limit``: the arm's own external-wrench estimate
   (real backend only, when the driver publishes one) exceeds its limits.
6. ``workspace``: the TCP position (world frame) is outside the box
   ``[workspace_min_m, workspace_max_m]``.
7. ``client_lost``: the client that sent the goal is gone: its lease (``iiwa/operation_lease``)
   was not renewed for ``client_lease_timeout_s``, or the action's feedback topic lost its last
   subscriber. Last, because every rule above names a more specific cause.

The timeouts (2, 3 and the lease of 7) are left out while the caller's own loop was not running
(``judge_timeouts=False``): its inputs are still catching up. The guard holds no ROS types and
no clock of its own: the caller passes times in seconds.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from .config import LimitsConfig


class StopReason(str, Enum):
    FIXTURE_FAULT = "fixture_fault"
    FIXTURE_STATE_TIMEOUT = "fixture_state_timeout"
    FT_TIMEOUT = "ft_timeout"
    FORCE_LIMIT = "force_limit"
    TORQUE_LIMIT = "torque_limit"
    EXTERNAL_FORCE_LIMIT = "external_force_limit"
    EXTERNAL_TORQUE_LIMIT = "external_torque_limit"
    WORKSPACE = "workspace"
    DISARMED = "disarmed"
    ARM_STATE_TIMEOUT = "arm_state_timeout"
    CANCELED = "canceled"
    CLIENT_LOST = "client_lost"
    INTERNAL_ERROR = "internal_error"    # an unexpected exception in the operation (runner.py)


@dataclass(frozen=True)
class Stop:
    reason: StopReason
    message: str

    def __str__(self) -> str:
        return f"{self.reason.value}: {self.message}"


@dataclass
class GuardState:
    """What the guard looks at, all in SI units.

    ``wrench``: fixture wrench minus baseline ``[Fx, Fy, Fz, Mx, My, Mz]`` (sensor frame) or None
    before any sample; ``wrench_time_s``: when the latest sample was taken (its arrival minus
    the age its stamp shows; same clock as ``now_s``); ``tcp_position_world``: (3,) m;
    ``external_wrench``: the arm's estimate or None; ``fixture_state_time_s``: arrival of the
    latest fixture state (None: none yet); ``lease_time_s``: latest renewal of the running
    operation's client lease (None: the operation is not leased); ``client_gone``: why the
    client is known to be gone without a timeout (its feedback subscription vanished), or "".
    """

    now_s: float
    wrench: np.ndarray | None = None
    wrench_time_s: float | None = None
    fault_active: bool = False
    fault_description: str = ""
    tcp_position_world: np.ndarray | None = None
    external_wrench: np.ndarray | None = None
    fixture_state_time_s: float | None = None
    lease_time_s: float | None = None
    client_gone: str = ""


class CommandGuard:
    """Limits from :class:`~iiwa_bridge.config.LimitsConfig`; ``require_ft`` False skips the F/T
    timeout (simulation without any F/T publisher only); ``require_fixture_state`` False skips
    the fixture-state timeout (a test or simulation without a fixture supervisor);
    ``client_lease_timeout_s`` is how long a leased operation's client may stay silent (0: off)."""

    def __init__(self, limits: LimitsConfig, require_ft: bool = True,
                 require_fixture_state: bool = True, client_lease_timeout_s: float = 0.5):
        self.limits = limits
        self.require_ft = require_ft
        self.require_fixture_state = require_fixture_state
        self.client_lease_timeout_s = client_lease_timeout_s
        self._box_min = np.asarray(limits.workspace_min_m, dtype=float)
        self._box_max = np.asarray(limits.workspace_max_m, dtype=float)

    def check(self, state: GuardState, judge_timeouts: bool = True) -> Stop | None:
        """The first stop that applies, or None. ``judge_timeouts=False`` leaves the timeouts
        (fixture state, F/T, client lease) out: the caller's loop was not running and its inputs
        are still catching up."""
        lim = self.limits
        if state.fault_active:
            return Stop(StopReason.FIXTURE_FAULT, state.fault_description or "fixture fault active")
        if self.require_fixture_state and judge_timeouts:
            if state.fixture_state_time_s is None:
                return Stop(StopReason.FIXTURE_STATE_TIMEOUT, "no fixture state received")
            age = state.now_s - state.fixture_state_time_s
            if age > lim.fixture_state_timeout_s:
                return Stop(StopReason.FIXTURE_STATE_TIMEOUT,
                            f"last fixture state {age:.3f} s ago (limit {lim.fixture_state_timeout_s} s)")
        if self.require_ft and judge_timeouts:
            if state.wrench_time_s is None:
                return Stop(StopReason.FT_TIMEOUT, "no F/T sample received")
            age = state.now_s - state.wrench_time_s
            if age > lim.ft_timeout_s:
                return Stop(StopReason.FT_TIMEOUT,
                            f"newest F/T sample taken {age:.3f} s ago (limit {lim.ft_timeout_s} s)")
        if state.wrench is not None:
            w = np.asarray(state.wrench, dtype=float)
            f, m = float(np.linalg.norm(w[:3])), float(np.linalg.norm(w[3:]))
            if f > lim.max_force_n:
                return Stop(StopReason.FORCE_LIMIT, f"|F| {f:.2f} N > {lim.max_force_n} N")
            if m > lim.max_torque_nm:
                return Stop(StopReason.TORQUE_LIMIT, f"|M| {m:.3f} N·m > {lim.max_torque_nm} N·m")
        if state.external_wrench is not None:
            w = np.asarray(state.external_wrench, dtype=float)
            f, m = float(np.linalg.norm(w[:3])), float(np.linalg.norm(w[3:]))
            if f > lim.max_external_force_n:
                return Stop(StopReason.EXTERNAL_FORCE_LIMIT,
                            f"arm external |F| {f:.2f} N > {lim.max_external_force_n} N")
            if m > lim.max_external_torque_nm:
                return Stop(StopReason.EXTERNAL_TORQUE_LIMIT,
                            f"arm external |M| {m:.3f} N·m > {lim.max_external_torque_nm} N·m")
        if state.tcp_position_world is not None:
            p = np.asarray(state.tcp_position_world, dtype=float)
            if np.any(p < self._box_min) or np.any(p > self._box_max):
                return Stop(StopReason.WORKSPACE,
                            f"TCP {np.round(p, 4).tolist()} m outside box "
                            f"{self._box_min.tolist()}..{self._box_max.tolist()} m")
        if state.client_gone:
            return Stop(StopReason.CLIENT_LOST, state.client_gone)
        if state.lease_time_s is not None and self.client_lease_timeout_s > 0 and judge_timeouts:
            age = state.now_s - state.lease_time_s
            if age > self.client_lease_timeout_s:
                return Stop(StopReason.CLIENT_LOST,
                            f"client lease not renewed for {age:.3f} s "
                            f"(limit {self.client_lease_timeout_s} s)")
        return None
