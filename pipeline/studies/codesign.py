"""`make codesign`: structure and controller chosen together, in closed loop, under model
uncertainty and an actuator limit.

The Pareto study chooses the structure open loop (the ZeroDynamics FMU's accuracy, energy
and mass); this one co-simulates the plant and controller FMUs for every design. A design
is the structure (the design variables that are parameters of the plant FMU: the
five-bar's k_b, k_t, delta_b, delta_t, the pendubot's k_1, k_2, m_tip) and the controller's
weights (Qc_I, Qc_e, Qc_edot; log10-searched), and it is run against the nominal plant and
`scenarios.count` perturbed plants (the parameters `scenarios.perturbed` names, by default
the five-bar's masses, inertias, stiffnesses, uniform in +-spread, the same draws for every
design), each from a start off the orbit, under the actuator limit `u_max`
(pipeline/cosim/robust.py says what is computed). NSGA-II minimises (accuracy_cl,
energy_cl, mass) subject to every scenario converging (worst_distance <=
converged_distance).

Phases, each in the summary's phase times:
1. `audit`: a spread sample of the open-loop front (results/pareto/front.csv, made with
   configs/pareto.toml if missing) with the nominal weights, in closed loop under the
   default scenarios: how many of the open loop's designs fail there, and why;
2. `search`: NSGA-II, its first population the first `seeds.count` designs of that sample
   (nominal weights) and the rest drawn at random, checkpointed every
   `checkpoint.every` generations (`--resume` continues to the same front);
3. `fresh`: the front's designs again under fresh scenarios (another seed): do the
   convergence claims hold for plants the search never saw?
4. `report`: front.csv, picks (the compromise design), the knee design's runs, what
   robustness costs (energy_cl against the spread and against u_max), the figures.

Weights: LQR is invariant to scaling Q and R together (P scales, the gain B'P/R does not),
so of Qc_I, Qc_e, Qc_edot, Rc only three ratios matter: Rc is held at its [controller]
value unless [variables] names it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ..config import ConfigError
from ..cosim.robust import OUTPUTS, RobustSpec, evaluate_batch, evaluate_design
from ..fmi.backends import Backend, DaskBackend, make_backend
from ..fmi.evaluate import Counts, Evaluation, batch_size, chunks
from ..fmi.fmu import extracted
from ..paths import RESULTS, in_repository
from ..runner import StudyRun
from ..search import checkpoint as checkpoints
from ..search.archive import Archive
from ..search.nsga2 import FrontTracker, State, optimize
from ..search.problem import ProblemSpec
from . import _codesign_report as report
from ._codesign_config import (  # noqa: F401 (SCHEMA, check, load: the study's config API)
    OBJECTIVES,
    SCHEMA,
    check,
    fmus,
    load,
    problem_of,
    search_hash,
    spec_of,
)

STATE_VERSION = 1


@dataclass
class CodesignState(State):
    """NSGA-II's state (pipeline/search/nsga2.py) and what this study adds to it."""

    closed_loop_runs: int = 0
    audit: dict[str, Any] = field(default_factory=dict)
    codesign_version: int = STATE_VERSION


# ----------------------------------------------------------------------------- evaluation


class RobustEvaluator:
    """Designs (search points) -> Evaluations on a backend, as nsga2.optimize expects."""

    def __init__(self, spec: RobustSpec) -> None:
        self.spec = spec

    def evaluate_many(
        self, designs: Any, backend: Backend | None = None, chunk_size: int | None = None
    ) -> list[Evaluation]:
        points = [tuple(float(v) for v in d) for d in np.atleast_2d(designs)]
        if backend is None:
            return [evaluate_design(self.spec, p) for p in points]
        size = chunk_size or batch_size(len(points), backend.workers)
        batches = backend.map_batches(partial(evaluate_batch, self.spec), chunks(points, size))
        return [e for b in batches for e in b]


class RunCounter(FrontTracker):
    """The front tracker, also counting the closed-loop runs behind every evaluation."""

    def record(self, state: State, results: Sequence[Evaluation], phase: str) -> None:
        assert isinstance(state, CodesignState)
        state.closed_loop_runs += int(sum(e.values.get("closed_loop_runs", 0) for e in results))
        super().record(state, results, phase)


def columns(problem: ProblemSpec) -> tuple[str, ...]:
    return (*problem.names, *OBJECTIVES, *(n for n in OUTPUTS if n not in OBJECTIVES))


def make_backend_of(config: Mapping[str, Any]) -> Backend:
    from .pareto import make_dask_backend

    dask = make_dask_backend({"dask": {**config["dask"]}})
    return dask if dask is not None else make_backend(config["workers"])


# ----------------------------------------------------------------------------- phases


def open_loop_front(config: Mapping[str, Any], structure: Sequence[str]) -> dict[str, np.ndarray]:
    """The open-loop front (made with the open-loop config if the file is missing); it must
    have the structure's columns and the open-loop objectives."""
    path = Path(config["open_loop_front"])
    path = path if path.is_absolute() else RESULTS / path
    if not path.is_file():
        from . import pareto

        print(f"{path} is missing: running the Pareto study ({config['open_loop_config']})")
        cfg = Path(config["open_loop_config"])
        pareto.run(in_repository(cfg))
    front = report.read_front(path)
    missing = [n for n in (*structure, "accuracy", "energy", "mass") if n not in front]
    if missing:
        raise ConfigError(
            f"open_loop_front = {config['open_loop_front']!r} ({path}) has no column "
            f"{missing[0]!r}: the co-design starts from an open-loop front over its structure "
            f"({', '.join(structure)}) with accuracy, energy and mass"
        )
    return front


def spread_sample(front: Mapping[str, np.ndarray], count: int) -> np.ndarray:
    """Row indices of `count` front designs spread over its (log-scaled, normalized)
    objectives: farthest-point sampling from the most accurate design (deterministic)."""
    f = np.column_stack(
        [np.log10(front["accuracy"]), np.log10(front["energy"]), np.asarray(front["mass"])]
    )
    f = (f - f.min(axis=0)) / np.where(np.ptp(f, axis=0) > 0, np.ptp(f, axis=0), 1.0)
    n = min(count, len(f))
    if n == 0:
        return np.empty(0, dtype=int)
    chosen = [int(np.argmin(front["accuracy"]))]
    dist = np.linalg.norm(f - f[chosen[0]], axis=1)
    while len(chosen) < n:
        i = int(np.argmax(dist))
        chosen.append(i)
        dist = np.minimum(dist, np.linalg.norm(f - f[i], axis=1))
    return np.array(chosen)


def nominal_points(
    config: Mapping[str, Any],
    front: Mapping[str, np.ndarray],
    rows: np.ndarray,
    structure: Sequence[str],
) -> np.ndarray:
    """Search points of open-loop front rows (their structure) with the nominal weights."""
    ctrl = config["controller"]
    pts = []
    for i in rows:
        p = []
        for n, (lo, hi) in config["variables"].items():
            v = float(front[n][i]) if n in structure else float(ctrl[n])
            v = min(max(v, lo), hi)
            p.append(math.log10(v) if n in config["log10"] else v)
        pts.append(p)
    return np.array(pts, dtype=float).reshape(len(pts), len(config["variables"]))


def new_state(config: Mapping[str, Any], problem: ProblemSpec, seeds: np.ndarray) -> CodesignState:
    """NSGA-II set up, its first population the seeds and random designs."""
    from ..search.nsga2 import new_algorithm

    settings, term = config["nsga2"], config["termination"]
    rng = np.random.default_rng(settings["seed"])
    lo, hi = problem.bounds.T
    rest = lo + rng.random((settings["pop_size"] - len(seeds), len(lo))) * (hi - lo)
    sampling = np.vstack([seeds, rest]) if len(seeds) else rest
    return CodesignState(
        algorithm=new_algorithm(problem, settings, term, sampling=sampling),
        search_hash=search_hash(config),
        archive=Archive(columns(problem), len(problem.names), len(OBJECTIVES)),
    )


def identity(config: Mapping[str, Any]) -> dict[str, str]:
    shas = {r: extracted(p).sha256 for r, p in fmus(config).items()}
    return {
        "config hash": search_hash(config),
        "FMU SHA-256": ",".join(f"{r}={s}" for r, s in sorted(shas.items())),
        "co-design state version": str(STATE_VERSION),
    }


HINTS = {
    "config hash": "a table that decides the numbers differs (variables, log10, controller, "
    "cost, scenarios, log_scale, audit, seeds, nsga2, termination, hypervolume)",
    "FMU SHA-256": "an FMU was rebuilt since: resuming would mix the numbers of two FMUs",
    "co-design state version": "written by another version of this study",
}


def audit_phase(
    run: StudyRun, config: Mapping[str, Any], ev: RobustEvaluator, backend: Backend,
    front: Mapping[str, np.ndarray], sample: np.ndarray,
) -> tuple[list[Evaluation], dict[str, Any]]:  # fmt: skip
    """The open-loop front's spread sample, nominal weights, in closed loop."""
    points = nominal_points(config, front, sample, ev.spec.structure)
    results = ev.evaluate_many(points, backend=backend) if len(points) else []
    summary = report.audit_summary(results, front, sample, config)
    run.write_csv(
        "open_loop_in_closed_loop.csv",
        report.audit_columns(results, front, sample, ev.spec),
        header=[
            "the open-loop Pareto front's spread sample with the nominal controller weights, "
            "in closed loop under the default scenarios"
        ],
    )
    return results, summary


def fresh_phase(
    config: Mapping[str, Any], backend: Backend, rows: np.ndarray, problem: ProblemSpec
) -> dict[str, Any]:
    """Front designs (a spread subset) under scenarios of another seed."""
    n = min(config["fresh"]["max_designs"], len(rows))
    if n == 0:
        return {"designs": 0}
    k = len(problem.names)
    f = rows[:, k : k + 3]
    pick = spread_sample({"accuracy": f[:, 0], "energy": f[:, 1], "mass": f[:, 2]}, n)
    spec = spec_of(config, scenarios_seed=config["fresh"]["seed"])
    results = RobustEvaluator(spec).evaluate_many(rows[pick, :k], backend=backend)
    conv = np.array([e.values["converged"] for e in results], dtype=float)
    runs = len(results) * len(spec.scenarios)
    return {
        "seed": config["fresh"]["seed"],
        "designs": len(results),
        "runs": runs,
        "converged_runs": int(round(float(np.nansum(conv)) * len(spec.scenarios))),
        "converged_share": float(np.nansum(conv) / len(results)),
        "designs_all_converged": int(np.sum(conv == 1.0)),
        "worst_distance": float(np.nanmax([e.values["worst_distance"] for e in results])),
    }


# ----------------------------------------------------------------------------- run


def start_state(
    study: StudyRun, config: Mapping[str, Any], problem: ProblemSpec, seeds: np.ndarray
) -> CodesignState:
    """The checkpoint's state where `--resume` finds one (CheckpointError if it belongs to
    another config or FMU), else a new one."""
    fresh = new_state(config, problem, seeds)
    if not (study.resume and study.checkpoint_path.is_file()):
        return fresh
    state = checkpoints.load(study.checkpoint_path, fresh, identity(config), hints=HINTS)
    assert isinstance(state, CodesignState)
    state.sessions += 1
    print(f"resuming from {study.checkpoint_path} at generation {state.generation}")
    return state


def backend_words(backend: Backend) -> str:
    if isinstance(backend, DaskBackend):
        return f"dask {backend.address} ({backend.workers} workers)"
    return f"fork pool ({backend.workers} workers)" if backend.workers > 1 else "serial"


def search_phases(
    study: StudyRun, config: Mapping[str, Any], problem: ProblemSpec, ev: RobustEvaluator,
    backend: Backend,
) -> tuple[CodesignState, dict[str, np.ndarray], dict[str, Any]]:  # fmt: skip
    """The open-loop front, the audit, NSGA-II and the fresh scenarios, checkpointed."""
    with study.phase("open-loop front"):
        front = open_loop_front(config, ev.spec.structure)
    sample = spread_sample(front, config["audit"]["count"])
    seeds = nominal_points(config, front, sample[: config["seeds"]["count"]], ev.spec.structure)
    state = start_state(study, config, problem, seeds)
    ident = identity(config)
    tracker = RunCounter(problem, columns(problem), config["hypervolume"]["reference"], 1e4, 1.0)

    def save(s: State) -> None:
        checkpoints.save(study.checkpoint_path, s, ident)

    if not state.audit:
        with study.phase("audit"):
            results, state.audit = audit_phase(study, config, ev, backend, front, sample)
            tracker.record(state, results, "audit")
        save(state)
    with study.phase("search"):
        optimize(
            state, ev, tracker, progress=config["progress"],  # type: ignore[arg-type]
            total_generations=config["termination"]["n_gen"], backend=backend,
            checkpoint=save, every=config["checkpoint"]["every"],
        )  # fmt: skip
    save(state)
    with study.phase("fresh"):
        fresh = fresh_phase(config, backend, state.archive.rows, problem)
    return state, front, fresh


def run(config_path: Path, resume: bool = False) -> dict[str, Any]:
    config = load(config_path)
    study = StudyRun("codesign", config, resume)
    for role, path in fmus(config).items():
        study.uses(role, extracted(path))
    problem, spec = problem_of(config), spec_of(config)
    backend = make_backend_of(config)
    try:
        state, front, fresh = search_phases(study, config, problem, RobustEvaluator(spec), backend)
        rows = state.archive.rows
        with study.phase("report"):
            summary = report.write(study, config, state, problem, spec, rows, front, fresh)
    finally:
        backend.close()
    summary.update(
        scenarios=report.scenarios_summary(config, spec),
        closed_loop_runs=state.closed_loop_runs,
        counts=_counts(state.counts),
        audit=state.audit,
        wall_s=study.elapsed(),  # this session's
        search_time_s=state.optimization_time_s,  # NSGA-II over every session
        sessions=state.sessions,
        evaluated_on=backend_words(backend),
    )
    study.finish(summary)
    print(
        f"front {len(rows)} designs from {state.counts.evaluations} designs, "
        f"{state.closed_loop_runs} closed-loop runs in {study.elapsed():.0f} s; "
        f"wrote {study.out}/summary.json"
    )
    return summary


def _counts(counts: Counts) -> dict[str, Any]:
    return {"designs": counts.evaluations, "infeasible": counts.infeasible, "kinds": counts.reasons}
