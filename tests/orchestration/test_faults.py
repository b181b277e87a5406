"""Faults in long studies (issue 12, item 6): a pool worker killed with SIGKILL, a Dask
worker killed and another one stopped, workers that keep dying. The study either finishes
with exactly the front of an undisturbed run, or stops with a clear message and resumes to
it; nothing already computed is lost, and a batch evaluated again gives bitwise the same
numbers.

The studies are the reduced Pareto run of test_pareto.py (population 60, 30 generations).
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from reduced_pareto import GENS, NSGA_EVALS, POP, read_front, reduced, write_config

from pipeline import cli
from pipeline.fmi import evaluate as evaluate_module
from pipeline.fmi.backends import PoolBackend, WorkerLostError
from pipeline.fmi.evaluate import Evaluator, as_arrays, chunks, evaluate_batch
from pipeline.paths import fmu_path
from pipeline.studies import pareto

NAMES = ("k_b", "k_t", "delta_b", "delta_t")


@pytest.fixture(scope="module")
def undisturbed(tmp_path_factory):
    """The reduced study on the fork pool of 2, nothing killed: the reference."""
    root = tmp_path_factory.mktemp("undisturbed")
    out = root / "out"
    summary = pareto.run(write_config(root / "c.toml", reduced(out)))
    return {"summary": summary, "front": read_front(out)}


def assert_same_study(out: Path, summary: dict, undisturbed: dict) -> None:
    """Bitwise the undisturbed front, hypervolume history and counts."""
    pd.testing.assert_frame_equal(read_front(out), undisturbed["front"], check_exact=True)
    ref = undisturbed["summary"]
    assert summary["hypervolume"]["history"] == ref["hypervolume"]["history"]
    assert summary["evaluations"] == ref["evaluations"]  # none counted twice
    assert summary["hypervolume"]["evaluations_history"][GENS - 1] == NSGA_EVALS
    assert summary["infeasible_reasons"] == ref["infeasible_reasons"]


# ----------------------------------------------------------------------------- /proc


def children() -> list[int]:
    """This process's forked children (pool workers: same command line), from /proc."""
    me = os.getpid()
    cmdline = Path(f"/proc/{me}/cmdline").read_bytes()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == me and (entry / "cmdline").read_bytes() == cmdline:
                found.append(int(entry.name))
        except (OSError, ValueError, IndexError):
            continue  # gone meanwhile
    return found


def process_state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return "gone"


class BusyWorkerKiller(threading.Thread):
    """SIGKILLs the first pool worker seen running (state R: it holds a batch)."""

    def __init__(self, timeout: float = 20.0) -> None:
        super().__init__(daemon=True)
        self.timeout = timeout
        self.killed: int | None = None

    def run(self) -> None:
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            for pid in children():
                if process_state(pid) == "R":
                    os.kill(pid, signal.SIGKILL)
                    self.killed = pid
                    return
            time.sleep(0.0002)


# ----------------------------------------------------------------------------- batch functions
# module level, so that the pool can pickle them by reference


def die_once(marker: str, spec, designs):
    """evaluate_batch, except that the first call to see `marker` missing creates it and
    SIGKILLs its own process, holding the batch."""
    try:
        os.close(os.open(marker, os.O_CREAT | os.O_EXCL))
    except FileExistsError:
        return evaluate_batch(spec, designs)
    os.kill(os.getpid(), signal.SIGKILL)
    raise AssertionError("unreachable")


def always_die(batch):
    os.kill(os.getpid(), signal.SIGKILL)


def fail(batch):
    raise ValueError(f"a bug in the batch function ({batch})")


ARMED = Path(tempfile.gettempdir()) / f"synergy-armed-{os.getpid()}"


def deadly_when_armed(spec, designs):
    """evaluate_batch, or SIGKILL of the worker while the file ARMED exists."""
    if ARMED.exists():
        os.kill(os.getpid(), signal.SIGKILL)
    return evaluate_batch(spec, designs)


# ----------------------------------------------------------------------------- the pool


def test_pool_evaluates_again_only_the_lost_batches_bitwise(tmp_path, monkeypatch, capsys):
    """A worker SIGKILLed while holding a batch: the batches that came back are kept, the
    others are evaluated on a new pool, and every number equals the serial run bit for bit
    (NaN where the FMU could not compute); the new workers build their own FMU instance
    from the parent's extracted FMU (nothing left in the temp folder)."""
    private = tmp_path / "tmpdir"  # /tmp is shared with other users of the machine
    private.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(private))
    rng = np.random.default_rng(11)
    designs = rng.uniform([0, 0, 0.01, 0.01], [1, 1, 0.03, 0.03], size=(80, 4))

    def leftovers() -> set[Path]:
        return set(private.iterdir())

    with Evaluator(fmu_path("ZeroDynamics"), NAMES, tolerance=1e-9) as ev:
        serial = evaluate_batch(ev.spec, [tuple(d) for d in designs])
        before = leftovers()
        pool = PoolBackend(2)
        try:
            batches = chunks([tuple(d) for d in designs], 5)
            pool.map_batches(partial(evaluate_batch, ev.spec), batches[:2])  # pool is up
            first = pool.pids()
            marker = str(tmp_path / "died")
            got = pool.map_batches(partial(die_once, marker, ev.spec), batches)
            assert Path(marker).exists()
            assert (pool.rebuilds, 1 <= pool.rerun <= len(batches)) == (1, True)
            assert set(pool.pids()).isdisjoint(first) and len(pool.pids()) == 2
        finally:
            pool.close()
        assert leftovers() == before
    again = [r for batch in got for r in batch]
    a, b = as_arrays(serial), as_arrays(again)
    assert int((~a["feasible"]).sum()) >= 1
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert [r.reason for r in again] == [r.reason for r in serial]
    err = capsys.readouterr().err
    assert "killed by SIGKILL" in err and "batches again on new pool 1 of at most 3" in err


def test_pool_gives_up_after_bounded_rebuilds_with_the_cause():
    pool = PoolBackend(2, max_rebuilds=2)
    try:
        t = time.perf_counter()
        with pytest.raises(WorkerLostError) as info:
            pool.map_batches(always_die, [[1], [2], [3]])
        assert time.perf_counter() - t < 20
        text = str(info.value)
        assert "lost workers 3 times in a row" in text and "after 2 new pools" in text
        assert "killed by SIGKILL" in text and "out-of-memory killer" in text
        assert pool.rebuilds == 2
        # the backend is usable again afterwards
        assert pool.map_batches(sum, [[1, 2], [3]]) == [3, 3]
    finally:
        pool.close()


def test_an_error_in_the_batch_function_is_not_a_lost_worker():
    pool = PoolBackend(2)
    try:
        with pytest.raises(ValueError, match="a bug in the batch function"):
            pool.map_batches(fail, [[1], [2]])
        assert pool.rebuilds == 0 and len(pool.pids()) == 2
    finally:
        pool.close()


def test_pool_workers_exit_when_their_parent_is_killed(tmp_path):
    """kill -9 of the study's own process (what RESUME=1 is for) must not leave its pool
    workers waiting on the task queue forever: they exit within a second or so."""
    code = (
        "import os, signal\n"
        "from pipeline.fmi.backends import PoolBackend\n"
        "pool = PoolBackend(2)\n"
        "assert pool.map_batches(sum, [[1], [2]]) == [1, 2]\n"
        "print(*pool.pids(), flush=True)\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    root = Path(__file__).resolve().parents[2]
    log = tmp_path / "pids"
    with open(log, "w") as f:  # a file, not a pipe: the workers would hold a pipe open
        done = subprocess.run([sys.executable, "-c", code], cwd=root, stdout=f, timeout=60)
    assert done.returncode == -signal.SIGKILL
    pids = [int(p) for p in log.read_text().split()]
    assert len(pids) == 2
    deadline = time.monotonic() + 10
    try:
        while time.monotonic() < deadline and any(
            process_state(p) not in ("gone", "Z") for p in pids
        ):
            time.sleep(0.05)
        assert all(process_state(p) in ("gone", "Z") for p in pids)  # Z: exited, not reaped
    finally:
        for p in pids:  # a failed run: no orphan left behind (checked to be ours)
            with contextlib.suppress(OSError):
                if b"PoolBackend" in Path(f"/proc/{p}/cmdline").read_bytes():
                    os.kill(p, signal.SIGKILL)


def test_pool_study_with_a_worker_killed_mid_run_gives_the_same_front(
    undisturbed, tmp_path, capsys
):
    """kill -9 of a busy pool worker (found by a /proc scan of our children) in generation
    11 of 30: the study finishes with the undisturbed front, bit for bit."""
    out = tmp_path / "killed"
    killer = BusyWorkerKiller()

    def on_generation(state: pareto.State) -> None:
        if state.generation == 10:
            killer.start()

    summary = pareto.run(
        write_config(tmp_path / "c.toml", reduced(out)), on_generation=on_generation
    )
    killer.join()
    assert killer.killed is not None, "no pool worker was seen busy"
    err = capsys.readouterr().err
    assert f"process pool: worker {killer.killed} killed by SIGKILL" in err
    assert_same_study(out, summary, undisturbed)


def test_pool_study_stops_clearly_when_workers_keep_dying_and_resumes_to_the_front(
    undisturbed, tmp_path, monkeypatch, capsys
):
    """From generation 11 every worker dies on its first batch: after 3 new pools the study
    stops (WorkerLostError; the CLI: exit code 3, the cause and --resume, no traceback).
    The checkpoint of generation 8 is intact; resumed once the fault is gone, the study
    ends with the undisturbed front."""
    monkeypatch.setattr(evaluate_module, "evaluate_batch", deadly_when_armed)
    out = tmp_path / "stopped"
    path = write_config(tmp_path / "c.toml", reduced(out))
    ARMED.unlink(missing_ok=True)

    def arm(state: pareto.State) -> None:
        if state.generation == 10:
            ARMED.touch()

    try:
        with pytest.raises(WorkerLostError, match="lost workers 4 times in a row"):
            pareto.run(path, on_generation=arm)
        assert not (out / "front.csv").exists()
        assert pareto.load_checkpoint(out / "checkpoint.npz", pareto.load(path)).generation == 8
        capsys.readouterr()
        # still failing: through the CLI, resumed at generation 8
        assert cli.main(["pareto", "--config", str(path), "--resume"]) == 3
        err = capsys.readouterr().err
        assert "resuming from" in err and "at generation 8" in err
        assert "evaluation stopped: the process pool lost workers" in err
        assert "killed by SIGKILL" in err and "--resume" in err and "Traceback" not in err
    finally:
        ARMED.unlink(missing_ok=True)
    summary = pareto.run(path, resume=True)
    assert summary["session"]["resumed_at_generation"] == 8
    assert summary["session"]["sessions"] == 2  # the failed CLI session saved nothing
    assert summary["session"]["evaluations"] == undisturbed["summary"]["evaluations"] - 8 * POP
    assert_same_study(out, summary, undisturbed)


# ----------------------------------------------------------------------------- Dask


def test_dask_study_with_a_killed_and_a_stopped_worker_gives_the_same_front(
    undisturbed, tmp_path, monkeypatch
):
    """A LocalCluster of 2 workers, batches of 10. In generation 9 worker A's process is
    SIGKILLed while it holds a task (its nanny starts a new one); in generation 17 worker
    B is stopped (retired) while it holds a task. The scheduler runs the lost tasks again:
    the undisturbed front, bit for bit, and no extracted FMU left in the temp folder."""
    tmp = tmp_path / "tmpdir"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    backends = []
    make = pareto.make_dask_backend

    def capture(config):
        backends.append(make(config))
        return backends[-1]

    monkeypatch.setattr(pareto, "make_dask_backend", capture)
    events: dict = {}
    threads: list[threading.Thread] = []

    def when_busy(address: str, act) -> None:
        client = backends[0].client
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            processing = client.processing(workers=[address]).get(address)
            if processing:
                act()
                events.setdefault("held", []).append(len(processing))
                return
            time.sleep(0.001)

    def on_generation(state: pareto.State) -> None:
        client = backends[0].client
        if state.generation == 8:
            (a, pid_a), (b, pid_b) = sorted(client.run(os.getpid).items())
            events.update(a=a, pid_a=pid_a, b=b)
            kill = partial(os.kill, pid_a, signal.SIGKILL)
            threads.append(threading.Thread(target=when_busy, args=(a, kill)))
            threads[-1].start()
        if state.generation == 16:
            threads[0].join()
            client.wait_for_workers(2, timeout=60)  # A's nanny has started a new A

            def retire() -> None:
                retired = client.retire_workers(workers=[events["b"]], close_workers=True)
                events["retired"] = list(retired)

            threads.append(threading.Thread(target=when_busy, args=(events["b"], retire)))
            threads[-1].start()
        if state.generation == 24:
            threads[1].join()
            events["workers_at_24"] = client.run(os.getpid)

    out = tmp_path / "dask"
    config = reduced(out, dask={"scheduler": "local", "local_workers": 2, "batch_size": 10})
    summary = pareto.run(write_config(tmp_path / "dask.toml", config), on_generation=on_generation)
    assert summary["evaluated_on"] == "dask local (2 workers)"
    assert len(events["held"]) == 2 and min(events["held"]) >= 1  # both held a task
    assert events["retired"] == [events["b"]]
    (address, pid), *more = events["workers_at_24"].items()
    assert not more and address not in (events["a"], events["b"]) and pid != events["pid_a"]
    assert process_state(events["pid_a"]) in ("gone", "Z")
    assert_same_study(out, summary, undisturbed)
    assert sorted(os.listdir(tmp)) == []


def test_dask_lost_scheduler_stops_with_a_clear_error(tmp_path):
    """The scheduler goes away while its tasks run: a WorkerLostError that says so (the
    study stops, exit code 3, and resumes from its checkpoint), not a hang."""
    import dask
    from distributed import LocalCluster

    from pipeline.fmi.backends import DaskBackend

    rng = np.random.default_rng(5)
    designs = [tuple(d) for d in rng.uniform([0, 0, 0.01, 0.01], [1, 1, 0.03, 0.03], (3000, 4))]
    with (
        dask.config.set({"temporary-directory": str(tmp_path)}),
        Evaluator(fmu_path("ZeroDynamics"), NAMES, tolerance=1e-9) as ev,
    ):
        cluster = LocalCluster(
            n_workers=1, threads_per_worker=1, dashboard_address=":0", local_directory=tmp_path
        )
        backend = DaskBackend(cluster.scheduler_address)
        try:
            fn = partial(evaluate_batch, ev.spec)
            assert len(backend.map_batches(fn, [designs[:2]])[0]) == 2  # the worker is warm
            threading.Timer(0.3, cluster.close).start()
            t = time.perf_counter()
            with pytest.raises(WorkerLostError, match="scheduler-connection-lost") as info:
                backend.map_batches(fn, chunks(designs, 1000))
            assert time.perf_counter() - t < 30
            assert f"is the scheduler at {cluster.scheduler_address} still running" in str(
                info.value
            )
        finally:
            backend.close()
            cluster.close()
