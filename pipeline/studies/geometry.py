"""Study 2 (paper Sec. 3.2): stiffness and link depths p = (k_b, k_t, delta_b, delta_t).

GA (the problem's constraints, Omega > 0) and PSO (cost + barrier) on each objective of the
config's [problem] (the paper: J1 and J2 = J1 + delta' L delta), each polished by a bounded
local solve of the cost. Reports the optima, the link masses m3, m4 and their change against
the reference depths ([masses] reference, delta = 0.02 m), the Fig. 5 orbits (each optimum
against the reference) and summary.json.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..config import ConfigError, integer, load_config, number_table, string_list
from ..fmi.evaluate import Evaluation, Evaluator
from ..report import plots
from ..runner import StudyRun
from ..search import single_objective as so
from ..search.problem import ProblemSpec
from . import _common as c

SCHEMA: dict[str, Any] = {
    **c.COMMON_SCHEMA,
    "problem": c.PROBLEM_SCHEMA,
    "masses": {
        "reference": number_table(
            {"delta_b": 0.02, "delta_t": 0.02},
            doc="design variables at these values give the masses the optima are compared with",
        ),
        "outputs": string_list(["m3", "m4"], doc="the mass outputs to compare"),
    },
    "ga": c.ga_schema(100, 100, 11),
    "pso": c.pso_schema(100, 100, 12),
    "polish": c.POLISH_SCHEMA,
    "orbit": {"n_steps": integer(458, min=10)},
}


def check(config: dict[str, Any]) -> None:
    unknown = set(config["masses"]["reference"]) - set(config["problem"]["variables"])
    if unknown:
        raise ConfigError(
            f"masses.reference: {sorted(unknown)} are not design variables "
            f"({list(config['problem']['variables'])})"
        )


def load(path: str | Path) -> dict[str, Any]:
    return load_config(path, SCHEMA, check)


def design_report(
    ev: Evaluator, e: Evaluation, names: tuple[str, ...], masses: Mapping[str, Any]
) -> dict[str, Any]:
    """An optimum with its masses and their change against the reference design."""
    reference = dict(zip(names, e.design, strict=True)) | masses["reference"]
    ref = ev(reference)
    out = c.evaluation_summary(e, names)
    change: dict[str, float] = {}
    for m in masses["outputs"]:
        change[f"{m}_nominal"] = ref.values[m]
        change[f"{m}_change_percent"] = 100.0 * (e.values[m] - ref.values[m]) / ref.values[m]
    out["mass_change"] = change
    return out


def optimize_cost(
    ev: Evaluator, problem: ProblemSpec, config: Mapping[str, Any], cost: str
) -> tuple[dict[str, Any], Evaluation]:
    """GA (true cost) and PSO (cost + barrier) on one objective, each polished; the summary's
    entry of the objective and the better optimum's evaluation."""
    penalty, pso_cfg = config["problem"]["penalty"], config["pso"]
    true_cost = so.Objective(problem, cost, penalty)
    barrier_cost = so.Objective(
        problem, cost, penalty, pso_cfg["barrier_c"], pso_cfg["barrier_output"]
    )
    progress = config["progress"]
    ga = so.run_search("GA", ev, true_cost, config["ga"], progress, f"GA {cost}")
    so.polish(ga, ev, true_cost, config["polish"])
    pso = so.run_search("PSO", ev, barrier_cost, pso_cfg, progress, f"PSO {cost}")
    so.polish(pso, ev, true_cost, config["polish"])
    best = min((ga, pso), key=lambda r: r.polished_f)
    optimum = ev(best.polished_x)
    report = design_report(ev, optimum, problem.names, config["masses"])
    entry = {
        "optimum": report | {"found_by": best.algorithm},
        "ga": ga.as_dict(),
        "pso": pso.as_dict(),
        "distance_ga_pso": float(np.linalg.norm(np.subtract(ga.x, pso.x))),
        "distance_ga_pso_polished": float(
            np.linalg.norm(np.subtract(ga.polished_x, pso.polished_x))
        ),
    }
    return entry, optimum


def print_results(
    summary: Mapping[str, Any], config: Mapping[str, Any], costs: Sequence[str], out: Path
) -> None:
    """One line per objective's optimum (design, cost, masses, GA-PSO distance), one total."""
    for cost in costs:
        o = summary[cost]["optimum"]
        p = ", ".join(f"{v:.6g}" for v in o["p"].values())
        masses = ", ".join(
            f"{m} = {o[m]:.4f} ({o['mass_change'][m + '_change_percent']:+.1f} %)"
            for m in config["masses"]["outputs"]
        )
        print(
            f"geometry {cost}: p = ({p}), {cost} = {o[cost]:.7g}, {masses}; GA-PSO "
            f"distance {summary[cost]['distance_ga_pso']:.2e} "
            f"(polished {summary[cost]['distance_ga_pso_polished']:.2e})"
        )
    print(
        f"geometry: {summary['evaluations']} evaluations ({summary['infeasible']} infeasible), "
        f"{summary['wall_time_s']:.1f} s -> {out}"
    )


def run(config_path: Path, resume: bool = False) -> dict[str, Any]:
    """Run study 2 from a config; returns the summary (also written to summary.json).

    `resume` is accepted for the CLI's sake: the study is short and keeps no checkpoint.
    """
    config = load(config_path)
    study = StudyRun("geometry", config, resume)
    problem = c.problem_of(config)
    problems: dict[str, Any] = {}
    orbits: dict[str, dict[str, np.ndarray]] = {}

    with problem.evaluator(config["workers"]) as ev:
        study.uses(problem.fmu.name, ev.fmu)
        for cost in problem.objectives:
            with study.phase(cost):
                problems[cost], optimum = optimize_cost(ev, problem, config, cost)
                n_steps = config["orbit"]["n_steps"]
                orbits[cost] = c.orbit_trajectory(ev, list(optimum.design), n_steps)
                study.write_npz(f"orbit_{cost}.npz", orbits[cost])
        summary: dict[str, Any] = {
            **c.summary_header("geometry", problem, ev, config, study.phase_times, study.elapsed()),
            **problems,
        }

    with study.phase("figures"):
        figures = plots.orbit_figure(
            study.path("fig5_geometry_orbits"),
            [(f"{cost} design", orbits[cost]) for cost in reversed(problem.objectives)],
            title=_title(summary, problem.objectives),
        )
    summary["figures"] = study.add_files(figures)
    study.finish(summary)
    print_results(summary, config, problem.objectives, study.out)
    return summary


def _title(s: dict[str, Any], costs: Sequence[str]) -> str:
    def fmt(cost: str) -> str:
        o = s[cost]["optimum"]
        p = ", ".join(f"{v:.4g}" for v in o["p"].values())
        return f"{cost} design ({p}): {cost} = {o[cost]:.4g}"

    return ";   ".join([*(fmt(c) for c in reversed(costs)), "reference in red"])
