"""What the parts of `make bench` (tools/bench.py) share: the study tolerance the
ZeroDynamics timings run at, the speed targets and their verdicts. tools/bench.py puts the
repository and tests/support on the path before it imports the parts."""

from __future__ import annotations

from pipeline.paths import CONFIGS
from pipeline.studies import pareto
from tools import bench_pareto

T_R = 0.4579
TOLERANCE = float(pareto.load(CONFIGS / "pareto.toml")["problem"]["tolerance"])  # 2e-10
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
