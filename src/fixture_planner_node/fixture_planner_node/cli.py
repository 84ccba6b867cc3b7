"""``fixture-planner``: command-line interface of the planner.

Subcommands: ``products`` (list built-in products and folders given), ``check`` (validate a
product folder; cli_check.py), ``repair`` (cli_repair.py), ``evaluate`` (score a layout over all stages),
``show`` (draw a stage's R/G/E classification with a layout), ``plan-batch`` (many plans on Ray;
cli_batch.py). Each subcommand is registered by one
``add_<name>(subparsers)`` function in :data:`SUBCOMMANDS`; another module adds its own by appending
to that list (or calling :func:`register`) before :func:`main` runs. A subcommand's handler returns
the exit code; :class:`FixturePlannerError` is printed as ``fixture-planner: error: ...`` with exit
code 2, never as a traceback.

``--product`` and ``--config`` are resolved here, once per command, by
:func:`fixture_planner_node.resolve.load_evaluator`; everything below takes the evaluator.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from pathlib import Path
from typing import Callable, List, Optional

from .errors import FixturePlannerError

SubcommandAdder = Callable[[argparse._SubParsersAction], None]


def _common(p: argparse.ArgumentParser, product: bool = True) -> None:
    if product:
        p.add_argument("--product", required=True, help="built-in product name or product folder")
    p.add_argument("--config", default=None, help="planner configuration YAML (default: packaged config/planner.yaml)")


# ------------------------------------------------------------------------- products
def _run_products(args) -> int:
    from .products import builtin_products, load_product

    rows = []
    for name in builtin_products() + list(args.folders):
        p = load_product(name)
        rows.append({"name": p.name, "folder": str(p.folder), "description": p.description,
                     "stages": [s.name for s in p.stages], "models": list(p.models.names)})
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for r in rows:
            print(f"{r['name']:14s} {len(r['stages'])} stages: {', '.join(r['stages'])}")
            print(f"{'':14s} {r['description']}")
            print(f"{'':14s} {r['folder']}")
    return 0


def add_products(sub) -> None:
    p = sub.add_parser("products", help="list the built-in products (and the product folders given)")
    p.add_argument("folders", nargs="*", metavar="DIR", help="product folders to list after the built-ins")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=_run_products)


# ------------------------------------------------------------------------- evaluate
def format_report(rep, verbose: bool = False) -> str:
    """Human-readable text of a :class:`LayoutReport`."""
    L = []
    w = rep.weight_triplet
    L.append(f"product {rep.product}; weights {rep.weights} (w_C={w[0]:.2f}, w_mean_C={w[1]:.2f}, w_worst_Q={w[2]:.2f})")
    for hnd in rep.hands:
        p = ", ".join(f"{v * 1e3:.1f}" for v in hnd.position)
        L.append(f"  hand {hnd.id}: {hnd.model} at [{p}] mm")
    for st in rep.stages:
        verdict = "FEASIBLE" if st.feasible else "INFEASIBLE"
        cases = f", CoG cases min {min(st.tipping_margin_cases_m) * 1e3:.1f} mm" if st.tipping_margin_cases_m else ""
        L.append("")
        L.append(f"stage {st.index} ({st.name}): {verdict}  Q={st.quality:.3f}  v={st.violation:.3f}  "
                 f"c={st.soft_feasibility:.3f}  r_stab={st.components['r_stab']:.3f}")
        L.append(f"  active hands {st.active_hands}; tipping margin {st.tipping_margin_m * 1e3:.1f} mm{cases}; "
                 f"support area {st.hull_area_m2 * 1e4:.1f} cm^2; mass {st.mass_kg:.3f} kg")
        L.append("  hand model  active cov   z[mm] d_edge[mm] | min f [N] (load case)        cap [N] | max|mu| [N*m] cap")
        for i, hs in enumerate(st.hands):
            fs = [(ld.hands[i].force_n, ld.name) for ld in st.loads]
            fmin, fname = min(fs) if fs else (0.0, "-")
            mus = max(abs(ld.hands[i].torsion_nm) for ld in st.loads) if st.loads else 0.0
            z = f"{hs.mapped_position[2] * 1e3:6.1f}" if hs.mapped_position else "     -"
            de = f"{hs.d_edge_m * 1e3:8.1f}" if hs.d_edge_m is not None and hs.d_edge_m != float("inf") else "       -"
            L.append(f"  {hs.id:4d} {hs.model:6s} {'yes' if hs.active else 'no ':6s} {hs.coverage:4.2f} {z} {de}   | "
                     f"{fmin:9.2f} ({fname[:24]:24s}) {hs.force_capacity_n:7.2f} | {mus:8.3f}    {hs.torsion_capacity_nm:.2f}")
        if verbose:
            for ld in st.loads:
                fl = "  ".join(f"h{h.id}: f={h.force_n:7.2f} N mu={h.torsion_nm:+.3f}" for h in ld.hands)
                L.append(f"    {'ok ' if ld.feasible else 'FAIL'} {ld.name[:22]:22s} {fl}  residual {ld.residual:.3g}")
            L.append("    components: " + ", ".join(f"{k}={v:.3f}" for k, v in st.components.items()))
        L.append("  failed checks: " + ("none" if not st.failed_checks else ""))
        for f in st.failed_checks:
            L.append(f"    - {f}")
    L.append("")
    L.append(f"C = {rep.C:.4f}   Q_rob = {rep.Q_rob:.4f}   Q = {rep.Q:.4f}   J = {rep.J:.4f}   "
             f"all-stage feasible: {'yes' if rep.all_feasible else 'no'}")
    return "\n".join(L)


def _run_evaluate(args) -> int:
    from .layout_io import read_layout
    from .resolve import load_evaluator

    ev = load_evaluator(args.product, args.config)
    lay = read_layout(args.layout)
    models = lay.model_indices(ev.models.names)
    rep = ev.evaluate_layout(lay.positions, models, weights=args.weights, hand_ids=lay.ids)
    for warning in rep.warnings:
        print(f"fixture-planner: warning: {args.layout}: {warning}", file=sys.stderr)
    print(format_report(rep, verbose=args.verbose))
    limits = None
    if not args.no_limits:
        from .physics.directional_limits import format_limits, layout_directional_limits

        limits = layout_directional_limits(ev, lay.positions, models, slip=True)
        print("")
        print(f"predicted directional limits (model: tension, disc bending, torsion, tipping and slip; "
              f"capacities F_suc/alpha_sf, alpha_sf = {ev.config.physics.alpha_sf:g}; load at the grip point "
              "above the CoG; N for x/y/z, N*m for a/b/c; hN = the hand that fails):")
        print(format_limits([st.name for st in ev.stages], limits, lay.ids))
    if args.json:
        out = Path(args.json)
        d = rep.to_dict()
        d["layout"] = lay.to_dict()
        if limits is not None:
            d["directional_limits"] = [[x.to_dict() for x in st] for st in limits]
        try:
            out.write_text(json.dumps(d, indent=2) + "\n")
        except OSError as exc:
            raise FixturePlannerError(f"{out}: cannot write JSON report ({exc.strerror})") from None
    return 0


def add_evaluate(sub) -> None:
    p = sub.add_parser("evaluate", help="evaluate a layout over all stages of a product")
    _common(p)
    p.add_argument("--layout", required=True, help="layout JSON: {\"hands\": [{\"id\", \"model\", \"position\"}]} [m]")
    p.add_argument("--weights", default=None, help="objective weights preset J1..J10 (default from the config: J4)")
    p.add_argument("--json", default=None, metavar="OUT", help="also write the full report as JSON to OUT")
    p.add_argument("--verbose", "-v", action="store_true", help="print every load case and the score components")
    p.add_argument("--no-limits", action="store_true",
                   help="skip the predicted limits of the 11 directional tests per stage")
    p.set_defaults(func=_run_evaluate)


# ------------------------------------------------------------------------- show
def _run_show(args) -> int:
    from .layout_io import read_layout
    from .plotting import draw_stage
    from .resolve import load_evaluator

    ev = load_evaluator(args.product, args.config)
    if not 0 <= args.stage < ev.n_stages:
        raise FixturePlannerError(f"--stage {args.stage}: the product {ev.product.name} has stages 0..{ev.n_stages - 1}")
    pos = models = None
    ids = (1, 2, 3)
    if args.layout:
        lay = read_layout(args.layout)
        pos, models, ids = lay.positions, lay.model_indices(ev.models.names), lay.ids
    try:
        out = draw_stage(ev, args.stage, args.out, pos, models, ids)
    except OSError as exc:
        raise FixturePlannerError(f"{args.out}: cannot write image ({exc.strerror})") from None
    print(f"wrote {out}")
    return 0


def add_show(sub) -> None:
    p = sub.add_parser("show", help="draw a stage's R/G/E classification (paper Fig. rgo) with a layout")
    _common(p)
    p.add_argument("--stage", type=int, required=True, help="stage index (0 = intact)")
    p.add_argument("--layout", default=None, help="layout JSON to draw on it")
    p.add_argument("--out", required=True, help="output PNG")
    p.set_defaults(func=_run_show)


#: The subcommand registrars, in help order. Append ``add_<name>`` functions to extend the CLI.
SUBCOMMANDS: List[SubcommandAdder] = [add_products, add_evaluate, add_show]


def register(adder: SubcommandAdder) -> None:
    """Add a subcommand registrar (idempotent)."""
    if adder not in SUBCOMMANDS:
        SUBCOMMANDS.append(adder)


def _discover() -> None:
    """Import optional subcommand modules that live next to this one (e.g. a ``plan`` command in
    ``cli_plan.py`` exposing ``add_plan``), so that adding a file is enough."""
    import importlib

    for modname, fn in (("cli_plan", "add_plan"), ("cli_check", "add_check"), ("cli_batch", "add_plan_batch"),
                        ("cli_repair", "add_repair")):
        try:
            mod = importlib.import_module(f"{__package__}.{modname}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__package__}.{modname}":
                raise
            continue
        register(getattr(mod, fn))


def build_parser() -> argparse.ArgumentParser:
    _discover()
    ap = argparse.ArgumentParser(prog="fixture-planner", description="Shared fixture-layout planner across disassembly stages.")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for add in SUBCOMMANDS:
        add(sub)
    return ap


def main(argv: Optional[List[str]] = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except FixturePlannerError as exc:
        print(f"fixture-planner: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # the reader left (`... | head`): end quietly, as a command killed by SIGPIPE would; stdout
        # goes to /dev/null so the interpreter's final flush cannot raise again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE


if __name__ == "__main__":
    raise SystemExit(main())
