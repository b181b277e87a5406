"""Study 3: the Pareto front of the config's [problem] (the paper's case: accuracy, input
energy and mass over p = (k_b, k_t, delta_b, delta_t)), `make pareto`.

The paper scalarizes its goals into J2 with hand-picked weights; this study keeps them apart.
Each design goes through the problem's FMU. pymoo NSGA-II finds the front's shape (in the
problem's scaled space, log(1 + f/s), the problem's constraints as inequality constraints),
then rounds of scalarized local solves refine it (pipeline/search/refine.py), within an
evaluation budget, and passes of interpolation fill its widest gaps (search/densify.py);
before export every front design is re-verified at a tighter tolerance
(search/verify.py) and its Pareto criticality measured (search/criticality.py). A design the
FMU rejects is infeasible, its reason counted. The front is the nondominated set of every
feasible design evaluated (pipeline/search/archive.py), so its hypervolume (fixed reference
point, in the scaled space) never decreases. What is reported besides the arrays (front.csv's
provenance lines, the reference designs, the figures) is in _pareto_report.py.

This file holds the run and its phases; the config (schema, checks, search hash) is in
_pareto_config.py, the checkpoint glue in _pareto_checkpoint.py, and the drivers of the
phases after NSGA-II (refinement, densification, the verified front) in _pareto_phases.py.

The whole state (the algorithm's population, random generator and counters, the archive,
the counts, the histories) is saved atomically every `checkpoint.every` generations as a
data-only .npz (`pipeline/search/checkpoint.py`: arrays and JSON, no pickle), and `--resume`
continues from it to the same front as an uninterrupted run with the same seed, after
checking that it belongs to this config and FMU.

Evaluations run on a fork pool by default (`workers`), or on a Dask cluster: the config's
`dask.scheduler` ("local" for a LocalCluster) or the DASK_SCHEDULER environment variable.

Outputs in results/<output>/: front.csv, picks.json (knee points, the design closest to the
configured pseudo-weights, the reference designs against the front), front.html (choose a
design interactively), summary.json, figures (3-D front, pairwise projections, hypervolume).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..fmi.backends import Backend, DaskBackend
from ..fmi.evaluate import Evaluation
from ..report.front_page import UNITS, write_front_page
from ..runner import StudyRun
from ..search import decision
from ..search.nsga2 import (  # noqa: F401 (CHECKPOINT_VERSION: the checkpoints' layout, tested)
    CHECKPOINT_VERSION,
    FrontTracker,
    State,
    max_generations,
    optimize,
    population_front,
)
from ..search.problem import ProblemSpec
from . import _common as c
from ._pareto_checkpoint import (  # noqa: F401 (new_state, load_checkpoint: the checkpoint API)
    checkpoint_identity,
    load_checkpoint,
    new_state,
    save_checkpoint,
    start_state,
)
from ._pareto_config import (  # noqa: F401 (SCHEMA, check, search_hash: the config API)
    SCHEMA,
    check,
    columns_of,
    front_tracker,
    load,
    search_hash,
)
from ._pareto_phases import (  # noqa: F401 (budgeted_inside: the refinement's budget, tested)
    budgeted_inside,
    densify_front,
    refine_front,
    verify_and_measure_front,
)
from ._pareto_report import csv_header, reference_designs_report
from ._pareto_report import figures as _figures  # a name the tests can replace


def _task(
    rows: np.ndarray, columns: Sequence[str], max_accuracy: float
) -> tuple[np.ndarray | None, str]:
    """The front designs that do the task (decision.max_accuracy on the accuracy column, an
    objective or a [front] column) and the rule as text; None without an accuracy column."""
    if "accuracy" not in columns:
        return None, ""
    accuracy = rows[:, list(columns).index("accuracy")]
    return accuracy <= max_accuracy, f"accuracy <= {max_accuracy:g} (decision.max_accuracy)"


def make_dask_backend(config: Mapping[str, Any]) -> DaskBackend | None:
    """The Dask backend the config (or DASK_SCHEDULER) asks for, or None for the local pool."""
    d = config["dask"]
    address = d["scheduler"].strip()
    if not address:
        address = os.environ.get("DASK_SCHEDULER", "").strip()
    if not address:
        return None
    return DaskBackend(address, local_workers=d["local_workers"])


# ----------------------------------------------------------------------------- the study


@dataclass
class Searched:
    """What the search phases leave for the report: the final state, the reference designs'
    evaluations, the archive's order and the verified front rows with their checks."""

    state: State
    refs: dict[str, Evaluation]
    order: np.ndarray
    rows: np.ndarray
    checks: dict[str, Any]
    check_summary: dict[str, Any]


def search_phases(
    study: StudyRun, config: Mapping[str, Any], problem: ProblemSpec, state: State,
    tracker: FrontTracker, on_generation: Callable[[State], None] | None,
) -> tuple[Searched, str]:  # fmt: skip
    """NSGA-II, the refinement, the densification and the verified front, checkpointed;
    and where the evaluations ran."""
    columns = columns_of(problem, config)
    identity = checkpoint_identity(config, problem)
    ckpt = study.checkpoint_path
    backend: Backend | None = make_dask_backend(config)
    chunk = config["dask"]["batch_size"] if isinstance(backend, DaskBackend) else None
    chunk = chunk or config["chunk_size"] or None

    def save_state(s: State) -> None:
        save_checkpoint(ckpt, s, identity)

    save = save_state if config["checkpoint"]["every"] else None
    try:
        with (
            problem.evaluator(config["workers"], outputs=columns[len(problem.names) :]) as ev,
            study.phase("evaluations"),
        ):
            study.uses(problem.fmu.name, ev.fmu)
            state = optimize(
                state,
                ev,
                tracker,
                progress=config["progress"],
                total_generations=max_generations(config["nsga2"], config["termination"]),
                backend=backend,
                chunk_size=chunk,
                checkpoint=save,
                every=config["checkpoint"]["every"],
                on_generation=on_generation,
            )
            if config["checkpoint"]["every"]:
                save_checkpoint(ckpt, state, identity)  # the finished state: --resume reports
                study.add_files([ckpt])
            for phase in (refine_front, densify_front):
                phase(state, problem, ev, tracker, config, backend or ev.backend(), save)
            refs = {n: ev(d) for n, d in config["reference_designs"]["designs"].items()}
            order = state.archive.order()
            rows, checks, check_summary = verify_and_measure_front(
                state.archive.rows[order], problem, ev, config, backend or ev.backend()
            )
    finally:
        if backend is not None:
            backend.close()
    if backend is not None:
        where = f"dask {backend.address} ({backend.workers} workers)"
    else:
        where = f"fork pool ({config['workers']} workers)" if config["workers"] != 1 else "serial"
    return Searched(state, refs, order, rows, checks, check_summary), where


def write_front_and_picks(
    study: StudyRun, config: Mapping[str, Any], problem: ProblemSpec, s: Searched
) -> tuple[dict[str, Any], dict[str, Any]]:
    """front.csv, picks.json, the front page and the figures; (picks, reference report)."""
    columns = columns_of(problem, config)
    out, rows = study.out, s.rows
    subset = np.flatnonzero(np.isin(s.order[s.checks["kept"]], population_front(s.state)))
    prov = study.provenance()
    study.write_csv(
        "front.csv",
        {**dict(zip(columns, rows.T, strict=True)), **s.checks["columns"]},
        csv_header(problem, columns, config, s.state, prov, len(rows), s.check_summary),
    )
    n_var, n_obj = len(problem.names), len(problem.objectives)
    front = rows[:, n_var : n_var + n_obj]
    reference = reference_designs_report(
        s.refs, rows, front, columns, problem, config["reference_designs"]["margin"]
    )
    task, rule = _task(rows, columns, config["decision"]["max_accuracy"])
    picks = decision.picks(
        rows,
        problem.scaled(front),
        subset,
        config["decision"]["pseudo_weights"],
        columns,
        problem.names,
        task,
        rule,
    )
    picks["log_scale"] = list(problem.log_scale)
    picks["reference_designs"] = reference
    study.write_json("picks.json", picks)
    with study.phase("figures"):
        page = write_front_page(
            out / "front.csv",
            out / "picks.json",
            out / "front.html",
            objectives=problem.objectives,
            design_variables=problem.names,
            units=_fmu_units(problem),
            config_file=config["front"]["stabilize_config"],
            config_table=config["front"]["stabilize_table"],
        )
        study.add_files([page])
        if len(rows) < 2:
            print("fewer than two feasible designs on the front: no figures", file=sys.stderr)
        else:
            study.add_files(_figures(out, problem, s.state, front, reference, picks, config))
    return picks, reference


def _fmu_units(problem: ProblemSpec) -> dict[str, str]:
    """The units the FMU declares for columns the page's own table (front_page.UNITS, the
    five-bar's) does not know: another mechanism's variables (N.m/rad -> N m/rad)."""
    variables = problem.fmu.variables.items()
    return {n: v.unit.replace(".", " ") for n, v in variables if v.unit and n not in UNITS}


def summary_of(
    config: Mapping[str, Any], problem: ProblemSpec, tracker: FrontTracker, s: Searched,
    picks: Mapping[str, Any], reference: dict[str, Any], session: dict[str, Any], where: str,
) -> dict[str, Any]:  # fmt: skip
    """summary.json's entries."""
    state, rows = s.state, s.rows
    n_var, n_obj = len(problem.names), len(problem.objectives)
    front = rows[:, n_var : n_var + n_obj]
    h = state.history
    return {
        "study": "pareto",
        "problem": problem.describe(),
        "design_variables": list(problem.names),
        "objectives": list(problem.objectives),
        "generations": state.generation,
        "evaluations": state.counts.evaluations,
        "infeasible": state.counts.infeasible,
        "infeasible_reasons": state.counts.reasons,
        "front_size": len(rows),
        "hypervolume": {
            "reference_point": config["hypervolume"]["reference"],
            "space": "scaled: log(1 + f/s) per objective (problem.log_scale)",
            "final": h.hypervolume[-1] if h.hypervolume else 0.0,
            # of front.csv: the archive less the designs the re-verification dropped
            "exported": float(tracker.hv(problem.scaled(front))) if len(front) else 0.0,
            "exported_raw": float(tracker.hv_raw(front)) if len(front) else 0.0,
            "raw_final": h.hypervolume_raw[-1] if h.hypervolume_raw else 0.0,
            "history": h.hypervolume,
            "raw_history": h.hypervolume_raw,
            "front_size_history": h.front_size,
            "evaluations_history": h.evaluations,
            "phase_history": h.phase,
        },
        "refine": state.refine_summary,
        "densify": state.densify_summary,
        "verification": s.check_summary["verification"],
        "criticality": s.check_summary["criticality"],
        "reference_designs": reference,
        "dominance_margin_setting": config["reference_designs"]["margin"],
        "picks": {"knees": len(picks["knees"]), "file": "picks.json"},
        "optimization_time_s": state.optimization_time_s,
        "session": session,
        "evaluated_on": where,
    }


def run(
    config_path: Path,
    resume: bool = False,
    *,
    on_generation: Callable[[State], None] | None = None,
) -> dict[str, Any]:
    """Run the study from a config; returns the summary (also written to summary.json)."""
    config = load(config_path)
    problem = c.problem_of(config)
    study = StudyRun("pareto", config, resume)
    tracker = front_tracker(problem, config)
    state, resumed_at = start_state(study, config, problem)
    evals_before, time_before = state.counts.evaluations, state.optimization_time_s
    searched, where = search_phases(study, config, problem, state, tracker, on_generation)
    picks, reference = write_front_and_picks(study, config, problem, searched)
    state = searched.state
    session_evals = state.counts.evaluations - evals_before
    session_time = state.optimization_time_s - time_before
    session = {
        "resumed_at_generation": resumed_at,
        "sessions": state.sessions,
        "evaluations": session_evals,
        "optimization_time_s": session_time,
        "evaluations_per_s": session_evals / session_time if session_time > 0 else None,
    }
    summary = summary_of(config, problem, tracker, searched, picks, reference, session, where)
    study.finish(summary)
    margins = "; ".join(
        f"{n} design: closest margin {r['closest_margin']:+.3e}" for n, r in reference.items()
    )
    print(
        f"{state.counts.evaluations} evaluations ({state.counts.infeasible} infeasible) in "
        f"{state.generation} generations, front of {len(searched.rows)} designs, hypervolume "
        f"{summary['hypervolume']['final']:.6g}; {margins}; wrote {study.out}",
        file=sys.stderr,
    )
    return summary
