"""``fixture-planner repair``: re-check a layout with measured mass properties from a stage on and
write the smallest repair (:func:`fixture_planner_node.repair.repair_layout`).

Registered by :func:`add_repair` (discovered by :mod:`.cli`). Exit codes: 0 = the layout written
to ``--out`` is feasible at every stage from ``--from-stage`` on (unchanged, with
``moved_hands: []``, or repaired); 3 (:data:`~fixture_planner_node.repair.EXIT_NO_REPAIR`) = no
change within the configured costs makes it feasible (``--out`` still gets the current layout
with the reason); 2 = bad input (file, field, value); 130 = interrupted.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from .errors import FixturePlannerError


def _run_repair(args) -> int:
    from .layout_io import read_layout
    from .repair import EXIT_NO_REPAIR, read_measured, repair_layout
    from .resolve import load_evaluator

    out = Path(args.out)
    if out.parent and not out.parent.exists():
        raise FixturePlannerError(f"--out {out}: folder {out.parent} does not exist")
    if args.from_stage < 0:
        raise FixturePlannerError(f"--from-stage: must be a stage index >= 0 (got {args.from_stage})")
    ev = load_evaluator(args.product, args.config)
    lay = read_layout(args.layout)
    measured = read_measured(args.measured, ev.product, lay.ids)
    res = repair_layout(ev, lay, args.from_stage, measured, weights=args.weights, seed=args.seed)
    try:
        out.write_text(json.dumps(res.layout, indent=2) + "\n")
    except OSError as exc:
        raise FixturePlannerError(f"{out}: cannot write layout JSON ({exc.strerror})") from None
    stream = sys.stdout if res.success else sys.stderr
    print(f"{ev.product.name}: {res.reason}", file=stream)
    hands = "; ".join(f"{h['id']}: {h['model']} [{', '.join(f'{v * 1e3:.1f}' for v in h['position'])}] mm"
                      for h in res.layout["hands"])
    print(f"wrote {out}: moved hands {res.moved_hands}, changed models {res.changed_models}, retracted hands "
          f"{res.retracted_hands}, cost {res.cost:g}, J {res.layout['J']:.4f} (stages {args.from_stage}.."
          f"{ev.n_stages - 1}); {res.evaluated} candidates in {res.seconds:.1f} s; hands {hands}", file=stream)
    return 0 if res.success else EXIT_NO_REPAIR


def add_repair(sub) -> None:
    """Register ``repair``."""
    p = sub.add_parser("repair", help="re-check a layout with measured mass properties from a stage on; "
                                      "write the smallest change that restores feasibility")
    p.add_argument("--product", required=True, help="built-in product name or product folder")
    p.add_argument("--config", default=None, help="planner configuration YAML (default: packaged config/planner.yaml)")
    p.add_argument("--layout", required=True, help="the current layout JSON (as `plan` writes it)")
    p.add_argument("--from-stage", type=int, required=True, metavar="S",
                   help="first stage still to come (the stages before it are done and not re-checked)")
    p.add_argument("--measured", required=True, metavar="M.json",
                   help='measured properties: {"stages": {"S": {"mass_kg": m, "cog_m": [x, y, z]}}, "weak_hands": [ids]}')
    p.add_argument("--out", required=True, metavar="R.json", help="repaired (or unchanged) layout JSON to write")
    p.add_argument("--weights", default=None, help="objective weight preset J1..J10 (default J4)")
    p.add_argument("--seed", type=int, default=0, help="sub-sampling seed of the larger change sets (default 0)")
    p.set_defaults(func=_run_repair)
