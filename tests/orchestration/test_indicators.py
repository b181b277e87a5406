"""Front comparison indicators (pipeline/search/indicators.py) and the archive's sweep merge
against brute-force definitions and pymoo, on random fronts (seeded) with ties."""

from __future__ import annotations

import numpy as np
import pytest
from pymoo.indicators.hv import HV
from pymoo.indicators.igd_plus import IGDPlus

import pipeline.search.archive as archive_module
from pipeline.search import indicators as ind
from pipeline.search.archive import Archive, nondominated_mask


def brute_nondominated(f: np.ndarray) -> np.ndarray:
    """Not dominated by any row, and not equal to an earlier row."""
    keep = np.ones(len(f), dtype=bool)
    for i in range(len(f)):
        dominated = np.any(np.all(f <= f[i], axis=1) & np.any(f < f[i], axis=1))
        keep[i] = not dominated and not np.any(np.all(f[:i] == f[i], axis=1))
    return keep


@pytest.mark.parametrize("seed", range(12))
def test_sweep_mask_equals_brute_force(seed):
    rng = np.random.default_rng(seed)
    m, n = int(rng.integers(1, 5)), int(rng.integers(1, 600))
    # even seeds: integer grid values (many ties and equal rows); odd: continuous
    f = rng.integers(0, 5, (n, m)).astype(float) if seed % 2 == 0 else rng.random((n, m))
    if m <= 3:  # the sweep; four objectives go through the archive
        np.testing.assert_array_equal(nondominated_mask(f), brute_nondominated(f))
    np.testing.assert_array_equal(ind.nondominated(f), np.flatnonzero(brute_nondominated(f)))


@pytest.mark.parametrize("seed", range(6))
def test_archive_sweep_merge_equals_the_pairwise_merge(seed, monkeypatch):
    rng = np.random.default_rng(100 + seed)
    f = rng.integers(0, 25, (4000, 3)).astype(float) if seed % 2 else rng.random((4000, 3))
    rows = np.hstack([rng.random((4000, 2)), f])
    results = []
    for threshold in (300, 10**9):  # the sweep for big batches / the pairwise path always
        monkeypatch.setattr(archive_module, "SWEEP_BATCH", threshold)
        a = Archive(("x", "y", "f1", "f2", "f3"), n_var=2, n_obj=3)
        kept = [a.add(rows[i : i + 1000]) for i in range(0, 4000, 1000)]
        results.append((a.rows.copy(), kept))
    np.testing.assert_array_equal(results[0][0], results[1][0])  # same rows, same order
    assert results[0][1] == results[1][1]
    assert len(results[0][0]) == np.count_nonzero(brute_nondominated(f))


def test_igd_plus_and_epsilon_against_pymoo_and_brute_force():
    rng = np.random.default_rng(7)
    front, reference = rng.random((300, 3)), rng.random((700, 3))
    assert ind.igd_plus(front, reference) == pytest.approx(IGDPlus(reference)(front), rel=1e-12)
    eps = max(min(np.max(a - z) for a in front) for z in reference)
    assert ind.additive_epsilon(front, reference) == pytest.approx(eps, rel=1e-12)
    # a nondominated reference shifted by +d in every objective: epsilon exactly d (any other
    # shifted point is worse than d somewhere), IGD+ between d and d sqrt(3)
    reference = reference[ind.nondominated(reference)]
    shifted = reference + 0.01
    assert ind.additive_epsilon(shifted, reference) == pytest.approx(0.01, rel=1e-9)
    assert 0.01 <= ind.igd_plus(shifted, reference) <= 0.01 * np.sqrt(3) * (1 + 1e-12)


def test_compare_a_front_with_itself_and_with_a_subset():
    rng = np.random.default_rng(3)
    x = rng.random((2000, 2))
    f = np.column_stack([x[:, 0], 1 - np.sqrt(x[:, 0]) + 0.1 * x[:, 1], x[:, 1]])
    f = f[ind.nondominated(f)]
    same = ind.compare(f, f, [1.1, 1.1, 1.1], lambda v: v)
    assert same["hypervolume_ratio"] == pytest.approx(1.0, rel=1e-12)
    assert same["igd_plus"] == 0.0 and same["additive_epsilon"] <= 0.0
    half = ind.compare(f[::2], f, [1.1, 1.1, 1.1], lambda v: v)
    hv = HV(ref_point=np.array([1.1, 1.1, 1.1]))
    assert half["hypervolume_ratio"] == pytest.approx(hv(f[::2]) / hv(f), rel=1e-12)
    assert 0.9 < half["hypervolume_ratio"] < 1.0 and half["igd_plus"] > 0.0
