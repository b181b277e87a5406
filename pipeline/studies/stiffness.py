"""Study 1 (paper Sec. 3.1): the spring stiffness p = (k_b, k_t) at delta_b = delta_t = 0.02 m
(the config's [problem]: any two design variables of any FMU, and one objective; the
figures' axes are labelled with the variables' names and units).

1. The cost map J1(k_b, k_t) on a grid (saved as map.npz) and its grid-local minima.
2. pymoo GA (Omega > 0 as an inequality constraint) and PSO (J1 + B, B = -c log(Omega/(1+Omega))),
   each polished by a bounded local solve of J1 from its best point.
3. SciPy trust-constr (interior point, Omega > 0 as a constraint) from (0.8, 0.8): its path,
   end point, cost ratio to the global optimum, and whether its end is a local minimum.
4. The optimal orbit (Fig. 4 layout), the map figures (Fig. 3), summary.json.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import Bounds, NonlinearConstraint
from scipy.optimize import minimize as scipy_minimize
from tqdm import tqdm

from ..config import ConfigError, bounds, integer, load_config, number, vector
from ..fmi.evaluate import Evaluation, Evaluator, as_arrays
from ..report import plots
from ..runner import StudyRun
from ..search import single_objective as so
from ..search.problem import ProblemSpec
from . import _common as c

SCHEMA: dict[str, Any] = {
    **c.COMMON_SCHEMA,
    "problem": c.PROBLEM_SCHEMA,
    "map": {
        "n_1": integer(201, min=3, doc="grid points along the first design variable"),
        "n_2": integer(201, min=3, doc="grid points along the second design variable"),
        # the five-bar's former names of n_1, n_2 (0: not given)
        "n_kb": integer(0, min=0, doc="= n_1 (the five-bar's k_b)"),
        "n_kt": integer(0, min=0, doc="= n_2 (the five-bar's k_t)"),
        "zoom": bounds(2, [[0.0, 0.3], [0.0, 0.3]], doc="window of the 3-D surface"),
        "block": integer(2000, min=1, doc="designs per progress update"),
    },
    "ga": c.ga_schema(40, 40, 1),
    "pso": c.pso_schema(40, 40, 2),
    "polish": c.POLISH_SCHEMA,
    "local": {
        "x0": vector(2, [0.8, 0.8]),
        "maxiter": integer(300, min=1),
        "gtol": number(1e-8, min=0.0),
        "xtol": number(1e-10, min=0.0),
        "fd_step": number(1e-5, min=0.0, max=1e-2, doc="relative FD step (0: SciPy's)"),
        "barrier0": number(0.1, min=0.0, doc="initial barrier parameter (SciPy: 0.1)"),
    },
    "orbit": {"n_steps": integer(458, min=10, doc="communication points of the Fig. 4 orbit")},
}


def check(config: dict[str, Any]) -> None:
    variables = config["problem"]["variables"]
    if len(variables) != 2:
        raise ConfigError(
            "problem.variables: the cost map needs exactly two design variables, got "
            f"{list(variables)}"
        )
    if len(config["problem"]["objectives"]) != 1:
        raise ConfigError(
            f"problem.objectives = {config['problem']['objectives']}: this study minimises one"
        )
    _grid_sizes(config["map"])
    box = list(variables.values())
    for key, x in (("local.x0", config["local"]["x0"]),):
        if not all(lo <= v <= hi for v, (lo, hi) in zip(x, box, strict=True)):
            raise ConfigError(f"{key} = {x} lies outside problem.variables = {variables}")


def _grid_sizes(m: dict[str, Any]) -> None:
    """map.n_kb, map.n_kt, where given, are map.n_1, map.n_2 (not both names at once)."""
    for old, new in (("n_kb", "n_1"), ("n_kt", "n_2")):
        if m[old] == 0:
            continue
        if m[old] < 3:
            raise ConfigError(f"map.{old} = {m[old]} is not allowed: expected an integer >= 3")
        if m[new] != SCHEMA["map"][new].default and m[new] != m[old]:
            raise ConfigError(f"map.{old} = {m[old]} and map.{new} = {m[new]}: give one of them")
        m[new] = m[old]


def load(path: str | Path) -> dict[str, Any]:
    return load_config(path, SCHEMA, check)


def cost_map(ev: Evaluator, problem: ProblemSpec, config: dict[str, Any]) -> dict[str, np.ndarray]:
    (b0, b1), (t0, t1) = problem.bounds
    kb = np.linspace(b0, b1, config["map"]["n_1"])
    kt = np.linspace(t0, t1, config["map"]["n_2"])
    grid = np.stack(np.meshgrid(kb, kt, indexing="ij"), axis=-1).reshape(-1, 2)
    block = config["map"]["block"]
    results: list[Evaluation] = []
    with tqdm(
        total=len(grid), desc="cost map", unit="design", disable=not config["progress"]
    ) as bar:
        for i in range(0, len(grid), block):
            part = ev.evaluate_many(grid[i : i + block])
            results.extend(part)
            bar.update(len(part))
    cols = as_arrays(results)
    shape = (len(kb), len(kt))
    cost = problem.objectives[0]
    out = {
        problem.names[0]: kb,
        problem.names[1]: kt,
        cost: cols[cost].reshape(shape),
        "feasible": cols["feasible"].reshape(shape),
    }
    for con in problem.constraints:
        out[con.output] = cols[con.output].reshape(shape)
    return out


def trust_constr(ev: Evaluator, objective: so.Objective, config: dict[str, Any]) -> dict[str, Any]:
    """SciPy's interior-point trust-constr with the problem's constraints as nonlinear ones."""
    cache: dict[tuple[float, ...], Evaluation] = {}
    box = objective.problem.bounds

    def evaluate(x: np.ndarray) -> Evaluation:
        key = tuple(float(v) for v in np.clip(x, box[:, 0], box[:, 1]))
        if key not in cache:
            cache[key] = ev(key)
        return cache[key]

    path: list[list[float]] = [list(config["local"]["x0"])]

    def callback(intermediate_result: Any) -> None:
        path.append([float(v) for v in intermediate_result.x])

    local = config["local"]
    before = ev.counts.evaluations
    with warnings.catch_warnings():  # "delta_grad == 0": Omega is linear in p, as expected
        warnings.simplefilter("ignore", UserWarning)
        res = scipy_minimize(
            lambda x: objective.constrained_value(evaluate(x)),
            np.array(local["x0"]),
            method="trust-constr",
            bounds=Bounds(box[:, 0], box[:, 1]),
            constraints=[
                NonlinearConstraint(
                    lambda x, k=k: -objective.constraints(evaluate(x))[k], 0.0, np.inf
                )
                for k in range(len(objective.problem.constraints))
            ],
            options={
                "maxiter": local["maxiter"],
                "gtol": local["gtol"],
                "xtol": local["xtol"],
                "finite_diff_rel_step": local["fd_step"] or None,
                "initial_barrier_parameter": local["barrier0"],
            },
            callback=callback,
        )
    end = np.clip(res.x, box[:, 0], box[:, 1])
    return {
        "x0": list(local["x0"]),
        "x": [float(v) for v in end],
        "J1": float(res.fun),
        "path": path,
        "iterations": int(res.nit),
        "evaluations": ev.counts.evaluations - before,
        "message": str(res.message),
        "status": int(res.status),
    }


def neighbour_check(
    ev: Evaluator, cost: str, x: list[float], steps: tuple[float, float], box: list[list[float]]
) -> dict[str, Any]:
    """The cost at x and at its 8 neighbours one grid step away (inside the box)."""
    centre = ev(x)
    lower = []
    values = []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == dj == 0:
                continue
            p = [
                min(max(x[0] + di * steps[0], box[0][0]), box[0][1]),
                min(max(x[1] + dj * steps[1], box[1][0]), box[1][1]),
            ]
            if p == list(x):
                continue
            e = ev(p)
            values.append({"p": p, "J1": e.values[cost]})
            if e.feasible and e.values[cost] < centre.values[cost]:
                lower.append(p)
    return {
        "J1": centre.values[cost],
        "neighbours": values,
        "lower_neighbours": lower,
        "is_local_minimum": not lower,
    }


def _map_phase(ev: Evaluator, problem: ProblemSpec, config: dict[str, Any]) -> dict[str, Any]:
    """1. The cost map, its grid-local minima and its best feasible node."""
    names, cost = problem.names, problem.objectives[0]
    cmap = cost_map(ev, problem, config)
    kb, kt, jmap = cmap[names[0]], cmap[names[1]], cmap[cost]
    minima = c.grid_local_minima(jmap, cmap["feasible"])
    flat = np.argmin(np.where(cmap["feasible"], jmap, np.inf))
    i, j = np.unravel_index(flat, jmap.shape)
    return {
        "map": cmap,
        "axes": (kb, kt),
        "cost": jmap,
        "minima": minima,
        "grid_best": {"p": [float(kb[i]), float(kt[j])], cost: float(jmap[i, j])},
        "counts": {"evaluations": ev.counts.evaluations, "infeasible": ev.counts.infeasible},
    }


def _global_phase(
    ev: Evaluator, problem: ProblemSpec, config: dict[str, Any]
) -> tuple[so.SearchResult, so.SearchResult, so.Objective]:
    """2. GA and PSO, each polished on the true cost; returns them and the true cost."""
    cost, penalty, pso = problem.objectives[0], config["problem"]["penalty"], config["pso"]
    true_cost = so.Objective(problem, cost, penalty)
    barrier_cost = so.Objective(problem, cost, penalty, pso["barrier_c"], pso["barrier_output"])
    ga = so.run_search("GA", ev, true_cost, config["ga"], config["progress"], "GA")
    so.polish(ga, ev, true_cost, config["polish"])
    pso_run = so.run_search("PSO", ev, barrier_cost, pso, config["progress"], "PSO")
    so.polish(pso_run, ev, true_cost, config["polish"])
    return ga, pso_run, true_cost


def _local_phase(
    ev: Evaluator, true_cost: so.Objective, config: dict[str, Any], grid: dict[str, Any],
    optimum: Evaluation,
) -> dict[str, Any]:  # fmt: skip
    """3. The interior-point local solver from local.x0, and where it ends on the map."""
    cost, box = true_cost.problem.objectives[0], true_cost.problem.bounds.tolist()
    kb, kt = grid["axes"]
    local = trust_constr(ev, true_cost, config)
    steps = (float(kb[1] - kb[0]), float(kt[1] - kt[0]))
    local["neighbour_check"] = neighbour_check(ev, cost, local["x"], steps, box)
    ki = int(np.argmin(np.abs(kb - local["x"][0])))
    kj = int(np.argmin(np.abs(kt - local["x"][1])))
    local["nearest_grid_node"] = [float(kb[ki]), float(kt[kj])]
    local["nearest_grid_node_is_grid_local_minimum"] = bool(
        any((m == (ki, kj)).all() for m in grid["minima"])
    )
    local["cost_ratio_to_global"] = local["J1"] / optimum.values[cost]
    local["distance_to_global"] = float(np.linalg.norm(np.subtract(local["x"], optimum.design)))
    return local


def _map_summary(grid: dict[str, Any], box: list[list[float]]) -> dict[str, Any]:
    kb, kt = grid["axes"]
    jmap = grid["cost"]
    return {
        "file": "map.npz",
        "shape": list(jmap.shape),
        "bounds": box,
        "local_minima": len(grid["minima"]),
        "local_minima_points": [
            [float(kb[a]), float(kt[b]), float(jmap[a, b])] for a, b in grid["minima"]
        ],
        "grid_minimum": grid["grid_best"],
        **grid["counts"],
    }


def _figures(
    study: StudyRun, units: list[str], problem: ProblemSpec, config: dict[str, Any],
    grid: dict[str, Any], summary: dict[str, Any], optimum: Evaluation,
    traj: dict[str, np.ndarray],
) -> list[Path]:  # fmt: skip
    """4. Fig. 3 (the map, the local solver's path) and Fig. 4 (the optimal orbit)."""
    names, cost = problem.names, problem.objectives[0]
    kb, kt = grid["axes"]
    figures = plots.cost_map_figure(
        study.path("fig3_cost_map"),
        kb,
        kt,
        np.where(grid["map"]["feasible"], grid["cost"], np.nan),
        optimum=list(optimum.design),
        path=np.array(summary["local"]["path"]),
        zoom=config["map"]["zoom"],
        local_minima=np.array(summary["map"]["local_minima_points"])[:, :2],
        names=names,
        units=units,
    )
    figures += plots.orbit_figure(
        study.path("fig4_orbit"),
        [("J1 optimum", traj)],
        title=_orbit_title(optimum, names, cost),
    )
    return figures


def run(config_path: Path, resume: bool = False) -> dict[str, Any]:
    """Run study 1 from a config; returns the summary (also written to summary.json).

    `resume` is accepted for the CLI's sake: the study is short and keeps no checkpoint.
    """
    config = load(config_path)
    study = StudyRun("stiffness", config, resume)
    problem = c.problem_of(config)
    names = problem.names

    with problem.evaluator(config["workers"]) as ev:
        study.uses(problem.fmu.name, ev.fmu)
        units = [getattr(ev.fmu.variables[n], "unit", None) or "" for n in names]
        with study.phase("map"):
            grid = _map_phase(ev, problem, config)
            study.write_npz("map.npz", grid["map"])
        with study.phase("global"):
            ga, pso_run, true_cost = _global_phase(ev, problem, config)
        best = min((ga, pso_run), key=lambda r: r.polished_f)
        optimum = ev(best.polished_x)
        with study.phase("local"):
            local = _local_phase(ev, true_cost, config, grid, optimum)
        with study.phase("orbit"):  # the optimal orbit
            traj = c.orbit_trajectory(ev, list(optimum.design), config["orbit"]["n_steps"])
            study.write_npz("orbit.npz", traj)
        wall = study.elapsed()

        summary: dict[str, Any] = {
            **c.summary_header("stiffness", problem, ev, config, study.phase_times, wall),
            "optimum": c.evaluation_summary(optimum, names) | {"found_by": best.algorithm},
            "ga": ga.as_dict(),
            "pso": pso_run.as_dict(),
            "distance_ga_pso": float(np.linalg.norm(np.subtract(ga.x, pso_run.x))),
            "distance_ga_pso_polished": float(
                np.linalg.norm(np.subtract(ga.polished_x, pso_run.polished_x))
            ),
            "map": _map_summary(grid, problem.bounds.tolist()),
            "local": local,
            "orbit": {"file": "orbit.npz", "p": list(optimum.design)},
        }

    with study.phase("figures"):  # not part of the timed computation above
        figures = _figures(study, units, problem, config, grid, summary, optimum, traj)
    summary["figures"] = study.add_files(figures)
    study.finish(summary)
    _report(summary, study.out)
    return summary


def _orbit_title(e: Evaluation, names: tuple[str, ...], cost: str) -> str:
    p = ", ".join(f"{n} = {v:.6f}" for n, v in zip(names, e.design, strict=True))
    return f"{p}, {cost} = {e.values[cost]:.7g}"


def _report(s: dict[str, Any], out: Path) -> None:
    o = s["optimum"]
    print(
        f"stiffness: optimum {', '.join(f'{n} = {v:.6f}' for n, v in o['p'].items())}, "
        f"J1 = {o['J1']:.7g} ({o['found_by']}); GA-PSO distance {s['distance_ga_pso']:.2e} "
        f"(polished {s['distance_ga_pso_polished']:.2e}); trust-constr from "
        f"{s['local']['x0']} -> ({s['local']['x'][0]:.4f}, {s['local']['x'][1]:.4f}), "
        f"J1 = {s['local']['J1']:.5g} (x{s['local']['cost_ratio_to_global']:.1f}); "
        f"{s['map']['local_minima']} grid-local minima; {s['evaluations']} evaluations "
        f"({s['infeasible']} infeasible); {s['wall_time_s']:.1f} s -> {out}"
    )
    if not math.isfinite(o["J1"]):
        print("warning: the optimum is not finite")
