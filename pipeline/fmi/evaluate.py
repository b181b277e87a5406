"""Designs -> outputs through an FMU, one design or a whole batch.

An `Evaluator` knows the FMU, the names of the design variables (e.g. k_b, k_t), the
parameters held fixed (weights, depths, ...), the outputs to read and the feasibility `Rule`
(pipeline/fmi/rule.py). Calling it on a design runs one `doStep` over the horizon on this
process's reused FMU instance and returns an `Evaluation`: every output read by name, whether
the FMU computed them, and whether the design is feasible under the rule. A design the FMU
rejects is infeasible with the FMU's reason kept; an infeasible design is a value, never an
exception.

`evaluate_many` spreads a batch over a `Backend` (pipeline/fmi/backends.py): `SerialBackend`
(this process), `PoolBackend` (a fork process pool, one FMU instance per worker process) or
`DaskBackend` (a Dask cluster: a scheduler address, or a `LocalCluster`). A backend only has
to map a picklable function over batches of designs (`map_batches`). Every evaluation
resets the instance, so the numbers do not depend on the backend, the number of workers or
the chunking, and a batch evaluated again gives bitwise the same results.

That is what makes the backends survive a lost worker: `PoolBackend` replaces a pool whose
worker died (kill -9, the out-of-memory killer, a crash) and evaluates again only the
batches whose results had not come back; Dask's scheduler does the same for a worker that
dies or leaves. Losses beyond a bound (a batch that kills every worker it reaches) are a
`WorkerLostError` that says what happened.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from tqdm import tqdm

from .backends import Backend, make_backend, resolve_workers
from .failures import words
from .fmu import FMUError, extracted, process_instance
from .rule import Rule

T = TypeVar("T")
R = TypeVar("R")


@dataclass(frozen=True)
class Evaluation:
    """One design's outputs by name (NaN where the FMU did not compute them)."""

    design: tuple[float, ...]
    values: Mapping[str, float]
    ran: bool  # the FMU computed the outputs over the whole horizon
    feasible: bool  # ... and the rule holds
    reason: str = ""
    #: what kind of failure, without the numbers: the FMU's failure category in words
    #: (pipeline/fmi/failures.py), or the rule that failed
    kind: str = ""
    #: the constraint outputs at the start (after initialisation): what is known of a design
    #: whose run failed (e.g. Omega, a property of the design, not of the run)
    initial: Mapping[str, float] = field(default_factory=dict)

    def __getstate__(self) -> dict[str, Any]:
        return dict(self.__dict__)

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    def value(self, name: str, penalty: float = math.inf) -> float:
        """Output `name`, or `penalty` for an infeasible design (what an optimizer sees)."""
        return float(self.values[name]) if self.feasible else penalty

    def as_dict(self) -> dict[str, Any]:
        return {
            "design": list(self.design),
            **{k: float(v) for k, v in self.values.items()},
            "ran": self.ran,
            "feasible": self.feasible,
            "reason": self.reason,
            "kind": self.kind,
        }


@dataclass(frozen=True)
class EvaluatorSpec:
    """Everything a worker process needs to evaluate designs (small and picklable)."""

    fmu_path: str
    names: tuple[str, ...]
    fixed: tuple[tuple[str, float], ...]
    stop_time: float
    tolerance: float | None
    outputs: tuple[str, ...]
    rule: Rule

    def parameters(self, design: Sequence[float]) -> dict[str, float]:
        if len(design) != len(self.names):
            raise ValueError(f"a design has {len(self.names)} values {self.names}, got {design!r}")
        params = dict(self.fixed)
        params.update(zip(self.names, (float(v) for v in design), strict=True))
        return params


def evaluate_one(spec: EvaluatorSpec, design: Sequence[float]) -> Evaluation:
    """One design on this process's FMU instance; FMU errors become infeasible results."""
    inst = process_instance(spec.fmu_path)
    values = dict.fromkeys(spec.outputs, math.nan)
    initial: dict[str, float] = {}
    point = tuple(float(v) for v in design)
    watched = [c.output for c in spec.rule.constraints]
    try:
        inst.start(spec.parameters(point), spec.tolerance, stop_time=spec.stop_time)
        if watched:
            initial = dict(zip(watched, (float(v) for v in inst.get(watched)), strict=True))
        inst.step(spec.stop_time)
        got = inst.get(list(spec.outputs))
        values.update(zip(spec.outputs, (float(v) for v in got), strict=True))
    except FMUError as err:
        reason = _short_reason(str(err))
        return Evaluation(
            point, values, False, False, reason, kind=words(err.category), initial=initial
        )
    ok, kind, why = spec.rule.verdict(values)
    return Evaluation(point, values, True, ok, why, kind=kind, initial=initial)


def _short_reason(message: str) -> str:
    """The FMU's own words: drop the 'ZeroDynamics: doStep ... failed: [ERROR]' prefix."""
    text = message.split(" failed: ", 1)[-1]
    return text.removeprefix("[ERROR] ").strip()


def evaluate_batch(spec: EvaluatorSpec, designs: Sequence[Sequence[float]]) -> list[Evaluation]:
    """A batch of designs in one process (the unit of work a backend ships to a worker)."""
    return [evaluate_one(spec, d) for d in designs]


PROGRESS_SLICES = 20  # progress updates of a long evaluate_on (each waits for its slowest batch)


def batch_size(n: int, workers: int) -> int:
    """Designs per batch: a few batches per worker balance the load; one when serial."""
    return n if workers <= 1 else max(1, math.ceil(n / (4 * workers)))


def evaluate_on(
    backend: Backend,
    spec: EvaluatorSpec,
    points: Sequence[Sequence[float]],
    progress: str = "",
    chunk_size: int | None = None,
) -> list[Evaluation]:
    """`points` evaluated on `backend` in order, `chunk_size` designs a batch or a few
    batches per worker (no counting: `Evaluator.evaluate_many` counts).

    With a `progress` label, in PROGRESS_SLICES slices with a progress bar (and an estimate
    of the time left) after each; every point is evaluated on a reset instance, so the
    numbers do not depend on how the points are sliced or batched."""
    slices = PROGRESS_SLICES if progress and len(points) >= PROGRESS_SLICES else 1
    per_slice = math.ceil(len(points) / slices)
    out: list[Evaluation] = []
    with tqdm(total=len(points), desc=progress, unit="design", disable=slices == 1) as bar:
        for part in chunks(points, per_slice) if points else []:
            size = chunk_size or batch_size(len(part), backend.workers)
            batches = backend.map_batches(partial(evaluate_batch, spec), chunks(part, size))
            out += [e for batch in batches for e in batch]
            bar.update(len(part))
    return out


def chunks(items: Sequence[T], size: int) -> list[list[T]]:
    return [list(items[i : i + size]) for i in range(0, len(items), size)]


# ----------------------------------------------------------------------------- evaluator


@dataclass
class Counts:
    evaluations: int = 0
    infeasible: int = 0
    reasons: dict[str, int] = field(default_factory=dict)

    def add(self, results: Iterable[Evaluation]) -> None:
        for r in results:
            self.evaluations += 1
            if not r.feasible:
                self.infeasible += 1
                # group reasons by their kind, not by the exact time/x where they happened
                self.reasons[r.kind] = self.reasons.get(r.kind, 0) + 1


class Evaluator:
    """Designs -> `Evaluation`s through an FMU (serial, pool, or any backend).

    `names` are the FMU parameters that make up a design vector, in order; `fixed` sets
    other FMU parameters (weights, depths, the reference) for every evaluation. A design is
    a sequence of len(names) numbers or a mapping name -> value. `outputs` are read after the
    run (default: all the FMU's outputs); `rule` decides feasibility (default: the FMU ran).
    """

    def __init__(
        self,
        fmu_path: str | Path,
        names: Sequence[str],
        fixed: Mapping[str, float] | None = None,
        *,
        stop_time: float | None = None,
        tolerance: float | None = None,
        workers: int = 1,
        chunk_size: int | None = None,
        outputs: Sequence[str] | None = None,
        rule: Rule | None = None,
    ) -> None:
        fmu = extracted(fmu_path)  # extract once, here, before any worker is forked
        fixed = dict(fixed or {})
        rule = rule or Rule(objectives=())
        outputs = tuple(dict.fromkeys([*(outputs or fmu.outputs), *rule.outputs()]))
        fmu.refs([*names, *fixed, *outputs])  # unknown names fail now, naming the known ones
        overlap = set(names) & set(fixed)
        if overlap:
            raise ValueError(f"{sorted(overlap)} are both design variables and fixed")
        self.fmu = fmu
        self.spec = EvaluatorSpec(
            fmu_path=str(fmu.path),
            names=tuple(names),
            fixed=tuple(sorted((k, float(v)) for k, v in fixed.items())),
            stop_time=float(
                stop_time if stop_time is not None else fixed.get("T_r", fmu.default_stop)
            ),
            tolerance=tolerance,
            outputs=outputs,
            rule=rule,
        )
        self.workers = workers
        self.chunk_size = chunk_size
        self.counts = Counts()
        self._backends: dict[int, Backend] = {}

    @property
    def names(self) -> tuple[str, ...]:
        return self.spec.names

    def _vector(
        self, design: Sequence[float] | Mapping[str, float] | np.ndarray
    ) -> tuple[float, ...]:
        if isinstance(design, Mapping):
            missing = [n for n in self.names if n not in design]
            extra = [n for n in design if n not in self.names]
            if missing or extra:
                raise ValueError(
                    f"design keys must be {self.names}; missing {missing}, extra {extra}"
                )
            return tuple(float(design[n]) for n in self.names)
        return tuple(float(v) for v in np.asarray(design, dtype=float).ravel())

    def __call__(self, design: Sequence[float] | Mapping[str, float] | np.ndarray) -> Evaluation:
        result = evaluate_one(self.spec, self._vector(design))
        self.counts.add([result])
        return result

    def backend(self, workers: int | None = None) -> Backend:
        n = resolve_workers(self.workers if workers is None else workers)
        if n not in self._backends:
            self._backends[n] = make_backend(n)
        return self._backends[n]

    def evaluate_many(
        self,
        designs: Iterable[Sequence[float] | Mapping[str, float]] | np.ndarray,
        workers: int | None = None,
        *,
        backend: Backend | None = None,
        chunk_size: int | None = None,
    ) -> list[Evaluation]:
        """Evaluate a batch, in order. `backend` (e.g. a Dask one) overrides `workers`."""
        points = [self._vector(d) for d in designs]
        if not points:
            return []
        be = backend or self.backend(workers)
        results = evaluate_on(be, self.spec, points, chunk_size=chunk_size or self.chunk_size)
        self.counts.add(results)
        return results

    def close(self) -> None:
        for be in self._backends.values():
            be.close()
        self._backends.clear()

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def as_arrays(results: Sequence[Evaluation]) -> dict[str, np.ndarray]:
    """Column arrays (design, each output, feasible) of a list of evaluations."""
    out: dict[str, np.ndarray] = {"design": np.array([r.design for r in results], dtype=float)}
    names = list(dict.fromkeys(n for r in results for n in r.values))
    for name in names:
        out[name] = np.array([r.values.get(name, math.nan) for r in results], dtype=float)
    out["feasible"] = np.array([r.feasible for r in results], dtype=bool)
    return out
