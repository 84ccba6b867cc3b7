"""Why no all-stage-feasible layout was found: per stage, how often it failed and which checks.

The failure message aggregates, over all evaluated records, the share infeasible at each stage, and,
over the detailed evaluator reports (:meth:`Evaluator.evaluate_layout`) of the best records, the
share that failed each kind of check (mapping, coverage, too few active hands, spacing, boundary
margin, tipping, tensile suction capacity, torsion capacity).
"""
from __future__ import annotations

from collections import Counter
from typing import Dict, List

import numpy as np

from ...physics.evaluator import Evaluator
from ..encoding.archive import Archive

#: (label, substring of the evaluator's failed-check text) in report order
CHECKS = (
    ("mapping (no candidate point within d_map)", "no G_s candidate"),
    ("suction-perimeter coverage", "perimeter coverage"),
    ("too few active hands", "active hands"),
    ("hand spacing (collision)", "spacing short"),
    ("boundary margin", "boundary margin"),
    ("tipping", "tipping"),
    ("tensile suction capacity", "tensile demand"),
    ("torsion capacity", "torsion"),
)


def classify_failures(failed_checks: List[str]) -> List[str]:
    """The check labels (from :data:`CHECKS`) that occur in a stage report's ``failed_checks``."""
    out = []
    for label, pat in CHECKS:
        if any(pat in f for f in failed_checks):
            out.append(label)
    return out


def diagnose(ev: Evaluator, archive: Archive, weights, top_reports: int) -> Dict:
    """Per-stage failure statistics of an archive with no all-stage-feasible record.

    Returns ``{"n": records, "stages": [{index, name, infeasible_fraction, checks: {label: fraction}}],
    "message": str}``; the message names the stages that blocked feasibility, most blocking first.
    """
    n = len(archive)
    stages = []
    if n == 0:
        return {"n": 0, "stages": [], "message": "no layout was evaluated"}
    infeas = 1.0 - archive.feasible.mean(axis=0)
    best = archive.best_rows(top_reports, feasible_first=False)
    counts = [Counter() for _ in range(ev.n_stages)]
    n_inf = np.zeros(ev.n_stages, np.int64)
    for r in best.tolist():
        rep = ev.evaluate_layout(archive.positions([r])[0], archive.models[r], weights=weights)
        for s, st in enumerate(rep.stages):
            if not st.feasible:
                n_inf[s] += 1
                counts[s].update(classify_failures(st.failed_checks))
    for s, st in enumerate(ev.stages):
        checks = {label: float(counts[s][label] / n_inf[s]) for label, _ in CHECKS if n_inf[s] and counts[s][label]}
        stages.append({"index": s, "name": st.name, "infeasible_fraction": float(infeas[s]),
                       "checks": dict(sorted(checks.items(), key=lambda kv: -kv[1])), "top_infeasible": int(n_inf[s])})
    parts = []
    for st in sorted(stages, key=lambda d: (-d["infeasible_fraction"], d["index"])):
        if st["infeasible_fraction"] <= 0:
            continue
        if st["top_infeasible"]:
            desc = ", ".join(f"{lab} {100 * fr:.0f} %" for lab, fr in st["checks"].items()) or "no single check"
            desc = f"failed checks among the {len(best)} best: {desc}"
        else:
            desc = f"the {len(best)} best pass it"
        parts.append(f"stage {st['index']} ('{st['name']}') infeasible in {100 * st['infeasible_fraction']:.0f} % "
                     f"of the {n} evaluated layouts ({desc})")
    worst = max(stages, key=lambda d: (d["infeasible_fraction"], -d["index"]))
    head = "no all-stage-feasible layout"
    if worst["checks"]:
        lab, fr = next(iter(worst["checks"].items()))
        head += (f": stage {worst['index']} ('{worst['name']}') failed {lab} in {100 * fr:.0f} % of the best "
                 f"evaluated layouts")
    return {"n": n, "stages": stages, "message": head + "; " + "; ".join(parts)}
