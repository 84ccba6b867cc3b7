"""Weak hands: a hand that lost vacuum during a stage is taken as having a weak seal.

Model (``repair.weak_hands`` in ``config/planner.yaml``): the hand's suction force F_suc is scaled
by ``suction_factor`` and its torsion capacity T_suc by ``torsion_factor`` (0 = it only pushes:
no tensile force, no torsion; the packaged 0, 0). A hand that lost vacuum under an operation's
load is evidence that its capacity is below that load; the measurements name the hand, not the
load, so 0 is the bound the evidence gives (a milder factor let the planner call a hand holding
that then let go again under the same pulls). The weakness belongs to the hand's balloon, so it
follows the hand wherever it is moved; a model change replaces the balloon, and the new one is not
weak. A hand can also be retracted (lowered out of contact): then it carries nothing at all.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from .config import WeakHands


def weak_mask(hand_ids: Sequence[int], weak_ids: Sequence[int]) -> np.ndarray:
    """(3,) True for the hands (in layout order) listed as weak."""
    weak = {int(i) for i in weak_ids}
    return np.array([int(h) in weak for h in hand_ids], bool)


def capacity_scale(weak: np.ndarray, model_changed: np.ndarray, cfg: WeakHands) -> np.ndarray:
    """(N, 3, 2) factors on (F_suc, T_suc) of each hand of N candidates, for
    :meth:`~fixture_planner_node.physics.evaluator.Evaluator.evaluate_stages`.

    Args:
        weak: (3,) the weak hands. model_changed: (N, 3) or (3,) whether a candidate gives the hand
            another model (a new balloon: no longer weak). cfg: the configured factors.
    """
    changed = np.atleast_2d(np.asarray(model_changed, bool))
    still = np.asarray(weak, bool)[None, :] & ~changed                      # (N, 3)
    out = np.ones(changed.shape + (2,))
    out[still, 0] = cfg.suction_factor
    out[still, 1] = cfg.torsion_factor
    return out
