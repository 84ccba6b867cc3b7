"""Acquisition (Eq. ``bo_candidate_selection``): :mod:`.analytic` scores the candidate pool from the
surrogates' posteriors (EI of Q_0 and of J, blended, feasibility-gated); :mod:`.selection` picks
the next candidate (argmax or an exploration step)."""
from .analytic import blended_acquisition, expected_improvement, feasibility_gate
from .selection import select

__all__ = ["blended_acquisition", "expected_improvement", "feasibility_gate", "select"]
