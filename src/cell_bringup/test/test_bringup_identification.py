"""The sequencer weighs every stage, as its own process, against a stand-in cell: the test node
streams the F/T wrench of the fixture carrying the stage's product (statics worked out here) and
serves cell/reposition, which says which stage is on the fixture."""
import math
import re
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from cell_description.products import load_product
from fixture_msgs.msg import PayloadEstimate, StageRequest, StageStatus
from fixture_msgs.srv import Reposition

G = 9.81
OBJECT_IN_SENSOR = np.array([0.13, 0.0, 0.2])      # config/cell_geometry.yaml: worktable 0.04 + 0.16, 0.13 ahead
FIXTURE = [(2.0, np.array([0.13, 0.0, 0.03])), (0.15, np.array([0.10, 0.02, 0.15]))]
LATCHED_ALL = QoSProfile(depth=64, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def reaction(masses):
    """Table's wrench on the fixture about the sensor origin: F_z = sum m g, M = sum r x (m g z)."""
    F, M = np.zeros(3), np.zeros(3)
    for m, r in masses:
        f = np.array([0.0, 0.0, m * G])
        F += f
        M += np.cross(r, f)
    return np.concatenate([F, M])


class FakeCell:
    """Streams the wrench at 50 Hz; the product goes on at the first cell/reposition."""

    def __init__(self, node, product):
        self.product = product
        self.stage = None                  # None: the empty fixture
        self.scale = 1.0                   # the product weighs this times its file mass
        self.range = None                  # (low, high): the sensor's range, reported and clipped to
        self.ticks = 0
        self.rng = np.random.default_rng(3)
        self.lock = threading.Lock()
        self.pub = node.create_publisher(WrenchStamped, "ft_sensor/wrench", RELIABLE)
        self.diag_pub = node.create_publisher(DiagnosticArray, "/diagnostics", RELIABLE)
        node.create_service(Reposition, "cell/reposition", self.on_reposition)
        self.node = node
        node.create_timer(0.02, self.tick)

    def on_reposition(self, request, response):
        with self.lock:
            self.stage = int(request.stage)
        response.success, response.message = True, f"stage {request.stage} placed"
        return response

    def tick(self):
        with self.lock:
            masses = list(FIXTURE)
            if self.stage is not None:
                st = self.product.stages[self.stage]
                masses.append((self.scale * st.mass, OBJECT_IN_SENSOR + np.asarray(st.cog)))
        w = reaction(masses) + self.rng.normal(0, 1, 6) * np.array([0.02] * 3 + [0.002] * 3)
        if self.range is not None:
            w = np.clip(w, *self.range)
            self.ticks += 1
            if self.ticks % 25 == 1:                                   # every half second at 50 Hz
                status = DiagnosticStatus(name="ft_sensor: DynPick", values=[
                    KeyValue(key="range_min", value=",".join(f"{v:g}" for v in self.range[0])),
                    KeyValue(key="range_max", value=",".join(f"{v:g}" for v in self.range[1]))])
                self.diag_pub.publish(DiagnosticArray(status=[status]))
        msg = WrenchStamped()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z,
         msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z) = (float(v) for v in w)
        self.pub.publish(msg)


def _wait(pred, timeout_s, what):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        got = pred()
        if got:
            return got
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def test_one_estimate_per_stage_and_an_implausible_mass_fails_the_stage(procs, ros_probe):
    product = load_product("screwdriver")
    cell = FakeCell(ros_probe.node, product)
    cell.range = (np.array([-300.0] * 3 + [-50.0] * 3), np.array([300.0] * 3 + [50.0] * 3))   # a wide sensor
    seq = procs.python("-m", "cell_bringup.cell_sequencer_node", "--ros-args",
                       "-p", "component_trials:=0", "-p", "directional_trials:=0", "-p", "screw_locations:=0",
                       "-p", "regrip_after_reposition:=false", "-p", "stationary_s:=0.1",
                       "-p", "identify_window_s:=0.8", name="sequencer")
    seq.wait_for_line(r"waiting for StageRequest", timeout_s=90)
    seq.wait_for_line(r"F/T measuring range from ft_sensor: DynPick diagnostics: \[-300\.0", timeout_s=30)
    estimates = ros_probe.subscribe(PayloadEstimate, "cell/payload_estimate", LATCHED_ALL)
    statuses = ros_probe.subscribe(StageStatus, "cell/stage_status", LATCHED_ALL)
    baseline = ros_probe.subscribe(WrenchStamped, "cell/ft_baseline", LATCHED_ALL)
    reply = ros_probe.call(Trigger, "cell/record_baseline", Trigger.Request(), timeout_s=30.0)
    assert reply.success, reply.message
    assert ros_probe.wait_for(baseline, 1, 20)
    assert abs(ros_probe.snapshot(baseline)[0][1].wrench.force.z - 2.15 * G) < 0.05
    pub = ros_probe.node.create_publisher(StageRequest, "cell/stage", RELIABLE)
    _wait(lambda: pub.get_subscription_count() > 0, 30, "the sequencer's cell/stage subscription")

    def run(stage, sec):
        msg = StageRequest(object="screwdriver", stage=stage)
        msg.header.stamp.sec = sec
        pub.publish(msg)
        return _wait(lambda: next((m for _, m in ros_probe.snapshot(statuses) if m.request_stamp.sec == sec
                                   and m.state in ("done", "failed", "rejected")), None), 60,
                     f"the end of stage {stage}")

    for stage in range(product.n_stages):
        final = run(stage, 100 + stage)
        assert final.state == "done", final.message
    got = [m for _, m in ros_probe.snapshot(estimates)]
    assert [m.stage for m in got] == list(range(product.n_stages))
    for m in got:
        st = product.stages[m.stage]
        assert m.accepted, m.reason
        assert abs(m.mass_kg - st.mass) < max(5 * m.mass_sigma_kg, 0.002), (m.stage, m.mass_kg, st.mass)
        assert math.hypot(m.cog_m.x - st.cog[0], m.cog_m.y - st.cog[1]) < 0.002
        assert m.file_mass_kg == st.mass and m.sample_count >= 15
    for before, after in zip(got, got[1:]):        # the removed component: the drop in weight
        removed = product.stages[before.stage].mass - product.stages[after.stage].mass
        assert abs(after.removed_mass_kg - removed) < 0.003
    log = _wait(lambda: "stage 1: mass" in seq.output and seq.output, 10, "the log line")
    assert re.search(r"stage 1: mass 0\.48\d kg \(file 0\.485 kg, \+0 %\), CoG \(\d\d, -\d\d\) mm "
                     r"\(file \(69, -39\) mm, [01] mm off\); removed since stage 0: 0\.08\d+ kg", log), log
    # twenty times the file's mass: the stage stops with the named fault
    cell.scale = 20.0
    final = run(2, 200)
    assert final.state == "failed" and "implausible_mass" in final.message, final.message
    # the product missing (the fixture weighs as empty): no mass, which is implausible at a stage's start
    cell.scale = 0.0
    final = run(2, 201)
    weighs = re.search(r"implausible_mass: stage 2 weighs (\S+) kg", final.message)
    assert final.state == "failed" and weighs and abs(float(weighs.group(1))) < 0.005, final.message
    # the sensor's range, as its node reports it on /diagnostics: a load beyond reads the limit,
    # and the sequencer refuses that window as saturated (the stage goes on, unweighed)
    cell.scale = 1.0
    my = reaction(FIXTURE + [(product.stages[3].mass, OBJECT_IN_SENSOR + np.asarray(product.stages[3].cog))])[4]
    cell.range = (np.array([-300.0] * 3 + [-5.0, my + 0.02, -5.0]), np.array([300.0] * 3 + [5.0] * 3))
    _wait(lambda: "-5.0, " + f"{round(my + 0.02, 4)}" in seq.output, 20, "the narrow range followed")
    final = run(3, 300)
    assert final.state == "done", final.message
    last = [m for _, m in ros_probe.snapshot(estimates) if m.stage == 3][-1]
    assert not last.accepted and last.reason.startswith("saturated: My reads"), last.reason
