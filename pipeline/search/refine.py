"""Local refinement of a front: scalarized local solves started from the archive.

After the evolutionary search has found the front's shape, each round solves, from the
archive's best point for it, an augmented Chebyshev problem per weight vector in the
problem's scaled objective space normalized over the current front:

    minimize   t + rho sum_i w_i s_i(x)
    subject to w_i (s_i(x) - z_i) <= t   (each objective),   G(x) <= 0   (the constraints),
               x in the box,

with s = (scaled(f) - min) / (max - min) over the front and z slightly below its ideal point.
The weights cover the extremes (one objective: the corners the population reaches last), the
edges (two objectives) and the inside of the front; every solve is SciPy's SLSQP with
forward-difference gradients (one evaluation per variable). Solves run in parallel, one
per task on the evaluator's backend, each evaluating designs on its worker's own FMU instance;
every design a solve evaluates comes back, so the front stays the nondominated set of every
feasible design evaluated.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations
from typing import Any

import numpy as np
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

from ..fmi.backends import Backend
from ..fmi.evaluate import Evaluation, EvaluatorSpec, evaluate_one

REJECTED = 4.0  # normalized objective a design the FMU cannot run is given (the front: [0, 1])
# the solves towards a corner of the front (one objective) get this many times the budget:
# the corners are what the population reaches last, and one point each
EXTREME_BUDGET = 3


@dataclass(frozen=True)
class LocalTask:
    """One scalarized solve: everything a worker needs (small and picklable)."""

    spec: EvaluatorSpec
    objectives: tuple[str, ...]
    log_scale: tuple[float, ...]
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    z_min: tuple[float, ...]  # normalization of the scaled objectives over the front
    z_span: tuple[float, ...]
    weights: tuple[float, ...]
    x0: tuple[float, ...]
    rho: float
    maxiter: int
    max_evals: int
    fd_step: float


class _Budget(Exception):
    """A solve used its evaluations: stop it, keep what it found."""


class _Scalarized:
    """The normalized objectives and constraint values of a task at x in [0, 1]^n, cached:
    a gradient costs one evaluation per variable, shared by every constraint."""

    def __init__(self, task: LocalTask) -> None:
        self.task = task
        self.lo = np.array(task.lo)
        self.span = np.array(task.hi) - self.lo
        self.cache: dict[tuple[float, ...], tuple[np.ndarray, np.ndarray]] = {}
        self.evaluations: list[Evaluation] = []

    def values(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(normalized objectives, -G) at u (so that feasible means >= 0)."""
        u = np.clip(u, 0.0, 1.0)
        key = tuple(float(v) for v in u)
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        if len(self.evaluations) >= self.task.max_evals:
            raise _Budget
        e = evaluate_one(self.task.spec, self.lo + u * self.span)
        self.evaluations.append(e)
        t = self.task
        if e.ran:
            f = np.array([e.values[n] for n in t.objectives], dtype=float)
            s = _scale(f, t.log_scale)
            s = (s - np.array(t.z_min)) / np.array(t.z_span)
            s = np.where(np.isfinite(s), s, REJECTED)
            g = np.array([-c.violation(e.values[c.output]) for c in t.spec.rule.constraints])
        else:
            s = np.full(len(t.objectives), REJECTED)
            g = np.full(len(t.spec.rule.constraints), -1.0)
        g = np.where(np.isfinite(g), g, -1.0)
        self.cache[key] = (s, g)
        return s, g

    def jacobians(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forward differences of both, inward at the bounds."""
        s0, g0 = self.values(u)
        js = np.empty((len(s0), len(u)))
        jg = np.empty((len(g0), len(u)))
        for k in range(len(u)):
            h = self.task.fd_step if u[k] + self.task.fd_step <= 1.0 else -self.task.fd_step
            v = np.array(u, dtype=float)
            v[k] += h
            s1, g1 = self.values(v)
            js[:, k] = (s1 - s0) / h
            jg[:, k] = (g1 - g0) / h
        return js, jg


def _scale(f: np.ndarray, log_scale: Sequence[float]) -> np.ndarray:
    out = np.array(f, dtype=float, copy=True)
    for i, s in enumerate(log_scale):
        if s > 0.0:
            out[i] = math.log1p(out[i] / s) if out[i] > -s else -math.inf
    return out


def solve(task: LocalTask) -> list[Evaluation]:
    """One augmented Chebyshev solve (SLSQP on (u, t)); returns every design it evaluated."""
    fn = _Scalarized(task)
    w = np.array(task.weights)
    z = -0.02 * np.ones_like(w)  # just below the front's ideal point
    n = len(task.lo)
    u0 = (np.array(task.x0) - fn.lo) / fn.span
    try:
        s0, _ = fn.values(u0)
        t0 = float(np.max(w * (s0 - z)))

        def objective(v: np.ndarray) -> float:
            s, _ = fn.values(v[:n])
            return float(v[n] + task.rho * np.dot(w, s))

        def objective_grad(v: np.ndarray) -> np.ndarray:
            js, _ = fn.jacobians(v[:n])
            return np.append(task.rho * (w @ js), 1.0)

        def constraints(v: np.ndarray) -> np.ndarray:
            s, g = fn.values(v[:n])
            return np.concatenate([v[n] - w * (s - z), g])

        def constraints_jac(v: np.ndarray) -> np.ndarray:
            js, jg = fn.jacobians(v[:n])
            top = np.hstack([-(w[:, None] * js), np.ones((len(w), 1))])
            bottom = np.hstack([jg, np.zeros((len(jg), 1))])
            return np.vstack([top, bottom])

        minimize(
            objective,
            np.append(u0, t0),
            jac=objective_grad,
            method="SLSQP",
            bounds=[(0.0, 1.0)] * n + [(-1.0, 10.0)],
            constraints=[{"type": "ineq", "fun": constraints, "jac": constraints_jac}],
            options={"maxiter": task.maxiter, "ftol": 1e-10},
        )
    except _Budget:
        pass
    return fn.evaluations


def solve_batch(tasks: list[LocalTask]) -> list[list[Evaluation]]:
    """The unit of work a backend ships to a worker. BLAS on one thread: SLSQP's path (and
    so the designs it evaluates) changes in the last bits with the BLAS thread count, which
    differs between a fork pool, Dask workers (one thread) and machines."""
    with threadpool_limits(limits=1, user_api="blas"):
        return [solve(t) for t in tasks]


def weight_vectors(
    n_obj: int, n_inside: int, edge_points: int, seed: int, round_index: int = 0
) -> np.ndarray:
    """The extremes (one objective), points on the edges (two objectives) and Dirichlet
    samples of the inside of the simplex. Round 0 spaces the edge points evenly; later rounds
    draw them and the inside anew (seed + round), so that each round solves new problems
    instead of the last round's again."""
    eps = 1e-3  # a touch of the others: a corner of the front, not a weakly optimal point
    rng = np.random.default_rng([seed, round_index])
    out = []
    for i in range(n_obj):
        w = np.full(n_obj, eps)
        w[i] = 1.0
        out.append(w)
    for i, j in combinations(range(n_obj), 2):
        if round_index == 0:
            along = np.linspace(0.0, 1.0, edge_points + 2)[1:-1]
        else:
            along = rng.uniform(0.0, 1.0, edge_points)
        for a in along:
            w = np.full(n_obj, eps)
            w[i], w[j] = a, 1.0 - a
            out.append(w)
    out.extend(rng.dirichlet(np.ones(n_obj), size=n_inside))
    w = np.array(out)
    return w / w.sum(axis=1, keepdims=True)


def tasks_for_round(
    spec: EvaluatorSpec,
    objectives: Sequence[str],
    log_scale: Sequence[float],
    bounds: np.ndarray,
    archive_x: np.ndarray,
    archive_scaled: np.ndarray,
    weights: np.ndarray,
    settings: dict[str, Any],
    seeds: Sequence[Sequence[float]] = (),
) -> list[LocalTask]:
    """One task per weight vector, started from the archive design best for it, and from each
    seed design one towards each corner and one to the middle of the front (weights[:n_obj]
    must be the corners, as weight_vectors gives them)."""
    z_min = archive_scaled.min(axis=0)
    z_span = np.maximum(archive_scaled.max(axis=0) - z_min, 1e-12)
    s = (archive_scaled - z_min) / z_span
    z = -0.02
    lo, hi = bounds[:, 0], bounds[:, 1]
    starts: list[tuple[np.ndarray, np.ndarray]] = []
    used: set[int] = set()
    for w in weights:
        score = np.max(w * (s - z), axis=1) + settings["rho"] * (s @ w)
        order = np.argsort(score)
        # a start not used by another weight already, if one is nearly as good
        pick = next((i for i in order[:5] if i not in used), order[0])
        used.add(int(pick))
        starts.append((w, archive_x[pick]))
    n_obj = len(objectives)
    for x in seeds:  # each seed towards every corner of the front, and its middle
        for w in (*weights[:n_obj], np.full(n_obj, 1.0 / n_obj)):
            starts.append((w, np.asarray(x, float)))
    return [
        LocalTask(
            spec=spec,
            objectives=tuple(objectives),
            log_scale=tuple(log_scale),
            lo=tuple(float(v) for v in lo),
            hi=tuple(float(v) for v in hi),
            z_min=tuple(float(v) for v in z_min),
            z_span=tuple(float(v) for v in z_span),
            weights=tuple(float(v) for v in w),
            x0=tuple(float(v) for v in np.clip(x, lo, hi)),
            rho=settings["rho"],
            maxiter=settings["maxiter"] * (EXTREME_BUDGET if _extreme(w) else 1),
            max_evals=settings["max_evals_per_solve"] * (EXTREME_BUDGET if _extreme(w) else 1),
            fd_step=settings["fd_step"],
        )
        for w, x in starts
    ]


def _extreme(w: np.ndarray) -> bool:
    return bool(np.max(w) > 0.99)


def run_tasks(tasks: list[LocalTask], backend: Backend) -> list[Evaluation]:
    """Every design the tasks evaluated, in task order (deterministic for any backend)."""
    per_worker = max(1, math.ceil(len(tasks) / (2 * max(backend.workers, 1))))
    batches = [tasks[i : i + per_worker] for i in range(0, len(tasks), per_worker)]
    results = backend.map_batches(solve_batch, batches)
    return [e for batch in results for solved in batch for e in solved]
