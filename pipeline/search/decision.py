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
    task: np.ndarray | None = None,
    task_rule: str = "",
) -> dict[str, Any]:
    """Knee points (pymoo HighTradeoffPoints, among `subset` of the rows) and the row closest
    to the pseudo-weights, in the scaled objective space normalized to [0, 1] over the front.

    HighTradeoffPoints marks the designs whose trade-off with their neighbours is an outlier
    (2 sigma); on a dense archive most of the boundary qualifies, so it looks at a spread-out
    subset (the last population's front) instead.

    `task` (a mask over the rows, described by `task_rule`) restricts both to the designs that
    do the task: the front is normalized over them, the knees are among the subset's designs
    that do it and the pseudo-weight pick is one of them. A front's tail of designs that hardly
    move (springs off: accuracy ~0.53, energy ~1e-10) trades decades of energy for nothing and
    is where the knee lies otherwise. With fewer than three such designs, all rows; with fewer
    than three of them in the subset, up to 100 of them evenly spaced in the rows' order.
    """
    weights = np.asarray(pseudo_weights, dtype=float)
    weights = weights / weights.sum()
    among = np.arange(len(rows)) if task is None else np.flatnonzero(task)
    restricted = task is not None and len(among) >= 3
    if not restricted:
        among = np.arange(len(rows))
    subset = np.asarray(subset, dtype=int)
    subset = subset[np.isin(subset, among)]
    knees_among = f"{len(subset)} spread-out front designs (the last population's front)" + (
        " that do the task" if restricted else ""
    )
    if restricted and len(subset) < 3:  # e.g. a short run: up to 100 of them, evenly spaced
        subset = among[np.unique(np.linspace(0, len(among) - 1, min(len(among), 100)).astype(int))]
        knees_among = (
            f"{len(subset)} front designs that do the task, evenly spaced in the front's order"
        )
    out: dict[str, Any] = {
        "space": "log(1 + f/s) per objective (problem.log_scale), normalized to [0, 1] over "
        "the front" + (" designs that do the task" if restricted else ""),
        "knees_among": knees_among,
        "task": {
            "rule": task_rule or "none: every front design",
            "designs": int(len(among)),
            "of": int(len(rows)),
            "applied": bool(restricted),
        },
    }
    if task is not None and not restricted:
        out["task"]["note"] = "fewer than three front designs do the task: picks among all"
    if len(among) < 3:
        out.update(knees=[], pseudo_weights=None)
        return out
    lo, hi = scaled[among].min(axis=0), scaled[among].max(axis=0)
    sn = (scaled - lo) / np.where(hi > lo, hi - lo, 1.0)
    knee_rows: list[int] = []
    if len(subset) >= 3:
        knees = HighTradeoffPoints()(sn[subset])
        if knees is not None:
            knee_rows = sorted(int(subset[i]) for i in np.atleast_1d(knees))
    out["knees"] = [row_dict(rows[i], columns, names) for i in knee_rows]
    index, pw = PseudoWeights(weights).do(sn[among], return_pseudo_weights=True)
    index = int(index)
    out["pseudo_weights"] = {
        "requested": weights.tolist(),
        "achieved": pw[index].tolist(),
        "design": row_dict(rows[among[index]], columns, names),
    }
    return out
