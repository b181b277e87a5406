"""`make bench`: the cost of one design evaluation of the ZeroDynamics FMU (one horizon T_r),
four ways, and the pipeline's memory over many reset/evaluate cycles.

  reused instance   pipeline.fmu.Instance.run: reset, set, initialise, one doStep, get
  simulate_fmu      fmpy.simulate_fmu on the .fmu file per call (extract, load, instantiate)
  SciPy solve_ivp   the independent Python model (tests/reference_model.py), same tolerance
  raw C loop        the same FMI calls from C (fmus/tests/fmu_loop.c): the floor

Medians of repeated batches on a shared machine: compare the ratios. Results go to
results/bench/bench.json.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from collections.abc import Callable
from pathlib import Path

import fmpy

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import reference_model as rm  # noqa: E402

from pipeline.fmu import FMU  # noqa: E402
from pipeline.io import provenance, write_json_atomic  # noqa: E402
from pipeline.paths import FMU_DIR, RESULTS, fmu_path  # noqa: E402
from tools.bench_pareto import main as bench_pareto  # noqa: E402

T_R = 0.4579


def designs(n: int) -> list[tuple[float, float]]:
    return [(0.1 + 0.5 * (i % 97) / 97, 0.3 * (i % 13) / 13) for i in range(n)]


def per_call(fn: Callable[[float, float], object], n: int, batches: int = 5) -> float:
    """Median over batches of the mean seconds per call."""
    times = []
    for _ in range(batches):
        start = time.perf_counter()
        for kb, kt in designs(n):
            fn(kb, kt)
        times.append((time.perf_counter() - start) / n)
    return statistics.median(times)


def raw_c(fmu_file: Path, n: int, batches: int = 5) -> float:
    exe = FMU_DIR / "bin" / "fmu_loop"
    with tempfile.TemporaryDirectory() as tmp:
        zipfile.ZipFile(fmu_file).extractall(tmp)
        runs = []
        for _ in range(batches):
            out = subprocess.run(
                [str(exe), tmp, str(n)], check=True, capture_output=True, text=True
            ).stdout.split()
            runs.append(float(out[0]))
    return statistics.median(runs)


def rss_kib() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4


def main() -> None:
    path = fmu_path("ZeroDynamics")
    fmu = FMU(path)
    inst = fmu.instantiate()

    def reused(kb: float, kt: float) -> float:
        return inst.run({"k_b": kb, "k_t": kt}, T_R, ["J1"])[0]

    def simulate(kb: float, kt: float) -> float:
        res = fmpy.simulate_fmu(
            str(path),
            start_values={"k_b": kb, "k_t": kt},
            stop_time=T_R,
            output_interval=T_R,
            output=["J1"],
            relative_tolerance=1e-10,
        )
        return res["J1"][-1]

    def scipy(kb: float, kt: float) -> float:
        return rm.simulate_zero_dynamics(rm.Design(kb, kt))["J1"]

    # the same numbers whichever way: a benchmark of a wrong answer is worthless
    checks = [(reused(kb, kt), simulate(kb, kt), scipy(kb, kt)) for kb, kt in designs(3)]
    agree = max(
        abs(a - b) / abs(b) for row in checks for a, b in ((row[0], row[1]), (row[0], row[2]))
    )

    print("timing (median of 5 batches) ...", flush=True)
    t = {
        "reused_instance": per_call(reused, 400),
        "simulate_fmu_per_call": per_call(simulate, 20),
        "scipy_solve_ivp": per_call(scipy, 3),
        "raw_c_loop": raw_c(path, 2000),
    }
    cycles = designs(10_000)  # made before the first reading: only the FMU's memory counts
    for kb, kt in cycles[:500]:
        reused(kb, kt)
    before = rss_kib()
    for kb, kt in cycles:
        reused(kb, kt)
    growth = rss_kib() - before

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
    print(f"\n{'way to evaluate one design':28s} {'ms':>9s}")
    for name, sec in t.items():
        print(f"{name:28s} {1e3 * sec:9.3f}")
    print(f"\n{'ratio':28s} {'value':>9s}  target")
    for name, value in ratios.items():
        op, goal = targets[name]
        ok = value <= goal if op == "<=" else value >= goal
        print(f"{name:28s} {value:9.2f}  {op} {goal:g}  {'ok' if ok else 'MISSED'}")
    print(f"\nresident memory growth over 10000 reset/evaluate cycles: {growth} KiB")
    print(f"largest relative difference of J1 between the three implementations: {agree:.1e}")
    write_json_atomic(
        RESULTS / "bench" / "bench.json",
        {
            "seconds_per_evaluation": t,
            "ratios": ratios,
            "targets": {k: f"{op} {g}" for k, (op, g) in targets.items()},
            "rss_growth_kib_10000_cycles": growth,
            "J1_agreement_rel": agree,
            "provenance": provenance({}, {"ZeroDynamics": fmu}),
        },
    )
    inst.close()


if __name__ == "__main__":
    main()
    bench_pareto()
