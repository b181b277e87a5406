"""Study 3: the Pareto front of accuracy, input energy and mass over p = (k_b, k_t, delta_b,
delta_t), by pymoo NSGA-II (`make pareto`).

The paper scalarizes its three goals into J2 with hand-picked weights; this study keeps them
apart. Each design goes through the ZeroDynamics FMU (`Evaluator`); NSGA-II minimizes
(accuracy, energy, mass) with Omega > 0 as an inequality constraint, G = (margin - Omega) /
omega_scale <= 0. A design the FMU rejects (the orbit leaves the domain N) is infeasible:
G = rejected_violation > 0 unless Omega <= 0 already violates, and its reason is counted.

NSGA-II ranks and crowds in a scaled objective space: f -> log(1 + f / s) for s > 0
(`objectives.log_scale`; s = 0 keeps f). The transform is strictly increasing, so dominance
is the same as for the raw objectives; it only spreads the crowding distance over the
orders of magnitude that accuracy and energy span. The front is the nondominated set of
every feasible design evaluated (an archive), not just the last population: the NSGA-II
population's front can lose points to crowding truncation, the archive cannot, so its
hypervolume (fixed reference point, in the scaled space) never decreases.

The loop is ask/tell on a problem without an evaluation function, so the whole state (the
algorithm's population, random generator and counters, the archive, the counts, the
hypervolume history) is plain data: it is written atomically every `checkpoint.every`
generations as a data-only .npz (`pipeline/checkpoint.py`: arrays and JSON, no pickle), and
`--resume` continues from it to the same front as an uninterrupted run with the same seed,
after checking that it belongs to this config and FMU.

Evaluations run on a fork pool by default (`workers`), or on a Dask cluster: the config's
`dask.scheduler` ("local" for a LocalCluster) or the DASK_SCHEDULER environment variable.

Outputs in results/<output>/: front.csv, picks.json (knee points, the design closest to the
configured pseudo-weights), summary.json, figures (3-D front, pairwise projections,
hypervolume per generation) with the paper's weighted-sum optima drawn against the front.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.core.termination import Termination
from pymoo.indicators.hv import HV
from pymoo.mcdm.high_tradeoff import HighTradeoffPoints
from pymoo.mcdm.pseudo_weights import PseudoWeights
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.problems.static import StaticProblem
from pymoo.termination.collection import TerminationCollection
from pymoo.termination.default import DefaultMultiObjectiveTermination
from pymoo.termination.max_eval import MaximumFunctionCallTermination
from pymoo.termination.max_gen import MaximumGenerationTermination
from tqdm import tqdm

from .. import checkpoint as checkpoints
from .. import plots_pareto
from ..config import ConfigError, bounds, integer, load_config, number, string, vector
from ..evaluate import Backend, Counts, DaskBackend, Evaluation, Evaluator
from ..fmu import sha256
from ..front_page import write_front_page
from ..io import config_hash, provenance, write_csv_atomic, write_json_atomic
from ..paths import fmu_path
from . import _common as c

NAMES = ("k_b", "k_t", "delta_b", "delta_t")
OBJECTIVES = ("accuracy", "energy", "mass")
EXTRA = ("J1", "J2", "m3", "m4", "Omega")
COLUMNS = (*NAMES, *OBJECTIVES, *EXTRA)
CHECKPOINT_VERSION = 2  # of `State` (1: pickled, no longer read)
ENERGY_FLOOR = 1e-6  # figures: energy axes are logarithmic above this (designs that hardly move)
# config tables that do not change the numbers: how and where it runs, how often it saves
NOT_IN_SEARCH_HASH = ("output", "workers", "progress", "chunk_size", "dask", "checkpoint")

SCHEMA: dict[str, Any] = {
    **c.COMMON_SCHEMA,
    "chunk_size": integer(0, min=0, doc="designs per pool task (0: a few tasks per worker)"),
    "model": c.MODEL_SCHEMA,
    "design": {
        "bounds": bounds(4, [[0.0, 1.0], [0.0, 1.0], [0.01, 0.03], [0.01, 0.03]], doc="box for p")
    },
    "objectives": {
        "log_scale": vector(
            3, [1e-3, 1e-4, 0.0], doc="NSGA-II sees log(1 + f/s) for s > 0, f for s = 0"
        ),
    },
    "constraint": {
        "omega_margin": number(1e-9, min=0.0, doc="feasible means Omega >= omega_margin"),
        "omega_scale": number(100.0, min=1e-12, doc="G = (omega_margin - Omega) / omega_scale"),
        "rejected_violation": number(1.0, min=1e-12, doc="G of a design the FMU rejects"),
        "penalty": number(1e4, min=0.0, doc="objective values NSGA-II sees when infeasible"),
    },
    "nsga2": {
        "pop_size": integer(100, min=4),
        "n_offsprings": integer(0, min=0, doc="offspring per generation (0: pop_size)"),
        "seed": integer(1, min=0),
        "crossover_eta": number(5.0, min=0.0, doc="SBX distribution index"),
        "crossover_prob": number(0.9, min=0.0, max=1.0),
        "mutation_eta": number(10.0, min=0.0, doc="polynomial mutation distribution index"),
    },
    "termination": {
        "n_gen": integer(200, min=1, doc="generations (the first is the initial population)"),
        "n_eval": integer(0, min=0, doc="also stop after this many evaluations (0: no limit)"),
        "ftol": number(0.0, min=0.0, doc="> 0: also stop when the front stalls (pymoo ftol)"),
        "period": integer(50, min=1, doc="generations the ftol criterion looks back"),
    },
    "hypervolume": {
        "reference": vector(
            3, [1.0, 100.0, 0.52], doc="reference point (raw accuracy, energy, mass)"
        ),
    },
    "checkpoint": {
        "every": integer(10, min=0, doc="checkpoint every N generations (0: never)"),
        "file": string("checkpoint.npz", doc="a file name (.npz) in the output folder"),
    },
    "decision": {
        "pseudo_weights": vector(3, [0.4, 0.3, 0.3], doc="weights of (accuracy, energy, mass)"),
    },
    "reference_designs": {
        "J1": vector(4, doc="the weighted-sum J1-optimal design (k_b, k_t, delta_b, delta_t)"),
        "J2": vector(4, doc="the weighted-sum J2-optimal design, SPEC 7"),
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
    for i, s in enumerate(config["objectives"]["log_scale"]):
        if s < 0.0:
            raise ConfigError(f"objectives.log_scale[{i}] = {s!r} must be >= 0")
    w = config["decision"]["pseudo_weights"]
    if any(v < 0.0 for v in w) or sum(w) <= 0.0:
        raise ConfigError(f"decision.pseudo_weights = {w!r} must be >= 0 with a positive sum")
    for i, r in enumerate(config["hypervolume"]["reference"]):
        if r <= 0.0:
            raise ConfigError(f"hypervolume.reference[{i}] = {r!r} must be > 0")
    name = config["checkpoint"]["file"]
    if Path(name).name != name or name == ".npz" or not name.endswith(".npz"):
        raise ConfigError(
            f"checkpoint.file = {name!r} must be a file name ending in .npz, in the output "
            "folder (checkpoints are data-only .npz files; pickled ones are no longer read)"
        )
    box = config["design"]["bounds"]
    for name in ("J1", "J2"):
        p = config["reference_designs"][name]
        for (lo, hi), v, var in zip(box, p, NAMES, strict=True):
            if not lo <= v <= hi:
                raise ConfigError(
                    f"reference_designs.{name}: {var} = {v!r} is outside design.bounds "
                    f"[{lo:g}, {hi:g}]"
                )


def load(path: str | Path) -> dict[str, Any]:
    return load_config(path, SCHEMA, check)


def search_hash(config: Mapping[str, Any]) -> str:
    """Hash of the config tables that decide the numbers (a checkpoint must match it)."""
    return config_hash({k: v for k, v in config.items() if k not in NOT_IN_SEARCH_HASH})


# ----------------------------------------------------------------------------- objectives


def scale(f: np.ndarray, log_scale: Sequence[float]) -> np.ndarray:
    """The objective space NSGA-II sees: log(1 + f/s) for s > 0 (strictly increasing)."""
    out = np.array(f, dtype=float, copy=True)
    for i, s in enumerate(log_scale):
        if s > 0.0:
            out[..., i] = np.log1p(out[..., i] / s)
    return out


def is_feasible(e: Evaluation, omega_margin: float) -> bool:
    return e.feasible and e.Omega >= omega_margin


def objectives(e: Evaluation) -> list[float]:
    return [float(getattr(e, n)) for n in OBJECTIVES]


def row(e: Evaluation) -> list[float]:
    return [*e.design, *objectives(e), *(float(getattr(e, n)) for n in EXTRA)]


def problem_arrays(
    results: Sequence[Evaluation], cons: Mapping[str, float], log_scale: Sequence[float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(feasible mask, F in the scaled space, G) of a generation's evaluations."""
    feasible = np.array([is_feasible(e, cons["omega_margin"]) for e in results], dtype=bool)
    raw = np.array(
        [
            objectives(e) if ok else [cons["penalty"]] * 3
            for e, ok in zip(results, feasible, strict=True)
        ],
        dtype=float,
    )
    g = np.empty(len(results))
    for i, (e, ok) in enumerate(zip(results, feasible, strict=True)):
        omega_g = (cons["omega_margin"] - e.Omega) / cons["omega_scale"]
        if ok:
            g[i] = omega_g  # <= 0
        elif math.isfinite(omega_g) and omega_g > 0.0:
            g[i] = omega_g  # Omega below the margin: how far
        else:
            g[i] = cons["rejected_violation"]  # the FMU could not run it
    return feasible, scale(raw, log_scale), g[:, None]


# ----------------------------------------------------------------------------- the archive


@dataclass
class Archive:
    """The nondominated set of every feasible design seen; a design equal in all three
    objectives to one already kept is not added (rows stay mutually nondominated)."""

    rows: np.ndarray = field(default_factory=lambda: np.empty((0, len(COLUMNS))))

    @property
    def F(self) -> np.ndarray:
        i = len(NAMES)
        return self.rows[:, i : i + len(OBJECTIVES)]

    def add(self, rows: np.ndarray) -> None:
        if len(rows) == 0:
            return
        i = len(NAMES)
        f = rows[:, i : i + len(OBJECTIVES)]
        # within the batch: drop a point dominated by another, or equal to an earlier one
        le = np.all(f[:, None, :] <= f[None, :, :], axis=2)  # le[a, b]: f[a] <= f[b]
        lt = np.any(f[:, None, :] < f[None, :, :], axis=2)
        dominated = np.any(le & lt, axis=0)
        equal = le & le.T
        earlier_equal = np.any(np.tril(equal, k=-1), axis=1)
        keep = ~dominated & ~earlier_equal
        rows, f = rows[keep], f[keep]
        old = self.F
        if len(old):
            # a new point weakly dominated by (or equal to) a kept one stays out
            weakly = np.any(np.all(old[:, None, :] <= f[None, :, :], axis=2), axis=0)
            rows, f = rows[~weakly], f[~weakly]
            # a kept point dominated by a new one leaves
            if len(f):
                gone = np.any(np.all(f[:, None, :] <= old[None, :, :], axis=2), axis=0)
                self.rows = self.rows[~gone]
        self.rows = np.vstack([self.rows, rows])

    def order(self) -> np.ndarray:
        """Row indices by accuracy, then energy, then mass."""
        f = self.F
        return np.lexsort((f[:, 2], f[:, 1], f[:, 0]))


# ----------------------------------------------------------------------------- the run state


@dataclass
class State:
    """Everything a resumed run needs: the checkpoint (`pipeline/checkpoint.py` stores each
    field by its type; a new field must be plain data: numbers, strings, lists of numbers,
    arrays, dataclasses of those)."""

    algorithm: Any
    search_hash: str
    archive: Archive = field(default_factory=Archive)
    counts: Counts = field(default_factory=Counts)
    generation: int = 0
    hypervolume: list[float] = field(default_factory=list)
    hypervolume_raw: list[float] = field(default_factory=list)
    front_size: list[int] = field(default_factory=list)
    evaluations: list[int] = field(default_factory=list)
    optimization_time_s: float = 0.0
    sessions: int = 1
    version: int = CHECKPOINT_VERSION


def make_termination(t: Mapping[str, Any]) -> Termination:
    n_eval = t["n_eval"] if t["n_eval"] > 0 else math.inf
    if t["ftol"] > 0.0:
        return DefaultMultiObjectiveTermination(
            ftol=t["ftol"], period=t["period"], n_max_gen=t["n_gen"], n_max_evals=n_eval
        )
    if t["n_eval"] > 0:
        return TerminationCollection(
            MaximumGenerationTermination(t["n_gen"]), MaximumFunctionCallTermination(n_eval)
        )
    return MaximumGenerationTermination(t["n_gen"])


def new_state(config: Mapping[str, Any]) -> State:
    lo, hi = np.array(config["design"]["bounds"], dtype=float).T
    problem = Problem(n_var=len(NAMES), n_obj=len(OBJECTIVES), n_ieq_constr=1, xl=lo, xu=hi)
    s = config["nsga2"]
    algorithm = NSGA2(
        pop_size=s["pop_size"],
        n_offsprings=s["n_offsprings"] or None,
        crossover=SBX(eta=s["crossover_eta"], prob=s["crossover_prob"]),
        mutation=PM(eta=s["mutation_eta"]),
        eliminate_duplicates=True,
    )
    algorithm.setup(problem, termination=make_termination(config["termination"]), seed=s["seed"])
    return State(algorithm=algorithm, search_hash=search_hash(config))


def checkpoint_identity(search: str) -> dict[str, str]:
    """What a checkpoint must match to be resumed: the config tables that decide the
    numbers, the FMU that computed them, the layout of `State`."""
    return {
        "config hash": search,
        "ZeroDynamics FMU SHA-256": sha256(fmu_path("ZeroDynamics")),
        "Pareto state version": str(CHECKPOINT_VERSION),
    }


IDENTITY_HINTS = {
    "config hash": "a config table that decides the numbers differs: model, design, "
    "objectives, constraint, nsga2, termination, hypervolume, decision or reference_designs",
    "ZeroDynamics FMU SHA-256": "the FMU was rebuilt or changed since: resuming would mix "
    "the numbers of two FMUs",
    "Pareto state version": "written by another version of this study",
}


def save_checkpoint(path: Path, state: State) -> None:
    checkpoints.save(path, state, checkpoint_identity(state.search_hash))


def load_checkpoint(path: Path, config: Mapping[str, Any]) -> State:
    """The checkpoint at `path`, restored into a fresh state of `config`; a
    `CheckpointError` if it is unreadable, corrupt or of another config or FMU."""
    template = new_state(config)
    identity = checkpoint_identity(template.search_hash)
    state = checkpoints.load(path, template, identity, hints=IDENTITY_HINTS)
    state.sessions += 1
    return state


def max_generations(config: Mapping[str, Any]) -> int:
    t, s = config["termination"], config["nsga2"]
    n = t["n_gen"]
    if t["n_eval"] > 0:
        per_gen = s["n_offsprings"] or s["pop_size"]
        n = min(n, 1 + math.ceil(max(0, t["n_eval"] - s["pop_size"]) / per_gen))
    return n


def make_dask_backend(config: Mapping[str, Any]) -> DaskBackend | None:
    """The Dask backend the config (or DASK_SCHEDULER) asks for, or None for the local pool."""
    d = config["dask"]
    address = d["scheduler"].strip()
    if not address:
        address = os.environ.get("DASK_SCHEDULER", "").strip()
    if not address:
        return None
    return DaskBackend(address, local_workers=d["local_workers"])


def optimize(
    config: Mapping[str, Any],
    ev: Evaluator,
    state: State,
    *,
    backend: Backend | None = None,
    checkpoint: Path | None = None,
    on_generation: Callable[[State], None] | None = None,
) -> State:
    """Run NSGA-II (ask/tell) from `state` until its termination; returns the state."""
    algorithm = state.algorithm
    problem = algorithm.problem
    cons = config["constraint"]
    log_scale = config["objectives"]["log_scale"]
    ref = scale(np.asarray(config["hypervolume"]["reference"], dtype=float), log_scale)
    hv = HV(ref_point=ref)
    hv_raw = HV(ref_point=np.asarray(config["hypervolume"]["reference"], dtype=float))
    every = config["checkpoint"]["every"]
    chunk = config["dask"]["batch_size"] if isinstance(backend, DaskBackend) else None
    chunk = chunk or config["chunk_size"] or None
    start = time.perf_counter()
    with tqdm(
        total=max_generations(config),
        initial=state.generation,
        desc="NSGA-II",
        unit="gen",
        disable=not config["progress"],
    ) as bar:
        while algorithm.has_next():
            pop = algorithm.ask()
            results = ev.evaluate_many(pop.get("X"), backend=backend, chunk_size=chunk)
            feasible, f, g = problem_arrays(results, cons, log_scale)
            algorithm.evaluator.eval(StaticProblem(problem, F=f, G=g), pop)
            algorithm.tell(infills=pop)

            state.counts.add(results)
            state.archive.add(
                np.array([row(e) for e, ok in zip(results, feasible, strict=True) if ok])
            )
            front = state.archive.F
            state.generation += 1
            state.hypervolume.append(float(hv(scale(front, log_scale))) if len(front) else 0.0)
            state.hypervolume_raw.append(float(hv_raw(front)) if len(front) else 0.0)
            state.front_size.append(len(front))
            state.evaluations.append(state.counts.evaluations)
            state.optimization_time_s += time.perf_counter() - start
            start = time.perf_counter()
            if checkpoint is not None and every and state.generation % every == 0:
                save_checkpoint(checkpoint, state)
            bar.update(1)
            bar.set_postfix(
                evals=str(state.counts.evaluations),
                front=len(front),
                hv=f"{state.hypervolume[-1]:.5g}",
            )
            if on_generation is not None:
                on_generation(state)
    if checkpoint is not None:
        save_checkpoint(checkpoint, state)  # the finished state: a rerun with --resume reports
    return state


# ----------------------------------------------------------------------------- decisions


def dominance_margin(front: np.ndarray, target: np.ndarray) -> tuple[float, int]:
    """The smallest m such that a front point f has f <= (1 + m) target in every objective
    (m < 0: a front point dominates the target strictly), and that point's index."""
    if len(front) == 0:
        return math.inf, -1
    m = np.max(front / target[None, :] - 1.0, axis=1)
    i = int(np.argmin(m))
    return float(m[i]), i


def population_front(state: State) -> np.ndarray:
    """Indices (into the archive's rows) of the last NSGA-II population's nondominated
    designs: a spread-out subset of the front, thinned by crowding (the archive is dense)."""
    opt = state.algorithm.opt
    if opt is None or len(opt) == 0:
        return np.empty(0, dtype=int)
    x = np.asarray(opt.get("X"), dtype=float)
    designs = state.archive.rows[:, : len(NAMES)]
    same = np.all(designs[:, None, :] == x[None, :, :], axis=2)
    return np.flatnonzero(np.any(same, axis=1))


def picks(rows: np.ndarray, subset: np.ndarray, config: Mapping[str, Any]) -> dict[str, Any]:
    """Knee points (pymoo HighTradeoffPoints, among `subset` of the rows) and the row closest
    to the pseudo-weights, in the scaled objective space normalized to [0, 1] over the front.

    HighTradeoffPoints marks the designs whose trade-off with their neighbours is an outlier
    (2 sigma); on the dense archive most of the boundary qualifies, so it looks at the last
    population's front (`subset`, spread by crowding) instead.
    """
    s = scale(rows[:, len(NAMES) : len(NAMES) + 3], config["objectives"]["log_scale"])
    weights = np.asarray(config["decision"]["pseudo_weights"], dtype=float)
    weights = weights / weights.sum()
    out: dict[str, Any] = {
        "space": "log(1 + f/s) per objective (objectives.log_scale), normalized to [0, 1] "
        "over the front",
        "log_scale": config["objectives"]["log_scale"],
        "knees_among": f"the last NSGA-II population's nondominated designs ({len(subset)})",
    }
    if len(rows) < 3:
        out.update(knees=[], pseudo_weights=None)
        return out
    lo, hi = s.min(axis=0), s.max(axis=0)
    sn = (s - lo) / np.where(hi > lo, hi - lo, 1.0)
    knee_rows: list[int] = []
    if len(subset) >= 3:
        knees = HighTradeoffPoints()(sn[subset])
        if knees is not None:
            knee_rows = sorted(int(subset[i]) for i in np.atleast_1d(knees))
    out["knees"] = [design_dict(rows[i]) for i in knee_rows]
    index, pw = PseudoWeights(weights).do(sn, return_pseudo_weights=True)
    index = int(index)
    out["pseudo_weights"] = {
        "requested": weights.tolist(),
        "achieved": pw[index].tolist(),
        "design": design_dict(rows[index]),
    }
    return out


def design_dict(r: np.ndarray) -> dict[str, Any]:
    d = dict(zip(COLUMNS, (float(v) for v in r), strict=True))
    return {"p": {n: d.pop(n) for n in NAMES}, **d}


# ----------------------------------------------------------------------------- the study


def csv_header(
    config: Mapping[str, Any], state: State, prov: Mapping[str, Any], n_rows: int
) -> list[str]:
    versions = ", ".join(f"{k} {v}" for k, v in prov["packages"].items() if v)
    m = config["model"]
    return [
        "Pareto front of (accuracy, energy, mass) over p = (k_b, k_t, delta_b, delta_t), "
        "pymoo NSGA-II through the ZeroDynamics FMU",
        f"{n_rows} designs: the nondominated set of all feasible evaluations, sorted by accuracy",
        f"seed = {config['nsga2']['seed']}, population = {config['nsga2']['pop_size']}, "
        f"generations = {state.generation}, evaluations = {state.counts.evaluations} "
        f"(infeasible {state.counts.infeasible})",
        f"packages: {versions}",
        f"ZeroDynamics FMU SHA-256 = {prov['fmu_sha256']['ZeroDynamics']}",
        f"config hash = {prov['config_hash']}, git commit = {prov['git_commit']}",
        f"date = {prov['date']}",
        "units: k_b, k_t [N m/rad]; delta_b, delta_t [m]; "
        f"accuracy = int eps'Q eps ds + eps(T)'S eps(T) (Q = {m['Q']:g} I, S = {m['S']:g} I); "
        "energy = int tau^2 ds [N^2 m^2 s]; mass, m3, m4 [kg]; "
        f"J1 = accuracy + {m['R']:g} energy; J2 = J1 + delta'L delta (L = {m['L']:g} I); "
        "Omega [1/s^2]",
    ]


def run(
    config_path: Path,
    resume: bool = False,
    *,
    on_generation: Callable[[State], None] | None = None,
) -> dict[str, Any]:
    """Run the study from a config; returns the summary (also written to summary.json)."""
    config = load(config_path)
    t_start = time.perf_counter()
    out = c.output_dir(config)
    out.mkdir(parents=True, exist_ok=True)
    ckpt = out / config["checkpoint"]["file"]
    state: State | None = None
    if resume:
        if ckpt.is_file():
            state = load_checkpoint(ckpt, config)
            print(f"resuming from {ckpt} at generation {state.generation}", file=sys.stderr)
        elif (out / "checkpoint.pkl").is_file():
            raise checkpoints.CheckpointError(
                f"there is no {ckpt}, only {out / 'checkpoint.pkl'}, a checkpoint of an older "
                "version: a pickle, which is not read (loading it could run any code): run "
                "without --resume to start over"
            )
        else:
            print(f"no checkpoint at {ckpt}: starting from the beginning", file=sys.stderr)
    resumed_at = state.generation if state is not None else 0
    if state is None:
        state = new_state(config)
    evals_before = state.counts.evaluations
    time_before = state.optimization_time_s

    backend = make_dask_backend(config)
    try:
        with c.make_evaluator(config, NAMES) as ev:
            state = optimize(
                config,
                ev,
                state,
                backend=backend,
                checkpoint=ckpt if config["checkpoint"]["every"] else None,
                on_generation=on_generation,
            )
            refs = {name: ev(config["reference_designs"][name]) for name in ("J1", "J2")}
            fmu = ev.fmu
    finally:
        if backend is not None:
            backend.close()
    if backend is not None:
        where = f"dask {backend.address} ({backend.workers} workers)"
    else:
        where = f"fork pool ({config['workers']} workers)" if config["workers"] != 1 else "serial"

    order = state.archive.order()
    rows = state.archive.rows[order]
    subset = np.flatnonzero(np.isin(order, population_front(state)))
    prov = provenance(config, {"ZeroDynamics": fmu})
    write_csv_atomic(
        out / "front.csv",
        dict(zip(COLUMNS, rows.T, strict=True)),
        csv_header(config, state, prov, len(rows)),
    )

    front = rows[:, len(NAMES) : len(NAMES) + 3]
    cons = config["constraint"]
    reference: dict[str, Any] = {}
    for name, e in refs.items():
        target = np.array(objectives(e))
        feasible = is_feasible(e, cons["omega_margin"])
        margin, i = dominance_margin(front, target) if feasible else (math.inf, -1)
        reference[name] = {
            "p": dict(zip(NAMES, e.design, strict=True)),
            "feasible": feasible,
            "reason": e.reason,
            "objectives": dict(zip(OBJECTIVES, target.tolist(), strict=True)),
            "J1": e.J1,
            "J2": e.J2,
            "closest_margin": margin,
            "closest_front_design": design_dict(rows[i]) if i >= 0 else None,
            "within_margin": bool(margin <= config["reference_designs"]["margin"]),
        }
    decision = picks(rows, subset, config)
    decision["reference_designs"] = reference
    write_json_atomic(out / "picks.json", decision)
    write_front_page(
        out / "front.csv",
        out / "picks.json",
        out / "front.html",
        objectives=OBJECTIVES,
        design_variables=NAMES,
    )

    files: list[Path] = []
    if len(rows) < 2:
        print("fewer than two feasible designs on the front: no figures", file=sys.stderr)
    else:
        files = _figures(out, state, front, reference, decision, config)

    session_evals = state.counts.evaluations - evals_before
    session_time = state.optimization_time_s - time_before
    summary: dict[str, Any] = {
        "study": "pareto",
        "design_variables": list(NAMES),
        "objectives": list(OBJECTIVES),
        "generations": state.generation,
        "evaluations": state.counts.evaluations,
        "infeasible": state.counts.infeasible,
        "infeasible_reasons": state.counts.reasons,
        "front_size": len(rows),
        "hypervolume": {
            "reference_point": config["hypervolume"]["reference"],
            "space": "scaled: log(1 + f/s) per objective (objectives.log_scale)",
            "final": state.hypervolume[-1] if state.hypervolume else 0.0,
            "raw_final": state.hypervolume_raw[-1] if state.hypervolume_raw else 0.0,
            "history": state.hypervolume,
            "raw_history": state.hypervolume_raw,
            "front_size_history": state.front_size,
            "evaluations_history": state.evaluations,
        },
        "reference_designs": reference,
        "dominance_margin_setting": config["reference_designs"]["margin"],
        "picks": {"knees": len(decision["knees"]), "file": "picks.json"},
        "wall_time_s": time.perf_counter() - t_start,
        "optimization_time_s": state.optimization_time_s,
        "session": {
            "resumed_at_generation": resumed_at,
            "sessions": state.sessions,
            "evaluations": session_evals,
            "optimization_time_s": session_time,
            "evaluations_per_s": session_evals / session_time if session_time > 0 else None,
        },
        "evaluated_on": where,
        "files": ["front.csv", "picks.json", *(p.name for p in files)],
        "provenance": prov,
    }
    write_json_atomic(out / "summary.json", summary)
    j2 = reference["J2"]
    print(
        f"{state.counts.evaluations} evaluations ({state.counts.infeasible} infeasible) in "
        f"{state.generation} generations, front of {len(rows)} designs, hypervolume "
        f"{summary['hypervolume']['final']:.6g}; J2 design: closest margin "
        f"{j2['closest_margin']:+.3e}; wrote {out}",
        file=sys.stderr,
    )
    return summary


def _figures(
    out: Path,
    state: State,
    front: np.ndarray,
    reference: Mapping[str, Any],
    decision: Mapping[str, Any],
    config: Mapping[str, Any],
) -> list[Path]:
    """The 3-D front, its projections and the hypervolume history."""
    refs = {
        n: np.array(list(r["objectives"].values())) for n, r in reference.items() if r["feasible"]
    }
    picks = _pick_points(decision)
    files = plots_pareto.front_3d_figure(out / "front_3d", front, refs, picks, ENERGY_FLOOR)
    files += plots_pareto.projections_figure(
        out / "front_projections", front, refs, picks, ENERGY_FLOOR
    )
    files += plots_pareto.hypervolume_figure(
        out / "hypervolume",
        np.arange(1, state.generation + 1),
        np.array(state.hypervolume),
        np.array(state.evaluations),
        np.array(state.front_size),
        config["hypervolume"]["reference"],
    )
    return files


def _pick_points(decision: Mapping[str, Any]) -> dict[str, np.ndarray]:
    pts: dict[str, np.ndarray] = {}
    if decision["knees"]:
        pts["knee points"] = np.array([[k[o] for o in OBJECTIVES] for k in decision["knees"]])
    if decision["pseudo_weights"]:
        d = decision["pseudo_weights"]["design"]
        w = ", ".join(f"{v:.2g}" for v in decision["pseudo_weights"]["requested"])
        pts[f"pseudo-weights ({w})"] = np.array([[d[o] for o in OBJECTIVES]])
    return pts
