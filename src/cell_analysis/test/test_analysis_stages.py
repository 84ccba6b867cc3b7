"""TrialMarker.stage: bags recorded with it (new) and without it (before it existed, old).

The same session written both ways must give the same tables; a new bag's trials carry their
stage, and trials are keyed by it (a trial index reused in another stage is another trial)."""
import numpy as np
import pytest

from analysis_bag_writer import TrialPlan, synth_session, write_bag, write_bag_rclpy
from cell_analysis import analyse_bags, read_bag
from cell_analysis.bag_reader import Marker
from cell_analysis.tables import render_report
from cell_analysis.trials import pair_markers

pytestmark = pytest.mark.filterwarnings("ignore::cell_analysis.errors.CellAnalysisWarning")


def _protocol():
    """Screw removals at stage 0 and, with the same location indices, at stage 2; dis-1 at
    stage 0, dis-2 at stage 1; directional tests at stage 0."""
    plans = [TrialPlan("screwdriver", "operation", "removal", loc, (20.0 + loc, 1.0, -11.0), (0.3, 2.2, 0.4),
                       duration_s=1.0, rest_before_s=0.6, stage=0) for loc in range(3)]
    plans += [TrialPlan("screwdriver", "operation", "dis-1", i, (1.2, 1.7, 7.4 + 0.1 * i), (0.24, 0.24, 0.3),
                        duration_s=1.0, rest_before_s=0.6, stage=0) for i in range(2)]
    plans += [TrialPlan("screwdriver", "directional", d, i, (30.0 + i, 5.0, 10.0), (0.5, 4.0 + i, 0.8),
                        duration_s=1.0, rest_before_s=0.6, stage=0) for d in ("x-p", "a-n") for i in range(2)]
    plans += [TrialPlan("screwdriver", "operation", "dis-2", i, (1.4, 3.3, 13.4), (0.55, 0.37, 0.06),
                        duration_s=1.0, rest_before_s=0.6, stage=1) for i in range(2)]
    plans += [TrialPlan("screwdriver", "operation", "removal", loc, (30.0 + loc, 1.0, -11.0), (0.3, 2.2, 0.4),
                        duration_s=1.0, rest_before_s=0.6, stage=2) for loc in range(2)]
    return plans


def test_new_bags_carry_the_stage_and_old_ones_say_unknown(tmp_path):
    session = synth_session(_protocol(), seed=21)
    new = read_bag(write_bag(tmp_path / "new.mcap", session, with_stage=True))
    old = read_bag(write_bag(tmp_path / "old.mcap", session))
    assert [m.stage for m in new.markers] == [m["stage"] for m in session.markers]
    assert {m.stage for m in old.markers} == {None}
    strip = [(m.stamp_ns, m.object, m.kind, m.name, m.trial, m.active) for m in new.markers]
    assert strip == [(m.stamp_ns, m.object, m.kind, m.name, m.trial, m.active) for m in old.markers]
    assert np.array_equal(new.wrench, old.wrench) and new.warnings == old.warnings == []
    report = analyse_bags([tmp_path / "new.mcap"]).to_dict()
    by_name = {}
    for t in report["trials"]:
        by_name.setdefault(t["name"], set()).add(t["stage"])
    assert by_name == {"removal": {0, 2}, "dis-1": {0}, "dis-2": {1}, "x-p": {0}, "a-n": {0}}
    assert {t["stage"] for t in analyse_bags([tmp_path / "old.mcap"]).to_dict()["trials"]} == {None}


def test_stages_key_the_screw_locations(tmp_path):
    """Location 0 at stage 0 and location 0 at stage 2 are two screws: five locations, no repeat.
    Without stages (an old bag) they are one location recorded twice, as before."""
    plans = _protocol()
    session = synth_session(plans, seed=22)
    new = analyse_bags([write_bag(tmp_path / "new.mcap", session, with_stage=True)])
    old = analyse_bags([write_bag(tmp_path / "old.mcap", session)])
    removal = [p for p in plans if p.name == "removal"]
    fx = np.array([p.force[0] for p in removal])
    assert new.objects["screwdriver"].operations["removal"].n_trials == 5
    assert new.objects["screwdriver"].operations["removal"].mean["Fx"] == pytest.approx(fx.mean(), abs=0.1)
    assert not any("more than once" in w for w in new.warnings)
    by_loc = {loc: fx[[p.trial == loc for p in removal]].mean() for loc in range(3)}
    assert old.objects["screwdriver"].operations["removal"].n_trials == 3
    assert old.objects["screwdriver"].operations["removal"].mean["Fx"] == pytest.approx(
        np.mean(list(by_loc.values())), abs=0.1)
    assert any("more than once" in w and "trial 0" in w for w in old.warnings)


def test_same_tables_from_old_and_new_bags_when_each_name_belongs_to_one_stage(tmp_path):
    """The cell's own protocol (each operation in one stage, as the built-in products have it):
    the stage changes nothing in the tables."""
    plans = [p for p in _protocol() if not (p.name == "removal" and p.stage == 2)]
    session = synth_session(plans, seed=23)
    new = analyse_bags([write_bag(tmp_path / "new.mcap", session, with_stage=True)])
    old = analyse_bags([write_bag(tmp_path / "old.mcap", session)])
    assert render_report(new) == render_report(old)
    assert new.to_dict()["objects"] == old.to_dict()["objects"]
    assert new.warnings == old.warnings


def test_bag_written_like_a_ros_recorder_with_stages(tmp_path):
    pytest.importorskip("rclpy")
    marker = pytest.importorskip("fixture_msgs.msg").TrialMarker
    if "stage" not in marker.get_fields_and_field_types():
        pytest.skip("the installed fixture_msgs predates TrialMarker.stage")
    session = synth_session(_protocol(), seed=24)
    ros = read_bag(write_bag_rclpy(tmp_path / "ros.mcap", session))
    assert [m.stage for m in ros.markers] == [m["stage"] for m in session.markers]
    assert not ros.warnings


def test_a_trial_does_not_pair_across_stages():
    ms = 1_000_000
    markers = [Marker(0, "shaver", "operation", "dis-1", 0, True, 0),
               Marker(100 * ms, "shaver", "operation", "dis-1", 0, False, 1)]
    specs, notes = pair_markers(markers, "b.mcap")
    assert specs == []
    text = "\n".join(notes)
    assert "shaver stage 1 operation 'dis-1' trial 0: end marker" in text
    assert "shaver stage 0 operation 'dis-1' trial 0: start marker" in text


def test_the_builtin_marker_definition_reads_both_layouts():
    """A schema-less bag: markers are decoded with the built-in definition (with stage), or the
    one without it where the bytes end before a stage."""
    from mcap_ros2._dynamic import serialize_dynamic

    from analysis_bag_writer import TRIAL_MARKER_DEF, TRIAL_MARKER_STAGE_DEF
    from cell_analysis.bag_reader import TRIAL_TYPE, _TopicDecoder

    msg = {"header": {"stamp": {"sec": 1, "nanosec": 2}, "frame_id": ""}, "object": "shaver",
           "kind": "operation", "name": "dis-1", "trial": 3, "active": True}
    old = serialize_dynamic(TRIAL_TYPE, TRIAL_MARKER_DEF)[TRIAL_TYPE](msg)
    new = serialize_dynamic(TRIAL_TYPE, TRIAL_MARKER_STAGE_DEF)[TRIAL_TYPE](dict(msg, stage=2))
    decode = _TopicDecoder("b", "/cell/trial", TRIAL_TYPE, [])._builtin_decoder()
    assert decode(new).stage == 2 and decode(new).trial == 3
    assert getattr(decode(old), "stage", None) is None and decode(old).name == "dis-1"
