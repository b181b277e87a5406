"""Densification of a front: one new design in each of the front's widest gaps.

After the local refinement most front designs are Pareto-critical, and the Pareto set
between neighbouring ones is smooth: at a Pareto-critical point a convex combination of the
objective gradients vanishes, so the design halfway between neighbours (in the box scaled
to [0, 1]) lands on the front between them, up to second-order terms. One evaluation then
adds a front point where a local solve costs ~50 (the paper's case: 89-91 % of these designs
are nondominated when evaluated).

The gaps are the simplices of the front's Delaunay triangulation in the objective space the
search ranks in, normalized over the front and projected onto the hyperplane normal to
(1, ..., 1). There a front is a graph (two nondominated points never differ by a multiple of
(1, ..., 1)), so neighbours on the front are neighbours in the projection, and a simplex's
volume is the part of the front it leaves uncovered. The largest simplices get a design at
the centroid of their vertices' designs. A simplex across a hole of the front or between two
branches of the Pareto set gives a dominated design: it costs its evaluation, nothing else
(the front is the nondominated set of everything evaluated).

A face of the box that most of a simplex's designs lie on keeps the centroid on it. Pareto
sets often lie on faces (on the paper's case k_t = 0 and delta_t at its minimum over much of
the front), where the refinement's solves converge, while a design a little off the face (an
iterate, a population member) would pull the centroid off it too, onto a design that is not
Pareto-critical. Measured on the paper's case: the hypervolume ratio over 5 seeds 0.99843
with the rule, 0.99825 without; the median criticality of the front 2e-10 with it, 1e-3
without.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import Delaunay, QhullError

# a design within this of a bound (box scaled to [0, 1]) is on that face: the refinement's
# SLSQP ends 1e-16 to 1e-10 off the bounds it converges to
ON_FACE = 1e-8


def hyperplane_basis(n_obj: int) -> np.ndarray:
    """(n_obj, n_obj - 1): an orthonormal basis of the hyperplane normal to (1, ..., 1)."""
    q, _ = np.linalg.qr(np.column_stack([np.ones(n_obj), np.eye(n_obj)[:, : n_obj - 1]]))
    return q[:, 1:]


def gap_simplices(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The simplices of the front `s` (rows: normalized objectives of nondominated points)
    projected onto the hyperplane, as (k, n_obj) row indices, and their volumes there.
    Two objectives: the segments between neighbours along the front."""
    n, n_obj = s.shape
    none = np.zeros((0, n_obj), dtype=int), np.zeros(0)
    if n_obj < 2 or n < n_obj:
        return none
    p = s @ hyperplane_basis(n_obj)
    if n_obj == 2:
        order = np.argsort(p[:, 0], kind="stable")
        return np.column_stack([order[:-1], order[1:]]), np.diff(p[order, 0])
    try:
        simplices = Delaunay(p).simplices
    except (QhullError, ValueError):  # too few points, or all on a lower-dimensional set
        return none
    edges = p[simplices[:, 1:]] - p[simplices[:, :1]]  # (k, n_obj - 1, n_obj - 1)
    return simplices, np.abs(np.linalg.det(edges)) / math.factorial(n_obj - 1)


def normalized(scaled: np.ndarray) -> np.ndarray:
    """Objectives scaled to [0, 1] over the front (a constant one to 0)."""
    lo = scaled.min(axis=0)
    span = scaled.max(axis=0) - lo
    return (scaled - lo) / np.where(span > 0.0, span, 1.0)


def candidates(u: np.ndarray, scaled: np.ndarray, count: int) -> np.ndarray:
    """Up to `count` new designs (rows, in the box scaled to [0, 1]) at the centroids of the
    largest gaps of the front whose designs are `u` and whose scaled objectives are `scaled`
    (same rows), largest first."""
    simplices, volume = gap_simplices(normalized(scaled))
    order = np.argsort(-volume, kind="stable")[: max(count, 0)]
    order = order[volume[order] > 0.0]
    vertices = u[simplices[order]]
    centroids = vertices.mean(axis=1)
    for bound in (0.0, 1.0):  # a face most of the vertices are on: the centroid too
        near = np.abs(vertices - bound) <= ON_FACE
        centroids = np.where(2 * np.sum(near, axis=1) > vertices.shape[1], bound, centroids)
    return centroids
