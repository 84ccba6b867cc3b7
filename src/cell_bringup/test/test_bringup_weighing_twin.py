"""The sequencer's weighing (cell_bringup.weighing) on the MuJoCo twin, no ROS: the F/T stream is
the twin's sensor under the fixture as the DynPick emulator quantises it (14-bit counts, its
noise), fed to the Weigher on a simulated clock; the truth is the twin's (its stage specs).

- A window where the sensor saturates (the screwdriver at 2.5 x its mass, CoG 25 mm +x: the
  campaign's hard scenario) is refused ``saturated``; unchecked it reads the CoG tens of mm off.
- A repair applied with the hand-over (cell_bringup.repair_procedure, the hooks here act on the
  twin) that moves a hand takes the empty-fixture baseline again while the arm holds the product
  clear; the later stages then weigh within 2 mm of the truth, where the stale baseline is off.
"""
import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from cell_analysis.identification import SensorRange, estimate_payload, sensor_T_object, up_in_sensor
from cell_description.geometry import load_cell_geometry
from cell_description.products import load_product
from ft_sensor_node import dynpick_protocol as proto
from ft_sensor_node.sim.dynpick_emulator import DEFAULT_SENSITIVITIES as SENS

from cell_bringup.repair_procedure import apply_repair
from cell_bringup.weighing import Weigher

cell_twin = pytest.importorskip("cell_twin")
from cell_twin.scenario import scenario_from_dict  # noqa: E402
from cell_twin.simulated_cell import stage_specs, twin_geometry  # noqa: E402
from cell_twin.spec import TwinConfig, hands_from_layout  # noqa: E402
from cell_twin.twin import CellTwin  # noqa: E402

LAYOUT = json.loads((Path(__file__).parents[2] / "fixture_planner_node" / "examples" /
                     "screwdriver_layout.json").read_text())
RATE_HZ = 50.0
NOISE = np.array([0.02] * 3 + [0.002] * 3)          # the simulated cell's emulator noise (N, N*m)
#: the DynPick's range at the emulator's sensitivities, by hand: counts 0 and 0x3FFF, 8192 zero
DYNPICK = SensorRange([-8192 / s for s in SENS], [8191 / s for s in SENS], "the DynPick emulator")


def _cog_off_mm(est, spec):
    return 1000.0 * math.hypot(est.cog_m[0] - spec.cog_obj[0], est.cog_m[1] - spec.cog_obj[1])


class TwinCell:
    """The twin with the product at a stage on a layout, its F/T stream into a Weigher, and the
    repair's hooks (RepairHooks) acting on it: the Hand-E's weld on the product, the vents, the
    lift, the hands relocated under the held product, the place, the grip."""

    def __init__(self, product, specs, layout, stage, sensor_range=DYNPICK, seed=0):
        self.product, self.specs = product, specs
        self.geometry = load_cell_geometry()
        self.config = TwinConfig.default()
        self.rng = np.random.default_rng(seed)
        self.t = 0.0
        self.layout = layout
        self.twin = None
        self.product_on = False            # the simulated cell reads the empty fixture until then
        self.stage = stage
        self.weigher = Weigher(product, sensor_T_object(self.geometry), up_in_sensor(self.geometry),
                               window_s=1.0, attempts=3, sleep=self.sleep, clock=lambda: self.t,
                               sensor_range=sensor_range)
        self.place(stage)

    # --- the world ------------------------------------------------------------------------
    def place(self, stage):
        """Set the product up at ``stage`` on the current layout and grip (a cell/reposition)."""
        self.stage = stage
        self.twin = CellTwin(self.specs[stage], hands_from_layout(self.layout, self.config),
                             twin_geometry(self.geometry), self.config)

    def grip(self):
        for h in self.twin.hands:
            self.twin.set_vacuum(h.id, True)
        self.product_on = True
        self.sleep(1.0)

    def reading(self):
        w = self.twin.sensor_wrench6() if self.product_on else self.twin.empty_fixture_wrench()
        counts = proto.wrench_to_counts(w + self.rng.normal(0.0, 1.0, 6) * NOISE, SENS)
        return np.array(proto.counts_to_wrench(counts, SENS))

    def sleep(self, seconds):
        """Time passes: the twin steps and the sensor samples at 50 Hz into the weigher's buffer."""
        for _ in range(max(1, int(round(seconds * RATE_HZ)))):
            self.twin.settle(1.0 / RATE_HZ)
            self.t += 1.0 / RATE_HZ
            self.weigher.buffer.add(int(self.t * 1e9), self.reading())

    def _move_tool(self, dz, steps=20):
        pos, quat = self.twin.tool_pose()
        for k in range(1, steps + 1):
            self.twin.set_tool_pose(pos + np.array([0.0, 0.0, dz * k / steps]), quat)
            self.sleep(0.05)

    # --- RepairHooks -------------------------------------------------------------------------
    def arm(self, kind, target, direction=(0.0, 0.0, 0.0), max_displacement=0.0):
        if kind == "product_hold":
            self.twin.set_tool_pose(self.twin.point_world(target), (1.0, 0.0, 0.0, 0.0))
            self.twin.grasp("object")
        elif kind == "product_lift":
            self._move_tool(max_displacement)
        elif kind == "product_place":
            self._move_tool(-self.lifted)
        elif kind == "product_release":
            self.twin.release()
            self.sleep(0.5)
        else:
            raise AssertionError(kind)
        if kind == "product_lift":
            self.lifted = max_displacement

    def fixture_release(self):
        for h in self.twin.hands:
            self.twin.set_vacuum(h.id, False)
        self.sleep(0.2)

    def publish_layout(self, layout):
        self.layout = layout

    def fixture_apply(self, layout):
        self.twin.relocate_hands(hands_from_layout(layout, self.config))

    def fixture_grip(self):
        for h in self.twin.hands:
            self.twin.set_vacuum(h.id, True)
        self.sleep(0.5)

    def record_baseline(self):
        self.sleep(0.5)                     # the sequencer's stationary_s
        b = self.weigher.retake_baseline("after the repair")
        return f"new baseline from {b.sample_count} samples"


@pytest.fixture(scope="module")
def screwdriver():
    return load_product("screwdriver")


def test_a_saturated_weighing_is_refused_where_unchecked_it_reads_the_cog_far_off(screwdriver):
    """The campaign's hard scenario: 2.5 x the mass, CoG 25 mm +x. With the fixture's own -2.96
    N*m, stage 0 puts about -6.1 N*m on M_y, beyond the DynPick's -5.0: the sensor reads its limit."""
    hard = scenario_from_dict({"format_version": 1, "product": "screwdriver",
                               "stages": {i: {"mass_scale": 2.5, "cog_offset_m": [0.025, 0.0, 0.0]} for i in range(4)}})
    specs = stage_specs(screwdriver, hard)
    cell = TwinCell(screwdriver, specs, LAYOUT, 0)
    cell.weigher.record_baseline()                         # empty fixture: in range
    cell.grip()
    assert cell.twin.sensor_wrench6()[4] < DYNPICK.low[4] - 0.5      # the load itself: beyond the range
    est, fault = cell.weigher.weigh(0)
    assert est.code == "saturated" and fault == "", est.reason
    assert est.reason.startswith("saturated: My reads -4.996 N*m"), est.reason
    # the same window without the range: accepted, the mass right, the CoG tens of mm off
    stamps, samples = cell.weigher.buffer.between(cell.t - 1.0, cell.t)
    blind = estimate_payload(samples, cell.weigher.baseline, cell.weigher.sensor_T_object, stage=0,
                             up_sensor=cell.weigher.up, file_cog_m=tuple(specs[0].cog_obj))
    assert blind.accepted and abs(blind.mass_kg - specs[0].mass_kg) / specs[0].mass_kg < 0.01
    assert _cog_off_mm(blind, specs[0]) > 50.0
    # stage 2 is lighter: in range, weighed within 2 mm and 2 %
    cell.place(2)
    cell.grip()
    est, _ = cell.weigher.weigh(2)
    assert est.accepted, est.reason
    assert _cog_off_mm(est, specs[2]) < 2.0 and abs(est.mass_kg / specs[2].mass_kg - 1.0) < 0.02


def test_after_a_repair_that_moves_a_hand_the_later_stages_weigh_against_a_new_baseline(screwdriver):
    specs = stage_specs(screwdriver)
    moved = copy.deepcopy(LAYOUT)
    moved["hands"][1]["position"][0] += 0.03               # hand 2 moves 30 mm along x
    cell = TwinCell(screwdriver, specs, LAYOUT, 1)
    first = cell.weigher.record_baseline()                 # the empty fixture on the first layout
    cell.grip()
    est1, _ = cell.weigher.weigh(1)
    assert est1.accepted and _cog_off_mm(est1, specs[1]) < 2.0, est1.reason
    out = apply_repair(cell, screwdriver, 1, moved, lift_m=0.02)
    assert out.success, out.summary()
    assert out.baseline.startswith("new baseline from"), out.baseline
    new = cell.weigher.baseline
    # the fixture's own moment moved with its hand (a pad's weight 30 mm further along x)
    assert abs(new.wrench[4] - first.wrench[4]) > 0.01
    np.testing.assert_allclose(new.wrench, cell.twin.empty_fixture_wrench(), atol=0.01)
    for stage in (2, 3):
        cell.place(stage)
        cell.grip()
        est, fault = cell.weigher.weigh(stage)
        assert est.accepted and fault == "", est.reason
        off = _cog_off_mm(est, specs[stage])
        stamps, samples = cell.weigher.buffer.between(est.window_start_ns / 1e9 - 1e-6, est.window_end_ns / 1e9)
        stale = estimate_payload(samples, first, cell.weigher.sensor_T_object, stage=stage, up_sensor=cell.weigher.up,
                                 file_cog_m=tuple(specs[stage].cog_obj))
        print(f"stage {stage}: CoG {off:.2f} mm off with the new baseline, {_cog_off_mm(stale, specs[stage]):.2f} mm "
              f"with the stale one")
        assert off < 2.0 and abs(est.mass_kg / specs[stage].mass_kg - 1.0) < 0.02
        assert _cog_off_mm(stale, specs[stage]) > 3.0          # what the stale baseline would give


def test_a_refused_baseline_after_a_repair_refuses_the_later_weighings(screwdriver):
    specs = stage_specs(screwdriver)
    cell = TwinCell(screwdriver, specs, LAYOUT, 1)
    cell.weigher.record_baseline()
    cell.grip()
    shaking = cell.reading

    def shaken():                                          # the fixture keeps swinging: never at rest
        return shaking() + np.array([0.0, 0.0, 0.5 * math.sin(40.0 * cell.t), 0.0, 0.0, 0.0])

    cell.reading = shaken
    moved = copy.deepcopy(LAYOUT)
    moved["hands"][1]["position"][0] += 0.03
    out = apply_repair(cell, screwdriver, 1, moved, lift_m=0.02)
    assert out.success and out.baseline.startswith("no new baseline: the empty-fixture baseline after the "
                                                   "repair was refused (empty-fixture baseline refused: "
                                                   "not_stationary"), out.baseline
    cell.reading = shaking
    cell.place(2)
    cell.grip()
    est, fault = cell.weigher.weigh(2)
    assert est.code == "no_baseline" and "the one before is stale" in est.reason and fault == ""
