"""What the Pareto study reports besides its arrays: the provenance lines of front.csv, the
paper's weighted-sum designs against the front, and the figures (3-D front, pairwise
projections, hypervolume history by phase)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..fmi.evaluate import Evaluation
from ..report import plots_pareto
from ..search import decision
from ..search.nsga2 import State
from ..search.problem import ProblemSpec


def _accuracy_line(v: Mapping[str, Any]) -> str:
    return (
        f"accuracy: every design re-evaluated at tolerance {v['tolerance']:.3g} (search: "
        f"{v['search_tolerance']:.3g}); reverified_error = {v['error_definition']}: median "
        f"{v['error_median']:.2g}, worst {v['error_worst']:.2g}; {v['dropped']} designs above "
        f"{v['max_error_allowed']:g} or failing there were dropped"
    )


def _criticality_line(c: Mapping[str, Any]) -> str:
    if not c["enabled"]:
        return "criticality: not computed (criticality.enabled = false)"
    return (
        f"criticality: {c['definition']} ({c['scheme']} differences, step {c['step']:g}): "
        f"median {c['median']:.2g}, worst {c['worst']:.2g}"
    )


def csv_header(
    problem: ProblemSpec,
    cols: Sequence[str],
    config: Mapping[str, Any],
    state: State,
    prov: Mapping[str, Any],
    n_rows: int,
    checks: Mapping[str, Any],
) -> list[str]:
    versions = ", ".join(f"{k} {v}" for k, v in prov["packages"].items() if v)
    units = {n: v.unit or "-" for n, v in problem.fmu.variables.items()}
    fixed = ", ".join(f"{k} = {v:g}" for k, v in problem.fixed.items())
    return [
        f"Pareto front of ({', '.join(problem.objectives)}) over "
        f"({', '.join(problem.names)}), pymoo NSGA-II, local refinement and densification "
        f"through the {problem.fmu.name} FMU",
        f"{n_rows} designs: the nondominated set of all feasible evaluations, sorted by "
        f"{problem.objectives[0]}",
        f"constraints: {', '.join(str(x) for x in problem.constraints) or 'none'}; "
        f"fixed: {fixed or 'none'}; horizon {problem.horizon:g} s",
        f"seed = {config['nsga2']['seed']}, population = {config['nsga2']['pop_size']}, "
        f"generations = {state.generation}, evaluations = {state.counts.evaluations} "
        f"(infeasible {state.counts.infeasible})",
        _accuracy_line(checks["verification"]),
        _criticality_line(checks["criticality"]),
        f"packages: {versions}",
        f"{problem.fmu.name} FMU SHA-256 = {prov['fmu_sha256'][problem.fmu.name]}",
        f"config hash = {prov['config_hash']}, git commit = {prov['git_commit']}",
        f"date = {prov['date']}",
        "units: " + "; ".join(f"{n} [{units.get(n, '-')}]" for n in cols),
    ]


def reference_designs_report(
    refs: Mapping[str, Evaluation],
    rows: np.ndarray,
    front: np.ndarray,
    columns: Sequence[str],
    problem: ProblemSpec,
    margin_allowed: float,
) -> dict[str, Any]:
    """Each reference design's objectives and its dominance margin against the front: the
    smallest m such that a front design is within (1 + m) x its objectives in every one."""
    reference: dict[str, Any] = {}
    for name, e in refs.items():
        target = problem.objective_values(e)
        margin, i = decision.dominance_margin(front, target) if e.feasible else (math.inf, -1)
        reference[name] = {
            "p": dict(zip(problem.names, e.design, strict=True)),
            "feasible": e.feasible,
            "reason": e.reason,
            "objectives": dict(zip(problem.objectives, target.tolist(), strict=True)),
            "outputs": {k: float(v) for k, v in e.values.items()},
            "closest_margin": margin,
            "closest_front_design": decision.row_dict(rows[i], columns, problem.names)
            if i >= 0
            else None,
            "within_margin": bool(margin <= margin_allowed),
        }
    return reference


def figures(
    out: Path,
    problem: ProblemSpec,
    state: State,
    front: np.ndarray,
    reference: Mapping[str, Any],
    picks: Mapping[str, Any],
    config: Mapping[str, Any],
) -> list[Path]:
    """The 3-D front, its projections and the hypervolume history."""
    axes = plots_pareto.Axes.of(problem)
    refs = {
        n: np.array(list(r["objectives"].values())) for n, r in reference.items() if r["feasible"]
    }
    points = pick_points(picks, problem.objectives)
    files = plots_pareto.front_3d_figure(out / "front_3d", front, axes, refs, points)
    files += plots_pareto.projections_figure(out / "front_projections", front, axes, refs, points)
    h = state.history
    files += plots_pareto.hypervolume_figure(
        out / "hypervolume",
        np.array(h.evaluations),
        np.array(h.hypervolume),
        np.array(h.front_size),
        h.phase,
        config["hypervolume"]["reference"],
    )
    return files


def pick_points(picks: Mapping[str, Any], objectives: tuple[str, ...]) -> dict[str, np.ndarray]:
    pts: dict[str, np.ndarray] = {}
    if picks["knees"]:
        pts["knee points"] = np.array([[k[o] for o in objectives] for k in picks["knees"]])
    if picks["pseudo_weights"]:
        d = picks["pseudo_weights"]["design"]
        w = ", ".join(f"{v:.2g}" for v in picks["pseudo_weights"]["requested"])
        pts[f"pseudo-weights ({w})"] = np.array([[d[o] for o in objectives]])
    return pts
