"""Analytic acquisition values (Eq. ``bo_candidate_selection``): expected improvement of the two
surrogates' posteriors, blended by alpha_acq and gated by the stage-0 feasibility proxy.

Shapes: every array is (M,) over the candidate pool K_t.
"""
from __future__ import annotations

import numpy as np
from scipy.stats import norm


def expected_improvement(mean: np.ndarray, sd: np.ndarray, best: float, xi: float = 0.0) -> np.ndarray:
    """EI for maximisation: E[max(f - best - xi, 0)] under f ~ N(mean, sd^2); sd = 0 gives the plain
    improvement."""
    mean = np.asarray(mean, float)
    sd = np.asarray(sd, float)
    imp = mean - best - xi
    out = np.maximum(imp, 0.0)
    pos = sd > 1e-12
    z = imp[pos] / sd[pos]
    out[pos] = imp[pos] * norm.cdf(z) + sd[pos] * norm.pdf(z)
    return np.maximum(out, 0.0)


def feasibility_gate(proxy: np.ndarray, floor: float) -> np.ndarray:
    """g = floor + (1 - floor) f_proxy (paper: 0.3 + 0.7 f_proxy)."""
    return floor + (1.0 - floor) * np.asarray(proxy, float)


def blended_acquisition(ei_q0: np.ndarray, ei_j: np.ndarray, alpha: float, proxy: np.ndarray,
                        gate_floor: float) -> np.ndarray:
    """a = [(1 - alpha) EI_Q0 + alpha EI_J] g."""
    return ((1.0 - alpha) * np.asarray(ei_q0, float) + alpha * np.asarray(ei_j, float)) * feasibility_gate(proxy, gate_floor)
