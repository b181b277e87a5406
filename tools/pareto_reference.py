"""`make pareto-reference`: a best-known Pareto front of configs/pareto.toml's problem, built
with a much larger budget than the default study, and the default study measured against it.

Each of --seeds runs the Pareto study with a larger population, more generations, more
rounds of local refinement (without the default's budget) and more densification; the fronts
of all seeds are merged (the nondominated set of their union, with --keep FILE: and of a
previous full front). Its hypervolume, best values and provenance go to
tests/support/data/pareto_reference.json, its extremes and a seeded sample of --stored designs to
tests/support/data/pareto_reference_front.csv (tests/studies/test_pareto_reference.py holds the
default front to both), the whole merged front to results/pareto_reference/front_full.csv. Then
the default study runs with each of --default-seeds; its hypervolume ratio (to the whole
merged front's hypervolume), IGD+ and additive epsilon (against the stored sample;
pipeline/search/indicators.py), best values, evaluations and times go to
results/pareto_reference/summary.json, with their mean and spread. About 15 minutes on 2 cores.

    python tools/pareto_reference.py [--seeds 1 2 3] [--pop 200] [--gens 200] [--rounds 12]
        [--inside 200] [--passes 4] [--densify 200000] [--keep FILE] [--merge-only]
        [--default-seeds 1 2 3 4 5]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from pymoo.indicators.hv import HV

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline import toml_write  # noqa: E402
from pipeline.files import write_csv_atomic, write_json_atomic  # noqa: E402
from pipeline.paths import CONFIGS, RESULTS  # noqa: E402
from pipeline.search import indicators  # noqa: E402
from pipeline.studies import _common, pareto  # noqa: E402

DATA = ROOT / "tests" / "support" / "data" / "pareto_reference_front.csv"
DATA_SUMMARY = ROOT / "tests" / "support" / "data" / "pareto_reference.json"
OUT = RESULTS / "pareto_reference"


def read_front(path: Path, columns: list[str]) -> np.ndarray:
    """The `columns` of a front CSV ('#' comment lines skipped)."""
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    header = lines[0].split(",")
    idx = [header.index(c) for c in columns]
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    return rows[:, idx]


def study_config(base: dict[str, Any], output: Path, **tables: dict[str, Any]) -> Path:
    config = {**base, "output": str(output), "progress": True}
    for name, values in tables.items():
        config[name] = {**base[name], **values}
    config["criticality"] = {**base["criticality"], "enabled": False}  # not needed here
    config["checkpoint"] = {**base["checkpoint"], "every": 0}
    return toml_write.write(output.with_suffix(".toml"), config)


def build_reference(args: argparse.Namespace, base: dict[str, Any], keep: list[str]) -> tuple:
    fronts, runs = [], {}
    for seed in args.seeds:
        out = OUT / f"seed{seed}"
        if args.merge_only:
            summary = json.loads((out / "summary.json").read_text())
        else:
            path = study_config(
                base, out,
                nsga2={"pop_size": args.pop, "seed": seed},
                termination={"n_gen": args.gens},
                refine={"rounds": args.rounds, "inside": args.inside, "seed": seed,
                        "maxiter": 20, "max_evals_per_solve": 300, "max_evaluations": 0},
                densify={"passes": args.passes, "evaluations": args.densify},
            )  # fmt: skip
            summary = pareto.run(path)
        fronts.append(read_front(out / "front.csv", keep))
        runs[str(seed)] = {
            "evaluations": summary["evaluations"],
            "front_size": summary["front_size"],
            "hypervolume": summary["hypervolume"]["final"],
            "wall_time_s": summary["wall_time_s"],
        }
    if args.keep is not None:
        fronts.append(read_front(args.keep, keep))
    merged = np.vstack(fronts)
    return merged, runs


def compare_default(
    seed: int, base: dict[str, Any], problem: Any, f_ref: np.ndarray, hv_full: float
) -> dict[str, Any]:
    out = OUT / f"default_seed{seed}"
    path = study_config(base, out, nsga2={"seed": seed}, refine={"seed": seed})
    summary = pareto.run(path)
    f = read_front(out / "front.csv", list(problem.objectives))
    point = base["hypervolume"]["reference"]
    got: dict[str, Any] = indicators.compare(
        f, f_ref, point, problem.scaled, reference_hypervolume=hv_full
    )
    got["best_relative_to_reference"] = {
        o: float(f[:, i].min() / f_ref[:, i].min() - 1.0)
        for i, o in enumerate(problem.objectives)
        if f_ref[:, i].min() > 0
    }
    got["evaluations"] = summary["evaluations"]
    got["optimization_time_s"] = summary["optimization_time_s"]
    got["wall_time_s"] = summary["wall_time_s"]
    got["front_size"] = summary["front_size"]
    return got


def make_reference(
    args: argparse.Namespace, base: dict[str, Any], problem: Any, keep: list[str]
) -> tuple[dict[str, Any], np.ndarray, float]:
    """Merge the seeds' fronts, write the full front, the stored sample and its summary."""
    n_var, n_obj = len(problem.names), len(problem.objectives)
    merged, runs = build_reference(args, base, keep)
    merged = merged[indicators.nondominated(merged[:, n_var : n_var + n_obj])]
    f_ref = merged[:, n_var : n_var + n_obj]
    point = base["hypervolume"]["reference"]
    hv_full = float(HV(ref_point=problem.scaled(np.asarray(point)))(problem.scaled(f_ref)))
    how = (
        f"the nondominated union of seeds {args.seeds} (population {args.pop}, {args.gens} "
        f"generations, {args.rounds} refinement rounds of {args.inside} inner weights, "
        f"{args.passes} densification passes sharing {args.densify} designs, per seed)"
        + (f" and of {args.keep.name}" if args.keep is not None else "")
    )
    write_csv_atomic(OUT / "front_full.csv", dict(zip(keep, merged.T, strict=True)), [how])
    # stored: the extremes and a seeded sample (for IGD+ and epsilon); the hypervolume is the
    # whole front's, kept as a number
    rng = np.random.default_rng(0)
    extremes = sorted({int(np.argmin(f_ref[:, i])) for i in range(n_obj)})
    rest = np.setdiff1d(np.arange(len(merged)), extremes)
    sample = rng.choice(rest, size=min(len(rest), args.stored - len(extremes)), replace=False)
    stored = merged[np.sort(np.concatenate([extremes, sample]).astype(int))]
    write_csv_atomic(
        DATA,
        dict(zip(keep, stored.T, strict=True)),
        [
            "best-known Pareto front of configs/pareto.toml's problem (tools/pareto_reference.py)",
            f"{how}: {len(merged)} designs, of which these {len(stored)} (the extremes and a "
            f"seeded sample); its hypervolume: {DATA_SUMMARY.name}",
        ],
    )
    reference = {
        "how": how,
        "front_size": len(merged),
        "stored": len(stored),
        "hypervolume": hv_full,
        "hypervolume_reference_point": point,
        "hypervolume_space": "scaled: log(1 + f/s) per objective, s = problem.log_scale",
        "log_scale": list(problem.log_scale),
        "best": {o: float(f_ref[:, i].min()) for i, o in enumerate(problem.objectives)},
        "evaluations": sum(r["evaluations"] for r in runs.values()),
        "runs": runs,
    }
    write_json_atomic(DATA_SUMMARY, reference)
    print(f"wrote {DATA} ({len(stored)} of {len(merged)} designs) and {DATA_SUMMARY}")

    return reference, stored, hv_full


def spread(values: list[float]) -> dict[str, float]:
    v = np.array(values, dtype=float)
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
            "min": float(v.min()), "max": float(v.max())}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--pop", type=int, default=200)
    parser.add_argument("--gens", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=12)
    parser.add_argument("--inside", type=int, default=200)
    parser.add_argument("--passes", type=int, default=4, help="densification passes per seed")
    parser.add_argument("--densify", type=int, default=200_000, help="their designs per seed")
    parser.add_argument(
        "--stored", type=int, default=8000, help="designs kept in tests/support/data"
    )
    parser.add_argument("--keep", type=Path, help="a previous full front to merge in too")
    parser.add_argument(
        "--merge-only", action="store_true", help="merge the seeds' fronts already in results/"
    )
    parser.add_argument(
        "--compare-only",
        action="store_true",
        help="only the default seeds, against tests/support/data",
    )
    parser.add_argument("--default-seeds", type=int, nargs="*", default=[1, 2, 3, 4, 5])
    args = parser.parse_args()
    base = tomllib.loads((CONFIGS / "pareto.toml").read_text())
    problem = _common.problem_of(pareto.load(CONFIGS / "pareto.toml"))
    n_var, n_obj = len(problem.names), len(problem.objectives)
    keep = [*problem.names, *problem.objectives]
    OUT.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()

    if args.compare_only:  # the stored reference as it is
        reference = json.loads(DATA_SUMMARY.read_text())
        stored = read_front(DATA, keep)
        hv_full = reference["hypervolume"]
    else:
        reference, stored, hv_full = make_reference(args, base, problem, keep)

    result: dict[str, Any] = {"reference": reference, "default_seeds": {}}
    for seed in args.default_seeds:
        # IGD+ and epsilon against the stored sample (as the test does), the ratio against
        # the whole front's hypervolume
        f_sample = stored[:, n_var : n_var + n_obj]
        result["default_seeds"][str(seed)] = compare_default(seed, base, problem, f_sample, hv_full)
        print(seed, result["default_seeds"][str(seed)])
    if args.default_seeds:
        per = list(result["default_seeds"].values())
        result["default_spread"] = {
            k: spread([p[k] for p in per])
            for k in ("hypervolume_ratio", "igd_plus", "additive_epsilon", "evaluations",
                      "optimization_time_s", "wall_time_s")
        }  # fmt: skip
        result["default_spread"]["best_relative_to_reference"] = {
            o: spread([p["best_relative_to_reference"][o] for p in per])
            for o in per[0]["best_relative_to_reference"]
        }
    result["wall_time_s"] = time.perf_counter() - start
    write_json_atomic(OUT / "summary.json", result)
    print(json.dumps(result.get("default_spread", {}), indent=1))


if __name__ == "__main__":
    main()
