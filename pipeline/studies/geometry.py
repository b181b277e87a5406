"""Study 2 (paper Sec. 3.2): stiffness and link depths p = (k_b, k_t, delta_b, delta_t).

GA (Omega > 0 as an inequality constraint) and PSO (cost + barrier) on J1 and on J2
(J1 + delta' L delta), each polished by a bounded local solve of the cost. Reports the
optima, the link masses m3, m4 and their change against delta = 0.02 m, the Fig. 5 orbits
(J1 design and J2 design against the reference) and summary.json.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import plots
from ..config import bounds, integer, load_config, vector
from ..evaluate import Evaluation, Evaluator
from ..io import provenance, write_json_atomic, write_npz_atomic
from . import _common as c

NAMES = ("k_b", "k_t", "delta_b", "delta_t")
COSTS = ("J1", "J2")

SCHEMA: dict[str, Any] = {
    **c.COMMON_SCHEMA,
    "model": {
        **c.MODEL_SCHEMA,
        "delta_nominal": vector(
            2, [0.02, 0.02], doc="(delta_b, delta_t) the masses are compared against"
        ),
    },
    "design": {
        "bounds": bounds(4, [[0.0, 1.0], [0.0, 1.0], [0.01, 0.03], [0.01, 0.03]], doc="box for p")
    },
    "constraint": c.CONSTRAINT_SCHEMA,
    "ga": c.ga_schema(100, 100, 11),
    "pso": c.pso_schema(100, 100, 12),
    "polish": c.POLISH_SCHEMA,
    "orbit": {"n_steps": integer(458, min=10)},
}


def load(path: str | Path) -> dict[str, Any]:
    return load_config(path, SCHEMA)


def design_report(ev: Evaluator, e: Evaluation, nominal: list[float]) -> dict[str, Any]:
    """An optimum with its masses and their change against the nominal depths."""
    ref = ev((e.design[0], e.design[1], *nominal))
    out = c.evaluation_summary(e, NAMES)
    out["mass_change"] = {
        "m3_nominal": ref.m3,
        "m4_nominal": ref.m4,
        "m3_change_percent": 100.0 * (e.m3 - ref.m3) / ref.m3,
        "m4_change_percent": 100.0 * (e.m4 - ref.m4) / ref.m4,
    }
    return out


def run(config_path: Path, resume: bool = False) -> dict[str, Any]:
    """Run study 2 from a config; returns the summary (also written to summary.json).

    `resume` is accepted for the CLI's sake: the study is short and keeps no checkpoint.
    """
    config = load(config_path)
    t_start = time.perf_counter()
    out = c.output_dir(config)
    out.mkdir(parents=True, exist_ok=True)
    box = config["design"]["bounds"]
    cons = config["constraint"]
    nominal = config["model"]["delta_nominal"]
    problems: dict[str, Any] = {}
    orbits: dict[str, dict[str, np.ndarray]] = {}
    phases: dict[str, float] = {}

    with c.make_evaluator(config, NAMES) as ev:
        for cost in COSTS:
            t = time.perf_counter()
            true_cost = c.Objective(cost, cons["penalty"], cons["omega_margin"])
            barrier_cost = c.Objective(
                cost, cons["penalty"], cons["omega_margin"], config["pso"]["barrier_c"]
            )
            ga = c.run_search(
                "GA", ev, box, true_cost, config["ga"], config["progress"], f"GA {cost}"
            )
            c.polish(ga, ev, true_cost, box, config["polish"])
            pso = c.run_search(
                "PSO", ev, box, barrier_cost, config["pso"], config["progress"], f"PSO {cost}"
            )
            c.polish(pso, ev, true_cost, box, config["polish"])
            best = min((ga, pso), key=lambda r: r.polished_f)
            optimum = ev(best.polished_x)
            problems[cost] = {
                "optimum": design_report(ev, optimum, nominal) | {"found_by": best.algorithm},
                "ga": ga.as_dict(),
                "pso": pso.as_dict(),
                "distance_ga_pso": float(np.linalg.norm(np.subtract(ga.x, pso.x))),
                "distance_ga_pso_polished": float(
                    np.linalg.norm(np.subtract(ga.polished_x, pso.polished_x))
                ),
            }
            orbits[cost] = ev.trajectory(list(optimum.design), config["orbit"]["n_steps"])
            write_npz_atomic(out / f"orbit_{cost}.npz", orbits[cost])
            phases[cost] = time.perf_counter() - t
        summary: dict[str, Any] = {
            **c.summary_header(
                "geometry", NAMES, ev, config, phases, time.perf_counter() - t_start
            ),
            **problems,
        }
        fmu = ev.fmu

    t = time.perf_counter()
    figures = plots.orbit_figure(
        out / "fig5_geometry_orbits",
        [("J2 design", orbits["J2"]), ("J1 design", orbits["J1"])],
        title=_title(summary),
    )
    summary["phase_times_s"]["figures"] = time.perf_counter() - t
    summary["wall_time_s"] = time.perf_counter() - t_start
    summary["figures"] = [p.name for p in figures]
    summary["provenance"] = provenance(config, {"ZeroDynamics": fmu})
    write_json_atomic(out / "summary.json", summary)
    for cost in COSTS:
        o = summary[cost]["optimum"]
        p = ", ".join(f"{v:.6g}" for v in o["p"].values())
        print(
            f"geometry {cost}: p = ({p}), J1 = {o['J1']:.7g}, J2 = {o['J2']:.7g}, "
            f"m3 = {o['m3']:.4f} ({o['mass_change']['m3_change_percent']:+.1f} %), "
            f"m4 = {o['m4']:.4f} ({o['mass_change']['m4_change_percent']:+.1f} %); GA-PSO "
            f"distance {summary[cost]['distance_ga_pso']:.2e} "
            f"(polished {summary[cost]['distance_ga_pso_polished']:.2e})"
        )
    print(
        f"geometry: {summary['evaluations']} evaluations ({summary['infeasible']} infeasible), "
        f"{summary['wall_time_s']:.1f} s -> {out}"
    )
    return summary


def _title(s: dict[str, Any]) -> str:
    def fmt(cost: str) -> str:
        o = s[cost]["optimum"]
        p = ", ".join(f"{v:.4g}" for v in o["p"].values())
        return f"{cost} design ({p}): J1 = {o['J1']:.4g}"

    return f"{fmt('J2')};   {fmt('J1')};   reference in red"
