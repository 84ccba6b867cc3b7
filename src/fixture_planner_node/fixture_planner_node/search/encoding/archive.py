"""The archive of physics-evaluated candidates of one planning run.

Each record is one candidate on G_0 (hand indices ``idx`` (3,), ``models`` (3,)) with its
evaluation under the run's weights: per stage Q, h, v; C, Q_rob, Q_k, J; the stage-0 proxy; the
phase that produced it (``"random"``, ``"R0"``..``"R5"``, ``"seed"`` for random-init seeds, ``"bo"``)
and a step (DDPM round or BO iteration). Arrays grow by doubling.
"""
from __future__ import annotations

from typing import Dict, Iterable, List, Optional

import numpy as np

from ...physics.evaluator import BatchEvaluation
from .candidates import CandidateSpace


class Archive:
    """Growing table of evaluated records.

    Args:
        space: the candidate space (for keys and positions).
        n_stages: number of stages S.
    """

    _FIELDS = {"idx": ((3,), np.int64), "models": ((3,), np.int64), "key": ((), np.int64),
               "J": ((), float), "C": ((), float), "Q_rob": ((), float), "Qk": ((), float), "proxy": ((), float),
               "step": ((), np.int64), "phase": ((), np.int64)}

    def __init__(self, space: CandidateSpace, n_stages: int):
        self.space = space
        self.S = int(n_stages)
        self.n = 0
        self._cap = 0
        self._a: Dict[str, np.ndarray] = {}
        self._phases: List[str] = []
        self._keys: Dict[int, int] = {}   # key -> first row
        self._grow(1024)

    def _grow(self, need: int) -> None:
        cap = max(need, 2 * self._cap, 1024)
        specs = dict(self._FIELDS)
        specs.update({"quality": ((self.S,), float), "feasible": ((self.S,), bool), "violation": ((self.S,), float)})
        for name, (shape, dt) in specs.items():
            new = np.zeros((cap,) + shape, dt)
            if name in self._a:
                new[:self.n] = self._a[name][:self.n]
            self._a[name] = new
        self._cap = cap

    def _phase_code(self, phase: str) -> int:
        if phase not in self._phases:
            self._phases.append(phase)
        return self._phases.index(phase)

    # ------------------------------------------------------------------ adding
    def add(self, idx: np.ndarray, models: np.ndarray, res: BatchEvaluation, phase: str, step: int = 0,
            rows: Optional[np.ndarray] = None) -> np.ndarray:
        """Append candidates with their evaluation (``rows`` of ``res``, default all); returns the new
        record indices."""
        idx = np.asarray(idx, np.int64).reshape(-1, 3)
        models = np.asarray(models, np.int64).reshape(-1, 3)
        rows = np.arange(len(idx)) if rows is None else np.asarray(rows, np.int64)
        k = len(idx)
        if self.n + k > self._cap:
            self._grow(self.n + k)
        a, b = self.n, self.n + k
        A = self._a
        A["idx"][a:b], A["models"][a:b] = idx, models
        keys = self.space.keys(idx, models)
        A["key"][a:b] = keys
        A["J"][a:b], A["C"][a:b] = res.J[rows], res.C[rows]
        A["Q_rob"][a:b], A["Qk"][a:b], A["proxy"][a:b] = res.Q_rob[rows], res.Q[rows], res.proxy[rows]
        A["quality"][a:b], A["feasible"][a:b], A["violation"][a:b] = res.quality[rows], res.feasible[rows], res.violation[rows]
        A["step"][a:b] = step
        A["phase"][a:b] = self._phase_code(phase)
        for r, kk in enumerate(keys.tolist()):
            self._keys.setdefault(kk, a + r)
        self.n = b
        return np.arange(a, b)

    # ------------------------------------------------------------------ access
    def __len__(self) -> int:
        return self.n

    def __getattr__(self, name: str) -> np.ndarray:
        a = self.__dict__.get("_a")
        if a is not None and name in a:
            return a[name][:self.n]
        raise AttributeError(name)

    @property
    def all_feasible(self) -> np.ndarray:
        return self.feasible.all(axis=1)

    def phase_names(self) -> np.ndarray:
        """(n,) phase label of every record."""
        return np.array(self._phases, dtype=object)[self.phase] if self.n else np.array([], dtype=object)

    def rows_of(self, phases: Iterable[str]) -> np.ndarray:
        codes = [self._phases.index(p) for p in phases if p in self._phases]
        return np.nonzero(np.isin(self.phase, codes))[0]

    def contains(self, keys: np.ndarray) -> np.ndarray:
        """(k,) bool: key already in the archive."""
        return np.fromiter((int(k) in self._keys for k in np.asarray(keys).ravel()), bool, count=np.asarray(keys).size)

    def first_rows(self, keys: np.ndarray) -> np.ndarray:
        """(k,) int64: the first record of each key, -1 where the key is not in the archive."""
        keys = np.asarray(keys).ravel()
        return np.fromiter((self._keys.get(int(k), -1) for k in keys.tolist()), np.int64, count=keys.size)

    def unique_rows(self, rows: Optional[np.ndarray] = None) -> np.ndarray:
        """First record of each distinct candidate (among ``rows``), in record order."""
        rows = np.arange(self.n) if rows is None else np.asarray(rows, np.int64)
        _, first = np.unique(self.key[rows], return_index=True)
        return rows[np.sort(first)]

    def best_rows(self, n: int, rows: Optional[np.ndarray] = None, feasible_first: bool = True) -> np.ndarray:
        """Up to ``n`` unique records with the highest J (all-stage-feasible ones first when asked);
        ties keep record order (deterministic)."""
        u = self.unique_rows(rows)
        if len(u) == 0:
            return u
        J = self.J[u]
        if feasible_first:
            order = np.lexsort((np.arange(len(u)), -J, ~self.all_feasible[u]))
        else:
            order = np.lexsort((np.arange(len(u)), -J))
        return u[order[:n]]

    def positions(self, rows: np.ndarray) -> np.ndarray:
        return self.space.positions(self.idx[np.asarray(rows, np.int64)])
