#!/usr/bin/env python3
"""Directional-load peaks of the MuJoCo cell twin beside the paper's Table tab:directional_limits.

Runs the 11 directional tests (each on a freshly placed twin) for the screwdriver and the shaver at
stage 0 on a hand-picked three-hand layout (no planner output is used: the layouts below are
illustrative, SGB20 hands on the underside), and prints the twin's peak |dF| and |dM| next to the
paper's means, with wall time per trial. Product meshes, masses and CoGs are read from the planner's
built-in product folders when present (plain YAML + STL), otherwise a box stands in.

Usage:
    .venv/bin/python benchmarks/twin_directional.py [--products screwdriver shaver] [--rate 0.005]
"""
import os

for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import trimesh  # noqa: E402
import yaml  # noqa: E402

from cell_description.products import BUILTIN_DIR  # noqa: E402
from cell_twin import CellTwin, HandSpec, StageSpec  # noqa: E402
from cell_twin.experiments import DIRECTIONS, directional_load  # noqa: E402
from cell_twin.model_builder import underside_z  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PRODUCTS = BUILTIN_DIR

# paper Table tab:directional_limits, mean peak |dF| (N) and |dM| (N*m): screwdriver, shaver
PAPER = {
    "x-p": ((37.20, 5.61), (79.09, 5.47)), "x-n": ((56.13, 5.46), (88.75, 6.03)),
    "y-p": ((50.79, 5.29), (52.97, 6.26)), "y-n": ((38.64, 5.12), (58.02, 5.45)),
    "z-p": ((27.62, 2.02), (32.49, 1.02)),
    "a-p": ((20.70, 3.79), (7.82, 1.51)), "a-n": ((29.95, 4.55), (11.45, 2.01)),
    "b-p": ((52.01, 5.60), (54.18, 4.89)), "b-n": ((30.19, 5.18), (44.54, 5.44)),
    "c-p": ((46.05, 4.99), (57.32, 6.38)), "c-n": ((42.00, 5.11), (38.61, 5.26)),
}
# illustrative layouts (object frame xy, m); z is taken from the stage mesh underneath
LAYOUTS = {
    "screwdriver": [("SGB20", (0.045, 0.0)), ("SGB20", (0.150, 0.0)), ("SGB10", (0.025, -0.090))],
    "shaver": [("SGB20", (0.020, 0.0)), ("SGB20", (0.075, 0.008)), ("SGB20", (0.130, -0.008))],
}


def load_stage0(product: str):
    folder = PRODUCTS / product
    try:
        data = yaml.safe_load((folder / "product.yaml").read_text())
        s0 = data["stages"][0]
        surface = data.get("surface") or {}        # the product's contact assumptions, if any
        return StageSpec(f"{product}:{s0['name']}", str(folder / s0["mesh"]), float(s0["mass_kg"]), s0["cog_m"],
                         surface_friction=surface.get("friction"),
                         grip_twist_torque_nm=surface.get("grip_twist_torque_nm"))
    except (OSError, KeyError, TypeError, ValueError) as exc:
        print(f"# {product}: product folder not usable ({exc}); using a 0.2 x 0.04 x 0.04 m box")
        box = trimesh.creation.box((0.2, 0.04, 0.04))
        box.apply_translation((0.1, 0.0, 0.02))
        return StageSpec(f"{product}:box", box, 0.5, (0.1, 0.0, 0.02))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--products", nargs="+", default=["screwdriver", "shaver"])
    ap.add_argument("--rate", type=float, default=0.005, help="translation rate, m/s")
    ap.add_argument("--rot-rate", type=float, default=0.1, help="rotation rate, rad/s")
    args = ap.parse_args()
    for product in args.products:
        stage = load_stage0(product)
        hands = []
        for i, (model, xy) in enumerate(LAYOUTS.get(product, LAYOUTS["shaver"])):
            z = underside_z(stage.mesh, xy)
            hands.append(HandSpec.from_model(i, model, (xy[0], xy[1], 0.0 if z is None else z)))
        print(f"\n## {stage.name}: mass {stage.mass_kg} kg, hands "
              + ", ".join(f"{h.model}@({h.position_obj[0]:.3f},{h.position_obj[1]:.3f})" for h in hands))
        print(f"{'dir':4s} {'end':17s} {'why':8s} {'|dF| twin':>9s} {'paper':>6s} {'|dM| twin':>9s} {'paper':>6s}"
              f" {'sim s':>6s} {'wall s':>6s}")
        walls = []
        for d in DIRECTIONS:
            t0 = time.perf_counter()
            tr = directional_load(CellTwin(stage, hands), d, rate_m_s=args.rate, rate_rad_s=args.rot_rate)
            w = time.perf_counter() - t0
            walls.append(w)
            pk = tr.peaks()
            ref = PAPER[d][0 if product == "screwdriver" else 1]
            print(f"{d:4s} {tr.termination:17s} {str(tr.reason):8s} {pk['F']:9.2f} {ref[0]:6.2f} {pk['M']:9.2f} "
                  f"{ref[1]:6.2f} {tr.end_s - tr.load_start_s:6.2f} {w:6.2f}")
        print(f"wall per trial (incl. build + placement): mean {sum(walls) / len(walls):.2f} s, "
              f"max {max(walls):.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
