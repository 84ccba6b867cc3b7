"""Identification against the twin's truth (issue #17, acceptance "no discrepancy").

    tools/isolated .venv/bin/python -m cell_bringup.demo --product screwdriver --quick
    .venv/bin/python benchmarks/identification_twin.py bags/demo_screwdriver_<time> [more bags]

For each bag: the sequencer's own estimates as recorded (online) and `cell-identify`'s from the
raw wrench (offline), per stage, against what the twin simulated: the stage's body plus the
component still attached (`cell_twin.simulated_cell.stage_specs`, the masses and CoGs the
MuJoCo model is built from). Prints the errors, whether each is within 2 % of the mass and 2 mm
of the CoG, and every refusal. Exit 1 if any stage misses or is refused.
"""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np


def twin_truth(product):
    """{stage: (mass kg, CoG (3,) object frame)} of what the twin builds for each stage."""
    from cell_twin.simulated_cell import stage_specs

    out = {}
    for s, spec in enumerate(stage_specs(product)):
        m, c = spec.mass_kg, np.asarray(spec.cog_obj, float)
        if spec.component is not None:      # the stage's body as modelled: the rest + the component
            rm, rc = spec.rest_mass_and_cog()
            cm, cc = spec.component.mass_kg, np.asarray(spec.component.cog_obj, float)
            m, c = rm + cm, (rm * np.asarray(rc) + cm * cc) / (rm + cm)
        out[s] = (float(m), c)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bags", nargs="+")
    ap.add_argument("--mass-tol", type=float, default=0.02, help="relative (default 2 %%)")
    ap.add_argument("--cog-tol-m", type=float, default=0.002, help="default 2 mm")
    args = ap.parse_args(argv)
    from cell_analysis.identify_bag import identify_bag
    from cell_description.products import load_product

    bad = 0
    for bag in args.bags:
        res = identify_bag(bag)
        product = load_product(res.product)
        truth = twin_truth(product)
        print(f"{bag} ({res.product})")
        print(f"{'stage':>5} {'source':>7} {'n':>4} {'mass [kg]':>10} {'twin [kg]':>10} {'err':>8} "
              f"{'CoG x, y [mm]':>16} {'twin [mm]':>16} {'off [mm]':>8}  verdict")
        by_stage = {"online": {e.stage: e for e in res.online}, "offline": {e.stage: e for e in res.estimates}}
        for s in range(product.n_stages):
            tm, tc = truth[s]
            for source in ("online", "offline"):
                e = by_stage[source].get(s)
                if e is None:
                    print(f"{s:>5} {source:>7}  missing")
                    bad += 1
                    continue
                if not e.accepted:
                    print(f"{s:>5} {source:>7} {e.sample_count:>4}  refused: {e.reason}")
                    bad += 1
                    continue
                err = (e.mass_kg - tm) / tm
                off = math.hypot(e.cog_m[0] - tc[0], e.cog_m[1] - tc[1])
                ok = abs(err) <= args.mass_tol and off <= args.cog_tol_m
                bad += 0 if ok else 1
                print(f"{s:>5} {source:>7} {e.sample_count:>4} {e.mass_kg:>10.4f} {tm:>10.4f} {100 * err:>+7.2f}% "
                      f"{f'({1e3 * e.cog_m[0]:.1f}, {1e3 * e.cog_m[1]:.1f})':>16} "
                      f"{f'({1e3 * tc[0]:.1f}, {1e3 * tc[1]:.1f})':>16} {1e3 * off:>8.2f}  {'ok' if ok else 'MISS'}")
        for e in res.estimates[1:]:
            if math.isfinite(e.removed_mass_kg):
                true_removed = truth[e.stage - 1][0] - truth[e.stage][0]
                print(f"  removed before stage {e.stage}: {e.removed_mass_kg:.4f} ± {e.removed_mass_sigma_kg:.4f} kg "
                      f"(twin {true_removed:.4f} kg)")
    print(f"{bad} stage estimates missed, missing or refused")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
