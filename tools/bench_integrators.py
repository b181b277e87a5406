"""`make bench` part 1: the ZeroDynamics raw C loop (fmus/tests/zd_designs.c) at the study
tolerance, every build (today's, the CVODE variant, the issue's): the FMU's default design,
the random designs of tests/support/data/zd_box_reference.json, and each build's worst
relative errors against its SciPy references (rtol 1e-12) on the designs all accept; among
the builds the FMU before acceptance by error (ACCEPT_REV, issue 20, built from git into
build/bench/accept-<rev>): today's cost at most 10 % above it; and today's cost per
alpha_margin band (tools/bench_margins.py)."""

from __future__ import annotations

import json
import math
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.fmi.fmu import extracted
from pipeline.paths import FMU_DIR, ROOT, fmu_path
from tools import bench_pareto
from tools.bench_common import TOLERANCE, verdict
from tools.bench_margins import margin_bands

BOX = ROOT / "tests" / "support" / "data" / "zd_box_reference.json"
NAMES = ("k_b", "k_t", "delta_b", "delta_t")
OUTPUTS = ("accuracy", "energy", "J1", "tau_peak", "alpha_margin", "dyad_margin")  # zd_designs
COMPARED = ("accuracy", "energy", "J1", "tau_peak")
# tests/fmus/test_zd_box_accuracy.py: relative error |v - ref| / |ref| <= 1e-6 (energy: or
# |v - ref| <= 1e-12), tau_peak within 1e-6 relative
REL, ENERGY_ABS = 1e-6, 1e-12
TODAY, PREVIOUS = "today (ERK)", "previous (CVODE Adams)"
# the FMU before acceptance by its error estimate (issue 20 items 1-2): its alpha_margin >= 0.4
ACCEPT_REV = "a8a2bed90a52d21e4e1f9eaf1e07d59a4d257d9e"
ACCEPT_DIR = ROOT / "build" / "bench" / f"accept-{ACCEPT_REV[:7]}"
ACCEPT_LABEL = f"before ({ACCEPT_REV[:7]})"
# the timings per design a build reports, by the name of its ratio to today's
TIME_KEYS = {"default": "default_design_s", "random_median": "random_median_s",
             "random_p90": "random_p90_s"}  # fmt: skip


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


def per_build_results(
    rows: Sequence[Mapping[str, Any]],
    builds: Mapping[str, Path],
    at_default: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
    box: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, dict[str, Any]]:
    """The designs every build accepts (with a reference), and per build its timings,
    verdicts and accuracy."""
    random = np.array([r["kind"] == "random" for r in rows])
    has_ref = np.array([r["ref"] is not None for r in rows])
    both = has_ref & np.logical_and.reduce([box[k][1] == 0 for k in builds])
    table_accepts = np.array([r["fmu"]["accepted"] for r in rows])
    per_build: dict[str, Any] = {}
    for name in builds:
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
    return both, per_build


def print_timings(
    per_build: Mapping[str, Any], ratios: Mapping[str, Mapping[str, float]], against: str,
    issue: bool,
) -> None:  # fmt: skip
    """The table of times per design and their ratios, and the targets' lines."""
    t = per_build[TODAY]
    others = [n for n in per_build if n != TODAY]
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
            f"{1e6 * per_build[n][TIME_KEYS[rkey]]:9.1f} {ratios[n][rkey]:5.2f}" for n in others
        )
        print(f"{label:26s} {1e6 * t[TIME_KEYS[rkey]]:8.1f} {cells}")
    print(
        f"(previous: today's sources with CVODE Adams; {bench_pareto.ISSUE_LABEL}: the FMU as "
        "the speed issue found it)"
        if issue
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


def print_accuracy(per_build: Mapping[str, Any], compared: int, issue: bool) -> None:
    """Each build's worst relative errors against SciPy, and its rejections."""
    print(
        f"worst relative error vs SciPy (rtol 1e-12) over the {compared} designs every "
        "build accepts (the issue's FMU has no tau_peak):"
        if issue
        else f"worst relative error vs SciPy (rtol 1e-12) over the {compared} designs both accept:"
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


def print_vs_before(ratios: Mapping[str, Mapping[str, float]]) -> dict[str, float]:
    """Today's cost against the FMU before acceptance by error (the issue: at most 1.10)."""
    vs_before = {k: 1.0 / ratios[ACCEPT_LABEL][k] for k in ("default", "random_median")}
    for label, key, value in (
        ("today/before, default", "vs_before_default", vs_before["default"]),
        ("today/before, random median", "vs_before_random_median", vs_before["random_median"]),
    ):
        print(f"  {label:30s} {value:8.2f}  {verdict(key, value)}")
    return vs_before


def integrators(
    quick: bool, cvode_fmu: Path, issue_fmu: Path | None, accept_fmu: Path | None = None
) -> dict[str, Any]:
    data = json.loads(BOX.read_text())
    rows: list[dict[str, Any]] = data["designs"]
    if quick:
        rows = [r for r in rows if r["kind"] == "random"][:50]
    random = np.array([r["kind"] == "random" for r in rows])
    builds = {TODAY: fmu_path("ZeroDynamics"), PREVIOUS: cvode_fmu}
    if issue_fmu:
        builds[bench_pareto.ISSUE_LABEL] = issue_fmu
    if accept_fmu:
        builds[ACCEPT_LABEL] = accept_fmu
    dirs = {k: extracted(p).unzip_dir for k, p in builds.items()}
    today_fmu = extracted(builds[TODAY])
    default = [[today_fmu.parameters[n] for n in NAMES]]  # the model description's starts

    repeats, rounds = (101, 3) if quick else (201, 5)
    print(
        f"\n1. ZeroDynamics raw C loop (zd_designs), tolerance {TOLERANCE:g}: default design "
        f"{default[0]}, {int(random.sum())} random box designs ...",
        flush=True,
    )
    at_default = timed_rounds(dirs, default, repeats, rounds)
    box = timed_rounds(dirs, [r["p"] for r in rows], 5, 3)
    both, per_build = per_build_results(rows, builds, at_default, box)
    same = np.array_equal(box[TODAY][2], box[PREVIOUS][2], equal_nan=True)
    if same:  # two builds with bitwise the same costs: the variant is not the other integrator
        print("WARNING: both builds give bitwise the same outputs: is ZD_METHOD still honoured?")
    t = per_build[TODAY]
    ratios = {  # per other build: its time / today's
        name: {k: b[key] / t[key] for k, key in TIME_KEYS.items()}
        for name, b in per_build.items()
        if name != TODAY
    }
    # the targets' "today's path": the FMU as the issue found it, else the CVODE variant
    against = bench_pareto.ISSUE_LABEL if issue_fmu else PREVIOUS
    print_timings(per_build, ratios, against, issue_fmu is not None)
    vs_before = print_vs_before(ratios) if accept_fmu else {}
    print("cost per alpha_margin band, today:")
    sec_t, status_t, values_t = box[TODAY]
    box_margin = np.where(status_t == 0, values_t[:, OUTPUTS.index("alpha_margin")], np.nan)
    bands = margin_bands(
        timed_rounds, dirs[TODAY], box_margin[random], (sec_t[random], status_t[random]), quick
    )
    print_accuracy(per_build, int(both.sum()), issue_fmu is not None)
    return {
        "tolerance": TOLERANCE,
        "default_design": dict(zip(NAMES, default[0], strict=True)),
        "repeats": {"default": [rounds, repeats], "box": [3, 5]},
        "timing": "per design: least over rounds of the driver's median over repeats",
        "accuracy_reference": data["reference"],
        "designs_compared": int(both.sum()),
        "bitwise_same_outputs": bool(same),
        "builds": per_build,
        "ratio_previous_vs_today": ratios[PREVIOUS],
        "ratios_vs_today": ratios,
        "targets_against": against,
        "today_vs_before": vs_before,
        "cost_per_margin_band": bands,
    }
