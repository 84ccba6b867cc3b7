"""Figures of a planning run: DDPM samples per refinement round (paper Fig. ``fig:Generation_slices``)
and the BO result (Fig. ``fig:boresult``: cumulative unique all-stage-feasible count; explored
support locations with the chosen layout). matplotlib with the Agg backend, PNG files."""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, List, Union

import numpy as np

from .statistics import cumulative_unique_feasible

if TYPE_CHECKING:  # the loop imports reporting, never the other way round
    from ..loop.planner import PlanResult

HAND_COLORS = ("tab:blue", "tab:orange", "tab:purple")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _domain(ax, res: PlanResult) -> None:
    g = res.evaluator.domain_points * 1e3
    ax.scatter(g[:, 0], g[:, 1], s=1, c="0.88", marker="s", linewidths=0, rasterized=True, label="G_0")
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")


def plot_ddpm_rounds(res: PlanResult, out: Union[str, Path]) -> Path:
    """One panel per refinement round R0..: the generated hand positions (before deduplication,
    mapped to G_0) over the stage-0 domain, coloured by hand; the title gives the round's mean J and
    all-stage-feasible share of the newly evaluated layouts."""
    plt = _plt()
    out = Path(out)
    gen: List[np.ndarray] = res.ddpm.generated if res.ddpm else []
    n = max(len(gen), 1)
    cols = min(3, n)
    rows = int(np.ceil(n / cols))
    lo, hi = res.evaluator.domain_bounds
    aspect = float(np.clip((hi[1] - lo[1]) / max(hi[0] - lo[0], 1e-9), 0.2, 3.0))
    fig, axes = plt.subplots(rows, cols, figsize=(4.8 * cols, (4.8 * aspect + 1.0) * rows), squeeze=False)
    for k in range(rows * cols):
        ax = axes[k // cols][k % cols]
        if k >= len(gen):
            ax.axis("off")
            continue
        _domain(ax, res)
        p = res.evaluator.map_to_domain(gen[k]) * 1e3
        for i in range(3):
            ax.scatter(p[:, i, 0], p[:, i, 1], s=3, alpha=0.5, color=HAND_COLORS[i], label=f"hand {i + 1}")
        mj = res.ddpm.round_mean_J[k] if k < len(res.ddpm.round_mean_J) else float("nan")
        fr = res.ddpm.round_feasible[k] if k < len(res.ddpm.round_feasible) else float("nan")
        ax.set_title(f"R{k}: mean J {mj:.3f}, all-stage feasible {100 * fr:.0f} %", fontsize=9)
    axes[0][0].legend(loc="lower left", fontsize=7, markerscale=3)
    fig.suptitle(f"{res.evaluator.product.name}: DDPM samples per refinement round")
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out


def plot_bo(res: PlanResult, out: Union[str, Path]) -> Path:
    """(a) cumulative unique all-stage-feasible layouts over the BO iterations; (b) every hand
    position BO evaluated (grey: not all-stage feasible, coloured by J: feasible) and the chosen
    layout x* (suction circles)."""
    plt = _plt()
    from matplotlib.patches import Circle

    out = Path(out)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.6), gridspec_kw={"width_ratios": [1, 1.6]})
    curve = cumulative_unique_feasible(res.archive, res.bo_rows)
    a1.plot(np.arange(1, len(curve) + 1), curve, color="tab:green")
    # method evolve: its archive keeps the all-stage-feasible layouts of the CMA-ES and polish phases
    evolve = getattr(res, "method", "paper") == "evolve"
    a1.set_xlabel("archived CMA-ES / polish layout" if evolve else "BO iteration")
    a1.set_ylabel("unique all-stage-feasible layouts")
    a1.grid(alpha=0.3)
    a1.set_title("(1) cumulative unique all-stage-feasible")
    _domain(a2, res)
    ar = res.archive
    rows = res.bo_rows
    if len(rows):
        p = ar.positions(rows) * 1e3
        f = ar.all_feasible[rows]
        a2.scatter(p[~f][..., 0].ravel(), p[~f][..., 1].ravel(), s=4, c="0.55", alpha=0.5, label="explored (infeasible)")
        if f.any():
            sc = a2.scatter(p[f][..., 0].ravel(), p[f][..., 1].ravel(), s=6, c=np.repeat(ar.J[rows][f], 3),
                            cmap="viridis", label="explored (all-stage feasible)")
            fig.colorbar(sc, ax=a2, label="J")
    if res.report is not None:
        for h in res.report.hands:
            r = float(res.evaluator.models.r_suc[res.evaluator.models.index(h.model)]) * 1e3
            a2.add_patch(Circle((h.position[0] * 1e3, h.position[1] * 1e3), r, fill=False, lw=2, color="red"))
            a2.annotate(f"{h.id}:{h.model}", (h.position[0] * 1e3, h.position[1] * 1e3), fontsize=8, color="red",
                        xytext=(4, 4), textcoords="offset points")
        a2.set_title(f"(2) explored locations, x* (red): J = {res.report.J:.4f}")
    a2.legend(loc="lower left", fontsize=7, markerscale=2)
    fig.suptitle(f"{res.evaluator.product.name}: {'evolve' if evolve else 'BO'} search")
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out


def write_plots(res: PlanResult, folder: Union[str, Path]) -> List[Path]:
    """Write ``ddpm_rounds.png`` (DDPM runs only) and ``bo_result.png`` into ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    if res.ddpm is not None and res.ddpm.generated:
        out.append(plot_ddpm_rounds(res, folder / "ddpm_rounds.png"))
    out.append(plot_bo(res, folder / "bo_result.png"))
    return out
