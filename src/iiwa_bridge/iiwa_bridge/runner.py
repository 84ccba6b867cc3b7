"""BridgeCore: the bridge's control loop without ROS (the node only wires topics to it).

Once per control period the caller invokes :meth:`BridgeCore.step`. One cycle:

1. read the arm state; TCP pose by forward kinematics;
2. the fixture wrench minus the operation's baseline; the :class:`CommandGuard` checks it, the
   fixture-fault interlock, the fixture supervisor's liveness (its state stream), the F/T
   timeout (on the samples' own times), the arm's external-wrench estimate, the workspace box
   and the client's presence (lease, feedback subscription); plus arming, stale arm state and
   cancel requests;
3. on a stop: ``backend.hold()`` in this same cycle, the tool is told to stop, the operation ends
   with the stop as failure reason;
4. otherwise the running primitive gets the cycle's :class:`Observation` and returns the next
   setpoint, which is commanded;
5. ``backend.tick(dt)`` (the simulated arm integrates).

A cycle that comes ``control.stall_s`` late means the loop itself was not running (the host was
busy): the F/T samples and arm states that queued up meanwhile are not taken yet, so for
``control.stall_settle_s`` the timeouts (F/T, fixture state, client lease, joint state) are not
judged and the operation is not advanced: nothing is commanded, the arm rests at its last
setpoint. Every other stop (limits, fault, workspace, disarm, cancel, a vanished client) still
acts at once (:class:`cell_common.timing.StallGuard`).

An input that is late but not yet timed out holds the motion: while the newest F/T sample or
fixture state is older than ``limits.input_hold_s`` the operation is not advanced (the arm rests
at its last setpoint, one control period ahead), and it goes on from there when fresh ones come.
Only an input that stays silent for its timeout (``ft_timeout_s``, ``fixture_state_timeout_s``)
fails the operation. Pushing on while the fixture load is unobserved is what the timeouts guard
against; resting does not add load, so a sensor stream that pauses for a few tenths of a second
on a busy host (the simulated cell: the twin that hosts the DynPick emulator shares two cores
with seven processes) costs a pause, not the trial.

A goal is validated before anything moves (:mod:`iiwa_bridge.goal_validation`): a bad field
raises :class:`~iiwa_bridge.errors.InvalidGoalError` from :meth:`BridgeCore.start`, naming the
field and the value. An unexpected exception inside a cycle (a primitive, the guard, a backend
raising an untyped error) ends the running operation with ``internal_error: <where>: <type>:
<message>`` and holds the arm in that cycle; :meth:`BridgeCore.step` itself never raises, so the
node's control loop lives on and the next goal runs. A NaN target once raised a ``ValueError``
in the Cartesian planner here: it escaped the cycle with the operation still set as running,
which ended the node's spin and left its action server waiting forever.

Every wait is bounded and named: a tool request by the primitive's ``tool_timeout_s`` (the
timeout error names the tool and the action); :meth:`BridgeCore.long_wait` says what the
operation has waited for when a wait passes each ``LONG_WAIT_S`` (the node logs it).

Inputs from other threads (``on_wrench``, ``on_fault``, ``on_fixture_state``, ``on_lease``,
``client_gone``, ``start``, ``cancel``, ``abort``) are thread-safe. Times are seconds on
``clock`` (monotonic by default).
"""
from __future__ import annotations

import threading
import time
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from cell_common.timing import StallGuard

from .backend.base import ArmBackend
from .command_guard import CommandGuard, GuardState, Stop, StopReason
from .config import BridgeConfig, CellGeometry
from .errors import BackendError, IiwaBridgeError, MotionError
from .goal_validation import GoalValidator
from .kinematics import TOOL_FRAMES, IiwaKinematics
from .motions.primitives import (MotionContext, Observation, Outcome, ToolRequest, ToolState,
                                 component_removal, directional_load, product_hold, product_lift,
                                 product_place, product_release, screw_removal, tightening)

KIND_TOOL = {"screw_removal": "screwdriver", "tightening": "screwdriver",
             "component_removal": "gripper", "directional": "gripper",
             # a layout repair's hand-over (cell_description.vocabulary.ARM_HANDLING_KINDS)
             "product_hold": "gripper", "product_lift": "gripper", "product_place": "gripper",
             "product_release": "gripper"}
#: A wait (a tool request, the node's wait for the control loop) this long is reported, and again
#: after each further period of this length: where a slow or stuck operation spends its time.
LONG_WAIT_S = 10.0


@dataclass
class OperationGoal:
    """One operation (mirrors ``fixture_msgs/action/RunOperation`` goal; SI units, object frame)."""

    kind: str
    name: str = ""
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    direction: tuple[float, float, float] = (0.0, 0.0, 0.0)
    force: float = 0.0
    torque: float = 0.0
    rate: float = 0.0
    max_displacement: float = 0.0


@dataclass
class OperationResult:
    success: bool
    failure_reason: str
    peak_abs: np.ndarray            # per-component max |dF|, |dM| during the operation (6,)
    duration_s: float
    stop: Stop | None = None
    data: dict = field(default_factory=dict)
    phases: list = field(default_factory=list)   # [(phase, seconds spent in it)] in order


class ToolWorker:
    """Runs one tool request at a time in a background thread; the loop polls :meth:`state`."""

    def __init__(self, tool):
        self.tool = tool
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="tool")
        self._future: Future | None = None
        self._request: ToolRequest | None = None
        self.submitted_at = 0.0          # time.monotonic() of the latest submit (tools work in real time)

    @property
    def busy(self) -> bool:
        return self._future is not None and not self._future.done()

    def submit(self, request: ToolRequest) -> None:
        if self.tool is None:
            raise MotionError(f"tool request {request.action!r} but no tool is configured")
        method = getattr(self.tool, request.action, None)
        if method is None:
            raise MotionError(f"tool {getattr(self.tool, 'name', '?')} has no action {request.action!r}")
        self._request = request
        self.submitted_at = time.monotonic()
        self._future = self._pool.submit(method, **request.kwargs)

    @property
    def request(self) -> ToolRequest | None:
        return self._request

    def state(self) -> ToolState | None:
        if self._request is None or self._future is None:
            return None
        if not self._future.done():
            return ToolState(self._request.seq, self._request.action, False)
        exc = self._future.exception()
        return ToolState(self._request.seq, self._request.action, True,
                         None if exc else self._future.result(), exc)

    def abort(self) -> None:
        """Ask the tool to stop (from a helper thread: never blocks the control loop)."""
        if self.tool is not None and self.busy:
            threading.Thread(target=self._safe_stop, daemon=True).start()

    def _safe_stop(self) -> None:
        try:
            self.tool.stop()
        except Exception:  # noqa: BLE001 - best effort on an abort path
            pass

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


class BridgeCore:
    """Control loop core. Args:
        kin: kinematics (used only from the control thread).
        geometry: cell geometry (object, place, world_T_base).
        config: bridge configuration.
        backend: the arm.
        tool_name: "screwdriver", "gripper" (the tool the arm carries: its TCP frame, its
            operations) or "both" (a tool changer: each operation uses the tool it needs).
        tool: the tool adapter (``tools.adapters``) or None; for "both" a dict
            ``{"screwdriver": adapter, "gripper": adapter}``.
        require_ft: refuse/stop motion without F/T data (False only for simulation without a
            sensor publisher).
        joint_state_timeout_s: a real arm's state older than this stops motion.
        require_fixture_state: refuse an operation without a fresh fixture state and stop it
            when the states stop (``limits.fixture_state_timeout_s``); False only without a
            fixture supervisor (tests, a bare simulation).
        client_lease_timeout_s: an operation started while a client lease was fresh stops with
            ``client_lost`` once no lease renewal came for this long (0: leases are ignored).
    """

    def __init__(self, kin: IiwaKinematics, geometry: CellGeometry, config: BridgeConfig,
                 backend: ArmBackend, tool_name: str, tool=None, require_ft: bool = True,
                 clock=time.monotonic, joint_state_timeout_s: float = 0.2,
                 require_fixture_state: bool = True, client_lease_timeout_s: float = 0.5):
        if client_lease_timeout_s < 0:
            raise IiwaBridgeError(f"client_lease_timeout_s must be >= 0 (0: off), got {client_lease_timeout_s}")
        if tool_name not in (*TOOL_FRAMES, "both"):
            raise IiwaBridgeError(f"tool {tool_name!r} unknown; expected one of "
                                  f"{sorted(TOOL_FRAMES) + ['both']}")
        self.kin = kin
        self.geometry = geometry
        self.config = config
        self.backend = backend
        self.tool_name = tool_name
        names = list(TOOL_FRAMES) if tool_name == "both" else [tool_name]
        adapters = tool if isinstance(tool, dict) else {tool_name: tool}
        self._workers = {n: ToolWorker(adapters.get(n)) for n in names}
        self.active_tool = names[0]
        self.frame = TOOL_FRAMES[self.active_tool]
        self.tools = self._workers[self.active_tool]
        self.require_ft = require_ft
        self.require_fixture_state = require_fixture_state
        self.client_lease_timeout_s = float(client_lease_timeout_s)
        self.guard = self._make_guard(config)
        self.validator = GoalValidator(config, geometry)
        self.stall_guard = StallGuard(config.control.stall_s, config.control.stall_settle_s)
        self.input_holds = 0               # motion holds for a late input (diagnostics)
        self.just_held: str | None = None  # the latest cycle began such a hold: why (log it)
        self._holding = False
        self.clock = clock
        self.joint_state_timeout_s = joint_state_timeout_s
        self.world_T_base = geometry.world_T_base
        self.base_T_object = geometry.base_T("object")
        self.base_T_place = geometry.base_T("place") if "place" in geometry.names else self.base_T_object
        self._lock = threading.Lock()
        self._wrenches: deque[tuple[float, np.ndarray]] = deque(maxlen=4000)
        self._fault = (False, "")
        self._fixture_state_time: float | None = None
        self._leases: dict[str, float] = {}       # client name -> time of its latest renewal
        self._lease_holders: tuple[str, ...] = ()  # clients whose lease the running operation holds
        self._client_gone = ""
        self._gen = None
        self._started = False
        self._cancel = False
        self._baseline = np.zeros(6)
        self._q_cmd: np.ndarray | None = None
        self._t_start = 0.0
        self._peak = np.zeros(6)
        self.phase = "idle"
        self._phase_marks: list = []    # (phase, time it began) of the running operation
        self.goal: OperationGoal | None = None
        self.result: OperationResult | None = None
        self.last_stop: Stop | None = None
        self.tcp_pose_base: pin.SE3 | None = None
        self.wrench_delta: np.ndarray | None = None
        self.cycles = 0
        self.last_error = ""            # the latest unexpected exception of a cycle (idle or not)
        self._wait_reported = 0         # LONG_WAIT_S periods of the current tool wait reported

    def _make_guard(self, config: BridgeConfig) -> CommandGuard:
        return CommandGuard(config.limits, require_ft=self.require_ft,
                            require_fixture_state=self.require_fixture_state,
                            client_lease_timeout_s=self.client_lease_timeout_s)

    def update_config(self, config: BridgeConfig) -> None:
        """New settings (between operations): the guard is rebuilt with the same requirements."""
        with self._lock:
            self.config = config
            self.guard = self._make_guard(config)
            self.validator = GoalValidator(config, self.geometry)

    # ------------------------------------------------------------------ inputs (any thread)
    def on_wrench(self, wrench, t: float | None = None, age_s: float = 0.0) -> None:
        """One F/T sample that arrived at ``t`` (default: now) and was ``age_s`` old then (what
        its stamp says; negative ages, a stamp from the future, count as 0). The sample's time,
        ``t - age_s``, is what the F/T timeout and the baseline's freshness judge."""
        w = np.asarray(wrench, dtype=float).reshape(6)
        arrival = self.clock() if t is None else t
        with self._lock:
            self._wrenches.append((arrival - max(0.0, float(age_s)), w))

    def on_fixture_state(self, t: float | None = None) -> None:
        """A fixture state arrived (at ``t``, default now): the fixture supervisor is alive."""
        with self._lock:
            self._fixture_state_time = self.clock() if t is None else t

    def on_lease(self, client: str, t: float | None = None) -> None:
        """Client ``client`` renewed its lease (at ``t``, default now)."""
        if self.client_lease_timeout_s <= 0:
            return
        with self._lock:
            self._leases[str(client)] = self.clock() if t is None else t

    def client_gone(self, reason: str) -> None:
        """The running operation's client is known to be gone (e.g. its feedback subscription
        vanished): the next cycle stops with ``client_lost``. Ignored while idle."""
        with self._lock:
            if self._gen is not None and not self._client_gone:
                self._client_gone = reason or "client gone"

    def on_fault(self, active: bool, description: str = "") -> None:
        with self._lock:
            self._fault = (bool(active), description)

    @property
    def tool_workers(self) -> dict[str, ToolWorker]:
        return dict(self._workers)

    @property
    def running(self) -> bool:
        with self._lock:
            return self._gen is not None

    @property
    def lease_holders(self) -> tuple[str, ...]:
        """Clients whose lease the running operation holds (empty: not leased)."""
        with self._lock:
            return self._lease_holders

    def cancel(self) -> None:
        with self._lock:
            if self._gen is not None:
                self._cancel = True

    # ------------------------------------------------------------------ operations
    def _baseline_now(self, now: float) -> np.ndarray | None:
        """Median of the last ``baseline.samples`` F/T samples; None when fewer than
        ``min_samples`` exist or the newest is older than the F/T timeout."""
        cfg = self.config.baseline
        if len(self._wrenches) < cfg.min_samples:
            return None
        if now - self._wrenches[-1][0] > self.config.limits.ft_timeout_s:
            return None
        recent = [w for _, w in list(self._wrenches)[-cfg.samples:]]
        return np.median(np.array(recent), axis=0)

    def start(self, goal: OperationGoal) -> None:
        """Begin ``goal``; raises :class:`MotionError` (goal rejected) without moving anything
        or calling a tool: :class:`~iiwa_bridge.errors.InvalidGoalError` for a bad field (checked
        first, see :mod:`iiwa_bridge.goal_validation`), then the preconditions (tool, arming,
        joint state, fixture fault and state, F/T baseline)."""
        with self._lock:
            validator = self.validator
        validator.validate(goal)
        kind = goal.kind
        if KIND_TOOL[kind] not in self._workers:
            raise MotionError(f"{kind} needs the {KIND_TOOL[kind]}, but the arm carries the {self.tool_name}")
        if not self.backend.armed:
            raise MotionError("arm is disarmed: call the arm service (SetBool true) first")
        state = self.backend.state()
        if state is None:
            raise MotionError("no joint state from the arm yet")
        now = self.clock()
        with self._lock:
            if self._gen is not None:
                raise MotionError("another operation is running")
            if self._fault[0]:
                raise MotionError(f"fixture fault active: {self._fault[1]}")
            if self.require_fixture_state:
                limit = self.config.limits.fixture_state_timeout_s
                if self._fixture_state_time is None:
                    raise MotionError("no fixture state received (is the fixture supervisor "
                                      "balloon_hand_io running?)")
                if now - self._fixture_state_time > limit:
                    raise MotionError(f"fixture state stale: last {now - self._fixture_state_time:.2f} s "
                                      f"ago (limit {limit} s)")
            baseline = self._baseline_now(now)
            if baseline is None:
                if self.require_ft:
                    last = (f"last {now - self._wrenches[-1][0]:.2f} s ago" if self._wrenches
                            else "none received")
                    raise MotionError(
                        f"not enough fresh F/T samples for the baseline (need {self.config.baseline.min_samples}, "
                        f"the newest within {self.config.limits.ft_timeout_s} s; {len(self._wrenches)} "
                        f"received, {last})")
                baseline = np.zeros(6)
            self.active_tool = KIND_TOOL[kind]
            self.frame = TOOL_FRAMES[self.active_tool]
            self.tools = self._workers[self.active_tool]
            ctx = MotionContext.from_config(self.kin, self.frame, self.base_T_object,
                                            self.base_T_place, self.config)
            q0 = state.q.copy()
            target = np.asarray(goal.target, dtype=float)
            if kind == "screw_removal":
                gen = screw_removal(ctx, q0, target, goal.force)
            elif kind == "tightening":
                gen = tightening(ctx, q0, target, goal.torque, goal.force)
            elif kind == "component_removal":
                gen = component_removal(ctx, q0, target, goal.direction, goal.force)
            elif kind == "product_hold":
                gen = product_hold(ctx, q0, target)
            elif kind == "product_lift":
                gen = product_lift(ctx, q0, goal.direction, goal.max_displacement)
            elif kind == "product_place":
                gen = product_place(ctx, q0, goal.max_displacement)
            elif kind == "product_release":
                gen = product_release(ctx, q0)
            else:
                gen = directional_load(ctx, q0, target, goal.name, goal.rate, goal.max_displacement)
            self._gen = gen
            self._holding = False         # a hold belongs to the operation it began in
            self._started = False
            self._cancel = False
            # the clients whose lease is fresh now hold this operation; a client that starts
            # leasing later (a restarted sequencer) does not keep an orphaned operation alive
            self._lease_holders = tuple(
                name for name, t in self._leases.items()
                if self.client_lease_timeout_s > 0 and now - t <= self.client_lease_timeout_s)
            self._client_gone = ""
            self._baseline = baseline
            self._q_cmd = q0
            self._t_start = now
            self._peak = np.zeros(6)
            self.goal = goal
            self.result = None
            self.last_stop = None
            self.phase = "start"
            self._phase_marks = [("start", now)]
            self._wait_reported = 0

    def _finish(self, success: bool, reason: str, now: float, stop: Stop | None = None,
                data: dict | None = None) -> None:
        if self._gen is not None:
            try:
                self._gen.close()
            except Exception:  # noqa: BLE001 - a generator cleanup error must not mask the stop
                pass
        self._gen = None
        self._lease_holders = ()
        marks = self._phase_marks + [("", now)]
        phases = [(name, t1 - t0) for (name, t0), (_, t1) in zip(marks, marks[1:])]
        self.result = OperationResult(success, reason, self._peak.copy(), now - self._t_start, stop,
                                      data or {}, phases)
        self.last_stop = stop
        self.phase = "done" if success else "failed"

    # ------------------------------------------------------------------ the control cycle
    def step(self, dt: float | None = None) -> Stop | None:
        """One control cycle (see the module doc). Returns the stop issued in this cycle, if any.
        Never raises: an unexpected exception ends the running operation with an
        ``internal_error`` stop (arm held, tool stopped) and is kept in :attr:`last_error`."""
        try:
            return self._cycle(dt)
        except Exception as exc:  # noqa: BLE001 - one operation fails, never the control loop
            return self._internal_error("control cycle", exc)

    def _internal_error(self, where: str, exc: BaseException) -> Stop | None:
        """Hold the arm, stop the tool and end the running operation (if any) on ``exc``."""
        message = f"{where}: {type(exc).__name__}: {exc}"
        self.last_error = message
        return self.abort(message)

    def abort(self, message: str) -> Stop | None:
        """End the running operation now with ``internal_error: message``: the arm holds, the
        tool is told to stop. For the unexpected (a bug, a control loop that stopped running);
        returns the stop, or None while idle. Thread-safe; it waits for the cycle's lock at most
        1 s, and holds the arm even without it."""
        stop = Stop(StopReason.INTERNAL_ERROR, message)
        try:
            self.backend.hold()
        except Exception:  # noqa: BLE001 - the backend itself may be what failed
            pass
        locked = self._lock.acquire(timeout=1.0)
        try:
            if self._gen is None:
                return None
            self.tools.abort()
            self._finish(False, str(stop), self.clock(), stop)
            return stop
        finally:
            if locked:
                self._lock.release()

    def long_wait(self) -> str | None:
        """What the running operation is waiting for, once each time the wait passes another
        :data:`LONG_WAIT_S` (``removal: waiting 12 s for the screwdriver's loosen to finish``);
        None otherwise. Called by the node's execute loop, which logs it."""
        with self._lock:
            if self._gen is None or self.goal is None:
                return None
            worker, goal = self.tools, self.goal
            request = worker.request
            if request is None or not worker.busy:
                self._wait_reported = 0
                return None
            waited = time.monotonic() - worker.submitted_at
            periods = int(waited // LONG_WAIT_S)
            if periods <= self._wait_reported:
                return None
            self._wait_reported = periods
            label = goal.name or goal.kind
            shown = f"{waited:.0f}" if waited >= 10 else f"{waited:.1f}"
            return (f"{label}: waiting {shown} s for the {self.active_tool}'s {request.action} "
                    f"to finish (phase {self.phase}; bound {self._tool_timeout_s():g} s)")

    def _tool_timeout_s(self) -> float:
        return (self.config.screw.tool_timeout_s if self.active_tool == "screwdriver"
                else self.config.component.tool_timeout_s)

    def _cycle(self, dt: float | None) -> Stop | None:
        dt = self.config.control.period_s if dt is None else dt
        now = self.clock()
        self.cycles += 1
        self.just_held = None             # set again only in the cycle a hold begins
        current = self.stall_guard.may_judge(now)
        state = self.backend.state()
        issued: Stop | None = None
        with self._lock:
            latest = self._wrenches[-1] if self._wrenches else None
            fault = self._fault
            if latest is not None:
                self.wrench_delta = latest[1] - self._baseline
            wrench_time = latest[0] if latest is not None else None
            lease_time = (max(self._leases[n] for n in self._lease_holders)
                          if self._lease_holders else None)
            tcp_world = None
            if state is not None:
                self.tcp_pose_base = self.kin.fk(state.q, self.frame)
                tcp_world = (self.world_T_base * self.tcp_pose_base).translation
            if self._gen is not None:
                if self.wrench_delta is not None:
                    self._peak = np.maximum(self._peak, np.abs(self.wrench_delta))
                stop = self.guard.check(GuardState(
                    now, self.wrench_delta, wrench_time, fault[0], fault[1], tcp_world,
                    state.external_wrench if state is not None else None,
                    self._fixture_state_time, lease_time, self._client_gone),
                    judge_timeouts=current)
                if stop is None and current and (state is None
                                                 or now - state.stamp_s > self.joint_state_timeout_s):
                    age = "none" if state is None else f"{now - state.stamp_s:.3f} s old"
                    stop = Stop(StopReason.ARM_STATE_TIMEOUT, f"arm joint state stale ({age})")
                if stop is None and not self.backend.armed:
                    stop = Stop(StopReason.DISARMED, "arm was disarmed during the operation")
                if stop is None and self._cancel:
                    stop = Stop(StopReason.CANCELED, "operation canceled")
                if stop is not None:
                    self.backend.hold()
                    self.tools.abort()
                    self._finish(False, str(stop), now, stop)
                    issued = stop
                elif current:
                    late = self._late_input(now, wrench_time)
                    if late is not None and not self._holding:
                        self.just_held = late
                        self.input_holds += 1
                    self._holding = late is not None
                    if late is None:
                        self._advance(now, state, wrench_time)
        self.backend.tick(dt)
        return issued

    def _late_input(self, now: float, wrench_time: float | None) -> str | None:
        """Why the motion must rest this cycle (an input older than ``input_hold_s``), or None.
        Missing inputs are the guard's (it stops on them)."""
        hold_s = self.config.limits.input_hold_s
        if self.require_ft and wrench_time is not None and now - wrench_time > hold_s:
            return f"newest F/T sample {now - wrench_time:.3f} s old"
        state_time = self._fixture_state_time
        if self.require_fixture_state and state_time is not None and now - state_time > hold_s:
            return f"last fixture state {now - state_time:.3f} s old"
        return None

    def _advance(self, now: float, state, wrench_time) -> None:
        obs = Observation(now, self._q_cmd.copy(), state.q.copy(),
                          None if self.wrench_delta is None else self.wrench_delta.copy(),
                          wrench_time, self.tools.state())
        try:
            if not self._started:
                self._started = True
                sp = next(self._gen)
            else:
                sp = self._gen.send(obs)
        except StopIteration as done:
            outcome: Outcome = done.value if done.value is not None else Outcome(True)
            self.backend.hold()
            self._finish(outcome.success, outcome.reason, now, None, outcome.data)
            return
        except IiwaBridgeError as exc:
            self.backend.hold()
            self.tools.abort()
            if not self.backend.armed:  # the tool call failed because the arm was disarmed meanwhile
                self._finish_disarmed(now)
                return
            self._finish(False, f"{self.phase}: {exc}", now)
            return
        except Exception as exc:  # noqa: BLE001 - a bug in a primitive fails this operation only
            self.backend.hold()
            self.tools.abort()
            stop = Stop(StopReason.INTERNAL_ERROR, f"{self.phase}: {type(exc).__name__}: {exc}")
            self.last_error = stop.message
            self._finish(False, str(stop), now, stop)
            return
        if sp.rebaseline:
            baseline = self._baseline_now(now)
            if baseline is not None:
                self._baseline = baseline
                self._peak = np.zeros(6)
        if sp.tool is not None:
            try:
                self.tools.submit(sp.tool)
            except MotionError as exc:
                self.backend.hold()
                self._finish(False, str(exc), now)
                return
        try:
            self.backend.command(sp.q, sp.dq)
        except BackendError as exc:
            self.backend.hold()
            if not self.backend.armed:  # disarmed between the guard's check and this command
                self.tools.abort()
                self._finish_disarmed(now)
                return
            self._finish(False, f"backend refused the command: {exc}", now)
            return
        self._q_cmd = np.asarray(sp.q, dtype=float)
        if sp.phase != self.phase:
            self._phase_marks.append((sp.phase, now))
        self.phase = sp.phase

    def _finish_disarmed(self, now: float) -> None:
        stop = Stop(StopReason.DISARMED, "arm was disarmed during the operation")
        self._finish(False, str(stop), now, stop)

    def close(self) -> None:
        for worker in self._workers.values():
            worker.close()
