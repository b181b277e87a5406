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
                   designs of tests/support/data/zd_border_reference.json (bench_margins.py)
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
  6. generic kernel  the five-bar from configs/mechanisms/fivebar.toml on the generic kernel
                   (build/fmus/fivebar) against the hand kernel's FMU, side by side: the
                   default design, the median of the random box designs, whether they are
                   equal, and one call of each kernel (tools/bench_generic.py)

  .venv/bin/python tools/bench.py [--quick] [--part 1]

--quick: 50 random designs, NSGA-II 100 x 20, no study, fewer repeats: a smoke test. Per
design the median of repeats, the least over rounds that alternate the builds (a shared
machine's load only adds time): compare the ratios. Results go to
results/bench/bench.json (and results/bench/pareto.json). The parts: bench_integrators.py (1),
bench_pareto.py (2), default_study below (3), bench_ways.py (4), bench_closed_loop.py (5),
bench_generic.py (6);
bench_common.py the targets.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "support"))

from pipeline.files import provenance, write_json_atomic  # noqa: E402
from pipeline.fmi.fmu import extracted  # noqa: E402
from pipeline.paths import CONFIGS, RESULTS, fmu_path  # noqa: E402
from pipeline.studies import pareto  # noqa: E402
from pipeline.toml_write import value as toml_value  # noqa: E402
from tools import bench_pareto  # noqa: E402
from tools.bench_closed_loop import (  # noqa: E402
    CLOSED_LOOP_DIR,
    CLOSED_LOOP_REV,
    LOOP_MODELS,
    closed_loop,
)
from tools.bench_common import TARGETS, verdict  # noqa: E402
from tools.bench_generic import generic_kernel  # noqa: E402
from tools.bench_integrators import ACCEPT_DIR, ACCEPT_REV, integrators  # noqa: E402
from tools.bench_ways import evaluation_ways  # noqa: E402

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


# ----------------------------------------------------------------------------- main


def target_lines(result: Mapping[str, Any]) -> list[tuple[str, float, str]]:
    """The measured values that have targets (bench_common.TARGETS): label, value, key."""
    i, nsga2 = result["integrators"], result["nsga2"]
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
    return lines


def report_targets(result: dict[str, Any], quick: bool) -> None:
    """Print the targets' verdicts and keep them in the result."""
    lines = target_lines(result)
    print(f"\ntargets{' (quick run: small sizes)' if quick else ''}:")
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
    result["generic_kernel"] = generic_kernel(args.quick)
    report_targets(result, args.quick)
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
