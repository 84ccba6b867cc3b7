"""ROS 2 node ``ft_sensor``: publishes the DynPick's wrench, offers a tare, reports diagnostics.

Wiring only; the work is in :mod:`~ft_sensor_node.sensor_loop` (reader thread, reconnects),
:mod:`~ft_sensor_node.dynpick_driver` and :mod:`~ft_sensor_node.tare`.

Topics (relative names; default namespace shown):
    /ft_sensor/wrench   geometry_msgs/msg/WrenchStamped, reliable, keep-last ``qos_depth``,
                        transient-local unless ``qos_transient_local`` is false; header.stamp is
                        the honest sample time (ROS clock; never later than the read), and no
                        sample older than ``max_sample_age_s`` or implausible is published;
                        software tare applied.
    /diagnostics        diagnostic_msgs/msg/DiagnosticArray, every ``diagnostics_period_s``.
Services:
    /ft_sensor/tare     std_srvs/srv/Trigger: offset = mean of ``tare_samples`` stationary samples
                        (after a hardware ``O`` when ``tare_hardware`` is true).

With ``simulate`` true and ``port`` empty, an in-process :class:`DynPickEmulator` stands in for
the sensor, so ``ros2 run ft_sensor_node ft_sensor`` works on the simulated cell alone.
"""
from __future__ import annotations

import json
import math
import threading
import time
from typing import List, Optional

from cell_common.node_main import run_node
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from ft_sensor_node.dynpick_driver import Sample
from ft_sensor_node.errors import ConfigError
from ft_sensor_node.plausibility import DEFAULT_MAX_FORCE_RATE_N_S, DEFAULT_MAX_TORQUE_RATE_NM_S
from ft_sensor_node.sensor_loop import (DEFAULT_CONTINUOUS_RATE_HZ, DEFAULT_MAX_SAMPLE_AGE_S,
                                        MAX_RATE_HZ, SensorLoop)
from ft_sensor_node.sim.dynpick_emulator import DynPickEmulator
from ft_sensor_node.tare import SoftwareTare

STOP_JOIN_S = 5.0   # longest wait for the reader thread at shutdown (a connect takes < 1 s)

_RUNTIME_PARAMS = ("tare_samples", "tare_hardware", "tare_max_std_force_n",
                   "tare_max_std_torque_nm")


def _descriptor(text: str, array: bool = False, read_only: bool = True,
                number: bool = False) -> ParameterDescriptor:
    d = ParameterDescriptor(description=text, read_only=read_only)
    if array:
        d.type = ParameterType.PARAMETER_DOUBLE_ARRAY
    if number:
        d.dynamic_typing = True   # "rate_hz:=200" (an integer) is as good as 200.0
    return d


def _float(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"parameter {name}: expected a number, got {value!r}")
    return float(value)


def _positive(name: str, value) -> float:
    f = _float(name, value)
    if not (math.isfinite(f) and f > 0):
        raise ConfigError(f"parameter {name}: must be finite and > 0, got {value!r}")
    return f


class FtSensorNode(Node):
    """Publishes ``WrenchStamped`` from a DynPick (real or simulated)."""

    def __init__(self, **kwargs):
        super().__init__("ft_sensor", **kwargs)
        p = self.declare_parameter
        p("port", "", _descriptor("serial device path; empty + simulate: in-process emulator"))
        p("simulate", True, _descriptor("start an emulator when port is empty"))
        p("rate_hz", 50.0, _descriptor(f"polling rate, (0, {MAX_RATE_HZ:g}] Hz", number=True))
        p("frame_id", "ft_sensor", _descriptor("header.frame_id of the wrench"))
        p("sensitivities", [], _descriptor("6 values LSB/N x3, LSB/N·m x3; empty: read with 'p'",
                                           array=True))
        p("continuous", False, _descriptor("use the sensor's continuous output (S/E)"))
        p("read_timeout_s", 0.05, _descriptor("longest wait for one frame, s", number=True))
        p("reconnect_period_s", 1.0, _descriptor("wait between reconnect attempts, s", number=True))
        p("max_sample_age_s", DEFAULT_MAX_SAMPLE_AGE_S, _descriptor(
            "a sample older than this (honest stamp vs now) is dropped, never published, s",
            number=True))
        p("max_force_rate_n_s", DEFAULT_MAX_FORCE_RATE_N_S, _descriptor(
            "plausibility: largest force change between samples, N/s (beyond: held, dropped "
            "unless the next sample confirms it)", number=True))
        p("max_torque_rate_nm_s", DEFAULT_MAX_TORQUE_RATE_NM_S, _descriptor(
            "plausibility: largest torque change between samples, N·m/s", number=True))
        p("continuous_rate_hz", DEFAULT_CONTINUOUS_RATE_HZ, _descriptor(
            "the sensor's output rate in continuous mode, Hz (stamps of a burst's older frames)",
            number=True))
        p("qos_depth", 1000, _descriptor("keep-last depth of the reliable wrench publisher"))
        p("qos_transient_local", True, _descriptor(
            "offer the wrench transient-local, so a recorder that subscribes late still gets "
            "the last qos_depth samples"))
        p("diagnostics_period_s", 1.0, _descriptor("diagnostics publishing period, s", number=True))
        p("tare_samples", 50, _descriptor("samples averaged by the tare service", read_only=False))
        p("tare_hardware", False, _descriptor("send the hardware offset reset 'O' before the "
                                              "software tare", read_only=False))
        p("tare_max_std_force_n", 0.5, _descriptor("tare refused above this force std, N",
                                                   read_only=False, number=True))
        p("tare_max_std_torque_nm", 0.05, _descriptor("tare refused above this torque std, N·m",
                                                      read_only=False, number=True))
        p("sim_wrench", [0.0, 0.0, -20.0, 0.0, 0.0, 0.0],
          _descriptor("simulated constant load Fx Fy Fz [N] Mx My Mz [N·m]", array=True))
        p("sim_noise_force_n", 0.02, _descriptor("simulated force noise std, N", number=True))
        p("sim_noise_torque_nm", 0.001, _descriptor("simulated torque noise std, N·m", number=True))

        def g(name):
            try:
                return self.get_parameter(name).value
            except ParameterUninitializedException:   # e.g. "sensitivities: []" in a YAML file
                return None

        for name in _RUNTIME_PARAMS:
            self._check_runtime(name, g(name))
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.frame_id: str = g("frame_id")
        rate_hz = _float("rate_hz", g("rate_hz"))
        if not 0.0 < rate_hz <= MAX_RATE_HZ:
            raise ConfigError(f"parameter rate_hz: must be in (0, {MAX_RATE_HZ:g}] Hz, got {rate_hz}")
        sens = list(g("sensitivities") or [])
        port = str(g("port"))
        self.emulator: Optional[DynPickEmulator] = None
        if not port:
            if not g("simulate"):
                raise ConfigError("parameter port: empty, and simulate is false: "
                                  "give the DynPick's device path (e.g. /dev/ttyUSB0)")
            sim = list(g("sim_wrench"))
            if len(sim) != 6:
                raise ConfigError(f"parameter sim_wrench: expected 6 values, got {sim!r}")
            self.emulator = DynPickEmulator(
                noise_force_n=_float("sim_noise_force_n", g("sim_noise_force_n")),
                noise_torque_nm=_float("sim_noise_torque_nm", g("sim_noise_torque_nm"))).start()
            self.emulator.set_wrench(sim[:3], sim[3:])
            port = self.emulator.port_path

        depth = int(g("qos_depth"))
        if depth < 1:
            raise ConfigError(f"parameter qos_depth: must be >= 1, got {depth}")
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=(DurabilityPolicy.TRANSIENT_LOCAL if g("qos_transient_local")
                                     else DurabilityPolicy.VOLATILE))
        self.pub = self.create_publisher(WrenchStamped, "ft_sensor/wrench", qos)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.tare = SoftwareTare()
        # set by destroy_node: from then on the reader thread does not call into rclpy
        self._closing = False
        self._published = 0
        self._dropped_at_shutdown = 0
        self._count_lock = threading.Lock()

        max_age = _positive("max_sample_age_s", g("max_sample_age_s"))
        force_rate = _positive("max_force_rate_n_s", g("max_force_rate_n_s"))
        torque_rate = _positive("max_torque_rate_nm_s", g("max_torque_rate_nm_s"))
        cont_rate = _positive("continuous_rate_hz", g("continuous_rate_hz"))
        self.loop = SensorLoop(
            port, rate_hz, self._on_sample, sensitivities=sens or None,
            reconnect_period_s=_float("reconnect_period_s", g("reconnect_period_s")),
            continuous=bool(g("continuous")),
            frame_timeout_s=_float("read_timeout_s", g("read_timeout_s")),
            max_sample_age_s=max_age, max_force_rate_n_s=force_rate,
            max_torque_rate_nm_s=torque_rate, continuous_rate_hz=cont_rate,
            clock=self._now_ns, log=self._log)

        self.tare_srv = self.create_service(Trigger, "ft_sensor/tare", self._on_tare,
                                            callback_group=ReentrantCallbackGroup())
        self._diag_period = _float("diagnostics_period_s", g("diagnostics_period_s"))
        if not self._diag_period > 0:
            raise ConfigError(f"parameter diagnostics_period_s: must be > 0, got {self._diag_period}")
        self._diag_last = (time.monotonic(), 0)
        self._diag_drops = (0, 0, 0)   # stale, implausible, backlog frames at the last report
        self._rate_measured = 0.0
        self.diag_timer = self.create_timer(self._diag_period, self._publish_diagnostics,
                                            callback_group=MutuallyExclusiveCallbackGroup())
        self.get_logger().info(
            f"ft_sensor: port={port}{' (simulated)' if self.emulator else ''} rate_hz={rate_hz:g} "
            f"frame_id={self.frame_id} sensitivities={sens or 'from device'} "
            f"continuous={bool(g('continuous'))} qos=reliable/keep_last({depth})/"
            f"{'transient_local' if g('qos_transient_local') else 'volatile'} "
            f"tare_samples={g('tare_samples')} tare_hardware={g('tare_hardware')} "
            f"reconnect_period_s={g('reconnect_period_s')} max_sample_age_s={max_age:g} "
            f"max_force_rate_n_s={force_rate:g} max_torque_rate_nm_s={torque_rate:g} "
            f"continuous_rate_hz={cont_rate:g}")
        self.loop.start()

    # ---------------------------------------------------------------- parameters
    @staticmethod
    def _check_runtime(name: str, value) -> None:
        if name == "tare_samples" and (not isinstance(value, int) or value < 1):
            raise ConfigError(f"parameter tare_samples: must be an integer >= 1, got {value!r}")
        if name in ("tare_max_std_force_n", "tare_max_std_torque_nm") and not (
                isinstance(value, (int, float)) and value > 0):
            raise ConfigError(f"parameter {name}: must be > 0, got {value!r}")
        if name == "tare_hardware" and not isinstance(value, bool):
            raise ConfigError(f"parameter tare_hardware: must be a bool, got {value!r}")

    def _on_set_parameters(self, params) -> SetParametersResult:
        for prm in params:
            if prm.name in _RUNTIME_PARAMS:
                try:
                    self._check_runtime(prm.name, prm.value)
                except ConfigError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    # ---------------------------------------------------------------- reader thread side
    def _now_ns(self) -> int:
        if self._closing:       # the node's clock may be gone; samples are not published now
            return time.time_ns()
        return self.get_clock().now().nanoseconds

    def _log(self, level: str, text: str) -> None:
        if self._closing:
            return
        # one call site per severity: rclpy refuses a call site whose severity changes
        logger = self.get_logger()
        if level == "debug":
            logger.debug(text)
        elif level == "warn":
            logger.warning(text)
        elif level == "error":
            logger.error(text)
        else:
            logger.info(text)

    def _on_sample(self, sample: Sample) -> None:
        # shutting down: rclpy may already have torn the context down
        if self._closing or not self.context.ok():
            with self._count_lock:
                self._dropped_at_shutdown += 1
            return
        self.tare.feed(sample.wrench)
        w = self.tare.apply(sample.wrench)
        msg = WrenchStamped()
        msg.header.frame_id = self.frame_id
        sec, nsec = divmod(sample.stamp_ns, 1_000_000_000)
        msg.header.stamp.sec = sec
        msg.header.stamp.nanosec = nsec
        f, t = msg.wrench.force, msg.wrench.torque
        f.x, f.y, f.z, t.x, t.y, t.z = w
        try:
            self.pub.publish(msg)
        except Exception:
            if not self.context.ok():
                with self._count_lock:
                    self._dropped_at_shutdown += 1
                return
            raise
        with self._count_lock:
            self._published += 1

    @property
    def published(self) -> int:
        with self._count_lock:
            return self._published

    # ---------------------------------------------------------------- service
    def _on_tare(self, request, response):
        n = int(self.get_parameter("tare_samples").value)
        if not self.loop.status().connected:
            response.success = False
            response.message = "sensor not connected; offset unchanged"
            return response
        if self.get_parameter("tare_hardware").value:
            if not self.loop.request_offset_reset():
                response.success = False
                response.message = "hardware offset reset could not be sent; offset unchanged"
                return response
            self.tare.clear()
            time.sleep(0.05)  # let frames taken before the reset pass
        result = self.tare.tare(
            n, timeout_s=2.0 * n / self.loop.rate_hz + 1.0,
            max_std_force_n=float(self.get_parameter("tare_max_std_force_n").value),
            max_std_torque_nm=float(self.get_parameter("tare_max_std_torque_nm").value))
        response.success = result.success
        response.message = result.message
        if result.success:
            self.get_logger().info(f"tare: {result.message}")
        else:
            self.get_logger().warning(f"tare: {result.message}")
        return response

    # ---------------------------------------------------------------- diagnostics
    def _publish_diagnostics(self) -> None:
        st = self.loop.status()
        now = time.monotonic()
        t0, n0 = self._diag_last
        published = self.published
        if now > t0:
            self._rate_measured = (published - n0) / (now - t0)
        self._diag_last = (now, published)
        drops = (st.samples_dropped_stale, st.samples_dropped_implausible,
                 st.backlog_frames_discarded)
        recent = [b - a for a, b in zip(self._diag_drops, drops)]
        self._diag_drops = drops
        # the data is stale when the newest published sample is older than the bound plus the
        # sampling period (the gap that is normal between two samples)
        stale_after = st.max_sample_age_s + 1.0 / self.loop.rate_hz
        age = st.last_sample_age_s
        status = DiagnosticStatus()
        status.name = f"{self.get_name()}: DynPick"
        status.hardware_id = st.device.product_info if st.device else st.port
        if not st.connected:
            status.level = DiagnosticStatus.ERROR
            status.message = f"disconnected: {st.last_error}" if st.last_error else "disconnected"
        elif age is None or age > stale_after:
            status.level = DiagnosticStatus.ERROR
            status.message = ("stale: no sample published yet" if age is None else
                              f"stale: last sample {age:.3f} s old (bound {st.max_sample_age_s:g} s)")
        elif any(recent):
            status.level = DiagnosticStatus.WARN
            status.message = (f"dropped in the last {self._diag_period:g} s: {recent[0]} stale, "
                              f"{recent[1]} implausible, {recent[2]} backlog frames discarded")
        elif self._rate_measured < 0.8 * self.loop.rate_hz and not st.continuous:
            status.level = DiagnosticStatus.WARN
            status.message = f"rate {self._rate_measured:.1f} Hz below {self.loop.rate_hz:g} Hz"
        else:
            status.level = DiagnosticStatus.OK
            status.message = "streaming"
        off = self.tare.offset
        values = {
            "port": st.port, "connected": str(st.connected), "continuous": str(st.continuous),
            "rate_hz_target": f"{self.loop.rate_hz:g}", "rate_hz_measured": f"{self._rate_measured:.2f}",
            "samples_published": str(published), "frames_garbled": str(st.frames_garbled),
            "timeouts": str(st.timeouts), "tick_gaps": str(st.tick_gaps),
            "overruns": str(st.overruns), "connects": str(st.connects),
            "disconnects": str(st.disconnects), "last_error": st.last_error,
            "max_sample_age_s": f"{st.max_sample_age_s:g}",
            "last_sample_age_s": "" if age is None else f"{age:.4f}",
            "last_delivery_age_s": ("" if st.last_delivery_age_s is None
                                    else f"{st.last_delivery_age_s:.4f}"),
            "samples_dropped_stale": str(st.samples_dropped_stale),
            "samples_dropped_implausible": str(st.samples_dropped_implausible),
            "samples_dropped_out_of_range": str(st.samples_dropped_out_of_range),
            "samples_dropped_jump": str(st.samples_dropped_jump),
            "steps_confirmed": str(st.steps_confirmed),
            "backlog_bytes_discarded": str(st.backlog_bytes_discarded),
            "backlog_frames_discarded": str(st.backlog_frames_discarded),
            "input_backlog_bytes": str(st.input_backlog_bytes),
            "sensitivities": ",".join(f"{s:g}" for s in st.device.sensitivities) if st.device else "",
            "tare_offset": ",".join(f"{o:.6g}" for o in off),
        }
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [status]
        self.diag_pub.publish(arr)

    def summary(self) -> dict:
        """Counters for tests and benchmarks (also logged as FT_SENSOR_SUMMARY on shutdown)."""
        st = self.loop.status()
        with self._count_lock:
            dropped = self._dropped_at_shutdown
        return {"published": self.published, "read": st.samples, "dropped_at_shutdown": dropped,
                "frames_garbled": st.frames_garbled,
                "timeouts": st.timeouts, "tick_gaps": st.tick_gaps, "overruns": st.overruns,
                "connects": st.connects, "disconnects": st.disconnects,
                "samples_dropped_stale": st.samples_dropped_stale,
                "samples_dropped_out_of_range": st.samples_dropped_out_of_range,
                "samples_dropped_jump": st.samples_dropped_jump,
                "steps_confirmed": st.steps_confirmed,
                "backlog_bytes_discarded": st.backlog_bytes_discarded,
                "backlog_frames_discarded": st.backlog_frames_discarded}

    def destroy_node(self):
        # the reader thread must be out of rclpy before the node goes: a thread still inside
        # rclpy when the interpreter finalises aborts the process (C++ terminate)
        self._closing = True
        self.loop.stop(timeout_s=STOP_JOIN_S)
        if self.loop.running:
            print("ft_sensor: the reader thread did not stop within "
                  f"{STOP_JOIN_S:g} s; it no longer calls into rclpy", flush=True)
        if self.emulator is not None:
            self.emulator.stop()
        print("FT_SENSOR_SUMMARY " + json.dumps(self.summary()), flush=True)
        return super().destroy_node()


def main(args: Optional[List[str]] = None) -> int:
    # SIGINT and SIGTERM stop the node the same way; a second one during the shutdown is
    # ignored (cell_common.stop_signals): exit code 0, no traceback
    return run_node(FtSensorNode, args=args, num_threads=2, errors={ConfigError: (2, "ft_sensor")})


if __name__ == "__main__":
    raise SystemExit(main())
