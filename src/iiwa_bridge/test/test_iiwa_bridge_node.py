"""The iiwa_bridge node across processes: operations through the action, the safety stops seen
from outside (F/T limit, fixture fault, F/T silence, cancel), the directional test driven by a
scripted F/T response from another process, the real-arm backend against a stand-in for the
joint_trajectory_controller with arm/disarm, and the liveness stops: a silent fixture
supervisor, stale F/T samples, a client that was kill -9'd (lease) or exited (feedback graph)."""
import json
import os
import shutil
import signal
import sys
import time
from pathlib import Path

import pytest

PEER = str(Path(__file__).with_name("iiwa_bridge_peer.py"))
NODE = shutil.which("iiwa_bridge", path=str(Path(sys.executable).parent)) or "iiwa_bridge"
# faster tool settings; a looser F/T timeout than the cell's 0.25 s: these machines are shared and
# a loaded 2-core box can delay a Python process by a few hundred ms
FT_TIMEOUT_S = 1.0
FIXTURE_STATE_TIMEOUT_S = 1.0       # the same reasoning (cell: 0.3 s)
SLACK_S = 0.6                       # DDS hops and scheduling on a loaded 2-core machine
FAST = ["-p", f"limits.ft_timeout_s:={FT_TIMEOUT_S}",
        "-p", f"limits.fixture_state_timeout_s:={FIXTURE_STATE_TIMEOUT_S}", "-p", "screw.press_timeout_s:=0.3", "-p", "component.grasp_speed_m_s:=0.15",
        "-p", "component.open_width_m:=0.03",
        "-p", "directional.approach_height_m:=0.02", "-p", "screw.approach_height_m:=0.02"]
LBR_NAMES = [f"lbr_A{i}" for i in range(1, 8)]
HOME = [0.0, 0.40, 0.0, -1.45, 0.0, 1.29, 0.0]


def start_node(procs, *params, name="iiwa_bridge"):
    node = procs.start([NODE, "--ros-args", *FAST, *params], name=name)
    node.wait_for_line(r"iiwa_bridge ready", timeout_s=30)
    return node


def run_scenario(procs, steps, timeout_s=90, **spec):
    peer = procs.python(PEER, "scenario", json.dumps({"steps": steps, **spec}), name="peer")
    try:
        peer.popen.wait(timeout_s)
    except Exception:  # noqa: BLE001 - report what we have
        pass
    lines = [l for l in peer.output.splitlines() if l.startswith("REPORT ")]
    got = {r["step"]: r for r in (json.loads(l[len("REPORT "):]) for l in lines)}
    assert set(got) >= {s["step"] for s in steps}, peer.output[-3000:]
    return got


def test_sim_arm_screw_operations_and_safety_stops(procs):
    node = start_node(procs, "-p", "tool:=screwdriver")
    approach = {"phase": "approach", "after_s": 0.1}
    steps = [
        {"step": "removal", "goal": {"kind": "screw_removal", "target": [0.0, 0.0, 0.0], "force": 18}},
        {"step": "force", "goal": {"kind": "screw_removal", "target": [0.02, 0.0, 0.0]},
         "trigger": dict(approach, do="big_wrench")},
        {"step": "fault", "goal": {"kind": "screw_removal", "target": [0.0, 0.02, 0.0]},
         "trigger": dict(approach, do="fault")},
        {"step": "latched", "goal": {"kind": "screw_removal", "target": [0.0, 0.0, 0.0]},
         "clear_fault": True},
        {"step": "silence", "goal": {"kind": "screw_removal", "target": [0.0, -0.02, 0.0]},
         "trigger": dict(approach, do="ft_off")},
        {"step": "cancel", "goal": {"kind": "screw_removal", "target": [0.0, 0.0, 0.0]},
         "trigger": dict(approach, do="cancel")},
        {"step": "wrong_tool", "goal": {"kind": "directional", "name": "x-p"}},
        {"step": "params", "set_params": [["limits.max_force_n", -1.0], ["control.period_s", 0.005],
                                          ["limits.max_force_n", 30.0]]},
        {"step": "lowered", "goal": {"kind": "screw_removal", "target": [0.0, 0.0, 0.0]},
         "trigger": dict(approach, do="force40")},
    ]
    got = run_scenario(procs, steps)

    ok = got["removal"]
    assert ok["success"], json.dumps(ok)
    assert ok["status"] == 4                                      # SUCCEEDED
    phases = [p for p in ok["phases"] if p != "start"]
    assert phases[:3] == ["approach", "descend", "press"] and "retract" in phases
    assert ok["joint_states"] >= 0.5 * 100 * ok["duration"]      # /joint_states at the control rate

    for step, reason in (("force", "force_limit"), ("fault", "fixture_fault"), ("silence", "ft_timeout")):
        r = got[step]
        assert r["status"] == 6 and not r["success"], r           # ABORTED
        assert r["failure_reason"].startswith(reason), json.dumps(r)
        motion = r["motion_after_trigger"]
        assert motion["samples"] > 10                             # joint states kept coming ...
        # ... and motion stopped promptly. The one-cycle stop itself is proven without transport
        # in test_iiwa_runner_safety; here the bound also holds the DDS hops (peer -> node ->
        # peer) and the scheduling delays of a shared 2-core machine.
        slack = 0.6  # DDS hops and scheduling on a loaded 2-core machine (1.34 s seen for silence)
        limit = FT_TIMEOUT_S + slack if step == "silence" else slack
        assert motion["last_change_after_s"] < limit, motion
    assert got["force"]["peak"][0] >= 400.0                       # the offending sample is the peak
    assert "vacuum_lost" in got["fault"]["failure_reason"]
    assert "fixture fault active" in got["latched"]["failure_reason"]
    assert got["cancel"]["status"] == 5                           # CANCELED
    assert "needs the gripper" in got["wrong_tool"]["failure_reason"]
    assert "motion stopped: force_limit" in node.output
    bad, fixed, good = got["params"]["set_params"]
    assert bad[0] is False and "limits.max_force_n" in bad[1] and "-1.0" in bad[1]
    assert fixed[0] is False and "restart" in fixed[1]
    assert good == [True, ""]
    # the new 30 N limit is in force: +40 N on top of the baseline stops the next goal
    assert got["lowered"]["failure_reason"].startswith("force_limit"), json.dumps(got["lowered"])
    assert "> 30.0 N" in got["lowered"]["failure_reason"]


def test_real_backend_arming_and_directional_test_with_scripted_support_loss(procs):
    """Real-arm backend (trajectory streaming to a stand-in controller), gripper tool, and a
    directional test whose F/T response (rise, then collapse at 3 mm) comes from another process."""
    jtc = procs.python(PEER, "fake_jtc", json.dumps(HOME), name="fake_jtc")
    jtc.wait_for_line("fake jtc ready", timeout_s=30)
    start_node(procs, "-p", "backend:=joint_trajectory", "-p", "tool:=gripper",
               "-p", "joint_state_timeout_s:=1.0",      # shared, loaded test machine (cell: 0.2 s)
               "-p", f"joint_names:={json.dumps(LBR_NAMES)}",
               "-p", "joint_states_topic:=lbr/joint_states",
               "-p", "command_topic:=lbr/joint_trajectory_controller/joint_trajectory")
    steps = [
        {"step": "unarmed", "goal": {"kind": "directional", "name": "x-p"}},
        {"step": "arm", "arm": True},
        {"step": "x-p", "wrench": "script", "script": {"k": 3000.0, "break_m": 0.003},
         "goal": {"kind": "directional", "name": "x-p", "target": [0.0, 0.0, 0.0], "rate": 0.004}},
        {"step": "disarm", "goal": {"kind": "directional", "name": "y-n", "target": [0.0, 0.0, 0.0]},
         "trigger": {"phase": "load", "after_s": 0.2, "do": "disarm"}},
    ]
    got = run_scenario(procs, steps)
    assert "disarmed" in got["unarmed"]["failure_reason"]
    assert got["arm"]["arm"] == [True, "armed"]
    r = got["x-p"]
    assert r["success"], json.dumps(r)
    assert "load" in r["phases"] and "back_off" in r["phases"]
    # peak incremental force along x: 3000 N/m up to the 3 mm break, sampled at 50 Hz
    assert 6.0 <= r["peak"][0] <= 10.0, r["peak"]
    assert r["peak"][4] == pytest.approx(0.13 * r["peak"][0], rel=0.05)
    # the stand-in controller integrated the streamed points: TCP back 20 mm above the grip point
    assert r["tcp_end"][2] == pytest.approx(0.22, abs=2e-3)
    assert got["disarm"]["failure_reason"].startswith("disarmed"), json.dumps(got["disarm"])


def test_sim_arm_stops_when_the_fixture_state_stops_or_the_ft_samples_are_stale(procs):
    """The fixture supervisor dies (its /fixture/state stops, no fault is ever latched): the arm
    stops within the timeout; no goal starts without a fresh fixture state. F/T samples that
    keep arriving but are stamped 2 s old stop the motion as the F/T timeout."""
    start_node(procs, "-p", "tool:=screwdriver")
    approach = {"phase": "approach", "after_s": 0.1}
    steps = [
        {"step": "fixture_silence", "goal": {"kind": "screw_removal", "target": [0.0, 0.0, 0.0]},
         "trigger": dict(approach, do="fixture_off")},
        {"step": "no_fixture", "fixture": "off", "sleep": FIXTURE_STATE_TIMEOUT_S + 0.3,
         "goal": {"kind": "screw_removal", "target": [0.0, 0.0, 0.0]}},
        {"step": "stale", "sleep": 0.5, "goal": {"kind": "screw_removal", "target": [0.02, 0.0, 0.0]},
         "trigger": dict(approach, do="ft_stale")},
        {"step": "fine", "goal": {"kind": "screw_removal", "target": [0.0, 0.0, 0.0]}},
    ]
    got = run_scenario(procs, steps)
    r = got["fixture_silence"]
    assert r["status"] == 6 and r["failure_reason"].startswith("fixture_state_timeout"), json.dumps(r)
    assert r["motion_after_trigger"]["last_change_after_s"] < FIXTURE_STATE_TIMEOUT_S + SLACK_S, r
    assert "no fixture state" in got["no_fixture"]["failure_reason"] or \
        "fixture state stale" in got["no_fixture"]["failure_reason"], json.dumps(got["no_fixture"])
    r = got["stale"]
    assert r["status"] == 6 and r["failure_reason"].startswith("ft_timeout"), json.dumps(r)
    assert r["max_wrench_gap_s"] < 0.5                  # the samples kept coming
    assert r["motion_after_trigger"]["last_change_after_s"] < SLACK_S, r
    assert got["fine"]["success"], json.dumps(got["fine"])


def _motion_stop_after(samples, t0_ns):
    """Seconds from ``t0_ns`` to the last change of the recorded joint positions."""
    states = [(t, list(m.position)) for t, m in samples if t >= t0_ns]
    last = t0_ns
    for (_, q1), (t2, q2) in zip(states, states[1:]):
        if max(abs(a - b) for a, b in zip(q1, q2)) > 1e-9:
            last = t2
    return len(states), (last - t0_ns) * 1e-9


def test_client_that_exits_or_is_killed_mid_goal_stops_the_operation(procs, ros_probe):
    """The sensors come from one process, the client from another. A client without a lease
    that exits (its node goes away) is noticed by the feedback topic losing its subscriber; a
    leasing client that is kill -9'd (DDS would notice only after its 20 s participant lease)
    by its lease not being renewed for client_lease_timeout_s (0.5 s). Both stop with
    client_lost, and iiwa/operation_active reports the operation at >= 10 Hz."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool
    joint_states = ros_probe.subscribe(JointState, "joint_states", 50)
    active = ros_probe.subscribe(Bool, "iiwa/operation_active",
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
    node = start_node(procs, "-p", "tool:=gripper")
    procs.python(PEER, "sensors", name="sensors").wait_for_line("sensors ready", timeout_s=30)
    # the bridge must have discovered the sensors' process (its F/T, fixture state and fault) before
    # a goal can start: "ready" there says only that it publishes
    node.wait_for_line(r"fixture fault cleared", timeout_s=30)
    time.sleep(1.0)
    # a long directional load (15 s to its bound); the client goes away 0.3 s into it
    goal = {"kind": "directional", "name": "x-p", "target": [0.0, 0.0, 0.0], "rate": 0.002}
    load = {"phase": "load", "after_s": 0.3}

    # 1. no lease, clean exit: the feedback graph
    spec = {"sensors": False, "lease": False, "name": "client_exits",
            "steps": [{"step": "exit", "goal": goal, "trigger": dict(load, do="exit")}]}
    client = procs.python(PEER, "scenario", json.dumps(spec), name="client_exits")
    t_exit = float(client.wait_for_line(r"EXITING (\S+)", timeout_s=60).group(1))
    node.wait_for_line(r"motion stopped: client_lost: action feedback topic", timeout_s=10)
    time.sleep(0.5)                                     # joint states keep coming meanwhile
    n, stopped_after = _motion_stop_after(ros_probe.snapshot(joint_states), int(t_exit * 1e9))
    assert n > 10 and stopped_after < 1.0 + SLACK_S, stopped_after
    assert "operation not leased" in node.output
    client.popen.wait(10)

    # 2. leased, kill -9: the lease
    spec = {"sensors": False, "lease": True, "name": "cell_sequencer",
            "steps": [{"step": "killed", "goal": goal, "trigger": dict(load, do="announce")}]}
    client = procs.python(PEER, "scenario", json.dumps(spec), name="client_killed")
    client.wait_for_line(r"TRIGGERED", timeout_s=60)
    t_kill = time.time()
    os.killpg(client.popen.pid, signal.SIGKILL)
    node.wait_for_line(r"motion stopped: client_lost: client lease not renewed", timeout_s=10)
    time.sleep(0.5)
    n, stopped_after = _motion_stop_after(ros_probe.snapshot(joint_states), int(t_kill * 1e9))
    assert n > 10 and stopped_after < 0.5 + SLACK_S, stopped_after
    assert "operation leased by cell_sequencer" in node.output

    # operation_active: true during the goals at >= 10 Hz, false once idle
    seen = ros_probe.snapshot(active)
    on = [t for t, m in seen if m.data]
    assert on and not seen[-1][1].data
    t_on = [t for t in on if t >= int(t_kill * 1e9) - int(1.5e9)]
    assert len(t_on) >= 10, len(t_on)                   # the 1.5 s before the kill: >= 10 Hz


NAN, INF = float("nan"), float("inf")
# one bad goal per field and kind of mistake: (step, field the reason must name, goal)
BAD_GOALS = [
    ("target_nan", "target", {"kind": "screw_removal", "target": [NAN, 0.0, 0.0]}),
    ("target_inf", "target", {"kind": "tightening", "target": [0.0, INF, 0.0]}),
    ("target_above_box", "target", {"kind": "screw_removal", "target": [0.0, 0.0, 1.0]}),
    ("target_in_table", "target", {"kind": "component_removal", "target": [0.0, 0.0, -0.17],
                                   "direction": [0.0, 0.0, 1.0]}),
    ("direction_nan", "direction", {"kind": "component_removal", "direction": [NAN, 0.0, 1.0]}),
    ("direction_zero", "direction", {"kind": "component_removal", "direction": [0.0, 0.0, 0.0]}),
    ("direction_inf", "direction", {"kind": "screw_removal", "direction": [0.0, 0.0, -INF]}),
    ("force_nan", "force", {"kind": "screw_removal", "force": NAN}),
    ("force_inf", "force", {"kind": "component_removal", "direction": [0.0, 0.0, 1.0], "force": INF}),
    ("force_negative", "force", {"kind": "component_removal", "direction": [0.0, 0.0, 1.0], "force": -5.0}),
    ("force_screwdriver_range", "force", {"kind": "screw_removal", "force": 50.0}),
    ("force_above_limit", "force", {"kind": "component_removal", "direction": [0.0, 0.0, 1.0],
                                    "force": 500.0}),
    ("torque_nan", "torque", {"kind": "tightening", "torque": NAN}),
    ("torque_negative", "torque", {"kind": "tightening", "torque": -0.5}),
    ("torque_range", "torque", {"kind": "tightening", "torque": 8.0}),
    ("torque_inf_unused", "torque", {"kind": "screw_removal", "torque": INF}),
    ("rate_nan", "rate", {"kind": "directional", "name": "x-p", "rate": NAN}),
    ("rate_inf", "rate", {"kind": "directional", "name": "a-p", "rate": INF}),
    ("rate_negative", "rate", {"kind": "directional", "name": "y-n", "rate": -0.002}),
    ("rate_too_fast", "rate", {"kind": "directional", "name": "x-p", "rate": 0.5}),
    ("max_displacement_nan", "max_displacement", {"kind": "directional", "name": "x-p",
                                                  "max_displacement": NAN}),
    ("max_displacement_negative", "max_displacement", {"kind": "directional", "name": "b-p",
                                                       "max_displacement": -0.1}),
    ("max_displacement_too_far", "max_displacement", {"kind": "directional", "name": "x-p",
                                                      "max_displacement": 0.5}),
    ("kind_unknown", "kind", {"kind": "drill"}),
    ("kind_empty", "kind", {"kind": ""}),
    ("name_unknown", "name", {"kind": "directional", "name": "up"}),
    ("name_z_n", "name", {"kind": "directional", "name": "z-n"}),
]


def test_every_bad_goal_is_refused_by_field_and_the_arm_stays_ready(procs):
    """A bad goal of every field, one after the other (the first, a NaN target, wedged the
    action server before goals were validated): each is accepted and at once aborted with a
    reason naming its field and value, the arm does not move, the node logs the refusal; then a
    good goal succeeds on the same node."""
    node = start_node(procs, "-p", "tool:=both")
    steps = [{"step": step, "goal": goal, "timeout_s": 10.0, "after_s": 0.2} for step, _, goal in BAD_GOALS]
    steps.append({"step": "good", "goal": {"kind": "screw_removal", "target": [0.0, 0.0, 0.0],
                                           "force": 18.0}})
    got = run_scenario(procs, steps, timeout_s=150)
    q_first = got[BAD_GOALS[0][0]]["q_last"]
    for step, field, goal in BAD_GOALS:
        r = got[step]
        assert r.get("status") == 6 and r["success"] is False, (step, json.dumps(r))   # ABORTED
        assert r["failure_reason"].startswith(f"invalid goal: {field} = "), (step, r["failure_reason"])
        assert r["duration"] == 0.0 and r["phases"] == [], (step, json.dumps(r))
        assert r["joint_states"] > 0, step                           # the node kept publishing
        assert r["q_spread"] == 0.0 and r["q_last"] == q_first, (step, r["q_spread"])  # nothing moved
        assert f"operation refused: {r['failure_reason']}" in node.output
    assert "force = nan: must be a finite number >= 0 N" in got["force_nan"]["failure_reason"]
    good = got["good"]
    assert good.get("success") and good["status"] == 4, (json.dumps(good), node.output[-3000:])
    assert procs_alive(node)


def procs_alive(proc) -> bool:
    return proc.popen.poll() is None
