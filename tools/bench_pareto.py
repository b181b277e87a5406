"""The Pareto study's speed: NSGA-II with the default config (population 100 x 200
generations = 20 000 evaluations) through the ZeroDynamics FMU, serial and on the local fork
pool (2 workers), and optionally (--dask) on a Dask LocalCluster of 2 workers.

For each way: the wall time of the whole run (NSGA-II, the archive, the hypervolume), the
evaluations per second of the run and of the evaluations alone, and the parallel speed-up.
The fronts must be identical whichever way (a benchmark of a wrong answer is worthless).
Target: 20 000 evaluations in under 30 s on this 2-core machine. Results go to
results/bench/pareto.json. `make bench` runs it after tools/bench.py's own benchmark.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline.evaluate import Backend, DaskBackend, Evaluation, Evaluator  # noqa: E402
from pipeline.fmu import FMU  # noqa: E402
from pipeline.io import provenance, write_json_atomic  # noqa: E402
from pipeline.paths import CONFIGS, RESULTS, fmu_path  # noqa: E402
from pipeline.studies import _common as c  # noqa: E402
from pipeline.studies import pareto  # noqa: E402

TARGET_S = 30.0


class TimedEvaluator(Evaluator):
    """An Evaluator that adds up the wall time spent in evaluate_many."""

    eval_time_s = 0.0

    def evaluate_many(self, designs: Any, *args: Any, **kwargs: Any) -> list[Evaluation]:
        start = time.perf_counter()
        try:
            return super().evaluate_many(designs, *args, **kwargs)
        finally:
            self.eval_time_s += time.perf_counter() - start


def one_run(config: dict[str, Any], workers: int, backend: Backend | None) -> dict[str, Any]:
    config = {**config, "workers": workers}
    ev = TimedEvaluator(
        fmu_path("ZeroDynamics"),
        pareto.NAMES,
        c.model_parameters(config["model"]),
        tolerance=config["model"]["tolerance"],
        workers=workers,
    )
    with ev:  # the wall time includes starting the pool
        start = time.perf_counter()
        state = pareto.optimize(config, ev, pareto.new_state(config), backend=backend)
        wall = time.perf_counter() - start
    n = state.counts.evaluations
    return {
        "workers": workers if backend is None else backend.workers,
        "evaluations": n,
        "generations": state.generation,
        "wall_time_s": wall,
        "evaluations_per_s": n / wall,
        "evaluation_time_s": ev.eval_time_s,
        "evaluations_per_s_evaluating": n / ev.eval_time_s,
        "nsga2_and_bookkeeping_s": wall - ev.eval_time_s,
        "front_size": len(state.archive.rows),
        "hypervolume": state.hypervolume[-1],
        "front": state.archive.rows,
    }


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dask", action="store_true", help="also a Dask LocalCluster (2 workers)")
    args = parser.parse_args(argv if argv is not None else [])
    config = pareto.load(CONFIGS / "pareto.toml")
    config["progress"] = False
    s, t = config["nsga2"], config["termination"]
    print(
        f"\nPareto study: NSGA-II population {s['pop_size']} x {t['n_gen']} generations",
        flush=True,
    )
    runs = {"serial": one_run(config, 1, None), "pool": one_run(config, 2, None)}
    if args.dask:
        backend = DaskBackend("local", local_workers=2)
        try:
            runs["dask"] = one_run(config, 2, backend)
        finally:
            backend.close()
    same = all(np.array_equal(r["front"], runs["serial"]["front"]) for r in runs.values())
    speedup = runs["serial"]["wall_time_s"] / runs["pool"]["wall_time_s"]
    eval_speedup = runs["serial"]["evaluation_time_s"] / runs["pool"]["evaluation_time_s"]

    print(f"{'way':8s} {'evals':>7s} {'wall s':>8s} {'evals/s':>9s} {'evals/s (eval only)':>20s}")
    for name, r in runs.items():
        print(
            f"{name:8s} {r['evaluations']:7d} {r['wall_time_s']:8.2f} "
            f"{r['evaluations_per_s']:9.0f} {r['evaluations_per_s_evaluating']:20.0f}"
        )
    best = min(r["wall_time_s"] for r in runs.values())
    print(
        f"parallel speed-up (pool of 2 vs serial): {speedup:.2f} for the run, "
        f"{eval_speedup:.2f} for the evaluations alone"
    )
    print(
        f"20 000 evaluations: fastest {best:.1f} s, target < {TARGET_S:g} s: "
        f"{'ok' if best < TARGET_S else 'MISSED'}; identical fronts: {same}"
    )
    result = {
        "runs": {k: {n: v for n, v in r.items() if n != "front"} for k, r in runs.items()},
        "speedup_pool_vs_serial": speedup,
        "speedup_pool_vs_serial_evaluations": eval_speedup,
        "target_s": TARGET_S,
        "target_met": bool(runs["pool"]["wall_time_s"] < TARGET_S),
        "identical_fronts": bool(same),
        "provenance": provenance(config, {"ZeroDynamics": FMU(fmu_path("ZeroDynamics"))}),
    }
    write_json_atomic(RESULTS / "bench" / "pareto.json", result)
    if not same:
        raise SystemExit("the fronts differ between the ways of evaluating")
    return result


if __name__ == "__main__":
    main(sys.argv[1:])
