"""Pareto criticality (pipeline/search/criticality.py) against problems whose answer is known.

For f_i(x) = |x - a_i|^2 the Pareto set is the convex hull of the a_i and the combined
gradient sum_i lambda_i 2 (x - a_i) = 2 (x - sum_i lambda_i a_i), so c(x) = 2 dist(x, hull):
the measure is checked against that distance from an independent solver (SciPy SLSQP on the
hull's weights), with active bounds, on random points (seeded) over the whole box.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from pipeline.search import criticality as cr

ANCHORS = np.array([[0.2, 0.2], [0.8, 0.3], [0.4, 0.9]])


def objectives(u: np.ndarray, anchors: np.ndarray = ANCHORS) -> np.ndarray:
    return np.stack([((u - a) ** 2).sum(-1) for a in anchors], -1)


def exact_gradients(u: np.ndarray, anchors: np.ndarray = ANCHORS) -> np.ndarray:
    return np.stack([2 * (u - a) for a in anchors], 1)


def hull_distance(x: np.ndarray, anchors: np.ndarray) -> float:
    k = len(anchors)
    r = minimize(
        lambda w: float(np.sum((w @ anchors - x) ** 2)),
        np.full(k, 1.0 / k),
        method="SLSQP",
        bounds=[(0.0, 1.0)] * k,
        constraints=[{"type": "eq", "fun": lambda w: w.sum() - 1.0}],
        options={"ftol": 1e-16, "maxiter": 200},
    )
    return float(np.sqrt(max(r.fun, 0.0)))


@pytest.mark.parametrize("scheme, step, tol", [("central", 1e-4, 1e-9), ("forward", 1e-6, 3e-6)])
def test_differences_match_the_exact_gradients_inside_and_at_the_bounds(scheme, step, tol):
    rng = np.random.default_rng(11)
    u = rng.uniform(0.0, 1.0, (400, 2))
    u[:40, 0], u[40:80, 1], u[80:90] = 0.0, 1.0, 1.0  # on faces and a corner
    pts, off = cr.probes(u, step, scheme)
    assert np.all((pts >= 0.0) & (pts <= 1.0))  # probes never leave the box
    g = cr.gradients(objectives(u), objectives(pts), off)
    np.testing.assert_allclose(g, exact_gradients(u), atol=tol)


def test_measure_is_twice_the_distance_to_the_hull():
    rng = np.random.default_rng(5)
    u = rng.uniform(0.0, 1.0, (300, 2))
    c, lam = cr.measure(exact_gradients(u), *cr.active_bounds(u, 1e-12))
    expected = np.array([2 * hull_distance(x, ANCHORS) for x in u])
    np.testing.assert_allclose(c, expected, atol=1e-6)
    assert np.allclose(lam.sum(axis=1), 1.0) and np.all(lam >= 0.0)
    # inside the triangle (barycentric coordinates all >= 0): Pareto-critical, c = 0
    t = np.column_stack([ANCHORS[1] - ANCHORS[0], ANCHORS[2] - ANCHORS[0]])
    bary = np.linalg.solve(t, (u - ANCHORS[0]).T).T
    inside = (bary[:, 0] >= 0) & (bary[:, 1] >= 0) & (bary.sum(axis=1) <= 1)
    assert inside.sum() > 20 and np.all(c[inside] < 1e-9)


def test_an_active_bound_removes_the_outward_slope():
    """Anchors left of the box (x < 0): on the face x = 0 every combined gradient has
    v_x > 0, which only a move out of the box could follow, so c = 2 x (distance of y to the
    anchors' y range [0.2, 0.9]); the same points taken as free have c = 2 dist(x, hull)."""
    anchors = ANCHORS - np.array([1.0, 0.0])
    rng = np.random.default_rng(2)
    y = rng.uniform(0.0, 1.0, 200)
    on_face = np.column_stack([np.zeros_like(y), y])
    c, _ = cr.measure(exact_gradients(on_face, anchors), *cr.active_bounds(on_face, 1e-12))
    gap = np.where(y < 0.2, 0.2 - y, np.where(y > 0.9, y - 0.9, 0.0))
    np.testing.assert_allclose(c, 2 * gap, atol=1e-9)
    assert np.count_nonzero(gap == 0.0) > 100 and np.count_nonzero(gap > 0.0) > 20
    free = np.zeros_like(on_face, dtype=bool)
    c_free, _ = cr.measure(exact_gradients(on_face, anchors), free, free)
    expected = [2 * hull_distance(x, anchors) for x in on_face]
    np.testing.assert_allclose(c_free, expected, atol=1e-6)
    assert np.all(c_free >= 2 * 0.2 - 1e-9)  # the hull's nearest x is -0.2


def test_upper_bounds_and_nan_gradients():
    anchors = ANCHORS + np.array([0.0, 1.0])  # above the box: y = 1 is where they push
    u = np.array([[0.5, 1.0], [0.5, 0.5], [0.5, 1.0]])
    g = exact_gradients(u, anchors)
    g[2, 0, 0] = np.nan
    c, lam = cr.measure(g, *cr.active_bounds(u, 1e-9))
    assert c[0] < 1e-9  # on the upper face below the hull: critical
    assert c[1] > 0.5  # inside the box: the whole front is above it
    assert np.isnan(c[2]) and np.all(np.isnan(lam[2]))


def test_active_bounds_use_the_difference_resolution():
    u = np.array([[1e-6, 0.5, 1 - 1e-6, 0.3]])
    low, high = cr.active_bounds(u, 1e-4)
    assert low.tolist() == [[True, False, False, False]]
    assert high.tolist() == [[False, False, True, False]]
