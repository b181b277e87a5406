"""Pieces the weighted-sum studies share: config tables, the problem of a config, summaries.

The searches themselves (GA, PSO, the polish) are pipeline/search/single_objective.py's; what
is evaluated, over which box, under which constraints, is the config's [problem]
(pipeline/search/problem.py).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..config import boolean, integer, number, string
from ..fmi.evaluate import Evaluation, Evaluator
from ..fmi.fmu import process_instance
from ..search.problem import SCHEMA as PROBLEM_TABLE
from ..search.problem import ProblemSpec

# ----------------------------------------------------------------------------- config tables

PROBLEM_SCHEMA = {
    **PROBLEM_TABLE,
    "penalty": number(1e4, min=0.0, doc="cost a search sees for an infeasible design"),
}


def ga_schema(pop: int, gens: int, seed: int) -> dict[str, Any]:
    return {
        "pop_size": integer(pop, min=2),
        "n_gen": integer(gens, min=1),
        "seed": integer(seed, min=0),
    }


def pso_schema(pop: int, gens: int, seed: int) -> dict[str, Any]:
    return {
        "pop_size": integer(pop, min=2),
        "n_gen": integer(gens, min=1),
        "seed": integer(seed, min=0),
        "barrier_c": number(0.1, min=0.0, doc="B(p) = -c log(v / (1 + v)) of barrier_output"),
        "barrier_output": string("Omega", doc="the output v the PSO's barrier keeps > 0"),
    }


POLISH_SCHEMA = {
    "method": string("L-BFGS-B", choices=("L-BFGS-B", "Nelder-Mead", "none")),
    "gradient": string("3-point", choices=("3-point", "2-point"), doc="L-BFGS-B gradient"),
    "fd_step": number(0.0, min=0.0, max=1e-2, doc="relative FD step (0: SciPy's default)"),
    "maxiter": integer(200, min=1),
}

COMMON_SCHEMA = {
    "output": string(doc="results folder (relative to results/ or absolute)"),
    "workers": integer(2, min=0, doc="worker processes (0: one per CPU, 1: serial)"),
    "progress": boolean(True, doc="progress bars with an estimate of the time left"),
}


def problem_of(config: Mapping[str, Any]) -> ProblemSpec:
    """The config's [problem], checked against its FMU (ConfigError names the key)."""
    return ProblemSpec.from_config(config["problem"])


def evaluation_summary(e: Evaluation, names: Sequence[str]) -> dict[str, Any]:
    """An evaluation as JSON: the design by name, every output, feasibility and reason."""
    out: dict[str, Any] = {"p": dict(zip(names, e.design, strict=True))}
    out.update({k: v for k, v in e.as_dict().items() if k != "design"})
    return out


def timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    start = time.perf_counter()
    value = fn()
    return value, time.perf_counter() - start


def grid_local_minima(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Indices (i, j) of grid points no 8-neighbour of which is lower (valid points only)."""
    v = np.where(valid, values, np.inf)
    padded = np.pad(v, 1, constant_values=np.inf)
    n, m = v.shape
    is_min = valid.copy()
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == dj == 0:
                continue
            neighbour = padded[1 + di : 1 + di + n, 1 + dj : 1 + dj + m]
            is_min &= v <= neighbour
    return np.argwhere(is_min)


POLISH_NOTES = [
    "GA and PSO results are polished by a bounded L-BFGS-B solve (central-difference gradient) "
    "of the true cost from each one's best point; x/f are the raw search results, "
    "polished_x/polished_f after the polish.",
    "PSO minimises cost + B with B = -c log(v/(1+v)) of its barrier output (Omega); its "
    "polish does not use the barrier.",
]


def summary_header(
    study: str,
    problem: ProblemSpec,
    ev: Evaluator,
    config: Mapping[str, Any],
    phases: Mapping[str, float],
    wall: float,
) -> dict[str, Any]:
    """The part of a weighted-sum study's summary.json that every such study shares."""
    counts = ev.counts
    return {
        "study": study,
        "problem": problem.describe(),
        "design_variables": list(problem.names),
        "wall_time_excluding_figures_s": wall,
        "phase_times_s": dict(phases),
        "workers": ev.backend().workers,
        "evaluations": counts.evaluations,
        "infeasible": counts.infeasible,
        "infeasible_reasons": counts.reasons,
        "seeds": {"ga": config["ga"]["seed"], "pso": config["pso"]["seed"]},
        "notes": POLISH_NOTES,
    }


# ----------------------------------------------------------------------------- the orbit

#: what the orbit figures show: the ZeroDynamics FMU's orbit, its torque and the reference
ORBIT_OUTPUTS = ("x", "xdot", "tau", "r_x", "r_xdot")


def orbit_trajectory(
    ev: Evaluator, design: Sequence[float] | Mapping[str, float], n_steps: int = 458
) -> dict[str, np.ndarray]:
    """x, xdot, tau, r_x, r_xdot (and time) of the ZeroDynamics FMU at n_steps + 1 points of
    [0, T_r], and the errors eps1 = x - r_x, eps2 = xdot - r_xdot of the paper's cost."""
    spec = ev.spec
    point = (
        tuple(float(design[n]) for n in spec.names)
        if isinstance(design, Mapping)
        else (tuple(float(v) for v in design))
    )
    inst = process_instance(spec.fmu_path)
    tr = inst.trajectory(
        spec.parameters(point), spec.stop_time, spec.stop_time / n_steps,
        list(ORBIT_OUTPUTS), spec.tolerance,
    )  # fmt: skip
    tr["eps1"] = tr["x"] - tr["r_x"]
    tr["eps2"] = tr["xdot"] - tr["r_xdot"]
    return tr
