"""Where batches of designs are evaluated: a `Backend` maps a picklable function over batches.

`SerialBackend` (this process), `PoolBackend` (a fork process pool, one FMU instance per
worker process) or `DaskBackend` (a Dask cluster: a scheduler address, or a `LocalCluster`).
`PoolBackend` replaces a pool whose worker died (kill -9, the out-of-memory killer, a crash)
and evaluates again only the batches whose results had not come back; Dask's scheduler does
the same for a worker that dies or leaves. Losses beyond a bound (a batch that kills every
worker it reaches) are a `WorkerLostError` that says what happened. What is evaluated is
pipeline/fmi/evaluate.py's.
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import CancelledError, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from functools import partial
from typing import Any, Protocol, TypeVar

T = TypeVar("T")
R = TypeVar("R")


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


def resolve_workers(workers: int) -> int:
    """A config's `workers`: 0 means one per CPU."""
    return (os.cpu_count() or 1) if workers == 0 else workers


def make_backend(workers: int) -> Backend:
    """workers <= 1: this process; otherwise a fork pool (0 means one per CPU)."""
    workers = resolve_workers(workers)
    return SerialBackend() if workers <= 1 else PoolBackend(workers)
