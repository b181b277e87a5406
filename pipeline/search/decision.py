"""Choosing from a front: knee points, the design nearest to pseudo-weights, and how close the
front comes to a given design (the weighted-sum optima)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from pymoo.mcdm.high_tradeoff import HighTradeoffPoints
from pymoo.mcdm.pseudo_weights import PseudoWeights


def dominance_margin(front: np.ndarray, target: np.ndarray) -> tuple[float, int]:
    """The smallest m such that a front point f has f <= (1 + m) target in every objective
    (m < 0: a front point dominates the target strictly), and that point's index."""
    if len(front) == 0:
        return math.inf, -1
    m = np.max(front / target[None, :] - 1.0, axis=1)
    i = int(np.argmin(m))
    return float(m[i]), i


def row_dict(row: np.ndarray, columns: Sequence[str], names: Sequence[str]) -> dict[str, Any]:
    """A front row as JSON: the design under "p", every other column by name."""
    d = dict(zip(columns, (float(v) for v in row), strict=True))
    return {"p": {n: d.pop(n) for n in names}, **d}


def picks(
    rows: np.ndarray,
    scaled: np.ndarray,
    subset: np.ndarray,
    pseudo_weights: Sequence[float],
    columns: Sequence[str],
    names: Sequence[str],
) -> dict[str, Any]:
    """Knee points (pymoo HighTradeoffPoints, among `subset` of the rows) and the row closest
    to the pseudo-weights, in the scaled objective space normalized to [0, 1] over the front.

    HighTradeoffPoints marks the designs whose trade-off with their neighbours is an outlier
    (2 sigma); on a dense archive most of the boundary qualifies, so it looks at a spread-out
    subset (the last population's front) instead.
    """
    weights = np.asarray(pseudo_weights, dtype=float)
    weights = weights / weights.sum()
    out: dict[str, Any] = {
        "space": "log(1 + f/s) per objective (problem.log_scale), normalized to [0, 1] over "
        "the front",
        "knees_among": f"{len(subset)} spread-out front designs (the last population's front)",
    }
    if len(rows) < 3:
        out.update(knees=[], pseudo_weights=None)
        return out
    lo, hi = scaled.min(axis=0), scaled.max(axis=0)
    sn = (scaled - lo) / np.where(hi > lo, hi - lo, 1.0)
    knee_rows: list[int] = []
    if len(subset) >= 3:
        knees = HighTradeoffPoints()(sn[subset])
        if knees is not None:
            knee_rows = sorted(int(subset[i]) for i in np.atleast_1d(knees))
    out["knees"] = [row_dict(rows[i], columns, names) for i in knee_rows]
    index, pw = PseudoWeights(weights).do(sn, return_pseudo_weights=True)
    index = int(index)
    out["pseudo_weights"] = {
        "requested": weights.tolist(),
        "achieved": pw[index].tolist(),
        "design": row_dict(rows[index], columns, names),
    }
    return out
