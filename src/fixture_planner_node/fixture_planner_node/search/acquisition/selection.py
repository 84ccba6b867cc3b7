"""Choosing the next candidate from the acquisition values (Eq. ``bo_candidate_selection``): the
argmax, or with a small probability an exploration step among the top-ranked or the rest.

Shapes: ``acq`` is (M,) over the candidate pool K_t.
"""
from __future__ import annotations

from typing import Tuple

import numpy as np


def select(acq: np.ndarray, rng: np.random.Generator, explore_prob: float, explore_top: int,
           explore_top_prob: float) -> Tuple[int, str]:
    """Index of the next candidate and how it was chosen: ``"argmax"``, ``"explore-top"`` (uniform
    among the ``explore_top`` best-ranked) or ``"explore-pool"`` (uniform among the rest).

    The random numbers are drawn in the same order whatever the branch (determinism)."""
    acq = np.asarray(acq, float)
    M = len(acq)
    if M == 0:
        raise ValueError("empty candidate pool")
    u_explore, u_kind, u_pick = rng.random(3)
    if M == 1 or u_explore >= explore_prob:
        return int(np.argmax(acq)), "argmax"
    order = np.argsort(-acq, kind="stable")
    top = min(explore_top, M)
    if u_kind < explore_top_prob or top >= M:
        return int(order[min(int(u_pick * top), top - 1)]), "explore-top"
    rest = order[top:]
    return int(rest[min(int(u_pick * len(rest)), len(rest) - 1)]), "explore-pool"
