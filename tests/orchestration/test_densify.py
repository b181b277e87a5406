"""The densification's geometry (pipeline/search/densify.py) against closed forms: the
projection basis, the gaps' volumes summing to the projected front's area (the simplex
x + y + z = 1 projects onto an equilateral triangle of area sqrt(3)/2), the largest gap first
on a front with a known hole, and the degenerate fronts that give no candidate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from pipeline.search import densify
from pipeline.search.archive import nondominated_mask


@pytest.mark.parametrize("n_obj", [2, 3, 4, 5])
def test_basis_is_orthonormal_and_normal_to_the_ones(n_obj):
    b = densify.hyperplane_basis(n_obj)
    assert b.shape == (n_obj, n_obj - 1)
    np.testing.assert_allclose(b.T @ b, np.eye(n_obj - 1), atol=1e-14)
    np.testing.assert_allclose(np.ones(n_obj) @ b, 0.0, atol=1e-14)


def simplex_points(n_obj: int, n: int, seed: int) -> np.ndarray:
    """The corners of the unit simplex and n random points on it: all nondominated."""
    rng = np.random.default_rng(seed)
    return np.vstack([np.eye(n_obj), rng.dirichlet(np.ones(n_obj), size=n)])


def test_two_objective_gaps_are_the_segments_along_the_front():
    s = simplex_points(2, 50, seed=3)
    simplices, length = densify.gap_simplices(s)
    assert len(simplices) == len(s) - 1
    # the front runs from (0, 1) to (1, 0): length sqrt(2) in the projection
    assert length.sum() == pytest.approx(math.sqrt(2.0), rel=1e-12)
    assert np.all(length >= 0.0)
    # each segment joins neighbours along the front
    f1 = s[simplices, 0]
    assert np.all(np.sort(f1, axis=1)[:, 1] - np.sort(f1, axis=1)[:, 0] <= length + 1e-15)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_three_objective_gaps_cover_the_projected_front(seed):
    s = simplex_points(3, 400, seed)
    simplices, area = densify.gap_simplices(s)
    # the triangle with corners e1, e2, e3 has sides sqrt(2): area sqrt(3)/2
    assert area.sum() == pytest.approx(math.sqrt(3.0) / 2.0, rel=1e-12)
    assert np.all(area > 0.0) and simplices.shape[1] == 3


def test_four_objective_gaps_sum_to_the_hull_volume():
    s = simplex_points(4, 300, seed=5)
    _, volume = densify.gap_simplices(s)
    p = s @ densify.hyperplane_basis(4)
    assert volume.sum() == pytest.approx(ConvexHull(p).volume, rel=1e-10)
    # the regular tetrahedron of side sqrt(2): volume sqrt(2)^3 / (6 sqrt(2)) = 1/3
    assert volume.sum() == pytest.approx(1.0 / 3.0, rel=1e-10)


def test_the_first_candidate_fills_the_front_s_widest_hole():
    """Designs x in a triangle, objectives their barycentric coordinates (f = w, x = w A):
    every design is Pareto optimal and the front is the simplex, less the image of a disc
    of designs around `hole`."""
    anchors = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    hole, radius = np.array([0.3, 0.3]), 0.12
    rng = np.random.default_rng(7)
    w = rng.dirichlet(np.ones(3), size=3000)
    keep = np.linalg.norm(w @ anchors - hole, axis=1) > radius
    x, f = (w @ anchors)[keep], w[keep]
    assert nondominated_mask(f).all()
    cand = densify.candidates(x, f, 5)
    assert len(cand) == 5
    assert np.linalg.norm(cand[0] - hole) < radius  # the widest gap is the hole
    # the candidates' objectives (barycentric coordinates) are nondominated by the front's
    w_cand = np.column_stack([1.0 - cand.sum(axis=1), cand])
    assert np.all(w_cand >= 0.0)
    assert nondominated_mask(np.vstack([f, w_cand]))[len(f) :].all()


def test_candidates_come_largest_gap_first_and_at_most_count():
    s = simplex_points(3, 200, seed=11)
    simplices, area = densify.gap_simplices(s)
    u = np.random.default_rng(0).random((len(s), 4))
    cand = densify.candidates(u, s, 10)
    largest = np.argsort(-area, kind="stable")[:10]
    # designs off the faces: the centroids are the plain means
    np.testing.assert_allclose(cand, u[simplices[largest]].mean(axis=1), rtol=0, atol=0)
    assert len(densify.candidates(u, s, 10_000)) == len(simplices)
    assert len(densify.candidates(u, s, 0)) == 0


def test_a_face_most_vertices_are_on_takes_the_centroid_with_it():
    """Of three designs two lie on k_t = 0 (one exactly, one 1e-12 off, as SLSQP leaves it)
    and the third 0.3 above: the centroid goes onto the face; a variable on a face at one
    vertex only, or at none, is the plain mean."""
    u = np.array([[0.2, 0.0, 0.5, 1.0], [0.4, 1e-12, 0.6, 0.7], [0.6, 0.3, 0.7, 0.4]])
    s = np.eye(3)  # one gap, the triangle of the three
    (c,) = densify.candidates(u, s, 1)
    np.testing.assert_allclose(c, [0.4, 0.0, 0.6, 0.7], rtol=0, atol=1e-15)
    assert c[1] == 0.0


@pytest.mark.parametrize(
    "s",
    [
        np.array([[0.0, 1.0, 0.5]]),  # one point
        np.array([[0.0, 1.0, 0.5], [1.0, 0.0, 0.5]]),  # fewer points than objectives
        np.column_stack([np.linspace(0, 1, 9), np.linspace(1, 0, 9), np.full(9, 0.3)]),  # a curve
    ],
    ids=["one-point", "two-points", "collinear"],
)
def test_a_front_without_area_gives_no_candidate(s):
    cand = densify.candidates(np.zeros((len(s), 4)), s, 10)
    assert cand.shape == (0, 4)
