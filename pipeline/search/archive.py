"""The nondominated set of every feasible design seen.

Rows are (design variables, objectives, further outputs); dominance is on the objective
columns. A design equal in every objective to one already kept is not added, so the rows stay
mutually nondominated; the set's hypervolume therefore never decreases as designs arrive.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field

import numpy as np

SWEEP_BATCH = 300  # a batch larger than this is merged by the sweep (see Archive.add)


def nondominated_mask(f: np.ndarray) -> np.ndarray:
    """Rows of f (at most three objectives) that no other row weakly dominates; of equal
    rows, the first. Rows in lexicographic order: a row is out when a kept row before it is
    <= in objectives 2 and 3 (objective 1 is <= by the order); the kept rows' (f2, f3) form a
    staircase (f2 up, f3 down), so the test is one bisection."""
    n, m = f.shape
    g = np.hstack([f, np.zeros((n, 3 - m))]) if m < 3 else f
    order = np.lexsort((np.arange(n), g[:, 2], g[:, 1], g[:, 0]))
    keep = np.zeros(n, dtype=bool)
    stair1: list[float] = []
    stair2: list[float] = []
    for i, a, b in zip(order.tolist(), g[order, 1].tolist(), g[order, 2].tolist(), strict=True):
        j = bisect.bisect_right(stair1, a) - 1
        if j >= 0 and stair2[j] <= b:
            continue  # weakly dominated by a kept row
        keep[i] = True
        lo = bisect.bisect_left(stair1, a)
        hi = lo
        while hi < len(stair2) and stair2[hi] >= b:
            hi += 1
        stair1[lo:hi] = [a]
        stair2[lo:hi] = [b]
    return keep


def weakly_below(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """w[p, q] = a[p] <= b[q] in every objective, one objective at a time (no len(a) x len(b)
    x m intermediate: the archive's merge runs after every generation)."""
    w = a[:, None, 0] <= b[None, :, 0]
    for j in range(1, a.shape[1]):
        w &= a[:, None, j] <= b[None, :, j]
    return w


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
        if self.n_obj <= 3 and len(rows) > SWEEP_BATCH:
            return self._add_by_sweep(rows)
        i, k = self.n_var, self.n_var + self.n_obj
        f = rows[:, i:k]
        # within the batch: drop a point dominated by another, or equal to an earlier one
        le = weakly_below(f, f)  # le[a, b]: f[a] <= f[b]
        equal = le & le.T
        dominated = np.any(le & ~equal, axis=0)
        earlier_equal = np.any(np.tril(equal, k=-1), axis=1)
        keep = ~dominated & ~earlier_equal
        rows, f = rows[keep], f[keep]
        old = self.F
        if len(old):
            # a new point weakly dominated by (or equal to) a kept one stays out
            weakly = np.any(weakly_below(old, f), axis=0)
            rows, f = rows[~weakly], f[~weakly]
            # a kept point dominated by a new one leaves
            if len(f):
                gone = np.any(weakly_below(f, old), axis=0)
                self.rows = self.rows[~gone]
        self.rows = np.vstack([self.rows, rows])
        return len(rows)

    def _add_by_sweep(self, rows: np.ndarray) -> int:
        """`add` for a large batch and at most three objectives: one sweep over the kept rows
        and the batch together (O(N log N) comparisons instead of N x batch), same result."""
        both = np.vstack([self.rows, rows])
        keep = nondominated_mask(both[:, self.n_var : self.n_var + self.n_obj])
        self.rows = both[keep]
        return int(np.count_nonzero(keep[len(both) - len(rows) :]))

    def order(self) -> np.ndarray:
        """Row indices sorted by the objectives, first to last."""
        f = self.F
        return np.lexsort(tuple(f[:, j] for j in reversed(range(self.n_obj))))
