"""Knees and picks come from the designs that do the task (issue 20, item 5).

On the best-known front (tests/support/data/pareto_reference_front.csv, 8000 designs of the default
problem) the knee of HighTradeoffPoints, unrestricted, lands in the front's degenerate tail:
springs off, a machine that hardly moves in T_r (accuracy ~0.53, energy down to 1e-32), which
trades decades of energy for nothing. decision.picks with the task mask (decision.max_accuracy
= 0.05 in the study) never picks from it: over 20 seeded spread-out subsets every knee and the
pseudo-weight pick have accuracy <= 0.05, and the pick is the one recomputed here among them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.search import decision
from pipeline.studies import pareto

FRONT = Path(__file__).resolve().parents[1] / "support" / "data" / "pareto_reference_front.csv"
NAMES = ["k_b", "k_t", "delta_b", "delta_t"]
OBJ = ["accuracy", "energy", "mass"]
BOUND = 0.05
WEIGHTS = [0.4, 0.3, 0.3]


@pytest.fixture(scope="module")
def front() -> pd.DataFrame:
    return pd.read_csv(FRONT, comment="#")


def scaled(f: np.ndarray) -> np.ndarray:
    s = np.log1p(f / np.array([1e-3, 1e-4, 1.0]))
    s[:, 2] = f[:, 2]
    return s


def subsets(n: int) -> list[np.ndarray]:
    rng = np.random.default_rng(20)
    return [np.sort(rng.choice(n, 100, replace=False)) for _ in range(20)]


def test_the_front_has_a_degenerate_tail(front):
    tail = front[front["accuracy"] > 0.5]
    assert len(tail) >= 20 and tail["energy"].min() < 1e-20
    assert tail["k_b"].max() < 0.05  # springs (nearly) off


def test_unrestricted_knees_fall_into_the_tail(front):
    """Without the task bound: the rule the study used before."""
    rows, columns = front.to_numpy(), list(front.columns)
    s = scaled(front[OBJ].to_numpy())
    in_tail = 0
    for subset in subsets(len(rows)):
        p = decision.picks(rows, s, subset, WEIGHTS, columns, NAMES)
        in_tail += any(k["accuracy"] > 0.5 for k in p["knees"])
    assert in_tail >= 10


def test_knees_and_the_pick_do_the_task(front):
    rows, columns = front.to_numpy(), list(front.columns)
    s = scaled(front[OBJ].to_numpy())
    task, rule = pareto._task(rows, columns, BOUND)
    assert rule == "accuracy <= 0.05 (decision.max_accuracy)"
    assert task is not None and 0 < task.sum() < len(rows)
    # the pseudo-weight pick recomputed among the task designs: w = (nadir - s) / (nadir - ideal)
    st = s[task]
    w = (st.max(0) - st) / (st.max(0) - st.min(0))
    w /= w.sum(axis=1, keepdims=True)
    expected = front[task].iloc[int(np.argmin(np.abs(w - np.array(WEIGHTS)).sum(axis=1)))]
    knees = 0
    for subset in subsets(len(rows)):
        p = decision.picks(rows, s, subset, WEIGHTS, columns, NAMES, task, rule)
        assert p["task"] == {"rule": rule, "designs": int(task.sum()), "of": len(rows),
                             "applied": True}  # fmt: skip
        for k in p["knees"]:
            assert k["accuracy"] <= BOUND, k
        knees += len(p["knees"])
        pick = p["pseudo_weights"]["design"]
        assert pick["accuracy"] <= BOUND
        assert pick["p"] == dict(zip(NAMES, expected[NAMES], strict=True))
    assert knees >= 20  # the restricted subsets still have knees


def test_too_few_task_designs_fall_back_to_all(front):
    rows, columns = front.to_numpy(), list(front.columns)
    s = scaled(front[OBJ].to_numpy())
    task = np.zeros(len(rows), dtype=bool)
    task[:2] = True
    p = decision.picks(rows, s, subsets(len(rows))[0], WEIGHTS, columns, NAMES, task, "x")
    assert p["task"]["applied"] is False and "fewer than three" in p["task"]["note"]
    assert p["pseudo_weights"] is not None
