"""`make codesign`: structure and controller chosen together, in closed loop, under model
uncertainty and an actuator limit.

The Pareto study chooses the structure open loop (the ZeroDynamics FMU's accuracy, energy
and mass); this one co-simulates the plant and controller FMUs for every design. A design
is the structure (k_b, k_t, delta_b, delta_t) and the controller's weights (Qc_I, Qc_e,
Qc_edot; log10-searched), and it is run against the nominal plant and `scenarios.count`
perturbed plants (masses, inertias, stiffnesses uniform in +-spread, the same draws for
every design), each from a start off the orbit, under the actuator limit `u_max`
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
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ..config import (
    ConfigError,
    boolean,
    bound_table,
    integer,
    load_config,
    number,
    number_table,
    string,
    string_list,
    vector,
)
from ..cosim.closed_loop import DESIGN_KEYS
from ..cosim.robust import OUTPUTS, RobustSpec, evaluate_batch, evaluate_design
from ..cosim.scenarios import PERTURBED, draw
from ..files import config_hash
from ..fmi.backends import Backend, DaskBackend, make_backend
from ..fmi.evaluate import Counts, Evaluation, batch_size, chunks
from ..fmi.fmu import FMU, extracted
from ..paths import RESULTS, ROOT, fmu_path
from ..runner import StudyRun
from ..search import checkpoint as checkpoints
from ..search.archive import Archive
from ..search.nsga2 import FrontTracker, State, optimize
from ..search.problem import ProblemSpec, Variable
from ..search.rule import Constraint, Rule
from . import _codesign_report as report
from . import _common as c

# tables that do not change the search's numbers (a checkpoint stays valid across them)
NOT_IN_SEARCH_HASH = (
    "output", "workers", "progress", "dask", "checkpoint", "figures", "fresh", "picks",
)  # fmt: skip
OBJECTIVES = ("accuracy_cl", "energy_cl", "mass")
#: the plant FMU must have these (the actuator limit and what it reports)
PLANT_NEEDS = ("u_max", "u_applied", "u_energy", "t_saturated")

SCHEMA: dict[str, Any] = {
    **c.COMMON_SCHEMA,
    "plant_fmu": string("", doc="plant FMU; empty: the FMI 2 Mechanism build"),
    "controller_fmu": string("", doc="controller FMU; empty: the FMI 2 OrbitalStabilizer"),
    "zero_dynamics_fmu": string("", doc="open-loop FMU; empty: the FMI 2 ZeroDynamics"),
    "open_loop_front": string("pareto/front.csv", doc="relative to the results folder"),
    "open_loop_config": string("configs/pareto.toml", doc="makes the front if it is missing"),
    "variables": bound_table(doc="design variables: FMU parameter = [low, high]"),
    "log10": string_list([], doc="variables searched as log10 of the value (bounds stay values)"),
    "controller": {
        "r_y": number(0.175, doc="height of the virtual constraint [m]"),
        "x_start": number(-0.0235, doc="orbit start x [m]"),
        "Qc_I": number(100.0, min=0.0, doc="nominal weight (seeds; fixed unless a variable)"),
        "Qc_e": number(500.0, min=0.0),
        "Qc_edot": number(100.0, min=0.0),
        "Rc": number(1.0, min=0.0),
    },
    "cost": number_table({}, doc="ZeroDynamics parameters of the accuracy functional"),
    "scenarios": {
        "count": integer(8, min=1, max=200, doc="perturbed plants per design"),
        "seed": integer(2026, min=0),
        "spread": number(0.05, min=0.0, max=0.5, doc="uniform relative perturbation (+-)"),
        "start_offset": vector(2, [0.002, 0.001], doc="(dx, dy) from (x_start, r_y) [m]"),
        "step": number(1e-3, min=1e-5, max=0.02, doc="communication step [s]"),
        "periods": integer(
            3, min=2, max=50, doc="horizon in orbit periods T_q (>= 2: it must cover T_r)"
        ),
        "tolerance": number(1e-10, min=1e-14, max=1e-4, doc="plant relative tolerance"),
        "u_max": number(0.0, min=0.0, doc="actuator limit [N m] (0: none)"),
        "delay_compensation": boolean(True, doc="the controller predicts half a step"),
        "converged_distance": number(0.05, min=0.0, doc="max d over the last period below"),
    },
    "log_scale": vector(3, [1e-3, 1e-4, 0.0], doc="NSGA-II ranks log(1 + f/s) per objective"),
    "audit": {"count": integer(40, min=0, doc="open-loop front designs checked closed loop")},
    "seeds": {"count": integer(25, min=0, doc="of those, in the first population")},
    "nsga2": {
        "pop_size": integer(50, min=4),
        "n_offsprings": integer(0, min=0),
        "seed": integer(1, min=0),
        "crossover_eta": number(5.0, min=0.0),
        "crossover_prob": number(0.9, min=0.0, max=1.0),
        "mutation_eta": number(10.0, min=0.0),
        "snap_prob": number(0.1, min=0.0, max=1.0),
        "snap_width": number(0.02, min=0.0, max=0.5),
    },
    "termination": {
        "n_gen": integer(48, min=1),
        "n_eval": integer(0, min=0),
        "ftol": number(0.0, min=0.0),
        "period": integer(50, min=1),
    },
    "picks": {
        "max_accuracy": number(
            0.05, min=0.0, doc="the compromise among designs that track to this accuracy_cl"
        ),
    },
    "fresh": {
        "seed": integer(2027, min=0, doc="fresh scenarios for the front check"),
        "max_designs": integer(40, min=0, doc="front designs checked (a spread subset)"),
    },
    "hypervolume": {"reference": vector(3, [10.0, 1000.0, 0.52], doc="raw objectives")},
    "figures": {
        "spreads": vector(None, [0.0, 0.025, 0.05, 0.1, 0.15], doc="robustness cost sweep"),
        "u_max": vector(None, [0.05], doc="actuator limits of the sweep [N m] (> 0)"),
    },
    "checkpoint": {
        "every": integer(5, min=0, doc="generations between checkpoints (0: never)"),
        "file": string("checkpoint.npz"),
    },
    "dask": {
        "scheduler": string("", doc='"local": LocalCluster; an address; "": DASK_SCHEDULER'),
        "local_workers": integer(2, min=1),
    },
}

STATE_VERSION = 1


@dataclass
class CodesignState(State):
    """NSGA-II's state (pipeline/search/nsga2.py) and what this study adds to it."""

    closed_loop_runs: int = 0
    audit: dict[str, Any] = field(default_factory=dict)
    codesign_version: int = STATE_VERSION


# ----------------------------------------------------------------------------- config


def fmu_file(config: Mapping[str, Any], key: str, default: str) -> Path:
    if not config[key]:
        return fmu_path(default)
    path = Path(config[key])
    return path if path.is_absolute() else ROOT / path


def fmus(config: Mapping[str, Any]) -> dict[str, Path]:
    return {
        "plant": fmu_file(config, "plant_fmu", "Mechanism"),
        "controller": fmu_file(config, "controller_fmu", "OrbitalStabilizer"),
        "zero_dynamics": fmu_file(config, "zero_dynamics_fmu", "ZeroDynamics"),
    }


def _load(path: Path, key: str) -> FMU:
    if not path.is_file():
        raise ConfigError(f"{key}: no FMU at {path} (build it with `make fmus`)")
    try:
        return extracted(path)
    except Exception as err:  # not an FMU, no co-simulation
        raise ConfigError(f"{key}: {path} is not a usable FMU: {err}") from None


def check(config: dict[str, Any]) -> None:
    """Every name against the FMUs, every bound and count, before anything runs."""
    paths = fmus(config)
    loaded = {role: _load(p, f"{role} FMU") for role, p in paths.items()}
    plant, ctrl, zd = loaded["plant"], loaded["controller"], loaded["zero_dynamics"]
    missing = [n for n in PLANT_NEEDS if n not in plant.variables]
    if missing:
        raise ConfigError(
            f"plant_fmu = {config['plant_fmu']!r} ({paths['plant']}): the plant has no "
            f"{missing[0]!r}; the co-design needs the actuator limit u_max and its reports "
            f"u_applied, u_energy, t_saturated (rebuild the FMUs with `make fmus`)"
        )
    variables = config["variables"]
    if not variables:
        raise ConfigError("variables: name at least one design variable")
    for name, (lo, hi) in variables.items():
        owners = [f for f in (plant, ctrl) if name in f.parameters]
        if not owners:
            raise ConfigError(
                f"variables.{name}: neither {plant.name} nor {ctrl.name} has a parameter "
                f"{name!r}; the controller's are: {', '.join(ctrl.parameters)}"
            )
        if name in DESIGN_KEYS and name not in zd.parameters:
            raise ConfigError(f"variables.{name}: {zd.name} has no parameter {name!r}")
        if not lo < hi and not (lo == hi and name not in config["log10"]):
            raise ConfigError(f"variables.{name} = [{lo:g}, {hi:g}]: low must be < high")
    for name in config["log10"]:
        if name not in variables:
            raise ConfigError(f"log10 names {name!r}, which is not in [variables]")
        lo, hi = variables[name]
        if not lo > 0.0:
            raise ConfigError(f"variables.{name} = [{lo:g}, {hi:g}] is log10-searched: low > 0")
    for name in config["cost"]:
        if name not in zd.parameters:
            raise ConfigError(f"cost.{name}: {zd.name} has no parameter {name!r}")
    missing = [p for p in PERTURBED if p not in plant.parameters]
    if missing:
        raise ConfigError(f"the plant has no parameter {missing[0]!r} the scenarios perturb")
    if config["seeds"]["count"] > config["audit"]["count"]:
        raise ConfigError(
            f"seeds.count = {config['seeds']['count']} must be <= audit.count = "
            f"{config['audit']['count']} (the seeds are the first designs of the audit)"
        )
    if config["seeds"]["count"] > config["nsga2"]["pop_size"]:
        raise ConfigError("seeds.count must be <= nsga2.pop_size")
    if any(not 0 < u < math.inf for u in config["figures"]["u_max"]):
        raise ConfigError(f"figures.u_max = {config['figures']['u_max']}: limits > 0 [N m]")
    if any(not 0.0 <= x <= 0.5 for x in config["figures"]["spreads"]):
        raise ConfigError(f"figures.spreads = {config['figures']['spreads']}: in [0, 0.5]")
    name = config["checkpoint"]["file"]
    if Path(name).name != name or not name.endswith(".npz"):
        raise ConfigError(f"checkpoint.file = {name!r}: a file name ending in .npz")


def load(path: str | Path) -> dict[str, Any]:
    return load_config(path, SCHEMA, check)


def search_hash(config: Mapping[str, Any]) -> str:
    """Hash of the tables that decide the numbers (a checkpoint must match it)."""
    return config_hash({k: v for k, v in config.items() if k not in NOT_IN_SEARCH_HASH})


def spec_of(
    config: Mapping[str, Any], scenarios_seed: int | None = None, **overrides: Any
) -> RobustSpec:
    """The evaluation spec of the config (fresh scenarios from another seed if given)."""
    s = config["scenarios"]
    paths = fmus(config)
    names = tuple(config["variables"])
    ctrl = dict(config["controller"])
    controller_fixed = tuple((k, float(v)) for k, v in ctrl.items() if k not in names)
    seed = s["seed"] if scenarios_seed is None else scenarios_seed
    spec = RobustSpec(
        plant_fmu=str(paths["plant"]),
        controller_fmu=str(paths["controller"]),
        zd_fmu=str(paths["zero_dynamics"]),
        names=names,
        log10=tuple(n in config["log10"] for n in names),
        structure=tuple(n for n in names if n in DESIGN_KEYS),
        controller_fixed=controller_fixed,
        zd_fixed=tuple((k, float(v)) for k, v in config["cost"].items()),
        scenarios=draw(s["count"], seed, s["spread"], PERTURBED),
        start_offset=(float(s["start_offset"][0]), float(s["start_offset"][1])),
        step=s["step"],
        periods=s["periods"],
        tolerance=s["tolerance"],
        zd_tolerance=None,
        u_max=s["u_max"],
        predict_half_step=s["delay_compensation"],
        converged_distance=s["converged_distance"],
        rule=Rule(OBJECTIVES, (constraint_of(config),)),
    )
    return replace(spec, **overrides) if overrides else spec


def constraint_of(config: Mapping[str, Any]) -> Constraint:
    return Constraint("worst_distance", "<=", config["scenarios"]["converged_distance"])


def problem_of(config: Mapping[str, Any]) -> ProblemSpec:
    """The search space as the searches see it (log10 coordinates for the log10 variables)."""
    plant = extracted(fmus(config)["plant"])
    variables = [
        Variable(n, math.log10(lo), math.log10(hi)) if n in config["log10"] else Variable(n, lo, hi)
        for n, (lo, hi) in config["variables"].items()
    ]
    return ProblemSpec(
        plant, variables, {}, OBJECTIVES, config["log_scale"], (constraint_of(config),), 0.0, None
    )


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


def open_loop_front(config: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The open-loop front (made with the open-loop config if the file is missing)."""
    path = Path(config["open_loop_front"])
    path = path if path.is_absolute() else RESULTS / path
    if not path.is_file():
        from . import pareto

        print(f"{path} is missing: running the Pareto study ({config['open_loop_config']})")
        cfg = Path(config["open_loop_config"])
        pareto.run(cfg if cfg.is_absolute() else ROOT / cfg)
    return report.read_front(path)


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
    config: Mapping[str, Any], front: Mapping[str, np.ndarray], rows: np.ndarray
) -> np.ndarray:
    """Search points of open-loop front rows with the nominal weights."""
    ctrl = config["controller"]
    pts = []
    for i in rows:
        p = []
        for n, (lo, hi) in config["variables"].items():
            v = float(front[n][i]) if n in DESIGN_KEYS else float(ctrl[n])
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
    points = nominal_points(config, front, sample)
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


def run(config_path: Path, resume: bool = False) -> dict[str, Any]:
    config = load(config_path)
    study = StudyRun("codesign", config, resume)
    for role, path in fmus(config).items():
        study.uses(role, extracted(path))
    problem = problem_of(config)
    spec = spec_of(config)
    ev = RobustEvaluator(spec)
    backend = make_backend_of(config)
    if isinstance(backend, DaskBackend):
        where = f"dask {backend.address} ({backend.workers} workers)"
    else:
        where = f"fork pool ({backend.workers} workers)" if backend.workers > 1 else "serial"
    try:
        with study.phase("open-loop front"):
            front = open_loop_front(config)
        sample = spread_sample(front, config["audit"]["count"])
        seeds = nominal_points(config, front, sample[: config["seeds"]["count"]])
        ident = identity(config)
        tracker = RunCounter(
            problem, columns(problem), config["hypervolume"]["reference"], 1e4, 1.0
        )
        if resume and study.checkpoint_path.is_file():
            state = checkpoints.load(
                study.checkpoint_path, new_state(config, problem, seeds), ident, hints=HINTS
            )
            state.sessions += 1
            print(f"resuming from {study.checkpoint_path} at generation {state.generation}")
        else:
            state = new_state(config, problem, seeds)
        assert isinstance(state, CodesignState)
        if not state.audit:
            with study.phase("audit"):
                results, state.audit = audit_phase(study, config, ev, backend, front, sample)
                tracker.record(state, results, "audit")
            checkpoints.save(study.checkpoint_path, state, ident)

        def save(s: State) -> None:
            checkpoints.save(study.checkpoint_path, s, ident)

        with study.phase("search"):
            optimize(
                state, ev, tracker, progress=config["progress"],  # type: ignore[arg-type]
                total_generations=config["termination"]["n_gen"], backend=backend,
                checkpoint=save, every=config["checkpoint"]["every"],
            )  # fmt: skip
        save(state)
        rows = state.archive.rows
        with study.phase("fresh"):
            fresh = fresh_phase(config, backend, rows, problem)
        with study.phase("report"):
            summary = report.write(study, config, state, problem, spec, rows, front, fresh)
    finally:
        backend.close()
    summary["scenarios"] = report.scenarios_summary(config, spec)
    summary["closed_loop_runs"] = state.closed_loop_runs
    summary["counts"] = _counts(state.counts)
    summary["audit"] = state.audit
    summary["wall_s"] = study.elapsed()  # this session's
    summary["search_time_s"] = state.optimization_time_s  # NSGA-II over every session
    summary["sessions"] = state.sessions
    summary["evaluated_on"] = where
    study.finish(summary)
    print(
        f"front {len(rows)} designs from {state.counts.evaluations} designs, "
        f"{state.closed_loop_runs} closed-loop runs in {study.elapsed():.0f} s; "
        f"wrote {study.out}/summary.json"
    )
    return summary


def _counts(counts: Counts) -> dict[str, Any]:
    return {"designs": counts.evaluations, "infeasible": counts.infeasible, "kinds": counts.reasons}
