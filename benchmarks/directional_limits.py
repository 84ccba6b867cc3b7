#!/usr/bin/env python3
"""Predicted directional limits (planner model) beside the twin's measured peaks and the paper's table.

For the screwdriver and the shaver at stage 0 on the planned layouts
(``src/fixture_planner_node/examples/<product>_layout.json``; the paper gives its layouts only as
figures), prints per directional test: the model's predicted limit
(:mod:`fixture_planner_node.physics.directional_limits`, with slip, capacities at the physical F_suc
(alpha_sf = 1, what the twin's seals hold) and at the configured F_suc/alpha_sf), the twin's peak
(``cell_twin.experiments.directional_load``, how it ended) and the paper's mean peak (Table
tab:directional_limits): |dF| [N] for x/y/z, |dM| [N*m] for a/b/c, the highlighted columns. Then the
twin's deviation from the paper, and Spearman's rank correlation of predicted vs twin, predicted vs
paper and twin vs paper over the 5 translations, the 6 rotations, and over all 11 with each value
divided by its group's mean (so newtons and newton-metres can share one ranking); "predicted_push"
is the model's limit capped by the gripper's own limits (pull-out for z-p, the product's grip twist
torque for a-p/a-n), which end those tests before the fixture does. The twin runs with the
product's ``surface:`` assumptions (pad friction, grip twist torque), and the paper's translations
are split into their horizontal and vertical force components.

Usage:
    .venv/bin/python benchmarks/directional_limits.py [--products screwdriver shaver] [--twin-config FILE]
"""
import os

for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from cell_description.vocabulary import DIRECTIONAL_TESTS  # noqa: E402
from fixture_planner_node.physics.directional_limits import layout_directional_limits, sensor_point  # noqa: E402
from fixture_planner_node.resolve import load_evaluator  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "src" / "fixture_planner_node" / "examples"

# paper Table tab:directional_limits, mean peak |dF| (N) for x/y/z and |dM| (N*m) for a/b/c
PAPER = {
    "screwdriver": {"x-p": 37.20, "x-n": 56.13, "y-p": 50.79, "y-n": 38.64, "z-p": 27.62,
                    "a-p": 3.79, "a-n": 4.55, "b-p": 5.60, "b-n": 5.18, "c-p": 4.99, "c-n": 5.11},
    "shaver": {"x-p": 79.09, "x-n": 88.75, "y-p": 52.97, "y-n": 58.02, "z-p": 32.49,
               "a-p": 1.51, "a-n": 2.01, "b-p": 4.89, "b-n": 5.44, "c-p": 6.38, "c-n": 5.26},
}

# the same table's force components |dFx| |dFy| |dFz| of the translations (sensor axes; the
# sensor's z is vertical, x/y are the robot's y/x): how much of each |dF| was vertical
PAPER_F_COMPONENTS = {
    "screwdriver": {"x-p": (6.07, 36.68, 13.01), "x-n": (7.65, 27.38, 48.80), "y-p": (28.35, 9.44, 42.04),
                    "y-n": (31.12, 15.05, 16.09), "z-p": (9.65, 7.59, 25.33)},
    "shaver": {"x-p": (14.54, 45.36, 70.53), "x-n": (18.52, 24.72, 84.86), "y-p": (36.99, 15.79, 42.53),
               "y-n": (31.94, 8.45, 53.55), "z-p": (6.52, 4.45, 32.17)},
}


def spearman(a, b) -> float:
    """Spearman's rho with average ranks for ties (nan where a ranking is constant)."""
    from scipy.stats import spearmanr

    a, b = np.asarray(a, float), np.asarray(b, float)
    if np.ptp(a) == 0 or np.ptp(b) == 0:
        return float("nan")
    return float(spearmanr(a, b).statistic)


def twin_peaks(product: str, layout: dict, twin_config):
    from cell_twin import CellTwin, HandSpec
    from cell_twin.experiments import directional_load
    from cell_twin.model_builder import underside_z
    from cell_twin.simulated_cell import stage_specs
    from cell_description.products import load_product

    # stage 0 without its removable component, with the product's surface assumptions
    stage = replace(stage_specs(load_product(product))[0], component=None)
    hands = []
    for i, h in enumerate(layout["hands"]):
        xy = h["position"][:2]
        z = underside_z(stage.mesh, xy)
        hands.append(HandSpec.from_model(i, h["model"], (xy[0], xy[1], 0.0 if z is None else z), config=twin_config))
    out = {}
    for t in DIRECTIONAL_TESTS:
        tr = directional_load(CellTwin(stage, hands, config=twin_config), t.name)
        pk = tr.peaks()
        detach = [e.reason for e in tr.events if e.kind == "grip-detach"]
        reason = tr.reason or (detach[0] if detach else None)
        out[t.name] = (pk[t.resistance], tr.termination, reason, pk)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--products", nargs="+", default=["screwdriver", "shaver"])
    ap.add_argument("--twin-config", default=None, help="twin.yaml to use (default: the packaged one)")
    ap.add_argument("--no-twin", action="store_true", help="predicted limits and the paper only")
    ap.add_argument("--json", default=None, help="also write the table as JSON here")
    ap.add_argument("--pure-moment", action="store_true",
                    help="the model's rotations as pure moments (without the hands' compliance)")
    args = ap.parse_args()
    twin_config = None
    if args.twin_config:
        from cell_twin import TwinConfig
        twin_config = TwinConfig.load(args.twin_config)
    dump = {}
    for product in args.products:
        t0 = time.perf_counter()
        layout = json.loads((EXAMPLES / f"{product}_layout.json").read_text())
        ev = load_evaluator(product)
        pos = np.array([h["position"] for h in layout["hands"]], float)
        mdl = [ev.models.index(h["model"]) for h in layout["hands"]]
        sensor = sensor_point()
        pred1 = layout_directional_limits(ev, pos, mdl, slip=True, alpha_sf=1.0, compliance=not args.pure_moment)[0]
        pred_a = layout_directional_limits(ev, pos, mdl, slip=True, compliance=not args.pure_moment)[0]
        prod = ev.product
        # the loading interface's own limits (the gripper's, not the fixture's): the test's peak
        # cannot exceed them; "predicted+grip" is the model's limit capped by them
        from cell_twin import TwinConfig
        grip = (twin_config or TwinConfig.default()).grip
        twist = grip.twist_torque_nm if prod.grip_twist_torque_nm is None else prod.grip_twist_torque_nm
        push = {"z-p": grip.pull_out_force_n, "a-p": twist, "a-n": twist}
        print(f"\n{product}: surface friction {prod.surface_friction}, grip twist torque "
              f"{prod.grip_twist_torque_nm} N*m (None: the catalogue's mu_s / twin.yaml), source: "
              f"{prod.surface_source or '-'}")
        twin = None if args.no_twin else twin_peaks(product, layout, twin_config)
        paper = PAPER[product]
        print(f"\n## {product}, stage 0, layout " + ", ".join(f"{h['model']}@({h['position'][0]:.3f},"
                                                             f"{h['position'][1]:.3f})" for h in layout["hands"]))
        print("pred: what the sensor reads at the model's limit (|dF|; |dM| about the sensor origin, "
              f"object frame {np.round(sensor, 3).tolist()} m); lam: the limit itself (N; N*m about the TCP)")
        print(f"{'dir':4s} {'unit':4s} {'pred a=1':>8s} {'(fails)':>11s} {'lam':>7s} {'pred a=' + format(ev.config.physics.alpha_sf, 'g'):>8s}"
              f" {'twin':>7s} {'(ends)':>22s} {'paper':>6s} {'twin/paper':>10s}")
        rows = []
        for j, t in enumerate(DIRECTIONAL_TESTS):
            p1, pa = pred1[j], pred_a[j]
            v1, va = p1.measured_at(sensor), pa.measured_at(sensor)
            tw = twin[t.name] if twin else (float("nan"), "-", None, None)
            ratio = tw[0] / paper[t.name] - 1.0 if twin else float("nan")
            unit = "N" if t.resistance == "F" else "N*m"
            why = f"{p1.check}" + (f" h{layout['hands'][p1.hand]['id']}" if p1.hand is not None else "")
            end = f"{tw[1]}/{tw[2]}" if tw[2] else str(tw[1])
            print(f"{t.name:4s} {unit:4s} {v1:8.2f} {why:>11s} {p1.limit:7.2f} {va:8.2f} {tw[0]:7.2f} {end:>22s} "
                  f"{paper[t.name]:6.2f} {ratio * 100:+9.1f}%")
            rows.append(dict(direction=t.name, unit=unit, predicted=v1, predicted_check=p1.check,
                             predicted_limit=p1.limit, predicted_alpha=va, twin=tw[0], twin_end=end,
                             paper=paper[t.name], predicted_push=min(v1, push.get(t.name, float("inf")))))
        print("translations split into horizontal hypot(|dFx|, |dFy|) and vertical |dFz| (peaks of components):")
        for name, (fx, fy, fz) in PAPER_F_COMPONENTS[product].items():
            line = f"  {name}: paper horizontal {np.hypot(fx, fy):6.2f} N, vertical {fz:6.2f} N"
            if twin:
                pk = twin[name][3]
                line += f"; twin horizontal {np.hypot(pk['Fx'], pk['Fy']):6.2f} N, vertical {pk['Fz']:6.2f} N"
            print(line)
        dump[product] = rows
        groups = {"translations": [r for r in rows if r["unit"] == "N"],
                  "rotations": [r for r in rows if r["unit"] == "N*m"]}

        def norm(key):
            vals = []
            for g in groups.values():
                m = np.mean([r[key] for r in g])
                vals += [r[key] / m for r in g]
            return vals

        pairs = (("predicted", "twin"), ("predicted_push", "twin"), ("predicted", "paper"),
                 ("predicted_push", "paper"), ("twin", "paper"))
        for a, b in pairs:
            if twin is None and "twin" in (a, b):
                continue
            rho_t = spearman([r[a] for r in groups["translations"]], [r[b] for r in groups["translations"]])
            rho_r = spearman([r[a] for r in groups["rotations"]], [r[b] for r in groups["rotations"]])
            rho_all = spearman(norm(a), norm(b))
            print(f"Spearman rho {a} vs {b}: translations {rho_t:+.2f}, rotations {rho_r:+.2f}, "
                  f"all 11 (group-normalised) {rho_all:+.2f}")
        if twin is not None:
            dev = [abs(r["twin"] / r["paper"] - 1.0) for r in rows]
            print(f"twin within +-20 % of the paper: {sum(d <= 0.2 for d in dev)}/11 directions; "
                  f"worst {max(dev) * 100:.0f} %")
        print(f"wall {time.perf_counter() - t0:.1f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(dump, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
