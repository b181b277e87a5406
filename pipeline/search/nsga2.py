"""NSGA-II (pymoo) as an ask/tell loop over a declared problem, with the nondominated archive
of every feasible design evaluated and the archive's hypervolume after every generation.

The loop keeps its whole state in `State` (the algorithm with its random generator, the
archive, the counts, the histories), so a study can save it and continue to the same front.
NSGA-II ranks and crowds in the problem's scaled objective space (log(1 + f/s), increasing),
so dominance and the front are those of the raw objectives.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.repair import Repair
from pymoo.core.termination import Termination
from pymoo.indicators.hv import HV
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.problems.static import StaticProblem
from pymoo.termination.collection import TerminationCollection
from pymoo.termination.default import DefaultMultiObjectiveTermination
from pymoo.termination.max_eval import MaximumFunctionCallTermination
from pymoo.termination.max_gen import MaximumGenerationTermination
from tqdm import tqdm

from ..fmi.backends import Backend
from ..fmi.evaluate import Counts, Evaluation, Evaluator
from .archive import Archive
from .problem import ProblemSpec

CHECKPOINT_VERSION = 5  # of `State`; 3: stored as data (checkpoint.py); 4: refinement;
# 5: densification


@dataclass
class History:
    """The front after every generation (or refinement round): what the figures show."""

    hypervolume: list[float] = field(default_factory=list)
    hypervolume_raw: list[float] = field(default_factory=list)
    front_size: list[int] = field(default_factory=list)
    evaluations: list[int] = field(default_factory=list)
    phase: list[str] = field(default_factory=list)


@dataclass
class State:
    """Everything a resumed run needs. pipeline/search/checkpoint.py stores each field by its type:
    a new field must be plain data (numbers, strings, lists of them, arrays, JSON-like
    dicts, dataclasses of those)."""

    algorithm: Any
    search_hash: str
    archive: Archive
    counts: Counts = field(default_factory=Counts)
    generation: int = 0
    history: History = field(default_factory=History)
    optimization_time_s: float = 0.0
    sessions: int = 1
    refined: bool = False
    refine_rounds: int = 0  # local refinement rounds done
    refine_summary: dict[str, Any] = field(default_factory=dict)
    densify_passes: int = 0  # densification passes done
    densify_summary: dict[str, Any] = field(default_factory=dict)
    version: int = CHECKPOINT_VERSION


def progress_postfix(state: State) -> dict[str, Any]:
    """What a search's progress bar shows after a generation or a refinement round."""
    return {
        "evals": str(state.counts.evaluations),
        "front": len(state.archive.rows),
        "hv": f"{state.history.hypervolume[-1]:.5g}",
    }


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


class SnapToBounds(Repair):
    """Put an offspring's variable that lands within `width` (a fraction of its range) of a
    bound on that bound, with probability `prob`. Pareto sets often lie on faces of the box
    (here k_t = 0 and delta_t at its minimum over much of the front); SBX and polynomial
    mutation only come near a face, never onto it, so without this the search keeps paying
    for the last fraction of a percent that a face gives."""

    def __init__(self, prob: float, width: float) -> None:
        super().__init__()
        self.prob, self.width = prob, width

    def _do(self, problem: Any, X: np.ndarray, random_state: Any = None, **kwargs: Any) -> Any:
        if self.prob <= 0.0 or self.width <= 0.0:
            return X
        rng = random_state if random_state is not None else np.random.default_rng()
        xl, xu = problem.xl, problem.xu
        band = self.width * (xu - xl)
        pick = rng.random(X.shape) < self.prob
        X = np.array(X, dtype=float, copy=True)
        low, high = pick & (X - xl < band), pick & (xu - X < band)
        X[low] = np.broadcast_to(xl, X.shape)[low]
        X[high & ~low] = np.broadcast_to(xu, X.shape)[high & ~low]
        return X


def new_algorithm(
    problem: ProblemSpec,
    settings: Mapping[str, Any],
    termination: Mapping[str, Any],
    sampling: np.ndarray | None = None,
) -> Any:
    """NSGA-II over the problem; `sampling`: the first population's designs (pymoo's
    random sampling when None)."""
    extra = {} if sampling is None else {"sampling": np.asarray(sampling, dtype=float)}
    algorithm = NSGA2(
        pop_size=settings["pop_size"],
        **extra,
        n_offsprings=settings["n_offsprings"] or None,
        crossover=SBX(eta=settings["crossover_eta"], prob=settings["crossover_prob"]),
        mutation=PM(eta=settings["mutation_eta"]),
        repair=SnapToBounds(settings["snap_prob"], settings["snap_width"]),
        eliminate_duplicates=True,
    )
    algorithm.setup(
        problem.pymoo(), termination=make_termination(termination), seed=settings["seed"]
    )
    return algorithm


def max_generations(settings: Mapping[str, Any], termination: Mapping[str, Any]) -> int:
    n = termination["n_gen"]
    if termination["n_eval"] > 0:
        per_gen = settings["n_offsprings"] or settings["pop_size"]
        n = min(n, 1 + math.ceil(max(0, termination["n_eval"] - settings["pop_size"]) / per_gen))
    return n


class FrontTracker:
    """Rows for the archive and the hypervolume of the archive, for any phase of a search."""

    def __init__(
        self,
        problem: ProblemSpec,
        columns: Sequence[str],
        reference: Sequence[float],
        penalty: float,
        rejected_violation: float,
    ) -> None:
        self.problem = problem
        self.columns = tuple(columns)
        self.extra = tuple(columns[len(problem.names) + len(problem.objectives) :])
        ref = np.asarray(reference, dtype=float)
        self.hv = HV(ref_point=problem.scaled(ref))
        self.hv_raw = HV(ref_point=ref)
        self.penalty = penalty
        self.rejected_violation = rejected_violation

    def new_archive(self) -> Archive:
        return Archive(self.columns, len(self.problem.names), len(self.problem.objectives))

    def row(self, e: Evaluation) -> list[float]:
        f = self.problem.objective_values(e)
        return [*e.design, *f, *(e.values.get(n, math.nan) for n in self.extra)]

    def arrays(self, results: Sequence[Evaluation]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(feasible mask, F in the scaled space, G) of a batch, as pymoo sees them."""
        feasible = np.array([e.feasible for e in results], dtype=bool)
        n_obj = len(self.problem.objectives)
        raw = np.array(
            [
                self.problem.objective_values(e) if ok else np.full(n_obj, self.penalty)
                for e, ok in zip(results, feasible, strict=True)
            ],
            dtype=float,
        ).reshape(len(results), n_obj)
        g = np.array(
            [self.problem.violations(e, self.rejected_violation) for e in results], dtype=float
        ).reshape(len(results), len(self.problem.constraints))
        return feasible, self.problem.scaled(raw), g

    def record(self, state: State, results: Sequence[Evaluation], phase: str) -> None:
        """Count a batch, add its feasible designs to the archive, extend the history."""
        state.counts.add(results)
        rows = [self.row(e) for e in results if e.feasible]
        if rows:
            state.archive.add(np.array(rows, dtype=float))
        self.snapshot(state, phase)

    def snapshot(self, state: State, phase: str) -> None:
        front = state.archive.F
        h = state.history
        h.hypervolume.append(float(self.hv(self.problem.scaled(front))) if len(front) else 0.0)
        h.hypervolume_raw.append(float(self.hv_raw(front)) if len(front) else 0.0)
        h.front_size.append(len(front))
        h.evaluations.append(state.counts.evaluations)
        h.phase.append(phase)


def optimize(
    state: State,
    ev: Evaluator,
    tracker: FrontTracker,
    *,
    progress: bool,
    total_generations: int,
    backend: Backend | None = None,
    chunk_size: int | None = None,
    checkpoint: Callable[[State], None] | None = None,
    every: int = 0,
    on_generation: Callable[[State], None] | None = None,
) -> State:
    """Run NSGA-II (ask/tell) from `state` until its termination; returns the state."""
    algorithm = state.algorithm
    start = time.perf_counter()
    with tqdm(
        total=total_generations,
        initial=state.generation,
        desc="NSGA-II",
        unit="gen",
        disable=not progress,
    ) as bar:
        while algorithm.has_next():
            pop = algorithm.ask()
            results = ev.evaluate_many(pop.get("X"), backend=backend, chunk_size=chunk_size)
            _, f, g = tracker.arrays(results)
            algorithm.evaluator.eval(StaticProblem(algorithm.problem, F=f, G=g), pop)
            algorithm.tell(infills=pop)
            state.generation += 1
            tracker.record(state, results, "NSGA-II")
            state.optimization_time_s += time.perf_counter() - start
            start = time.perf_counter()
            if checkpoint is not None and every and state.generation % every == 0:
                checkpoint(state)
            bar.update(1)
            bar.set_postfix(progress_postfix(state))
            if on_generation is not None:
                on_generation(state)
    return state


def population_front(state: State) -> np.ndarray:
    """Indices (into the archive's rows) of the last NSGA-II population's nondominated
    designs: a spread-out subset of the front, thinned by crowding (the archive is dense)."""
    opt = state.algorithm.opt
    if opt is None or len(opt) == 0:
        return np.empty(0, dtype=int)
    x = np.asarray(opt.get("X"), dtype=float)
    designs = state.archive.X
    same = np.all(designs[:, None, :] == x[None, :, :], axis=2)
    return np.flatnonzero(np.any(same, axis=1))
