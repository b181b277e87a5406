"""The pieces of the hybrid search: the weight vectors of the refinement rounds, one
scalarized solve through the FMU, the bound-snapping repair of NSGA-II's offspring, and the
re-verification of a front at a tighter tolerance (pipeline/search/refine.py, nsga2.py,
verify.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.fmi.backends import SerialBackend
from pipeline.fmi.evaluate import evaluate_batch
from pipeline.paths import CONFIGS
from pipeline.search import refine, verify
from pipeline.search.nsga2 import SnapToBounds
from pipeline.studies import _common, pareto


@pytest.fixture(scope="module")
def problem():
    return _common.problem_of(pareto.load(CONFIGS / "pareto.toml"))


@pytest.mark.parametrize("n_obj", [2, 3, 4])
def test_weight_vectors_cover_extremes_edges_and_inside(n_obj):
    w0 = refine.weight_vectors(n_obj, n_inside=30, edge_points=3, seed=1, round_index=0)
    pairs = n_obj * (n_obj - 1) // 2
    assert w0.shape == (n_obj + 3 * pairs + 30, n_obj)
    assert np.allclose(w0.sum(axis=1), 1.0) and np.all(w0 > 0.0)
    # the extremes: one objective at ~1, the others at the small touch
    np.testing.assert_array_equal(np.argmax(w0[:n_obj], axis=1), np.arange(n_obj))
    assert np.all(w0[:n_obj].max(axis=1) > 0.99)
    # the edges: two objectives carry all but the touch of the others
    edges = w0[n_obj : n_obj + 3 * pairs]
    assert np.all(np.sort(edges, axis=1)[:, -2:].sum(axis=1) > 1 - n_obj * 1e-3)
    # later rounds: new edges and inside, same extremes; reproducible from (seed, round)
    w1 = refine.weight_vectors(n_obj, 30, 3, seed=1, round_index=1)
    np.testing.assert_array_equal(w0[:n_obj], w1[:n_obj])
    assert not np.allclose(w0[n_obj:], w1[n_obj:])
    np.testing.assert_array_equal(w1, refine.weight_vectors(n_obj, 30, 3, 1, 1))


def test_a_solve_improves_its_scalarization_and_returns_every_design(problem):
    """An augmented Chebyshev solve from the paper's J2 design: every design it evaluates
    comes back (inside the box, within the budget), and the best of them is no worse in
    the scalarization than the start."""
    with problem.evaluator(1, outputs=problem.objectives) as ev:
        start = np.array(pareto.load(CONFIGS / "pareto.toml")["reference_designs"]["designs"]["J2"])
        f0 = problem.objective_values(ev(start))
        s0 = problem.scaled(f0[None, :])
        span = np.array([1.0, 1.0, 0.1])  # a normalization of the order of the front's
        task = refine.LocalTask(
            spec=ev.spec, objectives=tuple(problem.objectives),
            log_scale=tuple(problem.log_scale),
            lo=tuple(problem.bounds[:, 0]), hi=tuple(problem.bounds[:, 1]),
            z_min=tuple(s0[0] - span), z_span=tuple(span), weights=(0.6, 0.2, 0.2),
            x0=tuple(start), rho=1e-3, maxiter=10, max_evals=80, fd_step=1e-6,
        )  # fmt: skip
        found = refine.solve(task)
    assert 5 < len(found) <= 80
    x = np.array([e.design for e in found])
    assert np.all(x >= problem.bounds[:, 0]) and np.all(x <= problem.bounds[:, 1])
    np.testing.assert_allclose(x[0], start, rtol=0, atol=1e-15)

    def scalar(e):
        s = (problem.scaled(problem.objective_values(e)[None, :])[0] - task.z_min) / span
        w = np.array(task.weights)
        return np.max(w * (s + 0.02)) + 1e-3 * w @ s

    ok = [scalar(e) for e in found if e.feasible]
    assert min(ok) < scalar(found[0]) - 1e-4  # it moved, and downhill


def test_snap_to_bounds_puts_near_bound_values_on_the_bound():
    class Box:
        xl, xu = np.array([0.0, 0.01]), np.array([1.0, 0.03])

    rng = np.random.default_rng(4)
    x = np.column_stack([rng.uniform(0, 1, 20000), rng.uniform(0.01, 0.03, 20000)])
    out = SnapToBounds(prob=0.1, width=0.02)._do(Box, x, random_state=rng)
    near_low = x - Box.xl < 0.02 * (Box.xu - Box.xl)
    near_high = Box.xu - x < 0.02 * (Box.xu - Box.xl)
    moved = out != x
    assert not np.any(moved & ~(near_low | near_high))  # only values near a bound move
    assert np.all(out[moved & near_low] == np.broadcast_to(Box.xl, x.shape)[moved & near_low])
    assert np.all(out[moved & near_high] == np.broadcast_to(Box.xu, x.shape)[moved & near_high])
    share = moved.sum() / (near_low | near_high).sum()
    assert share == pytest.approx(0.1, abs=0.02)  # with the configured chance
    unchanged = SnapToBounds(prob=0.0, width=0.02)._do(Box, x, random_state=rng)
    np.testing.assert_array_equal(unchanged, x)


def test_relative_error_definition():
    f = np.array([[1.0, 1e-3, 0.4], [2.0, 1e-20, 0.4], [1.0, 1.0, 1.0]])
    tight = np.array([[1.0 + 1e-7, 1e-3, 0.4], [2.0, 2e-20, 0.4], [np.nan, 1.0, 1.0]])
    err = verify.relative_error(f, tight)
    assert err[0] == pytest.approx(1e-7, rel=1e-6)
    assert err[1] == pytest.approx(1e-20 / verify.FLOOR, rel=1e-9)  # below the floor: absolute
    assert err[2] == np.inf  # not resolved at the tighter tolerance


def test_verify_measures_the_error_and_drops_what_it_cannot_confirm(problem):
    """Random box designs at the study tolerance against the same designs at 1/100 of it:
    errors as recomputed here, all within 1e-6; a row whose recorded objectives are off by
    1e-4 is dropped with its reason."""
    rng = np.random.default_rng(9)
    lo, hi = problem.bounds[:, 0], problem.bounds[:, 1]
    x = lo + rng.random((40, 4)) * (hi - lo)
    with problem.evaluator(1, outputs=problem.objectives) as ev:
        results = [ev(d) for d in x]
        ok = [e for e in results if e.feasible]
        x = np.array([e.design for e in ok])
        f = np.array([problem.objective_values(e) for e in ok])
        f[0, 0] *= 1 + 1e-4  # a wrong number on the front
        checked = verify.verify(
            ev.spec, x, f, problem.objectives, tolerance=ev.spec.tolerance / 100,
            max_error=1e-6, backend=SerialBackend(),
        )  # fmt: skip
        tight = [problem.objective_values(e) for e in _at(ev, x, ev.spec.tolerance / 100)]
    assert len(ok) >= 20
    np.testing.assert_allclose(checked.error, verify.relative_error(f, np.array(tight)), rtol=0)
    assert not checked.keep[0] and checked.error[0] == pytest.approx(1e-4, rel=1e-3)
    assert np.all(checked.keep[1:]) and np.all(checked.error[1:] < 1e-6)
    assert checked.reasons == {
        "error above 1e-06 in accuracy (not resolved at the study tolerance)": 1
    }


def _at(ev, x, tolerance):
    return evaluate_batch(dataclasses.replace(ev.spec, tolerance=tolerance), x.tolist())


def _state_after(rounds: dict, evaluations: int):
    """What budgeted_inside reads of a study's state."""
    from types import SimpleNamespace

    return SimpleNamespace(refine_summary=rounds, counts=SimpleNamespace(evaluations=evaluations))


def test_the_evaluation_budget_trims_the_last_round_and_then_stops():
    """refine.max_evaluations: a round costs what the costliest one before cost per solve,
    plus 10 % (before the first, half a solve's budget); the inside weights are cut to fit,
    and when not even the extremes and edges fit, the round is not run (-1)."""
    r = {"inside": 80, "max_evals_per_solve": 120, "max_evaluations": 60_000}
    n_tasks = 92  # 3 extremes + 9 edge points + 80 inside
    done = {"round 1": {"solves": 100, "evaluations": 5000}, "round 2": {"solves": 92,
            "evaluations": 5520}}  # fmt: skip
    expected = 1.1 * 60.0  # round 2's 60 per solve
    # plenty left: the full round
    assert pareto.budgeted_inside(_state_after(done, 40_000), r, n_tasks) == 80
    # 3000 left: floor(3000 / 66) = 45 solves, 12 of them extremes and edges
    left = 3000
    assert pareto.budgeted_inside(_state_after(done, 60_000 - left), r, n_tasks) == (
        int(left // expected) - 12
    )
    # less than 12 solves' worth: not run
    assert pareto.budgeted_inside(_state_after(done, 60_000 - 700), r, n_tasks) == -1
    # before any round: half of max_evals_per_solve per solve
    assert pareto.budgeted_inside(_state_after({}, 60_000 - 6000), r, n_tasks) == 80
    assert pareto.budgeted_inside(_state_after({}, 60_000 - 3000), r, n_tasks) == 50 - 12
    # a round that was not run does not count
    skipped = {**done, "round 3": {"solves": 0, "evaluations": 0, "not_run": "budget"}}
    assert pareto.budgeted_inside(_state_after(skipped, 40_000), r, n_tasks) == 80


def test_evaluate_on_gives_the_same_numbers_in_slices_with_a_progress_bar(problem):
    """The re-verification and the criticality probes show progress by evaluating in slices:
    the same evaluations, in the same order, bitwise, as in one go."""
    from pipeline.fmi.evaluate import PROGRESS_SLICES, evaluate_on

    rng = np.random.default_rng(3)
    lo, hi = problem.bounds[:, 0], problem.bounds[:, 1]
    points = (lo + rng.random((PROGRESS_SLICES + 7, len(lo))) * (hi - lo)).tolist()
    with problem.evaluator(1, outputs=problem.objectives) as ev:
        whole = evaluate_on(SerialBackend(), ev.spec, points)
        sliced = evaluate_on(SerialBackend(), ev.spec, points, progress="test")
    assert [e.design for e in sliced] == [e.design for e in whole]
    assert [e.values for e in sliced] == [e.values for e in whole]
    assert [e.reason for e in sliced] == [e.reason for e in whole]
