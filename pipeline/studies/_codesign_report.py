"""What the closed-loop co-design reports: front.csv, picks, the audit of the open-loop
front, the compromise design's runs, what robustness costs, and the figures. The structure's
names (`RobustSpec.structure`), their units (the plant FMU's) and the perturbed parameters
come from the config and the FMUs: nothing here knows the mechanism."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import spearmanr

from ..cosim.robust import OUTPUTS, RobustSpec, design_runs, evaluate_design
from ..cosim.scenarios import draw
from ..fmi.evaluate import Evaluation
from ..report import plots_codesign
from ..report.front_page import read_front_csv
from ..runner import StudyRun
from ..search.archive import Archive
from ..search.nsga2 import State
from ..search.problem import ProblemSpec
from ._codesign_config import OBJECTIVES

#: the controller's (OrbitalStabilizer's) Riccati weights
WEIGHTS = ("Qc_I", "Qc_e", "Qc_edot", "Rc")
#: front.csv's columns after the variables: every output but the run count
FRONT_OUTPUTS = tuple(n for n in OUTPUTS if n != "closed_loop_runs")
#: the outputs' units (the structure's are the plant FMU's)
UNITS = {
    "energy_cl": "N2.m2.s",
    "mass": "kg",
    "worst_distance": "-",
    "u_peak": "N.m",
    "saturated": "fraction of the horizon",
    "energy": "N2.m2.s",
    "nominal_energy_cl": "N2.m2.s",
    "tau_peak": "N.m",
    "Omega": "1/s2",
    "T_q": "s",
}


def read_front(path: Path) -> dict[str, np.ndarray]:
    """A front.csv (or any of the study's CSVs) as numeric columns: the front page's reader."""
    _, _, columns = read_front_csv(path)
    return {n: np.asarray(v, dtype=float) for n, v in columns.items()}


# ----------------------------------------------------------------------------- the audit


def _verdict(e: Evaluation, converged_distance: float) -> str:
    v = e.values
    if not e.ran:
        return "controller rejects the design"
    if not math.isfinite(v["worst_distance"]):
        return "a run stopped early (diverged)"
    if v["worst_distance"] >= converged_distance:
        return "not converged"
    return "converged"


def audit_summary(
    results: Sequence[Evaluation],
    front: Mapping[str, np.ndarray],
    sample: np.ndarray,
    config: Mapping[str, Any],
) -> dict[str, Any]:
    """How the open-loop front's sample fares in closed loop with the nominal weights."""
    s = config["scenarios"]
    verdicts = [_verdict(e, s["converged_distance"]) for e in results]
    saturated = [e.ran and e.values["saturated"] > 0 for e in results]
    kinds: dict[str, int] = {}
    for e, v in zip(results, verdicts, strict=True):
        if v != "converged":
            kinds[e.kind or v] = kinds.get(e.kind or v, 0) + 1
    return {
        "designs": len(results),
        "open_loop_front_designs": int(len(next(iter(front.values())))) if front else 0,
        "weights": {k: config["controller"][k] for k in WEIGHTS},
        "verdicts": {v: verdicts.count(v) for v in dict.fromkeys(verdicts)},
        "saturated_designs": int(sum(saturated)),
        "failure_kinds": kinds,
        "feasible": int(sum(e.feasible for e in results)),
        "rows": [int(i) for i in sample],
    }


def audit_columns(
    results: Sequence[Evaluation],
    front: Mapping[str, np.ndarray],
    sample: np.ndarray,
    spec: RobustSpec,
) -> dict[str, np.ndarray]:
    cols: dict[str, np.ndarray] = {
        "open_loop_row": np.asarray(sample, dtype=float),
        **{k: front[k][sample] for k in spec.structure},
        "accuracy_open_loop": front["accuracy"][sample],
        "energy_open_loop": front["energy"][sample],
        "mass": front["mass"][sample],
        "tau_peak_open_loop": front["tau_peak"][sample]
        if "tau_peak" in front
        else np.full(len(sample), math.nan),
    }
    for n in ("accuracy_cl", "energy_cl", "converged", "worst_distance", "u_peak", "saturated"):
        cols[n] = np.array([e.values[n] for e in results], dtype=float)
    cols["controller_ok"] = np.array([float(e.ran) for e in results])
    cols["feasible"] = np.array([float(e.feasible) for e in results])
    return cols


# ----------------------------------------------------------------------------- the front


def fmu_values(
    rows: np.ndarray, problem: ProblemSpec, config: Mapping[str, Any], structure: Sequence[str]
) -> dict[str, np.ndarray]:
    """The variables of front rows by their FMU names, the structure first (10 ** x for
    log10 variables; the weights the search does not vary at their [controller] values)."""
    n = len(rows)
    out: dict[str, np.ndarray] = {}
    others = [v for v in problem.names if v not in structure]
    for name in dict.fromkeys((*structure, *others, *WEIGHTS)):
        if name in problem.names:
            v = rows[:, problem.names.index(name)]
            out[name] = 10.0**v if name in config["log10"] else v
        elif name in config["controller"]:
            out[name] = np.full(n, float(config["controller"][name]))
    return out


def compromise(f: np.ndarray, log_scale: Sequence[float]) -> int:
    """The row closest to the ideal point in the searches' space (log(1 + f/s), each
    objective normalized to [0, 1] over the front): a documented, parameter-free pick."""
    g = np.array(f, dtype=float, copy=True)
    for i, s in enumerate(log_scale):
        if s > 0:
            g[:, i] = np.log1p(g[:, i] / s)
    span = np.ptp(g, axis=0)
    g = (g - g.min(axis=0)) / np.where(span > 0, span, 1.0)
    return int(np.argmin(np.linalg.norm(g, axis=1)))


def dominated_share(front: np.ndarray, points: np.ndarray) -> tuple[int, int]:
    """How many of `points` (objective rows) some row of `front` dominates."""
    n = 0
    for p in points:
        if np.any(np.all(front <= p, axis=1) & np.any(front < p, axis=1)):
            n += 1
    return n, len(points)


def trade_offs(
    values: Mapping[str, np.ndarray], structure: Sequence[str]
) -> dict[str, dict[str, float]]:
    """Spearman rank correlation of each searched weight with the structure and the
    objectives over the front (how the weights trade against the structure)."""
    out: dict[str, dict[str, float]] = {}
    for w in WEIGHTS:
        if w not in values or np.ptp(values[w]) == 0:
            continue
        out[w] = {}
        for k in (*structure, *OBJECTIVES):
            if k in values and np.ptp(values[k]) > 0 and len(values[k]) > 2:
                out[w][k] = float(spearmanr(values[w], values[k]).statistic)
    return out


def _row_dict(values: Mapping[str, np.ndarray], i: int) -> dict[str, float]:
    return {k: float(v[i]) for k, v in values.items()}


def write(
    run: StudyRun,
    config: Mapping[str, Any],
    state: State,
    problem: ProblemSpec,
    spec: RobustSpec,
    rows: np.ndarray,
    front: Mapping[str, np.ndarray],
    fresh: Mapping[str, Any],
) -> dict[str, Any]:
    """front.csv, picks.json, the figures; returns the summary's entries."""
    archive: Archive = state.archive
    k = len(problem.names)
    cols = list(archive.columns)
    order = np.argsort(rows[:, k]) if len(rows) else np.empty(0, dtype=int)
    rows = rows[order]
    values = {**fmu_values(rows, problem, config, spec.structure)}
    units = {n: v.unit or "-" for n, v in problem.fmu.variables.items() if n in spec.structure}
    units.update(UNITS)
    for name in FRONT_OUTPUTS:
        values[name] = rows[:, cols.index(name)]
    prov = run.provenance()
    header = [
        "closed-loop co-design front of (accuracy_cl, energy_cl, mass) over "
        f"({', '.join(problem.names)}), pymoo NSGA-II; plant + controller co-simulated under "
        f"{len(spec.scenarios)} perturbed plants (+-{100 * config['scenarios']['spread']:g} %), "
        f"u_max = {spec.u_max:g} N m (0: none)",
        f"{len(rows)} designs: the nondominated set of all feasible designs (every scenario "
        f"converged: worst_distance <= {spec.converged_distance:g}), sorted by accuracy_cl",
        f"designs = {state.counts.evaluations}, closed-loop runs = "
        f"{getattr(state, 'closed_loop_runs', 0)}, generations = {state.generation}",
        f"config hash = {prov['config_hash']}, git commit = {prov['git_commit']}",
        *(f"{r} FMU SHA-256 = {s}" for r, s in prov["fmu_sha256"].items()),
        f"date = {prov['date']}",
        "units: " + "; ".join(f"{n} [{units.get(n, '-')}]" for n in values),
    ]
    run.write_csv("front.csv", values, header=header)
    summary: dict[str, Any] = {"front_size": len(rows), "fresh_scenarios": dict(fresh)}
    if not len(rows):
        return summary
    f = np.column_stack([values[o] for o in OBJECTIVES])
    bound = config["picks"]["max_accuracy"]
    tracking = np.flatnonzero(values["accuracy_cl"] <= bound)
    among = tracking if len(tracking) else np.arange(len(rows))
    best = int(among[compromise(f[among], config["log_scale"])])
    pick = _row_dict(values, best)
    summary["compromise"] = pick
    summary["compromise_rule"] = {
        "max_accuracy": bound,
        "designs_within": int(len(tracking)),
        "note": compromise.__doc__
        + (" Among the front designs with accuracy_cl <= max_accuracy (the task done)."
           if len(tracking) else " No front design meets max_accuracy: among all."),
    }  # fmt: skip
    summary["trade_offs"] = trade_offs(values, spec.structure)
    summary["saturation"] = _saturation(values, spec)
    summary["versus_open_loop"] = _versus_open_loop(config, front, f, pick, spec)
    design = {n: pick[n] for n in problem.names}
    point = [math.log10(design[n]) if n in config["log10"] else design[n] for n in problem.names]
    summary["robustness_cost"] = _robustness_cost(run, config, spec, point, pick)
    run.write_json("picks.json", {"compromise": pick, "rule": summary["compromise_rule"]})
    ol = summary["versus_open_loop"]["open_loop_compromise"]
    marks = [("the compromise design", pick["accuracy_cl"], pick["energy_cl"])]
    if ol["feasible_in_closed_loop"]:
        marks.append(("the open-loop compromise, nominal weights, in closed loop",
                      ol["accuracy_cl"], ol["energy_cl"]))  # fmt: skip
    _figures(run, config, spec, front, values, point, pick, marks)
    return summary


def _saturation(values: Mapping[str, np.ndarray], spec: RobustSpec) -> dict[str, Any]:
    """Which part of the front the actuator limit binds for (its ranges of the objectives,
    of the first structure variable, e.g. the five-bar's k_b, and of the peak demand)."""
    sat = values["saturated"] > 0
    out: dict[str, Any] = {"u_max": spec.u_max, "designs": int(sat.sum()), "of": len(sat)}
    if sat.any():
        for n in ("mass", "accuracy_cl", "energy_cl", *spec.structure[:1], "u_peak"):
            out[f"{n}_range"] = [float(values[n][sat].min()), float(values[n][sat].max())]
    return out


def _versus_open_loop(
    config: Mapping[str, Any],
    front: Mapping[str, np.ndarray],
    f: np.ndarray,
    pick: Mapping[str, float],
    spec: RobustSpec,
) -> dict[str, Any]:
    """The open-loop compromise design (same rule, the open-loop front) with the nominal
    weights in closed loop, against the closed-loop compromise."""
    of = np.column_stack([front["accuracy"], front["energy"], front["mass"]])
    i = compromise(of, config["log_scale"])
    ctrl = config["controller"]
    structure = {n: float(front[n][i]) for n in spec.structure}
    point = []
    for n in spec.names:
        v = structure[n] if n in structure else float(ctrl[n])
        point.append(math.log10(v) if spec.log10[spec.names.index(n)] else v)
    e = evaluate_design(spec, point)
    ol = {**structure, **{w: float(ctrl[w]) for w in WEIGHTS}}
    ol.update({n: float(e.values[n]) for n in OUTPUTS if n in e.values})
    out: dict[str, Any] = {
        "open_loop_compromise": {**ol, "feasible_in_closed_loop": e.feasible, "reason": e.reason},
        "closed_loop_compromise": dict(pick),
    }
    if e.feasible:
        # the closed-loop front designs that beat it in every objective, and the one that
        # beats it by the largest margin (its least relative improvement)
        target = np.array([e.values[o] for o in OBJECTIVES])
        better = np.flatnonzero(np.all(f <= target, axis=1) & np.any(f < target, axis=1))
        out["front_designs_dominating_it"] = int(len(better))
        if len(better):
            gain = np.min(1.0 - f[better] / target, axis=1)
            j = int(better[np.argmax(gain)])
            out["best_dominating"] = {
                "row": j,
                "least_relative_improvement": float(gain.max()),
                **{o: float(f[j, i]) for i, o in enumerate(OBJECTIVES)},
            }
    return out


def _robustness_cost(
    run: StudyRun,
    config: Mapping[str, Any],
    spec: RobustSpec,
    point: Sequence[float],
    pick: Mapping[str, float],
) -> dict[str, Any]:
    """The compromise design against the spread and the actuator limit."""
    fig = config["figures"]
    s = config["scenarios"]
    spreads, limits = list(fig["spreads"]), sorted(set(fig["u_max"]) | {spec.u_max} - {0.0})
    out: dict[str, Any] = {"spread": [], "u_max": []}
    for spread in spreads:
        e = evaluate_design(
            replace(spec, scenarios=draw(s["count"], s["seed"], spread, tuple(s["perturbed"]))),
            point,
        )
        out["spread"].append(
            {
                "spread": spread,
                "energy_cl": e.values["energy_cl"],
                "converged": e.values["converged"],
            }
        )
    for u_max in [*limits, 0.0]:  # 0: no limit
        e = evaluate_design(replace(spec, u_max=u_max), point)
        out["u_max"].append(
            {"u_max": u_max, "energy_cl": e.values["energy_cl"], "converged": e.values["converged"]}
        )
    base = run.out / "robustness_cost"
    paths = plots_codesign.robustness_cost_figure(
        base,
        spreads,
        [r["energy_cl"] for r in out["spread"]],
        [r["converged"] for r in out["spread"]],
        limits,
        [r["energy_cl"] for r in out["u_max"][:-1]],
        [r["converged"] for r in out["u_max"][:-1]],
        out["u_max"][-1]["energy_cl"],
        "what robustness costs, the compromise design ("
        + ", ".join(f"{n} = {pick[n]:.4g}" for n in fig["title_structure"] or spec.structure)
        + f"): {s['count']} plants per point",
    )
    run.add_files(paths)
    return out


def _figures(
    run: StudyRun,
    config: Mapping[str, Any],
    spec: RobustSpec,
    front: Mapping[str, np.ndarray],
    values: Mapping[str, np.ndarray],
    point: Sequence[float],
    pick: Mapping[str, float],
    marks: Sequence[tuple[str, float, float]],
) -> None:
    audit_path = run.out / "open_loop_in_closed_loop.csv"
    audit = read_front(audit_path) if audit_path.is_file() else {}
    audit = audit or {k: np.empty(0) for k in ("accuracy_cl", "energy_cl", "converged")}
    paths = plots_codesign.fronts_figure(
        run.out / "fronts",
        front,
        values,
        audit,
        spec.periods,
        f"open loop (the structure alone) and closed loop ({len(spec.scenarios)} plants "
        f"+-{100 * config['scenarios']['spread']:g} %, start off the orbit by "
        f"{spec.start_offset[0] * 1e3:g}, {spec.start_offset[1] * 1e3:g} mm, u_max = "
        f"{spec.u_max:g} N m)",
        marks,
    )
    run.add_files(paths)
    d = design_runs(spec, spec.values(point), keep_series=True)
    runs = [("nominal plant", d.runs[0].series or {})]
    runs += [(f"plant {i + 1}", r.series or {}) for i, r in enumerate(d.runs[1:])]
    paths = plots_codesign.scenarios_figure(
        run.out / "compromise_scenarios",
        runs,
        spec.converged_distance,
        spec.u_max,
        "the compromise design under every scenario:\n"
        + ", ".join(f"{n} = {pick[n]:.4g}" for n in (*spec.structure, *WEIGHTS)),
    )
    run.add_files(paths)


def scenarios_summary(config: Mapping[str, Any], spec: RobustSpec) -> dict[str, Any]:
    s = config["scenarios"]
    return {
        "count": s["count"],
        "seed": s["seed"],
        "spread": s["spread"],
        "perturbed_parameters": list(s["perturbed"]),
        "start_offset": list(spec.start_offset),
        "step": spec.step,
        "periods": spec.periods,
        "u_max": spec.u_max,
        "delay_compensation": spec.step / 2.0 if spec.predict_half_step else 0.0,
        "converged_distance": spec.converged_distance,
        "plant_tolerance": spec.tolerance,
    }
