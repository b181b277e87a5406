"""The nondominated set of every feasible design seen.

Rows are (design variables, objectives, further outputs); dominance is on the objective
columns. A design equal in every objective to one already kept is not added, so the rows stay
mutually nondominated; the set's hypervolume therefore never decreases as designs arrive.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Archive:
    columns: tuple[str, ...]
    n_var: int
    n_obj: int
    rows: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))

    def __post_init__(self) -> None:
        if self.rows.size == 0:
            self.rows = np.empty((0, len(self.columns)))

    @property
    def F(self) -> np.ndarray:
        return self.rows[:, self.n_var : self.n_var + self.n_obj]

    @property
    def X(self) -> np.ndarray:
        return self.rows[:, : self.n_var]

    def add(self, rows: np.ndarray) -> int:
        """Add the rows that no kept row weakly dominates; drop kept rows they dominate.
        Returns how many of `rows` were kept."""
        if len(rows) == 0:
            return 0
        i, k = self.n_var, self.n_var + self.n_obj
        f = rows[:, i:k]
        # within the batch: drop a point dominated by another, or equal to an earlier one
        le = np.all(f[:, None, :] <= f[None, :, :], axis=2)  # le[a, b]: f[a] <= f[b]
        lt = np.any(f[:, None, :] < f[None, :, :], axis=2)
        dominated = np.any(le & lt, axis=0)
        equal = le & le.T
        earlier_equal = np.any(np.tril(equal, k=-1), axis=1)
        keep = ~dominated & ~earlier_equal
        rows, f = rows[keep], f[keep]
        old = self.F
        if len(old):
            # a new point weakly dominated by (or equal to) a kept one stays out
            weakly = np.any(np.all(old[:, None, :] <= f[None, :, :], axis=2), axis=0)
            rows, f = rows[~weakly], f[~weakly]
            # a kept point dominated by a new one leaves
            if len(f):
                gone = np.any(np.all(f[:, None, :] <= old[None, :, :], axis=2), axis=0)
                self.rows = self.rows[~gone]
        self.rows = np.vstack([self.rows, rows])
        return len(rows)

    def order(self) -> np.ndarray:
        """Row indices sorted by the objectives, first to last."""
        f = self.F
        return np.lexsort(tuple(f[:, j] for j in reversed(range(self.n_obj))))
