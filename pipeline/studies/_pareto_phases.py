"""The Pareto study's phase drivers after NSGA-II: the rounds of local refinement
(search/refine.py) within the evaluation budget, the passes of densification
(search/densify.py), and the re-verification and Pareto-criticality of the front
(search/verify.py, search/criticality.py). Each refinement round and densification pass is
checkpointed, so a resumed run does only the rounds and passes it has not done."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from tqdm import tqdm

from ..fmi.backends import Backend
from ..fmi.evaluate import Evaluator, evaluate_on
from ..search import criticality, densify, refine, verify
from ..search.nsga2 import FrontTracker, State, progress_postfix
from ..search.problem import ProblemSpec


def refine_front(
    state: State,
    problem: ProblemSpec,
    ev: Evaluator,
    tracker: FrontTracker,
    config: Mapping[str, Any],
    backend: Backend,
    checkpoint: Callable[[State], None] | None,
) -> None:
    """The rounds of local refinement the state has not done yet (search/refine.py)."""
    r = config["refine"]
    seeds = list(config["reference_designs"]["designs"].values())
    with tqdm(
        total=r["rounds"], initial=state.refine_rounds, desc="refine", unit="round",
        disable=not config["progress"] or r["rounds"] == 0,
    ) as bar:  # fmt: skip
        while state.refine_rounds < r["rounds"] and len(state.archive.rows) > 0:
            start = time.perf_counter()

            def round_tasks(inside: int) -> list[refine.LocalTask]:
                weights = refine.weight_vectors(
                    len(problem.objectives), inside, r["edge_points"], r["seed"],
                    state.refine_rounds,
                )  # fmt: skip
                return refine.tasks_for_round(
                    ev.spec,
                    problem.objectives,
                    problem.log_scale,
                    problem.bounds,
                    state.archive.X,
                    problem.scaled(state.archive.F),
                    weights,
                    r,
                    seeds if r["from_reference_designs"] and state.refine_rounds == 0 else (),
                )

            tasks = round_tasks(r["inside"])
            if r["max_evaluations"]:
                inside = budgeted_inside(state, r, len(tasks))
                if inside < 0:  # recorded as a round not run, with the reason
                    state.refine_summary[f"round {state.refine_rounds + 1}"] = {
                        "solves": 0,
                        "evaluations": 0,
                        "not_run": "its expected evaluations would pass refine.max_evaluations "
                        f"= {r['max_evaluations']}",
                    }
                    break
                if inside < r["inside"]:
                    tasks = round_tasks(inside)
            results = refine.run_tasks(tasks, backend)
            state.refine_rounds += 1
            tracker.record(state, results, f"refine {state.refine_rounds}")
            state.refine_summary[f"round {state.refine_rounds}"] = {
                "solves": len(tasks),
                "evaluations": len(results),
            }
            state.optimization_time_s += time.perf_counter() - start
            if checkpoint is not None:
                checkpoint(state)
            bar.update(1)
            bar.set_postfix(progress_postfix(state))


def densify_front(
    state: State,
    problem: ProblemSpec,
    ev: Evaluator,
    tracker: FrontTracker,
    config: Mapping[str, Any],
    backend: Backend,
    checkpoint: Callable[[State], None] | None,
) -> None:
    """The passes of densification the state has not done yet (search/densify.py): each
    evaluates the centroids of the front's widest gaps, an equal share of what is left of
    densify.evaluations or, when the refinement has a budget, of the study's budget
    refine.max_evaluations + densify.evaluations (what the refinement left or overdrew of
    its own part is the passes')."""
    d, r = config["densify"], config["refine"]
    lo, span = problem.bounds[:, 0], problem.bounds[:, 1] - problem.bounds[:, 0]
    while state.densify_passes < d["passes"] and len(state.archive.rows) > 0:
        start = time.perf_counter()
        n = state.densify_passes + 1
        left = d["evaluations"] - sum(p["designs"] for p in state.densify_summary.values())
        if r["max_evaluations"]:
            left = r["max_evaluations"] + d["evaluations"] - state.counts.evaluations
        share = max(left, 0) // (d["passes"] - n + 1)
        u = densify.candidates(
            (state.archive.X - lo) / span, problem.scaled(state.archive.F), share
        )
        if len(u) == 0:  # recorded as a pass not run, with the reason
            why = (
                "the front has no gap to fill (fewer designs than objectives, or all on a "
                "lower-dimensional set)"
            )
            if share == 0:
                why = "the study's budget is spent"
            state.densify_summary[f"pass {n}"] = {"designs": 0, "not_run": why}
            break
        designs = lo + u * span
        label = f"densify {n}/{d['passes']}" if config["progress"] else ""
        results = evaluate_on(backend, ev.spec, [tuple(x) for x in designs], progress=label)
        state.densify_passes = n
        tracker.record(state, results, f"densify {n}")
        new = {tuple(x) for x in designs}
        state.densify_summary[f"pass {n}"] = {
            "designs": len(results),
            "on_front": sum(tuple(x) in new for x in state.archive.X),
        }
        state.optimization_time_s += time.perf_counter() - start
        if checkpoint is not None:
            checkpoint(state)


def budgeted_inside(state: State, r: Mapping[str, Any], n_tasks: int) -> int:
    """How many inside weight vectors the next round can have within r["max_evaluations"]
    (the study's evaluations so far included), expecting each solve to cost what one cost
    in the rounds before (the most of any round, plus 10 %; before the first round, half a
    solve's budget); -1 when not even the round's extremes and edges fit. Deterministic, so
    a resumed study makes the same choice."""
    per_solve = [
        v["evaluations"] / v["solves"]
        for k, v in state.refine_summary.items()
        if k.startswith("round") and v["solves"]
    ]
    expected = 1.1 * max(per_solve) if per_solve else 0.5 * r["max_evals_per_solve"]
    fits = math.floor((r["max_evaluations"] - state.counts.evaluations) / expected)
    fixed = n_tasks - r["inside"]  # extremes, edges and the seed designs' solves
    if fits < fixed:
        return -1
    return min(r["inside"], fits - fixed)


def verify_and_measure_front(
    rows: np.ndarray,
    problem: ProblemSpec,
    ev: Evaluator,
    config: Mapping[str, Any],
    backend: Backend,
) -> tuple[np.ndarray, dict[str, Any], dict[str, Any]]:
    """Re-verify the front at a tighter tolerance (dropping what it does not resolve) and
    measure each remaining design's Pareto criticality (search/verify.py, criticality.py).
    Returns the kept rows, {"kept": mask, "columns": the new front.csv columns} and the
    summary's entries."""
    n_var, n_obj = len(problem.names), len(problem.objectives)
    x, f = rows[:, :n_var], rows[:, n_var : n_var + n_obj]
    v = config["verify"]
    base = ev.spec.tolerance or problem.fmu.default_tolerance
    started = time.perf_counter()
    checked = verify.verify(
        ev.spec, x, f, problem.objectives, tolerance=base / v["tolerance_factor"],
        max_error=v["max_error"], backend=backend, progress=config["progress"],
    )  # fmt: skip
    verification = checked.summary(v["max_error"])
    verification["time_s"] = time.perf_counter() - started
    verification["search_tolerance"] = base
    kept = checked.keep
    # the FMU's own estimate is the estimated_error column (an output, [front] columns); this
    # one is the difference to the run at the tighter tolerance
    columns: dict[str, np.ndarray] = {"reverified_error": checked.error[kept]}
    crit = config["criticality"]
    criticality_summary: dict[str, Any] = {"enabled": crit["enabled"]}
    if crit["enabled"] and np.any(kept):
        started = time.perf_counter()
        measure, lam = criticality.of_front(
            ev.spec, x[kept], f[kept], problem.bounds, problem.objectives, problem.scaled,
            step=crit["step"], scheme=crit["scheme"], backend=backend,
            progress=config["progress"],
        )  # fmt: skip
        columns["criticality"] = measure
        finite = measure[np.isfinite(measure)]
        criticality_summary.update(
            definition="min over convex combinations of the objective gradients (scaled, "
            "normalized over the front; variables scaled to [0, 1]) of the norm projected on "
            "the active bounds; 0: Pareto-critical",
            scheme=crit["scheme"],
            step=crit["step"],
            designs=int(len(measure)),
            not_computed=int(len(measure) - len(finite)),
            median=float(np.median(finite)) if len(finite) else math.nan,
            worst=float(np.max(finite)) if len(finite) else math.nan,
            quantile_90=float(np.quantile(finite, 0.9)) if len(finite) else math.nan,
            time_s=time.perf_counter() - started,
        )
    return (
        rows[kept],
        {"kept": kept, "columns": columns},
        {"verification": verification, "criticality": criticality_summary},
    )
