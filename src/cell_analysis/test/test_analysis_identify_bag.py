"""cell-identify on bags written with cell_bag's writer: a session whose wrench is the statics of
the screwdriver's stages on the fixture (worked out here), with and without the sequencer's own
estimates, and the bags it must refuse."""
import json
import math

import numpy as np
import pytest

from cell_analysis.identify_bag import identify_bag
from cell_analysis.identify_cli import main
from cell_bag.writer import BagWriter
from cell_description.products import load_product

serialize_message = pytest.importorskip("rclpy.serialization").serialize_message
from fixture_msgs.msg import FixtureFault, PayloadEstimate, StageStatus, TrialMarker  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402

G = 9.81
OBJECT_IN_SENSOR = np.array([0.13, 0.0, 0.2])      # config/cell_geometry.yaml
FIXTURE = [(2.0, np.array([0.13, 0.0, 0.03])), (0.15, np.array([0.10, 0.02, 0.15]))]
NS = 1_000_000_000
T0 = 1_800_000_000 * NS


def reaction(masses):
    F, M = np.zeros(3), np.zeros(3)
    for m, r in masses:
        f = np.array([0.0, 0.0, m * G])
        F += f
        M += np.cross(r, f)
    return np.concatenate([F, M])


def _stamp(msg, t_ns):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), NS)
    return msg


def _wrench(w, t_ns):
    msg = WrenchStamped()
    (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z,
     msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z) = (float(v) for v in w)
    return _stamp(msg, t_ns)


def _diagnostics(sensor, t_ns):
    status = DiagnosticStatus(name="ft_sensor: DynPick", message="streaming")
    status.values = [KeyValue(key="rate_hz_target", value="50"),
                     KeyValue(key="range_min", value=",".join(f"{v:.6g}" for v in sensor[0])),
                     KeyValue(key="range_max", value=",".join(f"{v:.6g}" for v in sensor[1]))]
    return _stamp(DiagnosticArray(status=[status]), t_ns)


def write_session(bag_dir, *, estimates=True, baseline=True, markers=True, wrench=True, heavier=None,
                  sensor=None, report_range=True):
    """Empty fixture 2 s (baseline), then per stage: 'running', 3 s at rest, one 1 s trial that
    pushes 18 N, 'done'. ``heavier``: {stage: extra kg at the file CoG}. ``sensor``: (low, high)
    the sensor's range: the stream is clipped to it (the sensor reads its limit beyond) and, with
    ``report_range``, the ft_sensor node's diagnostics report it once a second."""
    product = load_product("screwdriver")
    rng = np.random.default_rng(5)
    w = BagWriter(bag_dir).open()
    w.add_topic("/ft_sensor/wrench", "geometry_msgs/msg/WrenchStamped")
    w.add_topic("/cell/trial", "fixture_msgs/msg/TrialMarker")
    w.add_topic("/cell/stage_status", "fixture_msgs/msg/StageStatus")
    w.add_topic("/cell/payload_estimate", "fixture_msgs/msg/PayloadEstimate")
    w.add_topic("/cell/ft_baseline", "geometry_msgs/msg/WrenchStamped")
    w.add_topic("/fixture/fault", "fixture_msgs/msg/FixtureFault")
    w.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
    t = T0
    noise = np.array([0.02] * 3 + [0.002] * 3)

    def stream(masses, seconds, push=False):
        nonlocal t
        for _ in range(int(seconds * 50)):
            x = reaction(masses) + rng.normal(0, 1, 6) * noise
            if push:
                x = x + np.array([0.0, 0.0, 18.0, 0.0, -18.0 * 0.2, 0.3])
            if sensor is not None:
                x = np.clip(x, sensor[0], sensor[1])
                if report_range and (t - T0) % NS == 0:
                    w.write("/diagnostics", serialize_message(_diagnostics(sensor, t)), t)
            if wrench:
                w.write("/ft_sensor/wrench", serialize_message(_wrench(x, t)), t)
            t += NS // 50

    stream(FIXTURE, 2.0)
    if baseline:
        b = reaction(FIXTURE)
        w.write("/cell/ft_baseline", serialize_message(_wrench(b, t)), t)
    truth = {}
    for s, st in enumerate(product.stages):
        mass = st.mass + (heavier or {}).get(s, 0.0)
        truth[s] = mass
        load = FIXTURE + [(mass, OBJECT_IN_SENSOR + np.asarray(st.cog))]
        if markers:
            w.write("/cell/stage_status", serialize_message(_stamp(StageStatus(
                object="screwdriver", stage=s, state="running"), t)), t)
        window_start = t + NS
        stream(load, 3.0)
        if estimates:
            est = _stamp(PayloadEstimate(object="screwdriver", stage=s, accepted=True, mass_kg=mass), t)
            est.window_start.sec, est.window_start.nanosec = divmod(window_start, NS)
            est.window_end.sec, est.window_end.nanosec = divmod(t - NS // 50, NS)
            w.write("/cell/payload_estimate", serialize_message(est), t)
        if markers:
            w.write("/cell/trial", serialize_message(_stamp(TrialMarker(
                object="screwdriver", kind="operation", name="removal", trial=0, active=True, stage=s), t)), t)
        stream(load, 1.0, push=True)
        if markers:
            w.write("/cell/trial", serialize_message(_stamp(TrialMarker(
                object="screwdriver", kind="operation", name="removal", trial=0, active=False, stage=s), t)), t)
        if s == 1:    # hand 2 loses its vacuum between trials: a weak hand
            w.write("/fixture/fault", serialize_message(_stamp(FixtureFault(
                active=True, hand_id=2, code="vacuum_lost"), t)), t)
        stream(load, 0.5)
        if markers:
            w.write("/cell/stage_status", serialize_message(_stamp(StageStatus(
                object="screwdriver", stage=s, state="done"), t)), t)
    w.close()
    return product, truth


@pytest.mark.parametrize("estimates", [True, False], ids=["sequencer windows", "searched windows"])
def test_every_stage_weighed_again_from_the_bag(tmp_path, estimates):
    product, truth = write_session(tmp_path / "bag", estimates=estimates, heavier={2: 0.1})
    result = identify_bag(tmp_path / "bag")
    assert [e.stage for e in result.estimates] == [0, 1, 2, 3]
    for e in result.estimates:
        st = product.stages[e.stage]
        assert e.accepted, e.reason
        assert abs(e.mass_kg - truth[e.stage]) < max(5 * e.mass_sigma_kg, 1e-3)
        assert math.hypot(e.cog_m[0] - st.cog[0], e.cog_m[1] - st.cog[1]) < 1e-3
        assert e.file_mass_kg == st.mass
    # stage 2 weighs 0.1 kg more than its file: what was removed before it looks 0.1 kg lighter
    removed = [e.removed_mass_kg for e in result.estimates]
    assert math.isnan(removed[0])
    assert removed[2] == pytest.approx(product.stages[1].mass - truth[2], abs=3e-3)
    assert removed[3] == pytest.approx(truth[2] - product.stages[3].mass, abs=3e-3)
    assert result.weak_hands == [2]
    assert len(result.online) == (4 if estimates else 0)


def test_the_cli_table_and_json(tmp_path, capsys):
    write_session(tmp_path / "bag", heavier={1: 0.2})
    out = tmp_path / "ident.json"
    assert main([str(tmp_path / "bag"), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    rows = [line.split() for line in text.splitlines() if line.split() and line.split()[0].isdigit()]
    assert [r[0] for r in rows] == ["0", "1", "2", "3"]
    assert "+41.2" in text                 # stage 1: 0.685 kg against the file's 0.485 kg
    doc = json.loads(out.read_text())
    rep = doc["bags"][0]["repair_input"]
    assert set(rep["stages"]) == {"0", "1", "2", "3"}
    assert rep["stages"]["1"]["mass_kg"] == pytest.approx(0.685, abs=3e-3)
    assert rep["weak_hands"] == [2]


@pytest.mark.parametrize("what, message", [
    ("wrench", "no wrench samples"),
    ("markers", "no stage markers"),
    ("baseline", "no empty-fixture baseline"),
])
def test_bags_it_cannot_use_are_refused_naming_why(tmp_path, capsys, what, message):
    kwargs = {what: False}
    if what == "markers":
        kwargs["estimates"] = False
    write_session(tmp_path / "bag", **kwargs)
    assert main([str(tmp_path / "bag")]) == 1
    err = capsys.readouterr().err
    assert message in err and str(tmp_path / "bag") in err


def test_a_baseline_given_by_hand(tmp_path, capsys):
    write_session(tmp_path / "bag", baseline=False)
    base = [str(v) for v in reaction(FIXTURE)]
    assert main([str(tmp_path / "bag"), "--baseline", *base]) == 0
    assert "accepted" in capsys.readouterr().out


#: the DynPick's range at the emulator's sensitivities, by hand: counts 0 and 0x3FFF about 8192
SENS = (24.9, 24.6, 24.5, 1664.7, 1639.7, 1638.0)
DYNPICK = (np.array([-8192 / v for v in SENS]), np.array([8191 / v for v in SENS]))


@pytest.mark.parametrize("reported", [True, False], ids=["range in the bag", "DynPick default"])
def test_a_saturated_window_is_refused_from_the_bag(tmp_path, capsys, reported):
    """Stage 0 1.5 kg heavier: M_y about the sensor beyond -5 N*m, the sensor reads its limit;
    refused as saturated, whether the bag carries the sensor's range or the DynPick's is assumed."""
    product, truth = write_session(tmp_path / "bag", heavier={0: 1.5}, sensor=DYNPICK, report_range=reported)
    result = identify_bag(tmp_path / "bag")
    by_stage = {e.stage: e for e in result.estimates}
    assert by_stage[0].code == "saturated", by_stage[0].reason
    assert "My reads -4.996 N*m" in by_stage[0].reason
    source = "ft_sensor: DynPick diagnostics in the bag" if reported else "the DynPick's default sensitivities"
    assert source in by_stage[0].reason
    assert any("no F/T measuring range in the bag" in n for n in result.notes) is not reported
    for s in (1, 2, 3):
        assert by_stage[s].accepted, by_stage[s].reason
    assert "0" not in result.repair_input()["stages"]          # the planner keeps the file's there
    # the CLI says the same, and a range given by hand replaces the bag's
    assert main([str(tmp_path / "bag")]) == 0
    assert "saturated: My" in capsys.readouterr().out
    # half the sensitivity: twice the range, the clipped stream no longer at its end: a wrong
    # range hides the saturation (stage 0 weighed 85 mm off), which is why it must be the sensor's
    wide = [str(v / 2) for v in SENS]
    assert main([str(tmp_path / "bag"), "--ft-sensitivities", *wide]) == 0
    assert "saturated:" not in capsys.readouterr().out
    with pytest.raises(SystemExit) as bad:
        main([str(tmp_path / "bag"), "--ft-sensitivities", "1", "2", "3", "4", "5", "0"])
    assert bad.value.code == 2 and "--ft-sensitivities: sensitivities: sensitivity of tz must be finite and > 0" \
        in capsys.readouterr().err
