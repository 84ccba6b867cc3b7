"""repair.measured: M.json checks (each names the file, field and value) and the mass properties of
the stages still to come (measured, carried forward, or the file's)."""
import json

import numpy as np
import pytest

from fixture_planner_node.repair import MeasuredError, measured_from_dict, read_measured
from fixture_planner_node.repair.measured import stage_properties


@pytest.fixture
def screwdriver(evaluators):
    return evaluators.get("screwdriver").product


def test_index_and_name_keys_and_a_cog_without_height(screwdriver):
    st1 = screwdriver.stages[1]
    m = measured_from_dict({"stages": {"1": {"mass_kg": 0.5, "cog_m": [0.07, -0.03]},
                                       "motor_removed": {"mass_kg": 0.3, "cog_m": [0.05, -0.06, 0.02]}},
                            "weak_hands": [2]}, screwdriver)
    assert sorted(m.stages) == [1, 2] and m.weak_hands == [2]
    mass, cog = m.stages[1]
    assert mass == 0.5 and cog[2] == pytest.approx(st1.cog[2])   # z from the file
    assert list(m.stages[2][1]) == [0.05, -0.06, 0.02]


@pytest.mark.parametrize("data,needle", [
    ({"stages": {"2": {"mass_kg": 0.0, "cog_m": [0.05, -0.06]}}}, "stages.2.mass_kg: must be > 0 kg (got 0.0)"),
    ({"stages": {"2": {"mass_kg": -0.3, "cog_m": [0.05, -0.06]}}}, "stages.2.mass_kg: must be > 0 kg (got -0.3)"),
    ({"stages": {"2": {"mass_kg": 3.2, "cog_m": [0.05, -0.06]}}}, "stages.2.mass_kg: 3.2 kg is more than 10 times"),
    ({"stages": {"7": {"mass_kg": 0.3, "cog_m": [0.05, -0.06]}}}, "stages.7: not a stage of the product"),
    ({"stages": {"lid_off": {"mass_kg": 0.3, "cog_m": [0.05, -0.06]}}}, "stages.lid_off: not a stage"),
    ({"stages": {"2": {"mass_kg": 0.3, "cog_m": [50.0, -60.0]}}}, "stages.2.cog_m: [50.0, -60.0] m lies outside"),
    ({"stages": {"2": {"mass_kg": 0.3, "cog_m": [0.05]}}}, "stages.2.cog_m"),
    ({"stages": {"2": {"mass_kg": "0.3", "cog_m": [0.05, -0.06]}}}, "stages.2.mass_kg"),
    ({"stages": {"2": {"mass_kg": 0.3, "cog_m": [0.05, -0.06]}}, "weak_hands": [4]},
     "weak_hands.0: the layout has no hand 4"),
    ({"stages": {}, "weak_hands": [2, 2]}, "weak_hands.1: hand 2 is given twice"),
    ({"stages": {}, "weak_hand": [2]}, "weak_hand"),
    ({"stage": {}}, "stages"),
    ([1, 2], "must be a JSON object"),
])
def test_bad_measurements_are_refused_with_file_field_and_value(screwdriver, data, needle):
    with pytest.raises(MeasuredError) as exc:
        measured_from_dict(data, screwdriver, source="M.json")
    assert str(exc.value).startswith("M.json") and needle in str(exc.value)


def test_malformed_json_file(screwdriver, tmp_path):
    p = tmp_path / "M.json"
    p.write_text('{"stages": {"1": ')
    with pytest.raises(MeasuredError, match=r"M.json: not valid JSON"):
        read_measured(p, screwdriver)
    with pytest.raises(MeasuredError, match=r"cannot read"):
        read_measured(tmp_path / "missing.json", screwdriver)


def test_unmeasured_later_stages_keep_the_measured_excess_and_its_first_moment(screwdriver):
    s1, s2, s3 = screwdriver.stages[1], screwdriver.stages[2], screwdriver.stages[3]
    c1 = np.array([0.075, -0.03, 0.02])
    m = measured_from_dict({"stages": {"1": {"mass_kg": 0.60, "cog_m": list(c1)}}}, screwdriver)
    props = stage_properties(screwdriver, m, 1, "discrepancy")
    assert [p.index for p in props] == [1, 2, 3]
    assert props[0].source == "measured" and props[0].mass_kg == 0.60
    # by hand: an excess of 0.60 - M_1 kg at the point that keeps the measured first moment
    dm = 0.60 - s1.mass
    dmc = 0.60 * c1 - s1.mass * np.asarray(s1.cog)
    for p, st in zip(props[1:], (s2, s3)):
        assert p.mass_kg == pytest.approx(st.mass + dm)
        assert np.allclose(p.cog_m, (st.mass * np.asarray(st.cog) + dmc) / (st.mass + dm))
        assert p.source.startswith("propagated from stage 1")
    # propagate: file leaves them as the file says; a stage measured later wins over the propagation
    props = stage_properties(screwdriver, m, 2, "file")
    assert [(p.mass_kg, p.source) for p in props] == [(s2.mass, "file"), (s3.mass, "file")]
    m2 = measured_from_dict({"stages": {"1": {"mass_kg": 0.6, "cog_m": list(c1)},
                                        "3": {"mass_kg": 0.3, "cog_m": [0.06, -0.06, 0.02]}}}, screwdriver)
    assert stage_properties(screwdriver, m2, 2)[1].mass_kg == 0.3


def test_a_measured_deficit_scales_the_later_stages_instead_of_subtracting(screwdriver):
    """-40 % at stage 0: subtracting 0.4 M_0 from the lighter later stages left stage 3 a few
    grams with its CoG clipped to the part's box; the product is taken as 0.6 x lighter."""
    s0 = screwdriver.stages[0]
    offset = np.array([0.004, -0.002, 0.0])
    c0 = np.asarray(s0.cog) + offset
    m = measured_from_dict({"stages": {"0": {"mass_kg": 0.6 * s0.mass, "cog_m": list(c0)}}}, screwdriver)
    props = stage_properties(screwdriver, m, 1, "discrepancy")
    for p in props:
        st = screwdriver.stages[p.index]
        assert p.mass_kg == pytest.approx(0.6 * st.mass)
        # by hand: the measured first-moment offset 0.6 M_0 x offset over the stage's 0.6 M_s
        assert np.allclose(p.cog_m, np.asarray(st.cog) + s0.mass / st.mass * offset)
        assert "scaled by 0.600" in p.source
    # continuous through no deficit: a CoG shift alone gives the excess rule's CoG
    m = measured_from_dict({"stages": {"0": {"mass_kg": s0.mass, "cog_m": list(c0)}}}, screwdriver)
    for p in stage_properties(screwdriver, m, 1, "discrepancy"):
        st = screwdriver.stages[p.index]
        assert np.allclose(p.cog_m, np.asarray(st.cog) + s0.mass / st.mass * offset)


def test_a_done_stage_alone_is_carried_forward(screwdriver):
    m = measured_from_dict({"stages": {"0": {"mass_kg": screwdriver.stages[0].mass,
                                             "cog_m": list(screwdriver.stages[0].cog)}}}, screwdriver)
    props = stage_properties(screwdriver, m, 2)
    # no discrepancy measured: the file's values come back
    for p in props:
        st = screwdriver.stages[p.index]
        assert p.mass_kg == pytest.approx(st.mass) and np.allclose(p.cog_m, st.cog)
    assert json.loads(json.dumps([p.to_dict() for p in props]))[0]["index"] == 2
