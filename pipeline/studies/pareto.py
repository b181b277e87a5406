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

import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from ..config import (
    ConfigError,
    boolean,
    integer,
    load_config,
    number,
    string,
    string_list,
    vector,
    vector_table,
)
from ..files import config_hash
from ..fmi.backends import Backend, DaskBackend
from ..fmi.evaluate import Evaluation, Evaluator, evaluate_on
from ..report.front_page import write_front_page
from ..runner import StudyRun
from ..search import checkpoint as checkpoints
from ..search import criticality, decision, densify, refine, verify
from ..search.archive import Archive
from ..search.nsga2 import (
    CHECKPOINT_VERSION,
    FrontTracker,
    State,
    max_generations,
    new_algorithm,
    optimize,
    population_front,
    progress_postfix,
)
from ..search.problem import SCHEMA as PROBLEM_TABLE
from ..search.problem import ProblemSpec
from . import _common as c
from ._pareto_report import csv_header, reference_designs_report
from ._pareto_report import figures as _figures  # a name the tests can replace

# config tables that do not change the numbers: how and where it runs, how often it saves
NOT_IN_SEARCH_HASH = ("output", "workers", "progress", "chunk_size", "dask", "checkpoint")

SCHEMA: dict[str, Any] = {
    **c.COMMON_SCHEMA,
    "chunk_size": integer(0, min=0, doc="designs per pool task (0: a few tasks per worker)"),
    "problem": PROBLEM_TABLE,
    "search": {
        "penalty": number(1e4, min=0.0, doc="objective values NSGA-II sees when infeasible"),
        "rejected_violation": number(1.0, min=1e-12, doc="G of a design the FMU rejects"),
    },
    "front": {
        "columns": string_list([], doc="further outputs in front.csv (default: every output)"),
    },
    "nsga2": {
        "pop_size": integer(100, min=4),
        "n_offsprings": integer(0, min=0, doc="offspring per generation (0: pop_size)"),
        "seed": integer(1, min=0),
        "crossover_eta": number(5.0, min=0.0, doc="SBX distribution index"),
        "crossover_prob": number(0.9, min=0.0, max=1.0),
        "mutation_eta": number(10.0, min=0.0, doc="polynomial mutation distribution index"),
        "snap_prob": number(0.1, min=0.0, max=1.0, doc="chance a near-bound variable snaps"),
        "snap_width": number(0.02, min=0.0, max=0.5, doc="near a bound: this part of the range"),
    },
    "termination": {
        "n_gen": integer(40, min=1, doc="generations (the first is the initial population)"),
        "n_eval": integer(0, min=0, doc="also stop after this many evaluations (0: no limit)"),
        "ftol": number(0.0, min=0.0, doc="> 0: also stop when the front stalls (pymoo ftol)"),
        "period": integer(50, min=1, doc="generations the ftol criterion looks back"),
    },
    "refine": {
        "rounds": integer(12, min=0, doc="local refinement rounds after NSGA-II (0: none)"),
        "inside": integer(80, min=0, doc="weight vectors inside the simplex per round"),
        "edge_points": integer(3, min=0, doc="weight vectors per pair of objectives"),
        "rho": number(1e-2, min=0.0, doc="augmentation of the Chebyshev scalarization"),
        "maxiter": integer(10, min=1, doc="SLSQP iterations per solve"),
        "max_evals_per_solve": integer(120, min=2, doc="evaluations per solve"),
        "fd_step": number(1e-6, min=1e-12, max=0.1, doc="forward-difference step (box = 1)"),
        "seed": integer(1, min=0, doc="of the weight vectors inside the simplex"),
        "from_reference_designs": boolean(True, doc="round 1 also starts from them"),
        "max_evaluations": integer(
            0, min=0, doc="the study's evaluation budget the rounds stay within (0: none)"
        ),
    },
    "densify": {
        "passes": integer(0, min=0, doc="interpolation passes after the refinement (0: none)"),
        "evaluations": integer(0, min=0, doc="designs the passes evaluate (> 0 with passes)"),
    },
    "verify": {
        "tolerance_factor": number(
            100.0, min=1.0, doc="re-verify the front at the tolerance divided by this"
        ),
        "max_error": number(1e-6, min=0.0, doc="a design whose estimated error is larger goes"),
    },
    "criticality": {
        "enabled": boolean(True, doc="Pareto-criticality of every front design"),
        "scheme": string("central", choices=("forward", "central"), doc="finite differences"),
        "step": number(1e-4, min=1e-9, max=0.1, doc="difference step (box scaled to 1)"),
    },
    "hypervolume": {"reference": vector(doc="reference point, raw objectives")},
    "checkpoint": {
        "every": integer(10, min=0, doc="checkpoint every N generations (0: never)"),
        "file": string("checkpoint.npz", doc="a file name (.npz) in the output folder"),
    },
    "decision": {
        "pseudo_weights": vector(doc="weights of the objectives"),
        "max_accuracy": number(
            0.05, min=0.0, doc="knees and picks among the front designs with accuracy <= this"
        ),
    },
    "reference_designs": {
        "designs": vector_table({}, doc="name = design (variables in order) to hold against"),
        "margin": number(0.01, min=0.0, doc="relative margin of the dominance check"),
    },
    "dask": {
        "scheduler": string(
            "", doc='"" (DASK_SCHEDULER or the local pool), "local" (LocalCluster) or address'
        ),
        "local_workers": integer(2, min=1, doc="workers of a LocalCluster"),
        "batch_size": integer(50, min=1, doc="designs per Dask task"),
    },
}


def check(config: dict[str, Any]) -> None:
    """Relations the schema cannot express; each error names its key."""
    p = config["problem"]
    n_obj, n_var = len(p["objectives"]), len(p["variables"])
    if n_obj < 2:
        raise ConfigError(f"problem.objectives = {p['objectives']}: a front needs two or more")
    for key, v in (
        ("hypervolume.reference", config["hypervolume"]["reference"]),
        ("decision.pseudo_weights", config["decision"]["pseudo_weights"]),
    ):
        if len(v) != n_obj:
            raise ConfigError(f"{key} = {v!r} needs one value per objective ({n_obj})")
    w = config["decision"]["pseudo_weights"]
    if any(v < 0.0 for v in w) or sum(w) <= 0.0:
        raise ConfigError(f"decision.pseudo_weights = {w!r} must be >= 0 with a positive sum")
    for i, r in enumerate(config["hypervolume"]["reference"]):
        if r <= 0.0:
            raise ConfigError(f"hypervolume.reference[{i}] = {r!r} must be > 0")
    _check_checkpoint_file(config)
    _check_densify(config)
    box = list(p["variables"].items())
    for name, d in config["reference_designs"]["designs"].items():
        if len(d) != n_var:
            raise ConfigError(
                f"reference_designs.designs.{name} has {len(d)} values for {n_var} variables"
            )
        for (var, (lo, hi)), v in zip(box, d, strict=True):
            if not lo <= v <= hi:
                raise ConfigError(
                    f"reference_designs.designs.{name}: {var} = {v!r} is outside "
                    f"problem.variables [{lo:g}, {hi:g}]"
                )


def _task(
    rows: np.ndarray, columns: Sequence[str], max_accuracy: float
) -> tuple[np.ndarray | None, str]:
    """The front designs that do the task (decision.max_accuracy on the accuracy column, an
    objective or a [front] column) and the rule as text; None without an accuracy column."""
    if "accuracy" not in columns:
        return None, ""
    accuracy = rows[:, list(columns).index("accuracy")]
    return accuracy <= max_accuracy, f"accuracy <= {max_accuracy:g} (decision.max_accuracy)"


def _check_densify(config: Mapping[str, Any]) -> None:
    d = config["densify"]
    if d["passes"] and not d["evaluations"]:
        raise ConfigError(
            f"densify.evaluations = 0 with densify.passes = {d['passes']}: the passes need "
            "designs to evaluate (e.g. 12000)"
        )


def _check_checkpoint_file(config: Mapping[str, Any]) -> None:
    name = config["checkpoint"]["file"]
    if Path(name).name != name or name == ".npz" or not name.endswith(".npz"):
        raise ConfigError(
            f"checkpoint.file = {name!r} must be a file name ending in .npz, in the output "
            "folder (checkpoints are data-only .npz files; pickled ones are no longer read)"
        )


def load(path: str | Path) -> dict[str, Any]:
    return load_config(path, SCHEMA, check)


def search_hash(config: Mapping[str, Any]) -> str:
    """Hash of the config tables that decide the numbers (a checkpoint must match it)."""
    return config_hash({k: v for k, v in config.items() if k not in NOT_IN_SEARCH_HASH})


def columns_of(problem: ProblemSpec, config: Mapping[str, Any]) -> tuple[str, ...]:
    extra = config["front"]["columns"] or [
        n for n in problem.fmu.outputs if n not in problem.objectives
    ]
    unknown = [n for n in extra if n not in problem.fmu.outputs]
    if unknown:
        raise ConfigError(
            f"front.columns: {problem.fmu.name} has no output {unknown[0]!r}; its outputs are: "
            f"{', '.join(problem.fmu.outputs)}"
        )
    return (*problem.names, *problem.objectives, *(n for n in extra if n not in problem.objectives))


def front_tracker(problem: ProblemSpec, config: Mapping[str, Any]) -> FrontTracker:
    """The archive rows and hypervolume bookkeeping of the config's study."""
    return FrontTracker(
        problem,
        columns_of(problem, config),
        config["hypervolume"]["reference"],
        config["search"]["penalty"],
        config["search"]["rejected_violation"],
    )


# ----------------------------------------------------------------------------- checkpoints


def new_state(config: Mapping[str, Any], problem: ProblemSpec | None = None) -> State:
    """The state of a run that has not started: NSGA-II set up from the config."""
    problem = problem or c.problem_of(config)
    return State(
        algorithm=new_algorithm(problem, config["nsga2"], config["termination"]),
        search_hash=search_hash(config),
        archive=Archive(columns_of(problem, config), len(problem.names), len(problem.objectives)),
    )


def checkpoint_identity(config: Mapping[str, Any], problem: ProblemSpec) -> dict[str, str]:
    """What a checkpoint must match to be resumed: the config tables that decide the
    numbers, the FMU that computed them, the layout of `State`."""
    return {
        "config hash": search_hash(config),
        "FMU SHA-256": problem.fmu.sha256,
        "Pareto state version": str(CHECKPOINT_VERSION),
    }


# the config tables search_hash covers: every table of SCHEMA but NOT_IN_SEARCH_HASH
SEARCH_HASH_TABLES = tuple(k for k in SCHEMA if k not in NOT_IN_SEARCH_HASH)

IDENTITY_HINTS = {
    "config hash": "a config table that decides the numbers differs: "
    f"{', '.join(SEARCH_HASH_TABLES[:-1])} or {SEARCH_HASH_TABLES[-1]}",
    "FMU SHA-256": "the problem's FMU was rebuilt or changed since: resuming would mix the "
    "numbers of two FMUs",
    "Pareto state version": "written by another version of this study",
}


def save_checkpoint(path: Path, state: State, identity: Mapping[str, str]) -> None:
    checkpoints.save(path, state, identity)


def load_checkpoint(
    path: Path, config: Mapping[str, Any], problem: ProblemSpec | None = None
) -> State:
    """The checkpoint at `path`, restored into a fresh state of `config`; a
    `CheckpointError` if it is unreadable, corrupt or of another config or FMU."""
    problem = problem or c.problem_of(config)
    identity = checkpoint_identity(config, problem)
    state = checkpoints.load(path, new_state(config, problem), identity, hints=IDENTITY_HINTS)
    state.sessions += 1
    return state


def make_dask_backend(config: Mapping[str, Any]) -> DaskBackend | None:
    """The Dask backend the config (or DASK_SCHEDULER) asks for, or None for the local pool."""
    d = config["dask"]
    address = d["scheduler"].strip()
    if not address:
        address = os.environ.get("DASK_SCHEDULER", "").strip()
    if not address:
        return None
    return DaskBackend(address, local_workers=d["local_workers"])


# ----------------------------------------------------------------------------- refinement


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


# ----------------------------------------------------------------------------- checks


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


# ----------------------------------------------------------------------------- the study


def start_state(
    study: StudyRun, config: Mapping[str, Any], problem: ProblemSpec
) -> tuple[State, int]:
    """The checkpoint's state where `--resume` finds one (a refused pickle of an older
    version is a CheckpointError), else a new one; and the generation it resumes at (0)."""
    out, ckpt = study.out, study.checkpoint_path
    if study.resume:
        if ckpt.is_file():
            state = load_checkpoint(ckpt, config, problem)
            print(f"resuming from {ckpt} at generation {state.generation}", file=sys.stderr)
            return state, state.generation
        if (out / "checkpoint.pkl").is_file():
            raise checkpoints.CheckpointError(
                f"there is no {ckpt}, only {out / 'checkpoint.pkl'}, a checkpoint of an older "
                "version: a pickle, which is not read (loading it could run any code): run "
                "without --resume to start over"
            )
        print(f"no checkpoint at {ckpt}: starting from the beginning", file=sys.stderr)
    return new_state(config, problem), 0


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
        )
        study.add_files([page])
        if len(rows) < 2:
            print("fewer than two feasible designs on the front: no figures", file=sys.stderr)
        else:
            study.add_files(_figures(out, problem, s.state, front, reference, picks, config))
    return picks, reference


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
