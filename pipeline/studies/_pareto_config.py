"""The Pareto study's config: its schema, the relations the schema cannot express, the hash
of the tables that decide the numbers, and what the config becomes (the front's columns, the
archive rows and hypervolume bookkeeping)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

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
from ..search.nsga2 import FrontTracker
from ..search.problem import SCHEMA as PROBLEM_TABLE
from ..search.problem import ProblemSpec
from . import _common as c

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
        "stabilize_config": string(
            "configs/stabilize.toml", doc="the stabilize config the front page's snippet is for"
        ),
        "stabilize_table": string("design_4p", doc="the design table the snippet replaces"),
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
