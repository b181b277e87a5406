"""One objective over a declared problem: GA and PSO through pymoo, and the polish (a bounded
local solve from a search's best point), for the weighted-sum studies (pipeline/studies/).

An optimizer never knows how an evaluation is computed: it sees a pymoo problem
(`DesignProblem`) whose `_evaluate` hands the population to `Evaluator.evaluate_many` and turns
each `Evaluation` into an objective value (`Objective`; and the problem's constraint values for
the GA). What is evaluated, over which box, under which constraints, is the config's [problem]
(pipeline/search/problem.py).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.algorithms.soo.nonconvex.pso import PSO
from pymoo.core.callback import Callback
from pymoo.core.problem import Problem as PymooProblem
from pymoo.optimize import minimize as pymoo_minimize
from scipy.optimize import minimize as scipy_minimize
from tqdm import tqdm

from ..fmi.evaluate import Evaluation, Evaluator
from .problem import ProblemSpec


@dataclass(frozen=True)
class Objective:
    """How an evaluation becomes a number to minimise.

    cost: the output to minimise (one of the problem's objectives). barrier_c > 0 adds the
    paper's barrier -c log(v / (1 + v)) of the output `barrier_output` (Omega). Infeasible
    designs (the problem's rule) cost `penalty`, except in `constrained` mode (the GA), where
    the problem's constraints are pymoo constraints and only designs the FMU could not run
    cost `penalty`.
    """

    problem: ProblemSpec
    cost: str
    penalty: float = 1e4
    barrier_c: float = 0.0
    barrier_output: str = "Omega"

    def value(self, e: Evaluation) -> float:
        """Cost (+ barrier) of a feasible design, `penalty` otherwise."""
        if not e.feasible:
            return self.penalty
        return float(e.values[self.cost]) + self.barrier(e.values.get(self.barrier_output, 1.0))

    def constrained_value(self, e: Evaluation) -> float:
        """The cost whenever the FMU computed it (the GA's F; G carries the constraints)."""
        v = float(e.values.get(self.cost, math.nan))
        return v if e.ran and math.isfinite(v) else self.penalty

    def constraints(self, e: Evaluation) -> np.ndarray:
        """pymoo's G (<= 0 feasible) of the problem's constraints."""
        return self.problem.violations(e)

    def barrier(self, v: float) -> float:
        if self.barrier_c == 0.0:
            return 0.0
        return -self.barrier_c * math.log(v / (1.0 + v))


class DesignProblem(PymooProblem):
    """The study's problem as pymoo sees it in one search: one objective, and the problem's
    constraints as pymoo constraints (GA) or folded into the objective (PSO)."""

    def __init__(self, evaluator: Evaluator, objective: Objective, constrained: bool) -> None:
        template = objective.problem.pymoo(n_obj=1)
        super().__init__(
            vars=template.vars,
            xl=template.xl,
            xu=template.xu,
            n_obj=1,
            n_ieq_constr=len(objective.problem.constraints) if constrained else 0,
        )
        self.evaluator = evaluator
        self.objective = objective
        self.constrained = constrained

    def _evaluate(self, x: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        results = self.evaluator.evaluate_many(x)
        if self.constrained:
            out["F"] = np.array([self.objective.constrained_value(r) for r in results])
            out["G"] = np.array([self.objective.constraints(r) for r in results])
        else:
            out["F"] = np.array([self.objective.value(r) for r in results])


class GenerationBar(Callback):
    """One tqdm step per generation; keeps the best objective of every generation."""

    def __init__(self, bar: tqdm) -> None:
        super().__init__()
        self.bar = bar
        self.best: list[float] = []

    def notify(self, algorithm: Any) -> None:
        f = float(algorithm.opt.get("F").min())
        self.best.append(f)
        self.bar.update(1)
        self.bar.set_postfix(best=f"{f:.6g}", evals=algorithm.evaluator.n_eval)


@dataclass
class SearchResult:
    """The outcome of one global search and its polish."""

    algorithm: str
    seed: int
    x: list[float]
    f: float
    evaluations: int
    infeasible: int
    generations: int
    best_per_generation: list[float]
    wall_time_s: float
    polished_x: list[float] = field(default_factory=list)
    polished_f: float = math.nan
    polish_evaluations: int = 0
    polish_message: str = ""

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def run_search(
    kind: str,
    evaluator: Evaluator,
    objective: Objective,
    settings: Mapping[str, Any],
    progress: bool,
    label: str,
) -> SearchResult:
    """pymoo GA (the problem's constraints as constraints) or PSO (objective with barrier)."""
    if kind == "GA":
        algorithm: Any = GA(pop_size=settings["pop_size"], eliminate_duplicates=True)
        problem = DesignProblem(evaluator, objective, constrained=True)
    elif kind == "PSO":
        algorithm = PSO(pop_size=settings["pop_size"])
        problem = DesignProblem(evaluator, objective, constrained=False)
    else:
        raise ValueError(f"unknown search {kind!r}")
    before = (evaluator.counts.evaluations, evaluator.counts.infeasible)
    start = time.perf_counter()
    with tqdm(total=settings["n_gen"], desc=label, unit="gen", disable=not progress) as bar:
        callback = GenerationBar(bar)
        res = pymoo_minimize(
            problem,
            algorithm,
            ("n_gen", settings["n_gen"]),
            seed=settings["seed"],
            callback=callback,
            verbose=False,
        )
    x = np.atleast_2d(res.X)[0] if res.X is not None else np.full(problem.n_var, np.nan)
    f = float(np.atleast_1d(res.F)[0]) if res.F is not None else math.nan
    return SearchResult(
        algorithm=kind,
        seed=settings["seed"],
        x=[float(v) for v in x],
        f=f,
        evaluations=evaluator.counts.evaluations - before[0],
        infeasible=evaluator.counts.infeasible - before[1],
        generations=len(callback.best),
        best_per_generation=callback.best,
        wall_time_s=time.perf_counter() - start,
    )


@dataclass
class LocalResult:
    x: list[float]
    f: float
    evaluations: int
    path: list[list[float]]
    message: str
    success: bool


def local_solve(
    evaluator: Evaluator,
    objective: Objective,
    x0: Sequence[float],
    method: str,
    fd_step: float,
    maxiter: int,
    gradient: str = "3-point",
) -> LocalResult:
    """A bounded local solve of `objective` from x0 (the polish after a global search)."""
    before = evaluator.counts.evaluations
    path: list[list[float]] = [[float(v) for v in x0]]

    def fun(x: np.ndarray) -> float:
        return objective.value(evaluator(np.clip(x, lo, hi)))

    def record(xk: Any) -> None:
        path.append([float(v) for v in np.asarray(getattr(xk, "x", xk))])

    lo, hi = objective.problem.bounds.T
    options: dict[str, Any] = {"maxiter": maxiter}
    jac: str | None = None
    if method == "L-BFGS-B":
        # central differences: a forward difference's O(h J'') bias moves the stationary
        # point along the stiff depth directions by more than the tolerance we want
        jac = gradient
        options.update(ftol=1e-15, gtol=1e-12, finite_diff_rel_step=fd_step or None)
    elif method == "Nelder-Mead":
        options.update(xatol=1e-9, fatol=1e-14, adaptive=True)
    res = scipy_minimize(
        fun,
        np.asarray(x0, dtype=float),
        method=method,
        jac=jac,
        bounds=list(zip(lo, hi, strict=True)),
        callback=record,
        options=options,
    )
    x = np.clip(res.x, lo, hi)
    return LocalResult(
        x=[float(v) for v in x],
        f=float(res.fun),
        evaluations=evaluator.counts.evaluations - before,
        path=path,
        message=str(res.message),
        success=bool(res.success),
    )


def polish(
    result: SearchResult,
    evaluator: Evaluator,
    objective: Objective,
    settings: Mapping[str, Any],
) -> None:
    """Refine a global search's best point with a bounded local solve of the true cost."""
    if settings["method"] == "none" or not all(math.isfinite(v) for v in result.x):
        result.polished_x, result.polished_f = list(result.x), objective.value(evaluator(result.x))
        result.polish_message = "no polish"
        return
    local = local_solve(
        evaluator,
        objective,
        result.x,
        settings["method"],
        settings["fd_step"],
        settings["maxiter"],
        settings["gradient"],
    )
    start_f = objective.value(evaluator(result.x))
    if local.f <= start_f:
        result.polished_x, result.polished_f = local.x, local.f
    else:  # never let the polish make things worse
        result.polished_x, result.polished_f = list(result.x), start_f
    result.polish_evaluations = local.evaluations + 1
    result.polish_message = f"{settings['method']}: {local.message}"
