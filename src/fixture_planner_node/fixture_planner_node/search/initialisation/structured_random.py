"""Structured-random initialisation (the paper's baseline, Table ``tab:dp_seed_ablation``): the BO
seeds are candidates drawn on the stage-0 candidate domain with random models, each hand where its
model is covered (:meth:`CandidateSpace.sample`), deduplicated and evaluated at every stage."""
from __future__ import annotations

import numpy as np

from ...physics.evaluator import Evaluator
from ..encoding.archive import Archive
from ..encoding.candidates import CandidateSpace


def random_seeds(ev: Evaluator, space: CandidateSpace, archive: Archive, n: int, weights,
                 rng: np.random.Generator, phase: str = "seed") -> np.ndarray:
    """Add ``n`` distinct structured-random candidates (evaluated) to ``archive``; returns their rows."""
    idx_parts, m_parts, seen = [], [], set()
    got = 0
    for _ in range(100):
        if got >= n:
            break
        idx, models = space.sample(rng, 2 * (n - got) + 8)
        keys = space.keys(idx, models)
        keep = []
        for i, k in enumerate(keys.tolist()):
            if k not in seen and got + len(keep) < n:
                seen.add(k)
                keep.append(i)
        idx_parts.append(idx[keep])
        m_parts.append(models[keep])
        got += len(keep)
    idx, models = np.concatenate(idx_parts), np.concatenate(m_parts)
    res = ev.evaluate_batch(space.positions(idx), models, weights=weights)
    return archive.add(idx, models, res, phase, 0)
