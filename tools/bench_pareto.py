"""The Pareto study's NSGA-II alone, end to end, with today's ZeroDynamics FMU (ARKODE ERK,
Prince-Dormand 8(7)), with the previous integrator's (CVODE Adams, built here into
build/bench/cvode with -DZD_METHOD=STEP_CVODE_ADAMS, everything else equal), and with the
FMU as the speed issue found it (commit ISSUE_REV: CVODE Adams, the mechanism evaluated in
every right-hand side; built from git into build/bench/issue-<rev>, skipped without the
history).

The run is configs/pareto.toml with termination n_gen = 200 (population 100: 20 000
evaluations) and no refinement rounds. For each way: the wall time of the whole run (the
pool's start, NSGA-II, the archive, the hypervolume), the evaluations per second of the run
and of the evaluations alone. Today's FMU runs serially and on the fork pool of 2 workers,
whose fronts must be identical (a benchmark of a wrong answer is worthless); the other two
run on the pool. The three pool runs behind the ratios run twice, each keeping its faster
run (load on the shared machine only adds time). Target: the issue's FMU's pool run >= 2x
today's (the CVODE variant's when that build is not there). Optionally (--dask) today's FMU
on a Dask LocalCluster too.

  .venv/bin/python tools/bench_pareto.py [--n-gen N] [--no-serial] [--dask]

Results go to results/bench/pareto.json; tools/bench.py (`make bench`) calls `compare` and
puts the same numbers into results/bench/bench.json.
"""

from __future__ import annotations

import argparse
import copy
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline.files import provenance, write_json_atomic  # noqa: E402
from pipeline.fmi.backends import Backend, DaskBackend  # noqa: E402
from pipeline.fmi.evaluate import Evaluation, Evaluator  # noqa: E402
from pipeline.fmi.fmu import extracted  # noqa: E402
from pipeline.paths import CONFIGS, RESULTS, fmu_path  # noqa: E402
from pipeline.search.nsga2 import max_generations, optimize  # noqa: E402
from pipeline.search.problem import ProblemSpec  # noqa: E402
from pipeline.studies import _common as c  # noqa: E402
from pipeline.studies import pareto  # noqa: E402

N_GEN = 200
WORKERS = 2
TARGET_RATIO = 2.0  # the issue's FMU / today, pool of 2, whole run
VARIANT_DIR = ROOT / "build" / "bench" / "cvode"
VARIANT_CFLAGS = "-O2 -DZD_METHOD=STEP_CVODE_ADAMS"
# "today's path" of the speed targets: the last commit before the ERK work (d0c759e's parent)
ISSUE_REV = "571408f324850caf6b08aba02496eaed9f5260a7"
ISSUE_DIR = ROOT / "build" / "bench" / f"issue-{ISSUE_REV[:7]}"
ISSUE_LABEL = f"at the issue ({ISSUE_REV[:7]})"


def short(label: str) -> str:
    """A build's label in one word: today, previous, issue."""
    return "issue" if label == ISSUE_LABEL else label.split()[0]


def make_zd_fmu(
    fmus_dir: Path, out: Path, what: str, cflags: str | None = None, model: str = "ZeroDynamics"
) -> Path:
    """out/fmi2/<model>.fmu built by the Makefile in fmus_dir (Linux only), made when
    missing or older than its sources; SystemExit with make's output if the build fails."""
    fmu = out / "fmi2" / f"{model}.fmu"
    sundials = Path(os.environ.get("SUNDIALS_DIR") or ROOT / "build" / "sundials").resolve()
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "CFLAGS")
    }
    # CFLAGS from the environment: on make's command line it would replace the Makefile's
    # `CFLAGS += -std=c11 -Wall ... -fPIC` instead of being appended to
    if cflags:
        env["CFLAGS"] = cflags
    cmd = [
        shutil.which("make") or "make", "-s", "-C", str(fmus_dir),
        f"PYTHON={sys.executable}",  # fmpy: the build simulates the reference result
        f"SUNDIALS_DIR={sundials}", "WINDOWS=0", "MACOS=0", f"OUT={out}", str(fmu),
    ]  # fmt: skip
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        flags = f"CFLAGS='{cflags}' " if cflags else ""
        raise SystemExit(
            f"building {what} failed:\n  {flags}{' '.join(cmd)}\n"
            f"{done.stdout[-2000:]}{done.stderr[-2000:]}"
        )
    return fmu


def cvode_variant() -> Path:
    """The ZeroDynamics FMU with the previous integrator, (re)built by make when missing or
    older than its sources. Objects go to OUT/obj, so the main build's are never touched."""
    # make does not see a change of flags: a folder built with other ones starts over
    stamp = VARIANT_DIR / "cflags"
    if not stamp.is_file() or stamp.read_text() != VARIANT_CFLAGS:
        shutil.rmtree(VARIANT_DIR, ignore_errors=True)
    fmu = make_zd_fmu(ROOT / "fmus", VARIANT_DIR, "the CVODE variant", VARIANT_CFLAGS)
    stamp.write_text(VARIANT_CFLAGS)
    return fmu


def issue_variant() -> Path | None:
    """The ZeroDynamics FMU built from ISSUE_REV's fmus/ (git archive, then its own Makefile),
    kept in ISSUE_DIR; None, with the reason printed, where this checkout has no such commit
    (a source tarball, a shallow clone)."""
    fmus = fmus_at(ISSUE_REV, ISSUE_DIR, ("ZeroDynamics",))
    return fmus["ZeroDynamics"] if fmus else None


def fmus_at(rev: str, folder: Path, models: Sequence[str]) -> dict[str, Path] | None:
    """The FMI 2 FMUs `models` built from commit `rev`'s fmus/ (git archive, then its own
    Makefile), kept in folder/out; None, with the reason printed, where this checkout has no
    such commit (a source tarball, a shallow clone)."""
    fmus = {m: folder / "out" / "fmi2" / f"{m}.fmu" for m in models}
    if all(f.is_file() for f in fmus.values()):
        return fmus
    git = shutil.which("git")
    has = git and subprocess.run(
        [git, "-C", str(ROOT), "cat-file", "-e", f"{rev}^{{commit}}"], capture_output=True
    )
    if not git or not has or has.returncode != 0:
        print(f"(no build of {rev[:7]}: the commit is not in this checkout)")
        return None
    src, extracted = folder / "src", folder / "extracted"
    if not extracted.is_file():  # one extraction; make then builds what is missing in it
        shutil.rmtree(folder, ignore_errors=True)
        src.mkdir(parents=True)
        with tempfile.TemporaryFile() as tar:
            subprocess.run(
                [git, "-C", str(ROOT), "archive", rev, "fmus", "tools"], stdout=tar, check=True
            )
            tar.seek(0)
            with tarfile.open(fileobj=tar) as t:
                t.extractall(src, filter="data")
        extracted.write_text(rev + "\n")
    for model in models:
        make_zd_fmu(src / "fmus", folder / "out", f"the {model} FMU of {rev[:7]}", model=model)
    return fmus


class TimedEvaluator(Evaluator):
    """An Evaluator that adds up the wall time spent in evaluate_many."""

    eval_time_s = 0.0

    def evaluate_many(self, designs: Any, *args: Any, **kwargs: Any) -> list[Evaluation]:
        start = time.perf_counter()
        try:
            return super().evaluate_many(designs, *args, **kwargs)
        finally:
            self.eval_time_s += time.perf_counter() - start


def study_config(n_gen: int, fmu: Path) -> dict[str, Any]:
    """configs/pareto.toml as NSGA-II alone for n_gen generations, on the given FMU."""
    config = copy.deepcopy(pareto.load(CONFIGS / "pareto.toml"))
    config["termination"]["n_gen"] = n_gen
    config["refine"]["rounds"] = 0
    config["problem"]["fmu"] = str(fmu)  # a path: ProblemSpec.from_config takes it as is
    config["progress"] = False
    return config


def timed_evaluator(problem: ProblemSpec, workers: int, outputs: Sequence[str]) -> TimedEvaluator:
    """What ProblemSpec.evaluator builds, with the timing."""
    return TimedEvaluator(
        problem.fmu.path,
        problem.names,
        problem.fixed,
        stop_time=problem.horizon,
        tolerance=problem.tolerance,
        workers=workers,
        outputs=outputs,
        rule=problem.rule,
    )


def one_run(config: dict[str, Any], workers: int, backend: Backend | None = None) -> dict[str, Any]:
    """NSGA-II as pipeline.studies.pareto.run runs it, without refinement or checks."""
    problem = c.problem_of(config)  # extracts the FMU (once per process and path)
    columns = pareto.columns_of(problem, config)
    start = time.perf_counter()
    tracker = pareto.front_tracker(problem, config)
    state = pareto.new_state(config, problem)
    # the study's chunking: Dask tasks of dask.batch_size designs, else chunk_size
    chunk = config["dask"]["batch_size"] if isinstance(backend, DaskBackend) else None
    chunk = chunk or config["chunk_size"] or None
    with timed_evaluator(problem, workers, columns[len(problem.names) :]) as ev:
        state = optimize(  # the wall time includes starting and closing the pool
            state,
            ev,
            tracker,
            progress=False,
            total_generations=max_generations(config["nsga2"], config["termination"]),
            backend=backend,
            chunk_size=chunk,
        )
    wall = time.perf_counter() - start
    n = state.counts.evaluations
    return {
        "fmu": str(problem.fmu.path),
        "workers": workers if backend is None else backend.workers,
        "evaluations": n,
        "infeasible": state.counts.infeasible,
        "generations": state.generation,
        "wall_time_s": wall,
        "evaluations_per_s": n / wall,
        "evaluation_time_s": ev.eval_time_s,
        "evaluations_per_s_evaluating": n / ev.eval_time_s,
        "nsga2_and_bookkeeping_s": wall - ev.eval_time_s,
        "front_size": len(state.archive.rows),
        "hypervolume": state.history.hypervolume[-1],
        "front": state.archive.rows,
    }


def run_ways(
    n_gen: int, cvode_fmu: Path, issue_fmu: Path | None, *, serial: bool, dask: bool
) -> dict[str, dict[str, Any]]:
    """Each way's run: today's FMU (serial, pool, optionally Dask), the CVODE variant and the
    issue's FMU (pool); the pool runs behind the ratios twice, each keeping its faster run."""
    config = study_config(n_gen, fmu_path("ZeroDynamics"))
    runs: dict[str, dict[str, Any]] = {}
    if serial:
        runs["today serial"] = one_run(config, 1)
    runs["today pool"] = one_run(config, WORKERS)
    if dask:
        backend = DaskBackend("local", local_workers=WORKERS)
        try:
            runs["today dask"] = one_run(config, WORKERS, backend)
        finally:
            backend.close()
    runs["cvode pool"] = one_run(study_config(n_gen, cvode_fmu), WORKERS)
    if issue_fmu:
        issue_config = study_config(n_gen, issue_fmu)
        issue_config["front"]["columns"] = []  # its own outputs (it has no tau_peak, margins)
        runs["issue pool"] = one_run(issue_config, WORKERS)
    # the pool runs the ratios come from, once more in the same order: each keeps its faster
    # run (load on the shared machine only adds time)
    again = {"today pool": config, "cvode pool": study_config(n_gen, cvode_fmu)}
    if issue_fmu:
        again["issue pool"] = issue_config
    for name, cfg in again.items():
        second = one_run(cfg, WORKERS)
        if second["wall_time_s"] < runs[name]["wall_time_s"]:
            runs[name] = second
    return runs


def print_runs(runs: dict[str, dict[str, Any]]) -> None:
    print(
        f"{'way':13s} {'evals':>6s} {'wall s':>7s} {'evals/s':>8s} {'eval-only/s':>11s} "
        f"{'front':>6s} {'hypervolume':>12s}"
    )
    for name, r in runs.items():
        print(
            f"{name:13s} {r['evaluations']:6d} {r['wall_time_s']:7.2f} "
            f"{r['evaluations_per_s']:8.0f} {r['evaluations_per_s_evaluating']:11.0f} "
            f"{r['front_size']:6d} {r['hypervolume']:12.6g}"
        )


def pool_vs_serial(runs: dict[str, dict[str, Any]]) -> dict[str, float]:
    """Today's pool against today's serial run, printed."""
    serial, pool = runs["today serial"], runs["today pool"]
    out = {
        "speedup_pool_vs_serial": serial["wall_time_s"] / pool["wall_time_s"],
        "speedup_pool_vs_serial_evaluations": (
            serial["evaluation_time_s"] / pool["evaluation_time_s"]
        ),
    }
    print(
        f"pool of {WORKERS} vs serial (today): {out['speedup_pool_vs_serial']:.2f}x the "
        f"run, {out['speedup_pool_vs_serial_evaluations']:.2f}x the evaluations alone"
    )
    return out


def issue_vs_today(runs: dict[str, dict[str, Any]], target: float) -> dict[str, float]:
    """The issue's FMU against today's, pool of WORKERS, printed."""
    out = {
        "ratio_issue_vs_today_pool": target,
        "ratio_issue_vs_today_pool_evaluations": (
            runs["issue pool"]["evaluation_time_s"] / runs["today pool"]["evaluation_time_s"]
        ),
    }
    print(
        f"{ISSUE_LABEL} / today, pool of {WORKERS}: {target:.2f}x the run "
        f"({out['ratio_issue_vs_today_pool_evaluations']:.2f}x the evaluations alone)"
    )
    return out


def compare(n_gen: int = N_GEN, *, serial: bool = True, dask: bool = False) -> dict[str, Any]:
    """Today's FMU (serial, pool, optionally Dask), the CVODE variant and the issue's FMU
    (pool); prints a table and returns the numbers."""
    today_fmu, cvode_fmu, issue_fmu = fmu_path("ZeroDynamics"), cvode_variant(), issue_variant()
    config = study_config(n_gen, today_fmu)
    s = config["nsga2"]
    print(
        f"\nPareto study, NSGA-II alone: population {s['pop_size']} x {n_gen} generations, "
        f"tolerance {config['problem']['tolerance']:g}",
        flush=True,
    )
    runs = run_ways(n_gen, cvode_fmu, issue_fmu, serial=serial, dask=dask)

    today = [r for k, r in runs.items() if k.startswith("today")]
    same = all(np.array_equal(r["front"], today[0]["front"], equal_nan=True) for r in today)
    ratio = runs["cvode pool"]["wall_time_s"] / runs["today pool"]["wall_time_s"]
    eval_ratio = runs["cvode pool"]["evaluation_time_s"] / runs["today pool"]["evaluation_time_s"]
    base = "issue pool" if issue_fmu else "cvode pool"  # what the target is measured against
    target = runs[base]["wall_time_s"] / runs["today pool"]["wall_time_s"]
    print_runs(runs)
    result: dict[str, Any] = {
        "n_gen": n_gen,
        "pop_size": s["pop_size"],
        "runs": {k: {n: v for n, v in r.items() if n != "front"} for k, r in runs.items()},
        "ratio_cvode_vs_today_pool": ratio,
        "ratio_cvode_vs_today_pool_evaluations": eval_ratio,
        "target_against": ISSUE_LABEL if issue_fmu else "previous (CVODE Adams)",
        "target_ratio_value": target,
        "target_ratio": f">= {TARGET_RATIO:g}",
        "target_met": bool(target >= TARGET_RATIO),
        "identical_fronts_today": bool(same),
    }
    if serial:
        result.update(pool_vs_serial(runs))
    if issue_fmu:
        result.update(issue_vs_today(runs, target))
    print(
        f"previous (CVODE) / today (ERK), pool of {WORKERS}: {ratio:.2f}x the run "
        f"({eval_ratio:.2f}x the evaluations alone); target >= {TARGET_RATIO:g}x against "
        f"{result['target_against']}: {'PASS' if target >= TARGET_RATIO else 'MISS'}; "
        "identical fronts of today's FMU across "
        f"{', '.join(k.split()[1] for k in runs if k.startswith('today'))}: {same}"
    )
    fmus = {"ZeroDynamics": extracted(today_fmu)}
    fmus["ZeroDynamics (CVODE Adams)"] = extracted(cvode_fmu)
    if issue_fmu:
        fmus[f"ZeroDynamics {ISSUE_LABEL}"] = extracted(issue_fmu)
    result["provenance"] = provenance(config, fmus)
    return result


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--n-gen", type=int, default=N_GEN, help="generations (default 200)")
    parser.add_argument("--no-serial", action="store_true", help="skip today's serial run")
    parser.add_argument("--dask", action="store_true", help="also a Dask LocalCluster (2 workers)")
    args = parser.parse_args(argv)
    result = compare(args.n_gen, serial=not args.no_serial, dask=args.dask)
    write_json_atomic(RESULTS / "bench" / "pareto.json", result)
    if not result["identical_fronts_today"]:
        raise SystemExit("the fronts of today's FMU differ between the ways of evaluating")
    return result


if __name__ == "__main__":
    main()
