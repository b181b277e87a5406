"""Running the misuse suite (tests/fmus/test_misuse.py): every case of every FMU and FMI
version, each batch in driver processes (tests/support/misuse_driver.py) under a watchdog
that records a crash or a hang and goes on in a fresh process."""

from __future__ import annotations

import json
import queue
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from misuse_calls import step_cases, stoptime_cases, vr_cases
from misuse_fmu import Case, Fmu, load
from misuse_instances import (
    cycle_cases,
    logging_cases,
    parallel_cases,
    random_cases,
    tiny_cases,
    token_cases,
)
from misuse_values import sequence_cases, value_cases

DRIVER = Path(__file__).parent / "misuse_driver.py"
MODELS = ("Mechanism", "ZeroDynamics", "OrbitalStabilizer")
VERSIONS = (2, 3)
CLASSES = (
    "values",
    "sequence",
    "vr",
    "step",
    "stoptime",
    "token",
    "tiny",
    "parallel",
    "cycles",
    "logging",
    "random",
)
BUILDERS = {
    "values": value_cases,
    "sequence": sequence_cases,
    "vr": vr_cases,
    "step": step_cases,
    "stoptime": stoptime_cases,
    "token": token_cases,
    "tiny": tiny_cases,
    "parallel": parallel_cases,
    "cycles": cycle_cases,
    "logging": logging_cases,
    "random": random_cases,
}


def all_cases(fmu: Fmu) -> list[Case]:
    cases = [c for cls in CLASSES for c in BUILDERS[cls](fmu)]
    ids = [c.id for c in cases]
    assert len(ids) == len(set(ids)), "case ids must be unique"
    return cases


@dataclass
class Outcome:
    calls: list[dict[str, Any]] = field(default_factory=list)
    crash: str = ""  # the driver died in this case: its return code and stderr
    hang: bool = False
    bad_format: list[str] = field(default_factory=list)


def run_batch(fmu: Fmu, cases: list[Case], folder: Path, worker: int) -> dict[str, Outcome]:
    """All cases in as few driver processes as possible: a crash or hang ends the process
    and the rest continue in a new one."""
    results: dict[str, Outcome] = {}
    header = folder / f"header-{fmu.model}{fmu.version}-{worker}.json"
    header.write_text(json.dumps({**fmu.header(), "worker": worker}))
    pending = list(cases)
    while pending:
        batch = folder / f"cases-{fmu.model}{fmu.version}-{worker}-{len(results)}.jsonl"
        batch.write_text("".join(c.json() + "\n" for c in pending))
        by_id = {c.id: c for c in pending}
        proc = subprocess.Popen(
            [sys.executable, str(DRIVER), str(header), str(batch)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        lines: queue.Queue[str | None] = queue.Queue()

        def pump(stream: Any = proc.stdout, out: queue.Queue[str | None] = lines) -> None:
            for line in stream:
                out.put(line)
            out.put(None)

        threading.Thread(target=pump, daemon=True).start()
        current: str | None = None
        while True:
            limit = by_id[current].timeout if current else 30.0
            try:
                line = lines.get(timeout=limit)
            except queue.Empty:  # a hang: kill it, record it, go on with the rest
                proc.kill()
                proc.wait()
                if current is None:
                    raise RuntimeError(f"the misuse driver did not start: {proc.stderr}") from None
                results[current] = Outcome(hang=True)
                break
            if line is None:  # the driver ended
                rc = proc.wait()
                if current is not None:  # ... in the middle of a case: a crash
                    stderr = proc.stderr.read() if proc.stderr else ""
                    results[current] = Outcome(crash=f"return code {rc}: {stderr[-2000:]}")
                elif rc != 0:
                    stderr = proc.stderr.read() if proc.stderr else ""
                    raise RuntimeError(f"misuse driver failed ({rc}): {stderr[-2000:]}")
                break
            msg = json.loads(line)
            if "start" in msg:
                current = msg["start"]
            else:
                results[msg["done"]] = Outcome(msg["calls"], bad_format=msg["bad_format"])
                current = None
        if proc.stderr:
            proc.stderr.close()
        pending = [c for c in pending if c.id not in results]
    return results


@dataclass
class Suite:
    fmus: dict[tuple[str, int], Fmu]
    cases: dict[tuple[str, int], list[Case]]
    outcomes: dict[tuple[str, int], dict[str, Outcome]]
    seconds: float


def run_suite(folder: Path) -> Suite:
    fmus = {(m, v): load(m, v, folder) for m in MODELS for v in VERSIONS}
    cases = {key: all_cases(f) for key, f in fmus.items()}
    t0 = time.perf_counter()
    # the two cores: the slowest batches (the controller's) first
    order = sorted(fmus, key=lambda k: (k[0] != "OrbitalStabilizer", k))
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {
            k: pool.submit(run_batch, fmus[k], cases[k], folder, i) for i, k in enumerate(order)
        }
        outcomes = {k: f.result() for k, f in futures.items()}
    return Suite(fmus, cases, outcomes, time.perf_counter() - t0)
