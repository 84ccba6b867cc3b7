"""``fixture-planner check DIR``: validate a product folder and show what the planner will see.

Loads the product (every schema and file error names the file, the field and the value), runs the
plausibility checks of :mod:`cell_description.products.checks` and builds the planner's stage
surfaces, then prints per stage: mass, CoG, mesh extents, closedness (volume, density), the
candidate area per hand model (where a hand of that model is active), the operations, and every
finding. Exit code 0 when there are no errors (warnings allowed), 2 otherwise.
"""
from __future__ import annotations

import json
import sys

import numpy as np

from .errors import FixturePlannerError


def _vec(v, scale=1000.0, unit="mm") -> str:
    return "[" + ", ".join(f"{round(x * scale, 1) + 0.0:.1f}" for x in np.asarray(v, float)) + f"] {unit}"


def candidate_areas(ev):
    """(n_stages, n_models) candidate area [m^2] per stage and hand model: the G_s nodes where a
    hand of that model reaches the perimeter coverage ``cov_min``, times the grid cell area."""
    from .physics.thresholds import at_least

    cell = ev.config.surface.grid_pitch_m ** 2
    return np.array([[float(at_least(st.surface.cov[m, :-1], ev.config.surface.cov_min).sum()) * cell
                      for m in range(len(ev.models))] for st in ev.stages])


def _run_check(args) -> int:
    from cell_description.products.checks import ERROR, WARNING, Finding, check_product, stage_geometry

    from .resolve import load_evaluator

    ev = load_evaluator(args.product_dir, args.config)   # ProductError / ConfigError: exit 2, one line
    prod = ev.product
    findings = check_product(prod)
    areas = candidate_areas(ev)
    for st in prod.stages:
        for m, name in enumerate(ev.models.names):
            if areas[st.index, m] == 0.0:
                findings.append(Finding(WARNING, "no_candidate_area", str(prod.source), f"stages.{st.index}.mesh",
                                        str(st.mesh_path), f"no place on the stage's bottom where a {name} hand "
                                        "is active (the model cannot be used at this stage)"))
    rows = []
    for st in prod.stages:
        geo = stage_geometry(st)
        rows.append({"index": st.index, "name": st.name, "mesh": str(st.mesh_path), "mass_kg": st.mass,
                     "cog_m": st.cog.tolist(), "computed": list(st.computed), "extents_m": geo.extents_m.tolist(),
                     "bounds_m": geo.bounds_m.tolist(), "watertight": geo.watertight,
                     "volume_m3": geo.volume_m3, "density_kg_m3": geo.density_kg_m3,
                     "candidate_area_m2": dict(zip(ev.models.names, areas[st.index].tolist())),
                     "operations": [{"type": op.kind, "name": op.name, "point_m": op.point.tolist(),
                                     "force_n": op.force.tolist(), "torque_nm": op.torque}
                                    for op in st.operations]})
    errors = [f for f in findings if f.level == ERROR]
    if args.json:
        print(json.dumps({"product": prod.name, "source": str(prod.source), "models": list(ev.models.names),
                          "stages": rows, "findings": [f.__dict__ for f in findings],
                          "ok": not errors}, indent=2))
    else:
        print(f"{prod.name}: {prod.n_stages} stages, models {', '.join(ev.models.names)} ({prod.source})")
        for r in rows:
            closed = (f"closed, volume {r['volume_m3'] * 1e6:.1f} cm^3, density {r['density_kg_m3']:.0f} kg/m^3"
                      if r["watertight"] else "OPEN (not watertight)")
            mark = {k: " (computed from the mesh)" if k in r["computed"] else "" for k in ("mass_kg", "cog_m")}
            print(f"stage {r['index']} {r['name']}: mass {r['mass_kg']:.4g} kg{mark['mass_kg']}, "
                  f"CoG {_vec(r['cog_m'])}{mark['cog_m']}")
            print(f"  mesh {r['mesh']}: extents {_vec(r['extents_m'])}, {closed}")
            areas_cm2 = (f"{k} {v * 1e4:.1f} cm^2" for k, v in r["candidate_area_m2"].items())
            print("  candidate area: " + ", ".join(areas_cm2))
            for op in r["operations"]:
                print(f"  {op['type']} {op['name']!r} at {_vec(op['point_m'])}, force {op['force_n']} N, "
                      f"torque {op['torque_nm']:g} N*m")
            if not r["operations"]:
                print("  gravity only")
        for f in findings:
            print(f"fixture-planner: {f}", file=sys.stderr)
        print(f"{prod.name}: {len(errors)} error(s), {len(findings) - len(errors)} warning(s)")
    return 2 if errors else 0


def add_check(sub) -> None:
    p = sub.add_parser("check", help="validate a product folder and print what the planner will see per stage")
    p.add_argument("product_dir", metavar="DIR", help="product folder (or product file, or built-in name)")
    p.add_argument("--config", default=None, help="planner configuration YAML (default: the packaged one)")
    p.add_argument("--json", action="store_true", help="print the summary and findings as JSON")
    p.set_defaults(func=_run_check)


__all__ = ["add_check", "candidate_areas", "FixturePlannerError"]
