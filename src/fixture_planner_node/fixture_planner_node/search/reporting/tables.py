"""The ablation results as text tables in the paper's form (Tables ``tab:jk_preset_results`` and
``tab:dp_seed_ablation``); the rows come from :mod:`fixture_planner_node.search.loop.ablations`."""
from __future__ import annotations

from typing import Any, Dict, List


def _f(x, fmt="{:.3f}") -> str:
    return "--" if x is None else fmt.format(x)


def format_weight_table(rows: List[Dict[str, Any]], stage_count: int) -> str:
    """Text table in the form of Table tab:jk_preset_results."""
    qh = " ".join(f"{'Q' + str(s):>6s}" for s in range(stage_count))
    head = (f"{'Combination':22s} {'Statistic':12s} {qh} {'r4/4%':>6s} {'r_feas':>6s} {'v':>6s} {'J_10%':>6s} "
            f"{'J_top':>6s} {'Qnew*':>6s} {'N_uniq':>6s}")
    L = ["Multi-stage BO objective settings (statistics over the BO evaluations, seeds excluded; "
         "trimmed means drop 10 % at each end)", head, "-" * len(head)]
    for r in rows:
        st = r["statistics"]
        lab = f"{r['preset']} ({r['triplet'][0]:.2f},{r['triplet'][1]:.2f},{r['triplet'][2]:.2f})"
        q = " ".join(f"{_f(x):>6s}" for x in st["Q_trimmed"])
        L.append(f"{lab:22s} {'Trimmed mean':12s} {q} {_f(st['r44_percent'], '{:.1f}'):>6s} {_f(st['r_feas_trimmed']):>6s} "
                 f"{_f(st['v_trimmed']):>6s} {_f(st['J_trimmed']):>6s} {_f(st['J_top']):>6s} {'--':>6s} "
                 f"{st['unique_all_feasible']:6d}")
        bn = st.get("best_new")
        qb = " ".join(f"{_f(x):>6s}" for x in (bn["Q"] if bn else [None] * stage_count))
        L.append(f"{'':22s} {'Best new':12s} {qb} {'--':>6s} {'--':>6s} {'--':>6s} {'--':>6s} {'--':>6s} "
                 f"{_f(bn['Q_mean'] if bn else None):>6s} {'':>6s}")
    return "\n".join(L)


def format_init_table(rows: List[Dict[str, Any]], stage_count: int) -> str:
    """Text table in the form of Table tab:dp_seed_ablation."""
    qh = " ".join(f"{'Q' + str(s):>6s}" for s in range(stage_count))
    head = f"{'Initialization':20s} {qh} {'r4/4%':>6s} {'r_feas':>6s} {'v':>6s} {'J_10%':>6s} {'N_uniq':>6s} {'J*':>7s}"
    L = ["DDPM-seed ablation (trimmed-mean stage quality; statistics over the BO evaluations, seeds excluded)",
         head, "-" * len(head)]
    for r in rows:
        st = r["statistics"]
        lab = "Without DDPM seeds" if r["init"] == "random" else "With DDPM seeds"
        q = " ".join(f"{_f(x):>6s}" for x in st["Q_trimmed"])
        L.append(f"{lab:20s} {q} {_f(st['r44_percent'], '{:.1f}'):>6s} {_f(st['r_feas_trimmed']):>6s} "
                 f"{_f(st['v_trimmed']):>6s} {_f(st['J_trimmed']):>6s} {st['unique_all_feasible']:6d} "
                 f"{_f(r['J_star'], '{:.4f}'):>7s}")
    return "\n".join(L)
