"""Node `cell_sequencer`: runs a stage when a StageRequest arrives on /cell/stage.

For each trial of the stage (cell_bringup.protocol) it asks for a repositioning of the object
(`cell/reposition`, fixture_msgs/srv/Reposition: the twin in the simulated cell, an operator on the
real one), sends the operation to the arm (`iiwa/run_operation`, fixture_msgs/action/RunOperation),
and publishes a TrialMarker (with the stage) on `cell/trial` where the operation's load phase
starts and ends.
Progress goes to `cell/stage_status` (latched).

At the start of every stage (`identify`) it sets the product up at that stage (`identify_setup`:
cell/reposition with no placement noise, then a grip), waits `stationary_s`, weighs it from a
window of `ft_sensor/wrench` against the empty-fixture baseline (cell_bringup.weighing,
cell_analysis.identification), publishes the estimate on `cell/payload_estimate` (latched, every
stage kept) and logs it against the file; an implausible mass fails the stage with the fault
`implausible_mass`. The baseline is taken on `cell/record_baseline` (std_srvs/Trigger: the layout
applied, the product not yet on) and published latched on `cell/ft_baseline`.

From its start it publishes its name on `iiwa/operation_lease` (std_msgs/String, `lease_rate_hz`):
the bridge stops an operation whose lease lapses (`client_lost`), so a sequencer that dies
mid-operation does not leave the arm loading the product on its own.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import List

from builtin_interfaces.msg import Time
from cell_analysis.identification import (IdentificationConfig, IdentificationError, SensorRange, repair_input,
                                          sensor_T_object, up_in_sensor)
from cell_common.futures import PROGRESS_S, wait_for_future
from cell_common.action_client import ActionClient
from cell_common.params import ParameterError, declare_parameters, param, parameter_errors
from cell_description import topics
from cell_description.geometry import load_cell_geometry
from cell_description.products import load_product
from cell_description.qos import LATCHED, PER_STAGE, reliable
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from cell_description.vocabulary import TRIAL_DIRECTIONAL
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from std_msgs.msg import Bool, String

from fixture_msgs.action import Grip, RunOperation
from std_srvs.srv import Trigger
from fixture_msgs.msg import PayloadEstimate, StageRequest, StageStatus, TrialMarker
from fixture_msgs.srv import Reposition

from .protocol import ProtocolConfig, stage_trials
from .stage_request import same_stamp
from .stage_runner import DEFAULT_ACTIVE_PHASES, OperationOutcome, StageRunner, directional_outcome
from .weighing import Weigher
from ft_sensor_node.dynpick_protocol import measuring_range
from ft_sensor_node.sim.dynpick_emulator import DEFAULT_SENSITIVITIES as DYNPICK_SENSITIVITIES

RELIABLE = reliable(100)


@dataclass(frozen=True)
class _Weighing:
    """Names the weighing's set-up in the re-grip's messages, as a trial would."""

    stage: int

    @property
    def name(self) -> str:
        return f"weighing stage {self.stage}"

    trial = 0


_PROTOCOL = ProtocolConfig()


@dataclass(frozen=True)
class SequencerParams:
    """The sequencer's parameters (fixed at start-up); the defaults are the paper's protocol."""

    product: str = param("screwdriver", "the product: a built-in name or a product folder", non_empty=True)
    quick: bool = param(False, "the short protocol of CI and make demo QUICK=1 (overrides the "
                        "trial counts)")
    component_trials: int = param(_PROTOCOL.component_trials, "trials per component operation", ge=0)
    directional_trials: int = param(_PROTOCOL.directional_trials, "trials per directional test", ge=0)
    directional_stage: int = param(_PROTOCOL.directional_stage, "the stage whose object the "
                                   "directional tests load", ge=0)
    screw_locations: int = param(-1, "screws tried per stage; -1: every screw of the stage", ge=-1)
    reposition_noise_m: float = param(_PROTOCOL.reposition_noise_m, "planar placement error, "
                                      "standard deviation", unit="m", ge=0.0)
    reposition_noise_rad: float = param(_PROTOCOL.reposition_noise_rad, "yaw placement error, "
                                        "standard deviation", unit="rad", ge=0.0)
    reposition_timeout_s: float = param(30.0, "longest wait for cell/reposition", unit="s", gt=0.0)
    operation_timeout_s: float = param(120.0, "longest wait for an iiwa/run_operation result",
                                       unit="s", gt=0.0)
    stationary_s: float = param(0.5, "the object is at rest this long after a trial", unit="s", ge=0.0)
    directional_rate: float = param(0.0, "directional load rate; 0: the arm's default",
                                    unit="m/s or rad/s", ge=0.0)
    active_phases: List[str] = param(list(DEFAULT_ACTIVE_PHASES), "operation phases marked active "
                                     "on cell/trial", non_empty=True)
    seed: int = param(0, "placement-noise seed", ge=0)
    # after each repositioning: grip again (the previous trial may have broken the seals) and
    # clear the fixture faults whose cause is gone (a loss of support latches vacuum_lost), as
    # the operator does on the real cell; a trial without repositioning clears them too
    regrip_after_reposition: bool = param(True, "grip again and clear stale fixture faults after "
                                          "each repositioning")
    lease_rate_hz: float = param(10.0, "iiwa/operation_lease publishing rate", unit="Hz", ge=1.0, le=100.0)
    # the bridge publishes iiwa/operation_active at 10 Hz: silence this long = bridge lost
    bridge_timeout_s: float = param(2.0, "iiwa/operation_active silent this long: the bridge is "
                                    "lost", unit="s", ge=0.2, le=60.0)
    # the closed loop (#17): at each stage's start, after identification, the planner re-checks
    # the layout with the measured mass properties (planner/repair)
    closed_loop: bool = param(False, "re-check the layout at each stage's start with the measured "
                              "mass properties (planner/repair); false: open loop")
    auto_repair: bool = param(False, "closed loop: apply a needed repair (the Hand-E holds the product "
                              "while the fixture reconfigures) and go on; false: stop the stage and "
                              "report the change it would make")
    repair_lift_m: float = param(0.02, "how far the arm lifts the product off the pads during a "
                                 "repair", unit="m", gt=0.0, le=0.05)
    # identification: weigh the product at the start of every stage (cell_analysis.identification)
    identify: bool = param(True, "weigh the product with the F/T sensor at the start of every stage")
    identify_setup: bool = param(True, "before weighing, set the product up at the stage "
                                 "(cell/reposition, no placement noise) and grip")
    identify_window_s: float = param(1.0, "length of the wrench window a weighing averages", unit="s",
                                     gt=0.0, le=30.0)
    identify_attempts: int = param(3, "windows tried before a weighing is refused", ge=1, le=20)
    identify_mass_factor: float = param(10.0, "an identified mass <= 0, or more than this factor off "
                                        "the file's either way, fails the stage (implausible_mass)", gt=1.0)
    cell_geometry_file: str = param("", "cell geometry YAML; empty: cell_description's config/cell_geometry.yaml")
    # the F/T sensor's measuring range: what the ft_sensor node reports in its diagnostics
    # (range_min, range_max: its sensitivities, tare applied); these until the first report
    ft_sensitivities: List[float] = param(list(DYNPICK_SENSITIVITIES), "the DynPick's sensitivities "
                                          "(LSB/N x3, LSB/N*m x3) the measuring range is taken from until the "
                                          "ft_sensor node's diagnostics report its range", gt=0.0, length=6)


class CellSequencerNode(Node):
    def __init__(self):
        super().__init__("cell_sequencer")
        p = declare_parameters(self, SequencerParams)
        with parameter_errors("product", p.product, (Exception,)):    # missing, or broken
            self.product = load_product(p.product)
        if not p.directional_stage < self.product.n_stages:
            raise ParameterError("directional_stage", p.directional_stage, f"must be a stage of "
                                 f"{self.product.name!r} in [0, {self.product.n_stages - 1}]")
        if p.quick:
            self.protocol = ProtocolConfig.quick()
        else:
            self.protocol = ProtocolConfig(
                component_trials=p.component_trials,
                directional_trials=p.directional_trials,
                directional_stage=p.directional_stage,
                screw_locations=None if p.screw_locations < 0 else p.screw_locations,
                reposition_noise_m=p.reposition_noise_m,
                reposition_noise_rad=p.reposition_noise_rad)
        self.reposition_timeout_s = p.reposition_timeout_s
        self.operation_timeout_s = p.operation_timeout_s
        self.directional_rate = p.directional_rate
        self.seed = p.seed
        self.regrip = p.regrip_after_reposition

        group = ReentrantCallbackGroup()
        self.trial_pub = self.create_publisher(TrialMarker, topics.CELL_TRIAL, RELIABLE)
        self.status_pub = self.create_publisher(StageStatus, topics.CELL_STAGE_STATUS, LATCHED)
        self.arm = ActionClient(self, RunOperation, topics.IIWA_RUN_OPERATION, callback_group=group)
        self.reposition_client = self.create_client(Reposition, topics.CELL_REPOSITION, callback_group=group)
        self.grip = ActionClient(self, Grip, topics.FIXTURE_GRIP, callback_group=group)
        self.reset_faults = self.create_client(Trigger, topics.FIXTURE_RESET_FAULTS, callback_group=group)
        lease_rate = p.lease_rate_hz
        self.lease_pub = self.create_publisher(String, topics.IIWA_OPERATION_LEASE, reliable(1))
        # always, not only while a goal is out: the bridge leases a goal only to a client whose
        # lease it already hears; its own group, so the lease goes out while other callbacks wait
        self.create_timer(1.0 / lease_rate, self._renew_lease, callback_group=MutuallyExclusiveCallbackGroup())
        self.create_subscription(StageRequest, topics.CELL_STAGE, self.on_stage, RELIABLE, callback_group=group)
        self.bridge_timeout_s = p.bridge_timeout_s
        self._bridge_heard_s = time.monotonic()
        self.create_subscription(Bool, topics.IIWA_OPERATION_ACTIVE, self._on_bridge_status, reliable(1),
                                 callback_group=MutuallyExclusiveCallbackGroup())
        self.runner = StageRunner(self, active_phases=p.active_phases, stationary_s=p.stationary_s)
        self.closed_loop = p.closed_loop
        from .repair_step import RepairStep
        self._setup_identification(p, group)
        self.repair_step = RepairStep(self, self.product, self._run_arm_goal, group, p.auto_repair,
                                      p.repair_lift_m, record_baseline=self._baseline_after_repair
                                      if p.identify else None)
        self._weighed = None                           # (stage, request stamp) last weighed
        self._stage = 0
        self._request: StageRequest | None = None      # the request of the stage last accepted
        self._last_status: StageStatus | None = None
        self._request_lock = threading.Lock()
        self._stage_active = False                     # from acceptance to the final status
        self.get_logger().info(
            f"cell_sequencer: product={self.product.name} ({self.product.n_stages} stages), "
            f"protocol={self.protocol}, waiting for StageRequest on {self.resolve_topic_name(topics.CELL_STAGE)}")

    # --- StageRequest -> worker thread -------------------------------------------------------
    def on_stage(self, msg: StageRequest) -> None:
        """Answer every request on cell/stage_status: accepted (then run) or rejected, with the
        request's stamp. A repeated request (same stamp: the requester did not hear the answer)
        is answered again, not run again."""
        with self._request_lock:
            stamped = msg.header.stamp.sec or msg.header.stamp.nanosec   # `ros2 topic pub` sends none
            if stamped and self._request is not None and same_stamp(msg.header.stamp, self._request.header.stamp):
                if self._last_status is not None:
                    self.status_pub.publish(self._last_status)
                return
            reason = self._rejection(msg)
            if reason:
                self.get_logger().error(f"stage request {msg.stage} for {msg.object!r} rejected: {reason}")
                self._publish_status(msg.stage, msg.header.stamp, StageStatus.STATE_REJECTED, 0, 0, 0, reason)
                return
            trials = stage_trials(self.product, msg.stage, self.protocol)
            self._request = msg
            self._stage = msg.stage
            self._stage_active = True
            self.status(StageStatus.STATE_ACCEPTED, 0, len(trials), 0,
                        f"stage {msg.stage} accepted: {len(trials)} trials")
        threading.Thread(target=self._run, args=(msg.stage, trials), daemon=True).start()

    def _rejection(self, msg: StageRequest) -> str:
        """Why ``msg`` cannot run now, or ''."""
        if msg.object and not self.product.refers_to(msg.object):
            return f"this cell runs {self.product.name!r}, not {msg.object!r}"
        try:
            stage_trials(self.product, msg.stage, self.protocol)
        except ValueError as exc:
            return str(exc)
        if self._stage_active:
            return f"stage {self._stage} is still running"
        return ""

    def _run(self, stage, trials):
        try:
            if self.closed_loop and not self._repair_at_start(stage, len(trials)):
                return
            done, failed = self.runner.run_stage(stage, trials, seed=self.seed)
            self.get_logger().info(f"stage {stage}: {done} trials, {failed} failed")
        except Exception as exc:  # already reported on cell/stage_status (which freed the sequencer)
            self.get_logger().error(f"stage {stage} aborted: {exc}")

    # --- closed loop: the repair step at the stage's start -------------------------------------
    def measured_for(self, stage: int) -> dict:
        """The repair's measured input for ``stage`` (``{"stages": {...}, "weak_hands": [...]}``),
        from the identification at this stage's start (weighed here, before the repair check; the
        stage's runner then does not weigh again). Every accepted estimate so far is in it; a
        refused one leaves its stage out. Weak hands: those that lost vacuum outside the directional
        tests so far (``RepairStep.weak_hands``, from fixture/fault). Raises on ``implausible_mass``."""
        self._weigh(stage)
        return repair_input(self.weigher.estimates.values(), self.repair_step.weak_hands())

    def _repair_at_start(self, stage: int, n_trials: int) -> bool:
        """Re-check the layout with what the cell measured; True: the stage goes on (the layout
        holds, or it was repaired); False: the stage stopped, its status says why."""
        try:
            decision = self.repair_step.at_stage_start(stage, self.measured_for(stage))
        except Exception as exc:  # noqa: BLE001 - the stage stops, named
            self.status(StageStatus.STATE_FAILED, 0, n_trials, 0, f"stage {stage}: repair check failed: {exc}")
            return False
        text = decision.message()
        if decision.action == "stop":
            self.get_logger().error(text)
            self.status(StageStatus.STATE_FAILED, 0, n_trials, 0, text)
            return False
        self.get_logger().info(text)
        # on cell/stage_status too (recorded): what the closed loop did at this stage's start
        self.status(StageStatus.STATE_RUNNING, 0, n_trials, 0, text)
        return True

    def _run_arm_goal(self, goal) -> OperationOutcome:
        """One RunOperation goal outside a trial (a repair's hand-over), bounded like a trial's."""
        from types import SimpleNamespace
        if not self.arm.wait_for_server(timeout_sec=10.0):
            return OperationOutcome(False, "no iiwa/run_operation action server within 10 s")
        handle = wait_for_future(self.arm.send_goal_async(goal), 10.0,
                                 f"the /iiwa/run_operation goal response for {goal.name}")
        if not handle.accepted:
            return OperationOutcome(False, "goal rejected by the arm")
        response, lost = self._await_result(handle, SimpleNamespace(name=goal.name, trial=0))
        if response is None:
            return OperationOutcome(False, lost)
        return OperationOutcome(bool(response.result.success), response.result.failure_reason)
    # --- identification --------------------------------------------------------------------------
    def _setup_identification(self, p: SequencerParams, group) -> None:
        with parameter_errors("cell_geometry_file", p.cell_geometry_file, (Exception,)):
            geometry = load_cell_geometry(p.cell_geometry_file or None)
        self.identify_enabled = p.identify
        self.identify_setup = p.identify_setup
        self.stationary_s = p.stationary_s
        self._published_baseline = None
        low, high = measuring_range(p.ft_sensitivities)
        default_range = SensorRange(low, high, "parameter ft_sensitivities, no tare")
        self.weigher = Weigher(self.product, sensor_T_object(geometry), up_in_sensor(geometry),
                               IdentificationConfig(), window_s=p.identify_window_s,
                               attempts=p.identify_attempts, mass_factor=p.identify_mass_factor,
                               sensor_range=default_range)
        self.estimate_pub = self.create_publisher(PayloadEstimate, topics.CELL_PAYLOAD_ESTIMATE, PER_STAGE)
        self.baseline_pub = self.create_publisher(WrenchStamped, topics.CELL_FT_BASELINE, LATCHED)
        self.create_subscription(WrenchStamped, topics.FT_WRENCH, self._on_wrench, reliable(100),
                                 callback_group=MutuallyExclusiveCallbackGroup())
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics, reliable(10),
                                 callback_group=MutuallyExclusiveCallbackGroup())
        self.create_service(Trigger, topics.CELL_RECORD_BASELINE, self._on_record_baseline, callback_group=group)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        """The F/T sensor's measuring range as its node reports it (range_min, range_max)."""
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if not (values.get("range_min") and values.get("range_max")):
                continue
            try:
                rng = SensorRange.from_text(values["range_min"], values["range_max"], f"{status.name} diagnostics")
            except IdentificationError as exc:
                self.get_logger().warning(f"{topics.DIAGNOSTICS}: {exc}", throttle_duration_sec=30.0)
                continue
            old = self.weigher.sensor_range
            if old is None or old.source != rng.source or not (np.allclose(old.low, rng.low)
                                                                and np.allclose(old.high, rng.high)):
                self.get_logger().info(f"F/T measuring range from {rng.source}: {np.round(rng.low, 4).tolist()} .. "
                                       f"{np.round(rng.high, 4).tolist()} (N, N*m)")
            self.weigher.sensor_range = rng

    def _on_wrench(self, msg: WrenchStamped) -> None:
        f, m = msg.wrench.force, msg.wrench.torque
        self.weigher.buffer.add(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec,
                                (f.x, f.y, f.z, m.x, m.y, m.z))

    def _on_record_baseline(self, _request, response):
        try:
            b = self.weigher.record_baseline()
        except IdentificationError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().error(str(exc))
            return response
        response.success = True
        response.message = self._publish_baseline(b)
        return response

    def _publish_baseline(self, b, why: str = "") -> str:
        """Publish baseline ``b`` on cell/ft_baseline (latched; a bag's later one supersedes it)."""
        msg = WrenchStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = "ft_sensor"
        w = [float(v) for v in b.wrench]
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = w[:3]
        msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = w[3:]
        self.baseline_pub.publish(msg)
        self._published_baseline = np.asarray(b.wrench, float).copy()
        text = (f"empty-fixture baseline{why} from {b.sample_count} samples: F = "
                f"{[round(v, 3) for v in w[:3]]} N, M = {[round(v, 4) for v in w[3:]]} N*m")
        self.get_logger().info(text)
        return text

    def _baseline_after_repair(self) -> str:
        """The repair's baseline step (the arm holds the product clear of the reconfigured
        fixture): wait until it is at rest, weigh the empty fixture again and publish it; raises
        when refused (the weigher then refuses later weighings, naming it)."""
        why = f" after the repair at stage {self._stage}"
        time.sleep(self.stationary_s)
        try:
            b = self.weigher.retake_baseline(why.strip())
        except IdentificationError as exc:
            self.get_logger().error(str(exc))
            raise
        old = self._published_baseline
        text = self._publish_baseline(b, why)
        if old is not None:
            d = b.wrench - old
            text += f" (moved by F {np.round(d[:3], 3).tolist()} N, M {np.round(d[3:], 4).tolist()} N*m)"
        return text

    def identify(self, stage: int) -> None:
        """StageRunner hook: weigh the stage's product, publish and log it; raise on a fault
        (once per stage run: the closed loop weighs before its repair check)."""
        if not self.identify_enabled or self._weighed == (stage, self._request_id()):
            return
        self._weigh(stage)

    def _request_id(self):
        stamp = self._request.header.stamp if self._request is not None else Time()
        return (stamp.sec, stamp.nanosec)

    def _weigh(self, stage: int) -> None:
        self._weighed = (stage, self._request_id())
        est = None
        if self.identify_setup:
            try:
                self._setup_for_weighing(stage)
            except Exception as exc:  # noqa: BLE001 - no weighing, the stage goes on
                est = self.weigher.refused(stage, f"setup_failed: {exc}")
        if est is None:
            time.sleep(self.stationary_s)
            est, fault = self.weigher.weigh(stage)
        else:
            fault = ""
        self._publish_estimate(est)
        # one call site per severity: rclpy refuses a call site whose severity changes (a refused
        # weighing after an accepted one raised there and failed the stage)
        if est.accepted:
            self.get_logger().info(est.describe())
        else:
            self.get_logger().warning(est.describe())
        if fault:
            raise RuntimeError(fault)

    def _setup_for_weighing(self, stage: int) -> None:
        if not self.reposition_client.wait_for_service(timeout_sec=self.reposition_timeout_s):
            raise RuntimeError("no cell/reposition service (twin or operator station) is available")
        req = Reposition.Request(stage=stage, noise_m=0.0, noise_rad=0.0, seed=0)
        result = wait_for_future(self.reposition_client.call_async(req), self.reposition_timeout_s,
                                 f"the cell/reposition answer for weighing stage {stage}", log=self._note)
        if not result.success:
            raise RuntimeError(f"setting stage {stage} up for weighing failed: {result.message}")
        if self.regrip:
            self._regrip(_Weighing(stage))

    def _publish_estimate(self, est) -> None:
        msg = PayloadEstimate(object=est.object or self.product.name, stage=int(est.stage),
                              accepted=bool(est.accepted), reason=est.reason, mass_kg=float(est.mass_kg),
                              mass_sigma_kg=float(est.mass_sigma_kg), sample_count=int(est.sample_count),
                              file_mass_kg=float(est.file_mass_kg), removed_mass_kg=float(est.removed_mass_kg),
                              removed_mass_sigma_kg=float(est.removed_mass_sigma_kg))
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = "object"
        msg.cog_m.x, msg.cog_m.y, msg.cog_m.z = (float(v) for v in est.cog_m)
        msg.cog_sigma_m.x, msg.cog_sigma_m.y, msg.cog_sigma_m.z = (float(v) for v in est.cog_sigma_m)
        msg.file_cog_m.x, msg.file_cog_m.y, msg.file_cog_m.z = (float(v) for v in est.file_cog_m)
        for field, ns in (("window_start", est.window_start_ns), ("window_end", est.window_end_ns)):
            stamp = getattr(msg, field)
            stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)
        self.estimate_pub.publish(msg)

    # --- StageHooks ----------------------------------------------------------------------------
    def reposition(self, stage, trial, seed):
        if not self.reposition_client.wait_for_service(timeout_sec=self.reposition_timeout_s):
            raise RuntimeError("no cell/reposition service (twin or operator station) is available")
        req = Reposition.Request(stage=stage, noise_m=self.protocol.reposition_noise_m,
                                 noise_rad=self.protocol.reposition_noise_rad, seed=seed)
        result = wait_for_future(self.reposition_client.call_async(req), self.reposition_timeout_s,
                                 f"the cell/reposition answer for {trial.name} #{trial.trial}", log=self._note)
        if not result.success:
            raise RuntimeError(f"repositioning for {trial.name} #{trial.trial} failed: {result.message}")
        if self.regrip:
            self._regrip(trial)

    def _regrip(self, trial):
        if not self.grip.wait_for_server(timeout_sec=10.0):
            raise RuntimeError("no fixture/grip action server")
        handle = self._send_grip(trial)
        result = wait_for_future(handle.get_result_async(), 30.0,
                                 f"the fixture/grip result before {trial.name} #{trial.trial}", log=self._note).result
        if not result.success:
            raise RuntimeError(f"re-grip before {trial.name} #{trial.trial} failed: {result.message}")
        # here, not just before the goal: re-enabled drives settle within the stationary window
        remaining = self._clear_faults()
        if remaining:
            raise RuntimeError(f"fixture faults remain before {trial.name} #{trial.trial}: {remaining}")

    def _send_grip(self, trial, attempts: int = 3, answer_s: float = 5.0):
        """Send the re-grip goal; again when it is not answered. A fixture supervisor that was
        killed and restarted still shows in the graph for a while (DDS's lease), and a goal sent
        to it then is never answered; vacuum on is safe to ask for twice."""
        for attempt in range(1, attempts + 1):
            try:
                # a hand a repair retracted cannot seal: the grip asks for the others
                goal = Grip.Goal(grip=True, hand_ids=self.repair_step.grip_hand_ids())
                return wait_for_future(self.grip.send_goal_async(goal), answer_s,
                                       f"the fixture/grip goal response before {trial.name} #{trial.trial}")
            except TimeoutError as exc:
                if attempt == attempts:
                    raise TimeoutError(f"{exc} ({attempts} attempts)") from None
                self.get_logger().warning(f"{exc}; sending the grip goal again ({attempt}/{attempts - 1})")

    def _clear_faults(self) -> str:
        """Clear the fixture faults whose cause is gone; the reason they remain, or ''. A fixture
        supervisor that does not answer is a fault itself: nobody watches the vacuum then."""
        if not self.reset_faults.wait_for_service(timeout_sec=5.0):
            return "no fixture/reset_faults service within 5 s: the fixture supervisor is not running"
        reply = wait_for_future(self.reset_faults.call_async(Trigger.Request()), 10.0, "reset_faults")
        return "" if reply.success else reply.message

    def run(self, trial, on_phase):
        # a directional test loads until support is lost: a vacuum lost there is no weak hand
        self.repair_step.stage, self.repair_step.excused = self._stage, trial.kind == TRIAL_DIRECTIONAL
        if not (trial.reposition and self.regrip):    # else cleared after the re-grip
            remaining = self._clear_faults()
            if remaining:
                return OperationOutcome(False, f"fixture faults remain: {remaining}")
        if not self.arm.wait_for_server(timeout_sec=10.0):
            return OperationOutcome(False, "no iiwa/run_operation action server within 10 s")
        goal = RunOperation.Goal(kind=trial.operation, name=trial.name, force=trial.force,
                                 torque=trial.torque, rate=self.directional_rate)
        goal.target.x, goal.target.y, goal.target.z = (float(v) for v in trial.target)
        goal.direction.x, goal.direction.y, goal.direction.z = (float(v) for v in trial.direction)
        handle = wait_for_future(self.arm.send_goal_async(
            goal, feedback_callback=lambda fb: on_phase(fb.feedback.phase)), 10.0,
            f"the /iiwa/run_operation goal response for {trial.name} #{trial.trial}")
        if not handle.accepted:
            return OperationOutcome(False, "goal rejected by the arm")
        response, lost = self._await_result(handle, trial)
        if response is None:
            return OperationOutcome(False, lost)
        result = response.result
        if trial.kind == TRIAL_DIRECTIONAL:
            return directional_outcome(bool(result.success), result.failure_reason)
        return OperationOutcome(bool(result.success), result.failure_reason)

    def _await_result(self, handle, trial):
        """The operation's result, or (None, why) when the bridge fell silent (its 10 Hz
        iiwa/operation_active stopped: the process died, and DDS would notice only after its
        lease) or the operation outlasted ``operation_timeout_s``."""
        what = f"the /iiwa/run_operation result of {trial.name} #{trial.trial}"
        future = handle.get_result_async()
        done = threading.Event()
        future.add_done_callback(lambda _: done.set())
        start = time.monotonic()
        next_note = start + PROGRESS_S
        while not done.wait(0.1):
            now = time.monotonic()
            silent = now - self._bridge_heard_s
            if silent > self.bridge_timeout_s:
                return None, (f"arm bridge lost: no iiwa/operation_active for {silent:.1f} s "
                              f"(limit {self.bridge_timeout_s:g} s) while waiting for {what}")
            if now - start > self.operation_timeout_s:
                return None, f"timed out after {self.operation_timeout_s:.0f} s waiting for {what}"
            if now >= next_note:
                self._note(f"waiting {now - start:.0f} s of {self.operation_timeout_s:.0f} s for {what}")
                next_note = now + PROGRESS_S
        return future.result(), ""

    def _on_bridge_status(self, msg) -> None:
        self._bridge_heard_s = time.monotonic()
        self.weigher.arm_status(bool(msg.data))

    def _note(self, text: str) -> None:
        self.get_logger().info(f"stage {self._stage}: {text}")

    def _renew_lease(self) -> None:
        if self.context.ok():
            self.lease_pub.publish(String(data=self.get_name()))

    def mark(self, trial, active):
        msg = TrialMarker(object=self.product.name, kind=trial.kind, name=trial.name,
                          trial=trial.trial, active=active, stage=self._stage)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.trial_pub.publish(msg)

    def status(self, state, done, total, failed, message):
        if state in (StageStatus.STATE_DONE, StageStatus.STATE_FAILED):
            # before the final status goes out: a client that answers it with the next request
            # at once must find the sequencer free
            self._stage_active = False
        stamp = self._request.header.stamp if self._request is not None else Time()
        self._last_status = self._publish_status(self._stage, stamp, state, done, total, failed, message)
        self.get_logger().info(f"[stage {self._stage}] {state} {done}/{total} ({failed} failed): {message}")

    def _publish_status(self, stage, request_stamp, state, done, total, failed, message) -> StageStatus:
        msg = StageStatus(object=self.product.name, stage=stage, state=state, trials_done=done,
                          trials_total=total, trials_failed=failed, message=message, request_stamp=request_stamp)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)
        return msg

    def destroy_node(self):
        self.runner.cancel()
        return super().destroy_node()


def main(args=None) -> int:
    """``python -m cell_bringup.cell_sequencer_node``; the console script is
    :func:`cell_bringup.entry_points.cell_sequencer` (stop handlers before this module's imports)."""
    from .entry_points import cell_sequencer

    return cell_sequencer(args)


if __name__ == "__main__":
    raise SystemExit(main())
