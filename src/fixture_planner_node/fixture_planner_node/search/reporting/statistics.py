"""Run statistics of Tables ``tab:jk_preset_results`` and ``tab:dp_seed_ablation``.

Computed over the BO evaluations (the initial seeds excluded, as in the paper): per-stage trimmed
mean quality Q_0..Q_S, the all-stage-feasible rate r_4/4 [%], the trimmed means of the
feasible-stage ratio |S_feas| / |S_all|, of the mean violation degree over the stages and of J_k,
the mean of the top-100 J_k, the number of unique all-stage-feasible layouts N_4/4^uniq, and the
"best new support": the all-stage-feasible BO evaluation with the highest J_k, its stage qualities
and their mean Q_mean^new,*. Trimmed means drop ``trim`` of the values at each end
(``scipy.stats.trim_mean``; paper: 10 %).
"""
from __future__ import annotations

from typing import Any, Dict

import numpy as np
from scipy.stats import trim_mean

from ..encoding.archive import Archive


def run_statistics(archive: Archive, rows: np.ndarray, trim: float = 0.10, top_n: int = 100) -> Dict[str, Any]:
    """The statistics over the records ``rows`` (normally the BO evaluations) of ``archive``.

    Returns a JSON-ready dict: ``n``, ``Q_trimmed`` (list per stage), ``r44_percent``,
    ``r_feas_trimmed``, ``v_trimmed``, ``J_trimmed``, ``J_top``, ``top_n``, ``n_all_feasible``,
    ``unique_all_feasible``, ``best_new`` ({``Q``, ``Q_mean``, ``J``, ``record``} or None), ``trim``.
    """
    rows = np.asarray(rows, np.int64)
    S = archive.S
    out: Dict[str, Any] = {"n": int(len(rows)), "trim": float(trim), "top_n": int(top_n)}
    if len(rows) == 0:
        out.update(Q_trimmed=[None] * S, r44_percent=None, r_feas_trimmed=None, v_trimmed=None, J_trimmed=None,
                   J_top=None, n_all_feasible=0, unique_all_feasible=0, best_new=None)
        return out
    Q = archive.quality[rows]
    h = archive.feasible[rows]
    v = archive.violation[rows]
    J = archive.J[rows]
    allf = h.all(axis=1)
    out["Q_trimmed"] = [float(trim_mean(Q[:, s], trim)) for s in range(S)]
    out["r44_percent"] = float(100.0 * allf.mean())
    out["r_feas_trimmed"] = float(trim_mean(h.mean(axis=1), trim))
    out["v_trimmed"] = float(trim_mean(v.mean(axis=1), trim))
    out["J_trimmed"] = float(trim_mean(J, trim))
    out["J_top"] = float(np.sort(J)[::-1][:top_n].mean())
    out["n_all_feasible"] = int(allf.sum())
    out["unique_all_feasible"] = int(len(np.unique(archive.key[rows][allf])))
    out["best_new"] = None
    if allf.any():
        fr = rows[allf]
        b = int(fr[np.lexsort((np.arange(len(fr)), -archive.J[fr]))[0]])
        out["best_new"] = {"Q": [float(x) for x in archive.quality[b]], "Q_mean": float(archive.quality[b].mean()),
                           "J": float(archive.J[b]), "record": b}
    return out


def cumulative_unique_feasible(archive: Archive, rows: np.ndarray) -> np.ndarray:
    """(len(rows),) number of distinct all-stage-feasible candidates among ``rows[:t + 1]``."""
    rows = np.asarray(rows, np.int64)
    seen = set()
    out = np.zeros(len(rows), np.int64)
    allf = archive.all_feasible
    for t, r in enumerate(rows.tolist()):
        if allf[r]:
            seen.add(int(archive.key[r]))
        out[t] = len(seen)
    return out


def format_statistics_row(label: str, st: Dict[str, Any], S: int) -> str:
    """One text row: label, Q_0..Q_S, r_4/4, r_feas, v, J trimmed, J top, N_uniq."""
    def f(x, fmt="{:.3f}"):
        return "   --" if x is None else fmt.format(x)
    q = " ".join(f(x) for x in st["Q_trimmed"])
    return (f"{label:22s} {q} {f(st['r44_percent'], '{:6.1f}')} {f(st['r_feas_trimmed'])} {f(st['v_trimmed'])} "
            f"{f(st['J_trimmed'])} {f(st['J_top'])} {st['unique_all_feasible']:6d}")
