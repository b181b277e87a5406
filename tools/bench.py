"""`make bench`: what one ZeroDynamics design evaluation costs, today's FMU (ARKODE ERKStep,
Prince-Dormand 8(7)) against the FMU as the speed issue found it (commit
bench_pareto.ISSUE_REV, built from git into build/bench/issue-<rev>; the targets' "today's
path", skipped without that history) and against today's sources with the previous
integrator (CVODE Adams: -DZD_METHOD=STEP_CVODE_ADAMS into build/bench/cvode, rebuilt by
make when stale), and what that makes of the Pareto study.

  1. integrators   the raw C loop (fmus/tests/zd_designs.c) at the study tolerance, every
                   build: the FMU's default design, the 1000 random designs of
                   tests/support/data/zd_box_reference.json, and each build's worst relative errors
                   against its SciPy references (rtol 1e-12) on the designs all accept; among
                   the builds the FMU before acceptance by error (ACCEPT_REV, issue 20, built
                   from git into build/bench/accept-<rev>): today's cost at most 10 % above
                   it; and today's cost per alpha_margin band over the box and the border
                   designs of tests/support/data/zd_border_reference.json
  2. NSGA-II       configs/pareto.toml as NSGA-II alone, 100 x 200 = 20 000 evaluations, every
                   build on the fork pool of 2 (tools/bench_pareto.py)
  3. study         `make pareto` as shipped (configs/pareto.toml: NSGA-II, the refinement, the
                   densification, the re-verification, the criticality, the figures) with
                   today's FMU
  4. ways          one design four ways with today's FMU: the reused instance
                   (pipeline.fmi.fmu.Instance.run), the raw C loop (fmus/tests/fmu_loop.c),
                   fmpy.simulate_fmu per call, the SciPy model (tests/support/reference_model.py);
                   the resident memory over 10 000 reset/evaluate cycles
  5. closed loop   one plant + controller run (Mechanism, OrbitalStabilizer; 5 periods at
                   1 ms, delay compensation 0 and h/2): the Python Master against the
                   FastMaster (its step loop in C, pipeline/cosim/fast_loop.c) on today's
                   FMUs, the FastMaster with the controller kept (the co-design's way), the
                   FMUs' own share (the C loop's per-call times), and the Master on the FMUs
                   of CLOSED_LOOP_REV (issue 21's "today"; built from git into
                   build/bench/issue-<rev>, skipped without that history)

  .venv/bin/python tools/bench.py [--quick] [--part 1]

--quick: 50 random designs, NSGA-II 100 x 20, no study, fewer repeats: a smoke test. Per
design the median of repeats, the least over rounds that alternate the builds (a shared
machine's load only adds time): compare the ratios. Results go to
results/bench/bench.json (and results/bench/pareto.json).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import fmpy
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "support"))

import reference_model as rm  # noqa: E402

from pipeline.files import provenance, write_json_atomic  # noqa: E402
from pipeline.fmi.fmu import FMU, extracted  # noqa: E402
from pipeline.paths import CONFIGS, FMU_DIR, RESULTS, fmu_path  # noqa: E402
from pipeline.studies import pareto  # noqa: E402
from pipeline.toml_write import value as toml_value  # noqa: E402
from tools import bench_pareto  # noqa: E402

T_R = 0.4579
TOLERANCE = float(pareto.load(CONFIGS / "pareto.toml")["problem"]["tolerance"])  # 2e-10
BOX = ROOT / "tests" / "support" / "data" / "zd_box_reference.json"
BORDER = ROOT / "tests" / "support" / "data" / "zd_border_reference.json"
# the FMU before acceptance by its error estimate (issue 20 items 1-2): its alpha_margin >= 0.4
ACCEPT_REV = "a8a2bed90a52d21e4e1f9eaf1e07d59a4d257d9e"
ACCEPT_DIR = ROOT / "build" / "bench" / f"accept-{ACCEPT_REV[:7]}"
ACCEPT_LABEL = f"before ({ACCEPT_REV[:7]})"
BANDS = (0.0, 0.01, 0.1, 0.2, 0.4, math.inf)  # alpha_margin bands of the cost per band
NAMES = ("k_b", "k_t", "delta_b", "delta_t")
OUTPUTS = ("accuracy", "energy", "J1", "tau_peak", "alpha_margin", "dyad_margin")  # zd_designs
COMPARED = ("accuracy", "energy", "J1", "tau_peak")
# tests/fmus/test_zd_box_accuracy.py: relative error |v - ref| / |ref| <= 1e-6 (energy: or
# |v - ref| <= 1e-12), tau_peak within 1e-6 relative
REL, ENERGY_ABS = 1e-6, 1e-12
TARGETS: dict[str, tuple[str, float]] = {
    "default_design_us": ("<=", 100.0),
    "random_median_us": ("<=", 150.0),
    "ratio_default": (">=", 3.0),
    "ratio_random_median": (">=", 3.0),
    "vs_before_default": ("<=", 1.10),
    "vs_before_random_median": ("<=", 1.10),
    "nsga2_ratio": (">=", bench_pareto.TARGET_RATIO),
    "study_evaluations": ("<=", 60_000.0),
    "study_search_s": ("<=", 20.0),
    "closed_loop_ratio": (">=", 10.0),
}


def verdict(name: str, value: float) -> str:
    if name not in TARGETS:
        return "reported (no target)"
    op, goal = TARGETS[name]
    ok = value <= goal if op == "<=" else value >= goal
    return f"{op} {goal:g}  {'PASS' if ok else 'MISS'}"


# ----------------------------------------------------------------------------- 1. integrators


def zd_designs(
    unzip_dir: Path, designs: Sequence[Sequence[float]], repeats: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(median seconds, status, outputs) per design from the raw C driver at TOLERANCE. The
    driver is the main build's for both builds: only the shared object differs."""
    text = "".join(" ".join(repr(float(v)) for v in d) + "\n" for d in designs)
    out = subprocess.run(
        [str(FMU_DIR / "bin" / "zd_designs"), str(unzip_dir), str(repeats), repr(TOLERANCE)],
        input=text,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split("\n")
    rows = [line.split() for line in out if line.strip()]
    if len(rows) != len(designs):
        raise RuntimeError(f"zd_designs answered {len(rows)} of {len(designs)} designs")
    seconds = np.array([float(r[0]) for r in rows])
    status = np.array([int(r[1]) for r in rows])
    values = np.array([[float(x) for x in r[2:]] for r in rows])
    return seconds, status, values


def timed_rounds(
    dirs: Mapping[str, Path], designs: Sequence[Sequence[float]], repeats: int, rounds: int
) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per build: the least over rounds of each design's median time, the status and
    outputs. The builds alternate round by round, so a burst of load on the shared machine
    falls on both; load only adds time, so the least round is the one it disturbed least."""
    times: dict[str, list[np.ndarray]] = {k: [] for k in dirs}
    first: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for _ in range(rounds):
        for name, d in dirs.items():
            sec, status, values = zd_designs(d, designs, repeats)
            times[name].append(sec)
            if name not in first:
                first[name] = (status, values)
            elif not (
                np.array_equal(first[name][0], status)
                and np.array_equal(first[name][1], values, equal_nan=True)
            ):
                raise RuntimeError(f"{name}: the same designs gave other outputs in another round")
    return {k: (np.min(np.array(times[k]), axis=0), *first[k]) for k in dirs}


def accuracy_against(
    rows: Sequence[Mapping[str, Any]], values: np.ndarray, both: np.ndarray
) -> dict[str, Any]:
    """Worst relative errors over the designs `both` builds accept (and that have a
    reference), as tests/fmus/test_zd_box_accuracy.py defines them."""
    worst = dict.fromkeys(COMPARED, 0.0)
    energy_beyond_abs = 0.0  # the worst energy error the test's absolute floor does not cover
    within = True
    for row, v in zip((r for r, b in zip(rows, both, strict=True) if b), values[both], strict=True):
        ref = row["ref"]
        for name in COMPARED:
            got = float(v[OUTPUTS.index(name)])
            err = abs(got - ref[name])
            rel = err / abs(ref[name]) if math.isfinite(got) else math.inf
            worst[name] = max(worst[name], rel)
            if name == "energy" and err > ENERGY_ABS:
                energy_beyond_abs = max(energy_beyond_abs, rel)
            within &= rel <= REL or (name == "energy" and err <= ENERGY_ABS)
    return {
        "worst_rel": worst,
        "worst_rel_energy_where_abs_error_above_1e-12": energy_beyond_abs,
        "within_test_bounds": bool(within),
    }


def margin_bands(
    today_dir: Path, box_margin: np.ndarray, box: tuple[np.ndarray, np.ndarray], quick: bool
) -> dict[str, Any]:
    """Today's cost per alpha_margin band: the box's random designs (timed already; margin:
    today's output, NaN where rejected) and the border designs (margin: the table's, from a
    run with every estimate accepted)."""
    rows = json.loads(BORDER.read_text())["designs"]
    if quick:
        rows = rows[:12]
    sec_b, status_b, _ = timed_rounds({"today": today_dir}, [r["p"] for r in rows], 5, 3)["today"]
    sec = np.concatenate([box[0], sec_b])
    status = np.concatenate([box[1], status_b])
    margin = np.concatenate([box_margin, [r["alpha_margin"] for r in rows]])
    border = np.concatenate([np.zeros(len(box_margin), bool), np.ones(len(rows), bool)])
    out: dict[str, Any] = {}
    print(f"{'alpha_margin band':18s} {'designs':>8s} {'border':>7s} {'rejected':>9s} "
          f"{'median us':>10s} {'p90 us':>8s}")  # fmt: skip
    for lo, hi in zip(BANDS[:-1], BANDS[1:], strict=True):
        inside = (margin >= lo) & (margin < hi)
        label = f"[{lo:g}, {hi:g})"
        if not np.any(inside):
            out[label] = {"designs": 0}
            continue
        b = out[label] = {
            "designs": int(inside.sum()),
            "border_designs": int(np.sum(inside & border)),
            "rejected": int(np.sum(status[inside] != 0)),
            "median_s": float(np.median(sec[inside])),
            "p90_s": float(np.quantile(sec[inside], 0.9)),
        }
        print(f"{label:18s} {b['designs']:8d} {b['border_designs']:7d} {b['rejected']:9d} "
              f"{1e6 * b['median_s']:10.1f} {1e6 * b['p90_s']:8.1f}")  # fmt: skip
    out["without_a_margin"] = int(np.sum(~np.isfinite(margin)))  # rejected box designs
    return out


def integrators(
    quick: bool, cvode_fmu: Path, issue_fmu: Path | None, accept_fmu: Path | None = None
) -> dict[str, Any]:
    data = json.loads(BOX.read_text())
    rows: list[dict[str, Any]] = data["designs"]
    if quick:
        rows = [r for r in rows if r["kind"] == "random"][:50]
    random = np.array([r["kind"] == "random" for r in rows])
    builds = {"today (ERK)": fmu_path("ZeroDynamics"), "previous (CVODE Adams)": cvode_fmu}
    if issue_fmu:
        builds[bench_pareto.ISSUE_LABEL] = issue_fmu
    if accept_fmu:
        builds[ACCEPT_LABEL] = accept_fmu
    dirs = {k: extracted(p).unzip_dir for k, p in builds.items()}
    today_fmu = extracted(builds["today (ERK)"])
    default = [[today_fmu.parameters[n] for n in NAMES]]  # the model description's starts

    repeats, rounds = (101, 3) if quick else (201, 5)
    print(
        f"\n1. ZeroDynamics raw C loop (zd_designs), tolerance {TOLERANCE:g}: default design "
        f"{default[0]}, {int(random.sum())} random box designs ...",
        flush=True,
    )
    at_default = timed_rounds(dirs, default, repeats, rounds)
    box = timed_rounds(dirs, [r["p"] for r in rows], 5, 3)

    has_ref = np.array([r["ref"] is not None for r in rows])
    both = has_ref & np.logical_and.reduce([box[k][1] == 0 for k in dirs])
    table_accepts = np.array([r["fmu"]["accepted"] for r in rows])
    per_build: dict[str, Any] = {}
    for name in dirs:
        sec, status, values = box[name]
        r_sec = sec[random]
        accepted = status == 0
        per_build[name] = {
            "fmu": str(builds[name]),
            "default_design_s": float(at_default[name][0][0]),
            "default_design_accepted": bool(at_default[name][1][0] == 0),
            "random_median_s": float(np.median(r_sec)),
            "random_p90_s": float(np.quantile(r_sec, 0.9)),
            "random_mean_s": float(np.mean(r_sec)),
            "designs_evaluated": len(rows),  # the accuracy's: every table design (quick: 50)
            "designs_timed": int(random.sum()),  # the timings': the random ones
            "rejected": int(np.sum(~accepted)),
            "verdicts_unlike_the_table": int(np.sum(accepted != table_accepts)),
            "accepted_without_reference": int(np.sum(accepted & ~has_ref)),
            **accuracy_against(rows, values, both),
        }
    same = np.array_equal(box["today (ERK)"][2], box["previous (CVODE Adams)"][2], equal_nan=True)
    if same:  # two builds with bitwise the same costs: the variant is not the other integrator
        print("WARNING: both builds give bitwise the same outputs: is ZD_METHOD still honoured?")
    t = per_build["today (ERK)"]
    keys = {"default": "default_design_s", "random_median": "random_median_s",
            "random_p90": "random_p90_s"}  # fmt: skip
    ratios = {  # per other build: its time / today's
        name: {k: b[key] / t[key] for k, key in keys.items()}
        for name, b in per_build.items()
        if name != "today (ERK)"
    }
    # the targets' "today's path": the FMU as the issue found it, else the CVODE variant
    against = bench_pareto.ISSUE_LABEL if issue_fmu else "previous (CVODE Adams)"

    others = [n for n in per_build if n != "today (ERK)"]
    print(
        f"{'per design, us':26s} {'today':>8s} "
        + " ".join(f"{bench_pareto.short(n):>9s} ratio" for n in others)
    )
    for label, rkey in (
        ("default design", "default"),
        ("random: median", "random_median"),
        ("random: 90th percentile", "random_p90"),
    ):
        cells = " ".join(
            f"{1e6 * per_build[n][keys[rkey]]:9.1f} {ratios[n][rkey]:5.2f}" for n in others
        )
        print(f"{label:26s} {1e6 * t[keys[rkey]]:8.1f} {cells}")
    print(
        f"(previous: today's sources with CVODE Adams; {bench_pareto.ISSUE_LABEL}: the FMU as "
        "the speed issue found it)"
        if issue_fmu
        else "(previous: today's sources with CVODE Adams)"
    )
    who = bench_pareto.short(against)
    for label, key, value in (
        ("today at the default design", "default_design_us", 1e6 * t["default_design_s"]),
        ("today, random median", "random_median_us", 1e6 * t["random_median_s"]),
        (f"{who}/today, default", "ratio_default", ratios[against]["default"]),
        (f"{who}/today, random median", "ratio_random_median", ratios[against]["random_median"]),
    ):
        print(f"  {label:30s} {value:8.2f}  {verdict(key, value)}")
    vs_before: dict[str, float] = {}
    if accept_fmu:  # today's cost against the FMU before acceptance by error (at most 1.10)
        vs_before = {k: 1.0 / ratios[ACCEPT_LABEL][k] for k in ("default", "random_median")}
        for label, key, value in (
            ("today/before, default", "vs_before_default", vs_before["default"]),
            ("today/before, random median", "vs_before_random_median",
             vs_before["random_median"]),
        ):  # fmt: skip
            print(f"  {label:30s} {value:8.2f}  {verdict(key, value)}")
    print("cost per alpha_margin band, today:")
    sec_t, status_t, values_t = box["today (ERK)"]
    box_margin = np.where(status_t == 0, values_t[:, OUTPUTS.index("alpha_margin")], np.nan)
    bands = margin_bands(dirs["today (ERK)"], box_margin[random],
                         (sec_t[random], status_t[random]), quick)  # fmt: skip
    print(
        f"worst relative error vs SciPy (rtol 1e-12) over the {int(both.sum())} designs every "
        "build accepts (the issue's FMU has no tau_peak):"
        if issue_fmu
        else f"worst relative error vs SciPy (rtol 1e-12) over the {int(both.sum())} designs both "
        "accept:"
    )
    print(f"{'':24s} " + " ".join(f"{n:>9s}" for n in COMPARED) + "  within test bounds")
    for name, b in per_build.items():
        errs = " ".join(f"{b['worst_rel'][n]:9.1e}" for n in COMPARED)
        print(f"{name:24s} {errs}  {b['within_test_bounds']}")
    print(
        "rejected / verdicts unlike the table: "
        + "; ".join(
            f"{n} {b['rejected']} / {b['verdicts_unlike_the_table']}" for n, b in per_build.items()
        )
    )
    return {
        "tolerance": TOLERANCE,
        "default_design": dict(zip(NAMES, default[0], strict=True)),
        "repeats": {"default": [rounds, repeats], "box": [3, 5]},
        "timing": "per design: least over rounds of the driver's median over repeats",
        "accuracy_reference": data["reference"],
        "designs_compared": int(both.sum()),
        "bitwise_same_outputs": bool(same),
        "builds": per_build,
        "ratio_previous_vs_today": ratios["previous (CVODE Adams)"],
        "ratios_vs_today": ratios,
        "targets_against": against,
        "today_vs_before": vs_before,
        "cost_per_margin_band": bands,
    }


# ----------------------------------------------------------------------------- 3. study


def default_study() -> dict[str, Any]:
    """`make pareto` as shipped, into a temporary folder, progress off."""
    print("\n3. the default Pareto study (make pareto as shipped) ...", flush=True)
    with tempfile.TemporaryDirectory(prefix="bench-pareto-") as tmp:
        text = (CONFIGS / "pareto.toml").read_text()
        for key, new in (("output", toml_value(str(Path(tmp) / "pareto"))), ("progress", "false")):
            text, n = re.subn(rf"^{key} = .*$", f"{key} = {new}", text, count=1, flags=re.M)
            if n != 1:
                raise RuntimeError(f"configs/pareto.toml has no top-level {key} line")
        config = Path(tmp) / "pareto.toml"
        config.write_text(text)
        start = time.perf_counter()
        summary = pareto.run(config)
        wall = time.perf_counter() - start
    result = {
        "evaluations": summary["evaluations"],
        "generations": summary["generations"],
        "front_size": summary["front_size"],
        "hypervolume": summary["hypervolume"]["final"],
        "optimization_time_s": summary["optimization_time_s"],
        "verification_time_s": summary["verification"]["time_s"],
        "criticality_time_s": summary["criticality"].get("time_s", math.nan),
        "wall_time_s": summary["wall_time_s"],
        "wall_time_with_setup_s": wall,
        "evaluated_on": summary["evaluated_on"],
    }
    n = result["evaluations"]
    print(f"{'evaluations':28s} {n:9d}  {verdict('study_evaluations', n)}")
    print(
        f"{'search (all three phases) s':28s} {result['optimization_time_s']:9.1f}  "
        f"{verdict('study_search_s', result['optimization_time_s'])}"
    )
    print(f"{'re-verification s':28s} {result['verification_time_s']:9.1f}")
    print(f"{'criticality s':28s} {result['criticality_time_s']:9.1f}")
    print(f"{'whole study (summary) s':28s} {result['wall_time_s']:9.1f}")
    print(
        f"front of {result['front_size']} designs, hypervolume {result['hypervolume']:.6g}, "
        f"{result['evaluated_on']}"
    )
    return result


# ----------------------------------------------------------------------------- 4. four ways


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


# ----------------------------------------------------------------------------- 5. closed loop

# the closed-loop FMUs when issue 21 (the co-design) was filed
CLOSED_LOOP_REV = "16d05f9e985129e5f8e803f7bd4ab3854fa26090"
CLOSED_LOOP_DIR = ROOT / "build" / "bench" / f"issue-{CLOSED_LOOP_REV[:7]}"
LOOP_MODELS = ("Mechanism", "OrbitalStabilizer")
LOOP_DESIGN = {"k_b": 0.128323, "k_t": 0.0, "delta_b": 0.02, "delta_t": 0.02}
LOOP_CONTROLLER = {"r_y": 0.175, "x_start": -0.0235, "Qc_I": 100.0, "Qc_e": 500.0,
                   "Qc_edot": 100.0, "Rc": 1.0}  # fmt: skip
LOOP_START = {"x_start": -0.0235 + 0.002, "y_start": 0.175 + 0.001, "xdot_start": 0.0,
              "ydot_start": 0.0}  # fmt: skip
LOOP_T_Q, LOOP_PERIODS, LOOP_STEP, LOOP_TOLERANCE = 0.4558305, 5, 1e-3, 1e-10


def closed_loop(
    quick: bool, issue_fmus: Mapping[str, Path] | None, record: Sequence[str] | None = None
) -> dict[str, Any]:
    """Per way (master, FMUs, controller restarted or kept) and delay compensation: the
    median and least over runs of the whole run (start + steps) and of the steps alone
    (simulate), the ways alternating run by run; the results must be bitwise the Master's.
    `record`: what the loop records (None: the closed loop's 18 signals, as `make stabilize`
    records them; the co-design records 4)."""
    from pipeline.cosim.closed_loop import closed_loop_system
    from pipeline.cosim.fast_loop import FastMaster
    from pipeline.cosim.system import Master

    today = {m: fmu_path(m) for m in LOOP_MODELS}
    ways: dict[str, tuple[type[Master], Mapping[str, Path], bool]] = {
        "master": (Master, today, False),
        "fast": (FastMaster, today, False),
        "fast, controller kept": (FastMaster, today, True),
    }
    if issue_fmus:
        ways[f"master at {CLOSED_LOOP_REV[:7]}"] = (Master, issue_fmus, False)
    t_end = LOOP_PERIODS * LOOP_T_Q
    n = round(t_end / LOOP_STEP)
    h = t_end / n
    plant = {**LOOP_DESIGN, **LOOP_START}
    what = f"recording {', '.join(record)}" if record else "recording the closed loop's signals"
    print(
        f"\n5. one closed-loop run: {LOOP_PERIODS} periods of {LOOP_T_Q} s at {LOOP_STEP:g} s "
        f"({n} steps), plant tolerance {LOOP_TOLERANCE:g}, {what} ...",
        flush=True,
    )
    runs = 5 if quick else 21
    out: dict[str, Any] = {
        "steps": n,
        "step_s": h,
        "runs": runs,
        "timing": "median (and least) over runs, the ways alternating run by run",
        "fmus": {k: {m: str(p) for m, p in f.items()} for k, (_, f, _) in ways.items()},
    }
    for compensation in (0.0, h / 2):
        controller = {**LOOP_DESIGN, **LOOP_CONTROLLER, "delay_compensation": compensation}
        masters = {}
        for way, (cls, fmus, kept) in ways.items():
            system = closed_loop_system(fmus["Mechanism"], fmus["OrbitalStabilizer"])
            if record is not None:
                system = system.recording(list(record))
            masters[way] = cls(system)
            if kept:  # the controller's initialisation, once, outside the timing
                masters[way].start({"controller": controller})
        whole: dict[str, list[float]] = {way: [] for way in ways}
        steps: dict[str, list[float]] = {way: [] for way in ways}
        results = {}
        for _ in range(runs):
            for way, master in masters.items():
                keep = ("controller",) if ways[way][2] else ()
                parameters = (
                    {"plant": plant} if keep else {"plant": plant, "controller": controller}
                )
                started = time.perf_counter()
                master.start(parameters, {"plant": LOOP_TOLERANCE}, keep=keep)
                between = time.perf_counter()
                results[way] = master.simulate(t_end, LOOP_STEP)
                done = time.perf_counter()
                whole[way].append(done - started)
                steps[way].append(done - between)
        # the FMUs' own share: one more FastMaster run with the C loop timing each call
        fast = masters["fast"]
        assert isinstance(fast, FastMaster)
        fast.time_calls = True
        fast.start({"plant": plant, "controller": controller}, {"plant": LOOP_TOLERANCE})
        started = time.perf_counter()
        fast.simulate(t_end, LOOP_STEP)
        simulate_s = time.perf_counter() - started
        calls = fast.call_seconds
        for master in masters.values():
            master.close()

        ref = results["master"]
        same = {
            way: bool(
                r.ok == ref.ok and all(r[k].tobytes() == ref[k].tobytes() for k in ref.series)
            )
            for way, r in results.items()
        }
        if not ref.ok or not (same["fast"] and same["fast, controller kept"]):
            raise RuntimeError(f"closed loop: the FastMaster is not the Master bitwise: {same}")
        per = {
            way: {
                "whole_run_median_s": statistics.median(whole[way]),
                "whole_run_least_s": min(whole[way]),
                "steps_median_s": statistics.median(steps[way]),
                "steps_least_s": min(steps[way]),
                "per_step_us": 1e6 * statistics.median(steps[way]) / n,
                "bitwise_the_master_today": same[way],
            }
            for way in ways
        }
        fmu_us = 1e6 * calls.sum() / n
        share = {
            "fmu_calls_per_step_us": fmu_us,
            "fmu_calls_per_step_us_by_call": {
                comp: dict(
                    zip(("set", "doStep", "get"), (1e6 * calls[i] / n).tolist(), strict=True)
                )
                for i, comp in enumerate(("plant", "controller"))
            },
            "c_loop_per_step_us": 1e6 * fast.loop_seconds / n,
            "c_loop_overhead_per_step_us": 1e6 * (fast.loop_seconds - calls.sum()) / n,
            "python_around_the_loop_per_run_us": 1e6 * (simulate_s - fast.loop_seconds),
        }
        # each Python Master against each FastMaster way
        ratios = {
            f"{slow}/{quick_way}, {part}": per[slow][key] / per[quick_way][key]
            for slow in ways
            if ways[slow][0] is Master
            for quick_way in ways
            if ways[quick_way][0] is FastMaster
            for part, key in (("whole run", "whole_run_median_s"), ("steps", "steps_median_s"))
        }
        key = f"delay_compensation={compensation:g}"
        out[key] = {"ways": per, "fmu_share": share, "ratios": ratios}

        print(f"delay compensation {compensation:g} s:")
        print(f"  {'way':30s} {'whole run ms':>12s} {'steps ms':>9s} {'us/step':>8s}  bitwise")
        for way, p in per.items():
            print(
                f"  {way:30s} {1e3 * p['whole_run_median_s']:12.1f} "
                f"{1e3 * p['steps_median_s']:9.1f} {p['per_step_us']:8.1f}  "
                f"{p['bitwise_the_master_today']}"
            )
        print(
            f"  the FMUs' own calls {fmu_us:.1f} us/step (plant doStep "
            f"{share['fmu_calls_per_step_us_by_call']['plant']['doStep']:.1f}, controller doStep "
            f"{share['fmu_calls_per_step_us_by_call']['controller']['doStep']:.1f}); the C loop "
            f"adds {share['c_loop_overhead_per_step_us']:.2f} us/step, the Python around it "
            f"{share['python_around_the_loop_per_run_us']:.0f} us/run"
        )
        for name, value in ratios.items():
            print(f"  {name:52s} {value:6.2f}")
    issue = f"master at {CLOSED_LOOP_REV[:7]}"
    slow = issue if issue_fmus else "master"
    # the issue's target: one closed-loop run as the co-design makes it (the plant started,
    # the controller kept from its one design per design) against the Python Master's steps
    # (the issue quoted the controller's design apart, 22 ms per design); the worse of the two
    # delay compensations. The whole runs with the controller restarted are in the ratios.
    out["target_ratio_value"] = min(
        out[k]["ways"][slow]["steps_median_s"]
        / out[k]["ways"]["fast, controller kept"]["whole_run_median_s"]
        for k in out
        if k.startswith("delay")
    )
    out["target_against"] = f"{slow}, steps / fast, controller kept, whole run"
    return out


# ----------------------------------------------------------------------------- main


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes: a smoke test")
    parser.add_argument(
        "--part", type=int, choices=[1], help="only part 1 (the integrators, their cost per "
        "margin band); results/bench/bench_part1.json"
    )  # fmt: skip
    args = parser.parse_args(argv)
    started = time.perf_counter()
    cvode_fmu = bench_pareto.cvode_variant()  # make: a no-op when up to date
    issue_fmu = bench_pareto.issue_variant()  # built once from git, None without the history
    accept = bench_pareto.fmus_at(ACCEPT_REV, ACCEPT_DIR, ("ZeroDynamics",))
    loop_fmus = bench_pareto.fmus_at(CLOSED_LOOP_REV, CLOSED_LOOP_DIR, LOOP_MODELS)

    result: dict[str, Any] = {"quick": args.quick}
    result["integrators"] = integrators(
        args.quick, cvode_fmu, issue_fmu, accept["ZeroDynamics"] if accept else None
    )
    if args.part == 1:
        result["bench_time_s"] = time.perf_counter() - started
        write_json_atomic(RESULTS / "bench" / "bench_part1.json", result)
        print(f"wrote {RESULTS / 'bench' / 'bench_part1.json'} ({result['bench_time_s']:.0f} s)")
        return
    print("\n2. NSGA-II alone on the fork pool of 2, today vs previous ...", end="", flush=True)
    nsga2 = bench_pareto.compare(20 if args.quick else bench_pareto.N_GEN)
    result["nsga2"] = nsga2
    write_json_atomic(RESULTS / "bench" / "pareto.json", nsga2)  # where the README points
    if not args.quick:
        result["study"] = default_study()
    result["evaluation_ways"] = evaluation_ways(args.quick)
    result["closed_loop"] = closed_loop(args.quick, loop_fmus)
    from pipeline.cosim.robust import RECORD  # what a co-design run records

    result["closed_loop_codesign"] = closed_loop(args.quick, loop_fmus, RECORD)

    i = result["integrators"]
    t = i["builds"]["today (ERK)"]
    base = i["ratios_vs_today"][i["targets_against"]]
    who = bench_pareto.short(i["targets_against"])
    lines = [
        ("today, default design [us]", 1e6 * t["default_design_s"], "default_design_us"),
        ("today, random median [us]", 1e6 * t["random_median_s"], "random_median_us"),
        (f"{who}/today, default", base["default"], "ratio_default"),
        (f"{who}/today, random median", base["random_median"], "ratio_random_median"),
        *(
            [("today/before, default", i["today_vs_before"]["default"], "vs_before_default"),
             ("today/before, random median", i["today_vs_before"]["random_median"],
              "vs_before_random_median")]
            if i["today_vs_before"] else []
        ),
        (f"NSGA-II {bench_pareto.short(nsga2['target_against'])}/today (pool)",
         nsga2["target_ratio_value"], "nsga2_ratio"),
    ]  # fmt: skip
    loop = result["closed_loop_codesign"]  # the issue's target: the co-design's run
    full = result["closed_loop"]
    lines.append(
        (f"closed loop, 18 signals, {full['target_against'].split(',')[0]}/fast",
         full["target_ratio_value"], "closed_loop_full_ratio")
    )  # fmt: skip
    lines.append(
        (f"co-design run {loop['target_against'].split(',')[0]}/fast",
         loop["target_ratio_value"], "closed_loop_ratio")
    )  # fmt: skip
    if "study" in result:
        s = result["study"]
        lines += [
            ("study evaluations", s["evaluations"], "study_evaluations"),
            ("study search [s]", s["optimization_time_s"], "study_search_s"),
        ]
    print(f"\ntargets{' (quick run: small sizes)' if args.quick else ''}:")
    for label, value, key in lines:
        shown = f"{value:10d}" if isinstance(value, int) else f"{value:10.2f}"
        print(f"  {label:32s} {shown}  {verdict(key, value)}")
    result["targets"] = {
        key: {
            "value": value,
            "target": " ".join(map(str, TARGETS[key])) if key in TARGETS else None,
            "met": verdict(key, value).endswith("PASS"),
        }
        for _, value, key in lines
    }
    result["bench_time_s"] = time.perf_counter() - started
    result["provenance"] = provenance(
        {},
        {
            "ZeroDynamics": extracted(fmu_path("ZeroDynamics")),
            "ZeroDynamics (CVODE Adams)": extracted(cvode_fmu),
            **{m: extracted(fmu_path(m)) for m in LOOP_MODELS},
            **{f"{m} ({CLOSED_LOOP_REV[:7]})": extracted(p) for m, p in (loop_fmus or {}).items()},
        },
    )
    out = RESULTS / "bench" / "bench.json"
    write_json_atomic(out, result)
    print(f"wrote {out} ({result['bench_time_s']:.0f} s)")
    if not nsga2["identical_fronts_today"]:
        raise SystemExit("the fronts of today's FMU differ between serial and pool")


if __name__ == "__main__":
    main()
