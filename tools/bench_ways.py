"""`make bench` part 4: one design four ways with today's ZeroDynamics FMU: the reused
instance (pipeline.fmi.fmu.Instance.run), the raw C loop (fmus/tests/fmu_loop.c),
fmpy.simulate_fmu per call, the SciPy model (tests/support/reference_model.py); and the
resident memory over 10 000 reset/evaluate cycles."""

from __future__ import annotations

import statistics
import subprocess
import time
from collections.abc import Callable
from typing import Any

import fmpy
import reference_model as rm  # tests/support, on the path tools/bench.py sets

from pipeline.fmi.fmu import FMU, extracted
from pipeline.paths import FMU_DIR, fmu_path
from tools.bench_common import T_R, TOLERANCE


def designs(n: int) -> list[tuple[float, float]]:
    return [(0.1 + 0.5 * (i % 97) / 97, 0.3 * (i % 13) / 13) for i in range(n)]


def per_call(fn: Callable[[float, float], object], n: int, batches: int) -> float:
    """Median over batches of the mean seconds per call."""
    times = []
    for _ in range(batches):
        start = time.perf_counter()
        for kb, kt in designs(n):
            fn(kb, kt)
        times.append((time.perf_counter() - start) / n)
    return statistics.median(times)


def raw_c(fmu: FMU, n: int, batches: int) -> float:
    exe = FMU_DIR / "bin" / "fmu_loop"
    runs = []
    for _ in range(batches):
        out = subprocess.run(
            [str(exe), str(fmu.unzip_dir), str(n)], check=True, capture_output=True, text=True
        ).stdout.split()
        runs.append(float(out[0]))
    return statistics.median(runs)


def rss_kib() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4


def evaluation_ways(quick: bool) -> dict[str, Any]:
    path = fmu_path("ZeroDynamics")
    fmu = extracted(path)
    inst = fmu.instantiate()

    def reused(kb: float, kt: float) -> float:
        return inst.run({"k_b": kb, "k_t": kt}, T_R, ["J1"], tolerance=TOLERANCE)[0]

    def simulate(kb: float, kt: float) -> float:
        res = fmpy.simulate_fmu(
            str(path),
            start_values={"k_b": kb, "k_t": kt},
            stop_time=T_R,
            output_interval=T_R,
            output=["J1"],
            relative_tolerance=TOLERANCE,
        )
        return res["J1"][-1]

    def scipy(kb: float, kt: float) -> float:
        return rm.simulate_zero_dynamics(rm.Design(kb, kt))["J1"]

    print("\n4. one design four ways (today's FMU) ...", flush=True)
    # the same numbers whichever way: a benchmark of a wrong answer is worthless
    checks = [(reused(kb, kt), simulate(kb, kt), scipy(kb, kt)) for kb, kt in designs(3)]
    agree = max(
        abs(a - b) / abs(b) for row in checks for a, b in ((row[0], row[1]), (row[0], row[2]))
    )
    b = 3 if quick else 5
    k = 5 if quick else 1  # fewer calls per batch in the smoke test
    t = {
        "reused_instance": per_call(reused, 400 // k, b),
        "simulate_fmu_per_call": per_call(simulate, 20 // k, b),
        "scipy_solve_ivp": per_call(scipy, 3 // min(k, 3), b),
        "raw_c_loop": raw_c(fmu, 2000 // k, b),
    }
    n_cycles = 1000 if quick else 10_000
    cycles = designs(n_cycles)  # made before the first reading: only the FMU's memory counts
    for kb, kt in cycles[:500]:
        reused(kb, kt)
    before = rss_kib()
    for kb, kt in cycles:
        reused(kb, kt)
    growth = rss_kib() - before
    inst.close()

    ratios = {
        "reused_vs_raw_c": t["reused_instance"] / t["raw_c_loop"],
        "simulate_fmu_vs_reused": t["simulate_fmu_per_call"] / t["reused_instance"],
        "scipy_vs_reused": t["scipy_solve_ivp"] / t["reused_instance"],
    }
    targets = {
        "reused_vs_raw_c": ("<=", 1.5),
        "simulate_fmu_vs_reused": (">=", 20.0),
        "scipy_vs_reused": (">=", 10.0),
    }
    print(f"{'way to evaluate one design':28s} {'ms':>9s}")
    for name, sec in t.items():
        print(f"{name:28s} {1e3 * sec:9.3f}")
    print(f"{'ratio':28s} {'value':>9s}  target")
    for name, value in ratios.items():
        op, goal = targets[name]
        ok = value <= goal if op == "<=" else value >= goal
        print(f"{name:28s} {value:9.2f}  {op} {goal:g}  {'PASS' if ok else 'MISS'}")
    print(f"resident memory growth over {n_cycles} reset/evaluate cycles: {growth} KiB")
    print(f"largest relative difference of J1 between the three implementations: {agree:.1e}")
    return {
        "seconds_per_evaluation": t,
        "ratios": ratios,
        "targets": {k: f"{op} {g}" for k, (op, g) in targets.items()},
        "rss_growth_kib": growth,
        "reset_cycles": n_cycles,
        "J1_agreement_rel": agree,
    }
