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
import threading
import time
from dataclasses import dataclass
from typing import List, Optional

from cell_common.params import ParameterError, declare_parameters, param
from cell_description import topics
from cell_description.qos import latched, reliable
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from std_srvs.srv import Trigger

from ft_sensor_node import dynpick_protocol as proto
from ft_sensor_node.dynpick_driver import Sample
from ft_sensor_node.plausibility import DEFAULT_MAX_FORCE_RATE_N_S, DEFAULT_MAX_TORQUE_RATE_NM_S
from ft_sensor_node.sensor_loop import (DEFAULT_CONTINUOUS_RATE_HZ, DEFAULT_MAX_SAMPLE_AGE_S,
                                        MAX_RATE_HZ, SensorLoop)
from ft_sensor_node.sim.dynpick_emulator import DynPickEmulator
from ft_sensor_node.tare import SoftwareTare

STOP_JOIN_S = 5.0   # longest wait for the reader thread at shutdown (a connect takes < 1 s)


@dataclass(frozen=True)
class FtSensorParams:
    """The node's parameters; only the tare_* ones may change while it runs."""

    port: str = param("", "serial device path; empty + simulate: in-process emulator")
    simulate: bool = param(True, "start an emulator when port is empty")
    rate_hz: float = param(50.0, "polling rate", unit="Hz", gt=0.0, le=MAX_RATE_HZ)
    frame_id: str = param("ft_sensor", "header.frame_id of the wrench", non_empty=True)
    sensitivities: List[float] = param([], "6 values LSB/N x3, LSB/N·m x3; empty: read with 'p'",
                                       gt=0.0, check=lambda v: None if len(v) in (0, 6) else
                                       "must be empty or 6 values", rule="empty or 6 values")
    continuous: bool = param(False, "use the sensor's continuous output (S/E)")
    read_timeout_s: float = param(0.05, "longest wait for one frame", unit="s", gt=0.0)
    reconnect_period_s: float = param(1.0, "wait between reconnect attempts", unit="s", gt=0.0)
    max_sample_age_s: float = param(DEFAULT_MAX_SAMPLE_AGE_S, "a sample older than this (honest "
                                    "stamp vs now) is dropped, never published", unit="s", gt=0.0)
    max_force_rate_n_s: float = param(DEFAULT_MAX_FORCE_RATE_N_S, "plausibility: largest force "
                                      "change between samples (beyond: held, dropped unless the "
                                      "next sample confirms it)", unit="N/s", gt=0.0)
    max_torque_rate_nm_s: float = param(DEFAULT_MAX_TORQUE_RATE_NM_S, "plausibility: largest "
                                        "torque change between samples", unit="N·m/s", gt=0.0)
    continuous_rate_hz: float = param(DEFAULT_CONTINUOUS_RATE_HZ, "the sensor's output rate in "
                                      "continuous mode (stamps of a burst's older frames)",
                                      unit="Hz", gt=0.0)
    qos_depth: int = param(1000, "keep-last depth of the reliable wrench publisher", ge=1)
    qos_transient_local: bool = param(True, "offer the wrench transient-local, so a recorder that "
                                      "subscribes late still gets the last qos_depth samples")
    diagnostics_period_s: float = param(1.0, "diagnostics publishing period", unit="s", gt=0.0)
    tare_samples: int = param(50, "samples averaged by the tare service", ge=1, read_only=False)
    tare_hardware: bool = param(False, "send the hardware offset reset 'O' before the software "
                                "tare", read_only=False)
    tare_max_std_force_n: float = param(0.5, "tare refused above this force std", unit="N", gt=0.0,
                                        read_only=False)
    tare_max_std_torque_nm: float = param(0.05, "tare refused above this torque std", unit="N·m",
                                          gt=0.0, read_only=False)
    sim_wrench: List[float] = param([0.0, 0.0, -20.0, 0.0, 0.0, 0.0], "simulated constant load "
                                    "Fx Fy Fz [N] Mx My Mz [N·m]", length=6)
    sim_noise_force_n: float = param(0.02, "simulated force noise std", unit="N", ge=0.0)
    sim_noise_torque_nm: float = param(0.001, "simulated torque noise std", unit="N·m", ge=0.0)


class FtSensorNode(Node):
    """Publishes ``WrenchStamped`` from a DynPick (real or simulated)."""

    def __init__(self, **kwargs):
        super().__init__("ft_sensor", **kwargs)
        p = declare_parameters(self, FtSensorParams)
        self.frame_id: str = p.frame_id
        rate_hz = p.rate_hz
        sens = list(p.sensitivities)
        port = p.port
        self.emulator: Optional[DynPickEmulator] = None
        if not port:
            if not p.simulate:
                raise ParameterError("port", port, "empty, and simulate is false: give the "
                                     "DynPick's device path (e.g. /dev/ttyUSB0)")
            sim = p.sim_wrench
            self.emulator = DynPickEmulator(noise_force_n=p.sim_noise_force_n,
                                            noise_torque_nm=p.sim_noise_torque_nm).start()
            self.emulator.set_wrench(sim[:3], sim[3:])
            port = self.emulator.port_path

        depth = p.qos_depth
        qos = latched(depth) if p.qos_transient_local else reliable(depth)    # keep-last, reliable
        self.pub = self.create_publisher(WrenchStamped, topics.FT_WRENCH, qos)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.tare = SoftwareTare()
        # set by destroy_node: from then on the reader thread does not call into rclpy
        self._closing = False
        self._published = 0
        self._dropped_at_shutdown = 0
        self._count_lock = threading.Lock()

        max_age, force_rate = p.max_sample_age_s, p.max_force_rate_n_s
        torque_rate, cont_rate = p.max_torque_rate_nm_s, p.continuous_rate_hz
        self.loop = SensorLoop(
            port, rate_hz, self._on_sample, sensitivities=sens or None,
            reconnect_period_s=p.reconnect_period_s, continuous=p.continuous,
            frame_timeout_s=p.read_timeout_s,
            max_sample_age_s=max_age, max_force_rate_n_s=force_rate,
            max_torque_rate_nm_s=torque_rate, continuous_rate_hz=cont_rate,
            clock=self._now_ns, log=self._log)

        self.tare_srv = self.create_service(Trigger, topics.FT_TARE, self._on_tare,
                                            callback_group=ReentrantCallbackGroup())
        self._diag_period = p.diagnostics_period_s
        self._diag_last = (time.monotonic(), 0)
        self._diag_drops = (0, 0, 0)   # stale, implausible, backlog frames at the last report
        self._rate_measured = 0.0
        self.diag_timer = self.create_timer(self._diag_period, self._publish_diagnostics,
                                            callback_group=MutuallyExclusiveCallbackGroup())
        self.get_logger().info(
            f"ft_sensor: port={port}{' (simulated)' if self.emulator else ''} rate_hz={rate_hz:g} "
            f"frame_id={self.frame_id} sensitivities={sens or 'from device'} "
            f"continuous={p.continuous} qos=reliable/keep_last({depth})/"
            f"{'transient_local' if p.qos_transient_local else 'volatile'} "
            f"tare_samples={p.tare_samples} tare_hardware={p.tare_hardware} "
            f"reconnect_period_s={p.reconnect_period_s:g} max_sample_age_s={max_age:g} "
            f"max_force_rate_n_s={force_rate:g} max_torque_rate_nm_s={torque_rate:g} "
            f"continuous_rate_hz={cont_rate:g}")
        self.loop.start()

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
        # what a reading can be at most, as published (tare applied): a consumer (the
        # identification) refuses a window that sits at either end, where the ADC saturates
        if st.device:
            low, high = proto.measuring_range(st.device.sensitivities)
            rng = {"range_min": ",".join(f"{lo - o:.6g}" for lo, o in zip(low, off)),
                   "range_max": ",".join(f"{hi - o:.6g}" for hi, o in zip(high, off))}
        else:
            rng = {"range_min": "", "range_max": ""}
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
            **rng,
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
    """``python -m ft_sensor_node.ft_sensor_node``; the console script is
    :func:`ft_sensor_node.entry_points.ft_sensor` (stop handlers before this module's imports)."""
    from ft_sensor_node.entry_points import ft_sensor

    return ft_sensor(args)


if __name__ == "__main__":
    raise SystemExit(main())
