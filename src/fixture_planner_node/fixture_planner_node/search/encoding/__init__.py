"""How a layout is represented in the search: :mod:`.candidates` (a hand = a G_0 point index and a
model index; keys for deduplication, BO features, the cheap stage-0 geometry, sampling and
perturbation on G_0) and :mod:`.archive` (the growing table of those candidates with their
evaluations, which every other part of the search reads and writes)."""
from .archive import Archive
from .candidates import CandidateSpace, Stage0Geometry

__all__ = ["Archive", "CandidateSpace", "Stage0Geometry"]
