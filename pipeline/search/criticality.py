"""First-order Pareto criticality of front designs.

A design x in a box is Pareto-critical when no feasible direction decreases every objective
to first order: some convex combination v = sum_i lambda_i grad f_i lies in minus the normal
cone of the box at x, i.e. v_k = 0 for a free variable, v_k >= 0 at a lower bound, v_k <= 0
at an upper bound. The measure is

    c(x) = min over lambda in the simplex of || P(sum_i lambda_i grad f_i) ||,

with P keeping v_k for a free variable, min(v_k, 0) at a lower and max(v_k, 0) at an upper
bound (the part of v a feasible direction can still descend along). c = 0 at a Pareto-critical
point; c > 0 gives the slope of the steepest common descent available there.

The gradients are those of the objectives in the study's scaled space (problem.log_scale),
normalized by their range over the front, with respect to the variables scaled to [0, 1]:
c is dimensionless and 1 is the order of a gradient of one objective alone. They come from
finite differences, forward (one probe per variable) or central (two; second-order one-sided
at a bound); the probes are analysis, not search: they do not enter the archive.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy.optimize import nnls
from threadpoolctl import threadpool_limits

from ..fmi import evaluate
from ..fmi.backends import Backend
from ..fmi.evaluate import EvaluatorSpec


def probes(u: np.ndarray, h: float, scheme: str = "central") -> tuple[np.ndarray, np.ndarray]:
    """The probes of each design u (rows, in [0, 1]^n) and the offsets used.

    Returns (points of shape (m, n, p, n), offsets of shape (m, n, p)), p = 2 probes per
    variable for "central": (+h, -h) inside, (+h, +2h) near the lower bound, (-h, -2h) near
    the upper; p = 1 for "forward": +h, or -h near the upper bound.
    """
    m, n = u.shape
    low = u - h < 0.0
    high = u + h > 1.0
    if scheme == "forward":
        off = np.where(high, -h, h)[..., None]
    else:
        off = np.empty((m, n, 2))
        off[..., 0], off[..., 1] = h, -h
        off[low] = (h, 2 * h)
        off[high & ~low] = (-h, -2 * h)
    p = off.shape[2]
    pts = np.repeat(u[:, None, None, :], p, axis=2).repeat(n, axis=1)
    idx = np.arange(n)
    pts[:, idx, :, idx] += np.moveaxis(off, 1, 0)
    return pts, off


def gradients(f0: np.ndarray, f_probe: np.ndarray, off: np.ndarray) -> np.ndarray:
    """Gradients (m, n_obj, n) from the values at the designs (m, n_obj) and at their probes
    (m, n, p, n_obj). One probe: the forward (backward) difference. Two: central differences,
    or where both offsets are on one side (a, 2a) the second-order one-sided formula
    f'(0) = (4 f(a) - f(2a) - 3 f(0)) / (2a)."""
    a = off[..., 0]
    fa = f_probe[:, :, 0, :]  # (m, n, n_obj)
    if off.shape[2] == 1:
        return np.moveaxis((fa - f0[:, None, :]) / a[..., None], 2, 1)
    b, fb = off[..., 1], f_probe[:, :, 1, :]
    central = (fa - fb) / (a - b)[..., None]
    one_sided = (4 * fa - fb - 3 * f0[:, None, :]) / (2 * a)[..., None]
    same = (np.sign(a) == np.sign(b))[..., None]
    return np.moveaxis(np.where(same, one_sided, central), 2, 1)


def measure(
    grad: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """c(x) and the minimizing lambda for each design: grad (m, n_obj, n); lower, upper (m, n)
    booleans of the active bounds; NaN where a gradient is not finite.

    min(v, 0)^2 = min over s >= 0 of (v - s)^2 (and max(v, 0)^2 with s <= 0), so c^2 is a
    nonnegative least-squares problem in (lambda, s) with sum(lambda) = 1 as a heavily
    weighted row: exact, tens of microseconds a design (scipy.optimize.nnls). lambda is then
    renormalized and c evaluated at it, an upper bound within rounding of the minimum."""
    m, n_obj, n = grad.shape
    c = np.full(m, np.nan)
    lam = np.full((m, n_obj), np.nan)
    eye = np.eye(n)
    for d in range(m):
        g = grad[d]
        if not np.all(np.isfinite(g)):
            continue
        low, up = lower[d], upper[d] & ~lower[d]
        a = np.hstack([g.T, -eye[:, low], eye[:, up]])
        weight = 1e4 * (1.0 + np.abs(g).max())
        row = np.zeros(a.shape[1])
        row[:n_obj] = weight
        theta, _ = nnls(np.vstack([a, row]), np.append(np.zeros(n), weight))
        w = theta[:n_obj]
        w = w / w.sum() if w.sum() > 0 else np.full(n_obj, 1.0 / n_obj)
        v = w @ g
        p = np.where(low, np.minimum(v, 0.0), np.where(up, np.maximum(v, 0.0), v))
        c[d], lam[d] = float(np.linalg.norm(p)), w
    return c, lam


def active_bounds(u: np.ndarray, within: float) -> tuple[np.ndarray, np.ndarray]:
    """Bounds a variable is on, to the resolution of the differences: closer than a step
    (box = 1), a move away from the bound is all a difference can see."""
    return u <= within, u >= 1.0 - within


def of_front(
    spec: EvaluatorSpec,
    designs: np.ndarray,
    f: np.ndarray,
    bounds: np.ndarray,
    objectives: Sequence[str],
    scale: Callable[[np.ndarray], np.ndarray],
    *,
    step: float,
    scheme: str,
    backend: Backend,
    progress: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """c(x) and lambda for each front design (rows of `designs`, raw objectives `f`), with
    the probes evaluated on `backend`; NaN where a probe did not run (a design against the
    border of the domain)."""
    lo, span = bounds[:, 0], bounds[:, 1] - bounds[:, 0]
    u = (designs - lo) / span
    pts, off = probes(u, step, scheme)
    m, n = u.shape
    flat = (lo + pts.reshape(-1, n) * span).tolist()
    results = evaluate.evaluate_on(backend, spec, flat, "criticality probes" if progress else "")
    raw = np.array(
        [[e.values.get(o, math.nan) if e.feasible else math.nan for o in objectives]
         for e in results],
        dtype=float,
    ).reshape(len(results), len(objectives))  # fmt: skip
    s0 = scale(f)
    z_min, z_span = s0.min(axis=0), np.maximum(np.ptp(s0, axis=0), 1e-300)
    s0 = (s0 - z_min) / z_span
    sp = ((scale(raw) - z_min) / z_span).reshape(m, n, off.shape[2], len(objectives))
    lower, upper = active_bounds(u, step)
    with threadpool_limits(limits=1, user_api="blas"):  # the same bits on any machine
        return measure(gradients(s0, sp, off), lower, upper)
