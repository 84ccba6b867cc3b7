"""What saturates the DynPick, and what a stale empty-fixture baseline costs (issue #17).

On the MuJoCo twin (no ROS), the screwdriver on the example layout
(src/fixture_planner_node/examples/screwdriver_layout.json), the F/T stream as the DynPick
emulator makes it (the twin's wrench, its noise, 14-bit counts at its default sensitivities):

1. Per stage, as the file says and in the campaign's hard scenario (2.5 x the mass, CoG 25 mm
   +x): the true M_y on the sensor against its range, and the weighing with the range checked
   (refused `saturated`) and without (the CoG from the clipped moment).
2. A repair that moves hand 2 (15, 30, 50 mm along x; 30 mm along y) or swaps its model: each
   stage weighed on the new layout against the baseline taken again (the hand-over's) and against
   the stale one (the first layout's empty fixture).

    .venv/bin/python benchmarks/identification_range_baseline.py
"""
from __future__ import annotations

import copy
import json
import math
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NOISE = np.array([0.02] * 3 + [0.002] * 3)


def main() -> None:
    from cell_analysis.identification import Baseline, SensorRange, estimate_payload, sensor_T_object, up_in_sensor
    from cell_description.geometry import load_cell_geometry
    from cell_description.products import load_product
    from cell_twin.scenario import scenario_from_dict
    from cell_twin.simulated_cell import stage_specs, twin_geometry
    from cell_twin.spec import TwinConfig, hands_from_layout
    from cell_twin.twin import CellTwin
    from ft_sensor_node import dynpick_protocol as proto
    from ft_sensor_node.sim.dynpick_emulator import DEFAULT_SENSITIVITIES as SENS

    t_start = time.monotonic()
    product, geo, cfg = load_product("screwdriver"), load_cell_geometry(), TwinConfig.default()
    layout = json.loads((ROOT / "src/fixture_planner_node/examples/screwdriver_layout.json").read_text())
    S_T_O, up = sensor_T_object(geo), up_in_sensor(geo)
    low, high = proto.measuring_range(SENS)
    rng_ = SensorRange(low, high, "DynPick emulator")
    rng = np.random.default_rng(0)

    def stream(w, n=50):
        return np.array([proto.counts_to_wrench(proto.wrench_to_counts(w + rng.normal(0, 1, 6) * NOISE, SENS), SENS)
                         for _ in range(n)])

    def held(spec, lay):
        twin = CellTwin(spec, hands_from_layout(lay, cfg), twin_geometry(geo), cfg)
        for h in twin.hands:
            twin.set_vacuum(h.id, True)
        twin.settle(1.0)
        return twin

    def off_mm(est, spec):
        return 1000.0 * math.hypot(est.cog_m[0] - spec.cog_obj[0], est.cog_m[1] - spec.cog_obj[1])

    print(f"DynPick range at the emulator's sensitivities: M_y {low[4]:.3f} .. {high[4]:.3f} N*m, "
          f"F_z {low[2]:.1f} .. {high[2]:.1f} N; 'near': 1 % of the span ({0.01 * (high[4] - low[4]):.3f} N*m)\n")
    print("1. saturation")
    print("| case | stage | mass [kg] | M_y on the sensor [N*m] | range checked | CoG off unchecked [mm] |")
    print("|---|---|---|---|---|---|")
    hard = scenario_from_dict({"format_version": 1, "product": "screwdriver",
                               "stages": {i: {"mass_scale": 2.5, "cog_offset_m": [0.025, 0.0, 0.0]} for i in range(4)}})
    for name, scen in (("file", None), ("2.5 x, CoG +25 mm x", hard)):
        specs = stage_specs(product, scen)
        for s, spec in enumerate(specs):
            twin = held(spec, layout)
            base = Baseline(stream(twin.empty_fixture_wrench()).mean(axis=0))
            w = stream(twin.sensor_wrench6())
            kw = dict(stage=s, up_sensor=up, file_cog_m=tuple(spec.cog_obj))
            checked = estimate_payload(w, base, S_T_O, sensor_range=rng_, **kw)
            blind = estimate_payload(w, base, S_T_O, **kw)
            verdict = f"{off_mm(checked, spec):.2f} mm off" if checked.accepted else checked.code
            print(f"| {name} | {s} | {spec.mass_kg:.3f} | {twin.sensor_wrench6()[4]:+.3f} | {verdict} | "
                  f"{off_mm(blind, spec):.1f} |")
    print(f"\n(the empty fixture alone: M_y {held(stage_specs(product)[0], layout).empty_fixture_wrench()[4]:+.3f} N*m)\n")

    print("2. baseline after a repair that changes hand 2 (CoG off [mm] against the new / the stale baseline)")
    print("| change | stage 0 | stage 1 | stage 2 | stage 3 | baseline moved M_x, M_y [N*m] |")
    print("|---|---|---|---|---|---|")
    specs = stage_specs(product)
    stale = Baseline(stream(held(specs[0], layout).empty_fixture_wrench()).mean(axis=0))
    for what, dx, dy, model in (("15 mm +x", 0.015, 0, None), ("30 mm +x", 0.03, 0, None),
                                ("50 mm +x", 0.05, 0, None), ("30 mm +y", 0, 0.03, None),
                                ("SGB40 -> SGB30", 0, 0, "SGB30")):
        lay = copy.deepcopy(layout)
        h = lay["hands"][1]
        h["position"][0] += dx
        h["position"][1] += dy
        if model:
            h["model"] = model
        cells = []
        new = None
        for s, spec in enumerate(specs):
            twin = held(spec, lay)
            new = new or Baseline(stream(twin.empty_fixture_wrench()).mean(axis=0))
            w = stream(twin.sensor_wrench6())
            kw = dict(stage=s, up_sensor=up, file_cog_m=tuple(spec.cog_obj), sensor_range=rng_)
            a, b = estimate_payload(w, new, S_T_O, **kw), estimate_payload(w, stale, S_T_O, **kw)
            cells.append(f"{off_mm(a, spec):.2f} / {off_mm(b, spec):.2f}" if a.accepted and b.accepted
                         else f"{a.code or 'ok'} / {b.code or 'ok'}")
        d = new.wrench - stale.wrench
        print(f"| {what} | " + " | ".join(cells) + f" | {d[3]:+.4f}, {d[4]:+.4f} |")
    print(f"\n{time.monotonic() - t_start:.0f} s")


if __name__ == "__main__":
    main()
