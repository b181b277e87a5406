"""The closed-loop co-design's config: its schema, the checks against the FMUs before
anything runs, and what the config becomes: the evaluation spec, the search space.

Nothing here knows the mechanism: the structure is the design variables that are parameters
of the plant FMU (the rest, the controller's weights, are the controller's alone), and the
scenarios perturb the plant parameters `[scenarios] perturbed` names (by default the
five-bar's masses, inertias and stiffnesses; another plant names its own).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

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
from ..cosim.robust import RobustSpec
from ..cosim.scenarios import PERTURBED, draw
from ..files import config_hash
from ..fmi.fmu import FMU, extracted
from ..fmi.rule import Constraint, Rule
from ..paths import configured_fmu
from ..search.problem import ProblemSpec, Variable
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
        "perturbed": string_list(
            list(PERTURBED), doc="plant parameters the scenarios scale (default: the five-bar's)"
        ),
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
        "title_structure": string_list(
            [], doc="structure variables the robustness-cost title names (default: every one)"
        ),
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


def fmus(config: Mapping[str, Any]) -> dict[str, Path]:
    return {
        "plant": configured_fmu(config["plant_fmu"], "Mechanism"),
        "controller": configured_fmu(config["controller_fmu"], "OrbitalStabilizer"),
        "zero_dynamics": configured_fmu(config["zero_dynamics_fmu"], "ZeroDynamics"),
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
        if name not in plant.parameters and name not in ctrl.parameters:
            raise ConfigError(
                f"variables.{name}: neither {plant.name} nor {ctrl.name} has a parameter "
                f"{name!r}; the plant's are: {', '.join(plant.parameters)}; the "
                f"controller's: {', '.join(ctrl.parameters)}"
            )
        # a structure variable: the controller designs from the nominal model and the
        # ZeroDynamics FMU gives its open loop and its mass, so both must know it
        for other in (ctrl, zd) if name in plant.parameters else ():
            if name not in other.parameters:
                raise ConfigError(
                    f"variables.{name} is a parameter of the plant {plant.name}, so a part of "
                    f"the structure, but {other.name} has no parameter {name!r}"
                )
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
    _check_perturbed(config, plant, paths["plant"])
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
    named = config["figures"]["title_structure"]
    for name in named:
        if name not in structure_names(config, plant):
            raise ConfigError(
                f"figures.title_structure names {name!r}, which is not a structure variable "
                f"(the design variables that are plant parameters: "
                f"{', '.join(structure_names(config, plant)) or 'none'})"
            )
    name = config["checkpoint"]["file"]
    if Path(name).name != name or not name.endswith(".npz"):
        raise ConfigError(f"checkpoint.file = {name!r}: a file name ending in .npz")


def _check_perturbed(config: Mapping[str, Any], plant: FMU, path: Path) -> None:
    """Every perturbed name a parameter of the plant, none twice."""
    perturbed = config["scenarios"]["perturbed"]
    for name in perturbed:
        if name not in plant.parameters:
            raise ConfigError(
                f"scenarios.perturbed names {name!r}, but the plant {plant.name} ({path}) has "
                f"no parameter {name!r} (without [scenarios] perturbed the list is the "
                f"five-bar's); the plant's parameters are: {', '.join(plant.parameters)}"
            )
    twice = [n for i, n in enumerate(perturbed) if n in perturbed[:i]]
    if twice:
        raise ConfigError(f"scenarios.perturbed names {twice[0]!r} twice")


def structure_names(config: Mapping[str, Any], plant: FMU) -> tuple[str, ...]:
    """The structure: the design variables that are parameters of the plant FMU, in the
    config's order (the others are the controller's alone, e.g. its weights)."""
    return tuple(n for n in config["variables"] if n in plant.parameters)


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
        structure=structure_names(config, extracted(paths["plant"])),
        controller_fixed=controller_fixed,
        zd_fixed=tuple((k, float(v)) for k, v in config["cost"].items()),
        scenarios=draw(s["count"], seed, s["spread"], tuple(s["perturbed"])),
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
