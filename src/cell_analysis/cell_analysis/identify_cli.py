"""cell-identify: every stage's mass and CoG from recorded bags, against the product file.

    cell-identify BAG [BAG ...] [--json OUT] [--product P] [--baseline FX FY FZ MX MY MZ]
                  [--window-s 1.0] [--cell-geometry FILE] [--ft-sensitivities S S S S S S]

Per bag a table: stage, samples, identified mass +- sigma, the file's mass and the difference,
the CoG (x, y, object frame) +- sigma, the file's and the distance, the mass removed since the
stage before, and the status (accepted, or the reason it was refused). ``--json`` writes every
estimate, the sequencer's own (as recorded), the weak hands and the repair planner's input
(``fixture-planner repair --measured``). A window at or near the end of the F/T sensor's
measuring range is refused ``saturated``: the range is the one the ``ft_sensor`` node reported in
the bag's ``/diagnostics``, else the DynPick's at ``--ft-sensitivities`` (default: its emulator's,
24.9 24.6 24.5 LSB/N and 1664.7 1639.7 1638.0 LSB/N*m), no tare. Exit 0; 1 on a bag that cannot be used (the reason
named: no wrench, no stage markers, no baseline); 2 on bad arguments.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import List

from .errors import CellAnalysisError
from .identify_bag import BagIdentification, identify_bag


def _f(v: float, spec: str, scale: float = 1.0) -> str:
    return format(v * scale, spec) if isinstance(v, (int, float)) and math.isfinite(v) else "-"


def render(result: BagIdentification) -> str:
    head = (f"{'stage':>5} {'n':>4} {'mass [kg]':>17} {'file [kg]':>9} {'diff':>7} {'CoG x, y [mm]':>26} "
            f"{'file [mm]':>16} {'off [mm]':>8} {'removed [kg]':>17}  status")
    lines = [f"{result.source} ({result.product})", head]
    for e in result.estimates:
        mass = f"{_f(e.mass_kg, '.4f')} ± {_f(e.mass_sigma_kg, '.4f')}" if e.accepted else "-"
        diff = f"{_f(e.mass_error(), '+.1f', 100.0)} %" if e.accepted else "-"
        cog = (f"({_f(e.cog_m[0], '.1f', 1e3)}, {_f(e.cog_m[1], '.1f', 1e3)}) ± "
               f"({_f(e.cog_sigma_m[0], '.1f', 1e3)}, {_f(e.cog_sigma_m[1], '.1f', 1e3)})") if e.accepted else "-"
        fcog = f"({_f(e.file_cog_m[0], '.1f', 1e3)}, {_f(e.file_cog_m[1], '.1f', 1e3)})"
        removed = (f"{_f(e.removed_mass_kg, '.4f')} ± {_f(e.removed_mass_sigma_kg, '.4f')}"
                   if math.isfinite(e.removed_mass_kg) else "-")
        status = "accepted" if e.accepted else e.reason
        lines.append(f"{e.stage:>5} {e.sample_count:>4} {mass:>17} {_f(e.file_mass_kg, '.4f'):>9} {diff:>7} "
                     f"{cog:>26} {fcog:>16} {_f(e.cog_error_m(), '.1f', 1e3):>8} {removed:>17}  {status}")
    if not result.estimates:
        lines.append("  (no stage weighed)")
    lines.append(f"weak hands (lost vacuum outside the directional tests): {result.weak_hands or 'none'}")
    lines += [f"note: {n}" for n in result.notes]
    return "\n".join(lines)


def main(argv: List[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="cell-identify", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("bags", nargs="+", help="bags: .mcap files or rosbag2 folders")
    parser.add_argument("--json", type=Path, help="write the estimates and the repair input here")
    parser.add_argument("--product", help="a built-in product name or folder (default: the one the bag names)")
    parser.add_argument("--baseline", type=float, nargs=6, metavar=("FX", "FY", "FZ", "MX", "MY", "MZ"),
                        help="the empty fixture's wrench [N, N*m] (default: the bag's /cell/ft_baseline)")
    parser.add_argument("--window-s", type=float, default=1.0,
                        help="window searched in a bag without the sequencer's estimates [s]")
    parser.add_argument("--cell-geometry", type=Path, help="cell geometry YAML (default: cell_description's)")
    parser.add_argument("--ft-sensitivities", type=float, nargs=6, metavar="S",
                        help="the DynPick's sensitivities (LSB/N x3, LSB/N*m x3) its measuring range is taken "
                             "from, instead of the range the bag's /diagnostics report")
    args = parser.parse_args(argv)
    if not (args.window_s > 0 and math.isfinite(args.window_s)):
        parser.error(f"--window-s must be > 0, got {args.window_s}")
    if args.baseline is not None and not all(math.isfinite(v) for v in args.baseline):
        parser.error(f"--baseline: every value must be finite, got {args.baseline}")
    sensor_range = None
    if args.ft_sensitivities is not None:
        from ft_sensor_node.dynpick_protocol import measuring_range
        from ft_sensor_node.errors import ConfigError

        from .identification import SensorRange
        try:
            low, high = measuring_range(args.ft_sensitivities)
        except ConfigError as exc:
            parser.error(f"--ft-sensitivities: {exc}")
        sensor_range = SensorRange(low, high, f"--ft-sensitivities {' '.join(f'{v:g}' for v in args.ft_sensitivities)}")
    geometry = None
    if args.cell_geometry is not None:
        from cell_description.errors import GeometryError
        from cell_description.geometry import load_cell_geometry
        try:
            geometry = load_cell_geometry(args.cell_geometry)
        except GeometryError as exc:
            print(f"cell-identify: {exc}", file=sys.stderr)
            return 2
    results = []
    for bag in args.bags:
        try:
            result = identify_bag(bag, product=args.product, cell_geometry=geometry, baseline=args.baseline,
                                  window_s=args.window_s, sensor_range=sensor_range)
        except CellAnalysisError as exc:
            print(f"cell-identify: {exc}", file=sys.stderr)
            return 1
        print(render(result))
        results.append(result)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"bags": [r.to_dict() for r in results]}, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
