"""Designs -> outputs through an FMU, one design or a whole batch.

An `Evaluator` knows the FMU, the names of the design variables (e.g. k_b, k_t), the
parameters held fixed (weights, depths, ...), the outputs to read and the feasibility `Rule`
(pipeline/search/rule.py). Calling it on a design runs one `doStep` over the horizon on this
process's reused FMU instance and returns an `Evaluation`: every output read by name, whether
the FMU computed them, and whether the design is feasible under the rule. A design the FMU
rejects is infeasible with the FMU's reason kept; an infeasible design is a value, never an
exception.

`evaluate_many` spreads a batch over a `Backend`: `SerialBackend` (this process),
`PoolBackend` (a fork process pool, one FMU instance per worker process) or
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
import multiprocessing
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import CancelledError, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np
from tqdm import tqdm

from ..search.rule import Rule
from .failures import words
from .fmu import FMUError, extracted, process_instance

TRAJECTORY_OUTPUTS = ("x", "xdot", "tau", "r_x", "r_xdot")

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
) -> list[Evaluation]:
    """`points` evaluated on `backend` in order, a few batches per worker (no counting).

    With a `progress` label, in PROGRESS_SLICES slices with a progress bar (and an estimate
    of the time left) after each; every point is evaluated on a reset instance, so the
    numbers do not depend on how the points are sliced or batched."""
    slices = PROGRESS_SLICES if progress and len(points) >= PROGRESS_SLICES else 1
    per_slice = math.ceil(len(points) / slices)
    out: list[Evaluation] = []
    with tqdm(total=len(points), desc=progress, unit="design", disable=slices == 1) as bar:
        for part in chunks(points, per_slice) if points else []:
            size = batch_size(len(part), backend.workers)
            batches = backend.map_batches(partial(evaluate_batch, spec), chunks(part, size))
            out += [e for batch in batches for e in batch]
            bar.update(len(part))
    return out


def trajectory(spec: EvaluatorSpec, design: Sequence[float], n_steps: int) -> dict[str, np.ndarray]:
    """x, xdot, tau, r_x, r_xdot (and time) at n_steps + 1 points of [0, T_r], and the errors
    eps1 = x - r_x, eps2 = xdot - r_xdot of the paper's cost."""
    inst = process_instance(spec.fmu_path)
    tr = inst.trajectory(
        spec.parameters(design),
        spec.stop_time,
        spec.stop_time / n_steps,
        list(TRAJECTORY_OUTPUTS),
        spec.tolerance,
    )
    tr["eps1"] = tr["x"] - tr["r_x"]
    tr["eps2"] = tr["xdot"] - tr["r_xdot"]
    return tr


# ----------------------------------------------------------------------------- backends


class Backend(Protocol):
    """Maps a picklable function over batches; results come back in the batches' order."""

    workers: int

    def map_batches(
        self, fn: Callable[[list[T]], list[R]], batches: list[list[T]]
    ) -> list[list[R]]: ...

    def close(self) -> None: ...


class SerialBackend:
    workers = 1

    def map_batches(
        self, fn: Callable[[list[T]], list[R]], batches: list[list[T]]
    ) -> list[list[R]]:
        return [fn(b) for b in batches]

    def close(self) -> None:
        pass


class WorkerLostError(RuntimeError):
    """Worker processes kept dying while evaluating: the evaluations stopped. The message
    says which workers died and how (signal or exit code)."""


def _init_pool_worker(parent: int) -> None:
    """Pool worker initializer. Ctrl-C reaches the whole process group: the parent handles
    it (and shuts the pool down), the workers finish their batch instead of dying mid-way.
    A parent killed with SIGKILL cannot shut the pool down, and its workers would wait on
    the task queue forever (they hold its write end too): they exit when it is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


_SIGNAL_CAUSES = {
    "SIGKILL": "kill -9, or the kernel's out-of-memory killer (see dmesg)",
    "SIGSEGV": "a crash in native code, e.g. the FMU",
    "SIGABRT": "an abort in native code, e.g. the FMU",
}


def describe_exit(code: int | None) -> str:
    """How a process ended, from its exit code (negative: the signal that killed it)."""
    if code is None:
        return "still running"
    if code >= 0:
        return f"exited with code {code}"
    try:
        return f"killed by {signal.Signals(-code).name}"
    except ValueError:
        return f"killed by signal {-code}"


class PoolBackend:
    """A fork process pool (`concurrent.futures.ProcessPoolExecutor`), created on first use
    and kept until `close()`.

    Fork (not spawn): workers inherit the extracted FMU and the imported modules, and build
    their own FMU instance on first use (`process_instance`, pid-checked, so the workers of
    a replacement pool build theirs too).

    A worker that dies (SIGKILL, a crash) breaks the pool: every batch not yet returned
    fails with BrokenProcessPool (multiprocessing.Pool would wait forever instead). The
    results that did come back are kept; the pool is replaced and only the missing batches
    are evaluated again, bitwise the same since every evaluation resets its instance. After
    `max_rebuilds` replacements within one `map_batches` call it gives up with a
    `WorkerLostError` naming the workers and how they died. `rebuilds` and `rerun` count the
    replacements and the batches evaluated again over the backend's life.
    """

    def __init__(self, workers: int, *, max_rebuilds: int = 3) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        if max_rebuilds < 0:
            raise ValueError(f"max_rebuilds must be >= 0, got {max_rebuilds}")
        self.workers = workers
        self.max_rebuilds = max_rebuilds
        self.rebuilds = 0
        self.rerun = 0
        self._pool: ProcessPoolExecutor | None = None

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("fork"),
                initializer=_init_pool_worker,
                initargs=(os.getpid(),),
            )
        return self._pool

    def pids(self) -> list[int]:
        """The worker processes of the current pool (none before its first batch)."""
        return sorted(getattr(self._pool, "_processes", None) or ())

    def map_batches(
        self, fn: Callable[[list[T]], list[R]], batches: list[list[T]]
    ) -> list[list[R]]:
        results: list[list[R] | None] = [None] * len(batches)
        missing = list(range(len(batches)))
        losses: list[str] = []
        while missing:
            pool = self._executor()
            futures: dict[Future[list[R]], int] = {}
            broken = False
            try:
                for i in missing:
                    futures[pool.submit(fn, batches[i])] = i
            except BrokenProcessPool:  # a worker died while the pool was idle
                broken = True
            wait(futures)
            for future, i in futures.items():
                err = future.exception()
                if err is None:
                    results[i] = future.result()
                elif isinstance(err, BrokenProcessPool):
                    broken = True
                else:
                    raise err  # the function itself failed: not a lost worker
            missing = [i for i in missing if results[i] is None]
            if not broken:
                continue
            losses.append(self._discard_broken_pool())
            if len(losses) > self.max_rebuilds:
                text = "; ".join(losses)
                causes = [f"{k}: {v}" for k, v in _SIGNAL_CAUSES.items() if k in text]
                raise WorkerLostError(
                    f"the process pool lost workers {len(losses)} times in a row ({text}); "
                    f"{len(missing)} of {len(batches)} batches have no result after "
                    f"{self.max_rebuilds} new pools" + (f" ({'; '.join(causes)})" if causes else "")
                )
            self.rebuilds += 1
            self.rerun += len(missing)
            print(
                f"process pool: {losses[-1]}; evaluating {len(missing)} of {len(batches)} "
                f"batches again on new pool {len(losses)} of at most {self.max_rebuilds}",
                file=sys.stderr,
            )
        return [r for r in results if r is not None]

    def _discard_broken_pool(self) -> str:
        """Shut the broken pool down; which workers died, and how."""
        pool, self._pool = self._pool, None
        assert pool is not None
        processes = dict(getattr(pool, "_processes", None) or {})
        pool.shutdown(wait=True, cancel_futures=True)
        codes = {pid: p.exitcode for pid, p in processes.items()}
        # the pool terminates (SIGTERM) the survivors of a broken pool itself
        dead = {pid: c for pid, c in codes.items() if c is not None and c != -signal.SIGTERM}
        shown = dead or codes
        if not shown:
            return "a worker process died"
        return ", ".join(f"worker {pid} {describe_exit(c)}" for pid, c in shown.items())

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


_WORKER_LOCK = threading.Lock()


def _one_at_a_time(fn: Callable[[list[T]], list[R]], batch: list[T]) -> list[R]:
    """A Dask task: a worker with several threads shares one FMU instance, so take turns."""
    with _WORKER_LOCK:
        return fn(batch)


class DaskBackend:
    """Batches as Dask tasks (one task per batch: ~5 ms scheduler overhead each, so make
    the batches large) on the cluster at `address`, or on a `LocalCluster` of
    `local_workers` single-threaded worker processes when the address is "local".

    address None means the environment variable DASK_SCHEDULER, and "local" if that is unset
    or empty. Workers of a remote cluster need this package installed and the FMU file at
    the same path (a shared file system); each worker process extracts it once. A
    LocalCluster keeps its scratch files and its workers' temporary files in a temporary
    folder that `close()` removes (even those of a worker that was killed).
    """

    def __init__(self, address: str | None = None, *, local_workers: int = 2) -> None:
        import dask
        from distributed import Client, LocalCluster

        if address is None:
            address = os.environ.get("DASK_SCHEDULER", "")
        self.address = address.strip() or "local"
        self._cluster: Any = None
        self._scratch: str | None = None
        self._dask_config: Any = None
        if self.address == "local":
            if local_workers < 1:
                raise ValueError(f"local_workers must be >= 1, got {local_workers}")
            # Dask writes dask-scratch-space into the temp folder unless told otherwise
            self._scratch = tempfile.mkdtemp(prefix="synergy-dask-")
            self._dask_config = dask.config.set({"temporary-directory": self._scratch})
            self._cluster = LocalCluster(
                n_workers=local_workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                local_directory=self._scratch,
                # the workers' temporary files (their extracted FMU) go there too: a worker
                # that is killed cannot remove its own, close() removes the folder
                env={"TMPDIR": self._scratch},
            )
            self.client = Client(self._cluster)
        else:
            self.client = Client(self.address)
        self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))

    def map_batches(
        self, fn: Callable[[list[T]], list[R]], batches: list[list[T]]
    ) -> list[list[R]]:
        """One task per batch, gathered in order. A worker that dies or leaves: the
        scheduler runs its tasks again elsewhere (and recomputes results it held that were
        not gathered yet); `fn` is deterministic, so the results do not change. A task on
        which `distributed.scheduler.allowed-failures` (3) workers died, or a lost scheduler,
        is a `WorkerLostError`."""
        from distributed import KilledWorker

        futures = self.client.map(partial(_one_at_a_time, fn), batches, pure=False)
        try:
            return self.client.gather(futures)
        except KilledWorker as err:
            raise WorkerLostError(f"Dask workers kept dying on a batch of designs: {err}") from err
        except CancelledError as err:
            raise WorkerLostError(
                f"the Dask tasks were cancelled ({err}); is the scheduler at {self.address} "
                "still running?"
            ) from err

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None
        if self._dask_config is not None:
            self._dask_config.__exit__(None, None, None)
            self._dask_config = None
        if self._scratch is not None:
            shutil.rmtree(self._scratch, ignore_errors=True)
            self._scratch = None


def make_backend(workers: int) -> Backend:
    """workers <= 1: this process; otherwise a fork pool (0 means one per CPU)."""
    if workers == 0:
        workers = os.cpu_count() or 1
    return SerialBackend() if workers <= 1 else PoolBackend(workers)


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
        n = self.workers if workers is None else workers
        if n == 0:
            n = os.cpu_count() or 1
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
        size = chunk_size or self.chunk_size or batch_size(len(points), be.workers)
        batches = be.map_batches(partial(evaluate_batch, self.spec), chunks(points, size))
        results = [r for batch in batches for r in batch]
        self.counts.add(results)
        return results

    def trajectory(
        self, design: Sequence[float] | Mapping[str, float] | np.ndarray, n_steps: int = 458
    ) -> dict[str, np.ndarray]:
        return trajectory(self.spec, self._vector(design), n_steps)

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
