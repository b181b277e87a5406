"""`make pareto-torque`: how the Pareto front changes under a peak-torque limit.

Runs the default Pareto study (configs/pareto.toml) as shipped and again with the constraint
`tau_peak <= --tau-max` added (the FMU's tau_peak: max |tau| over the horizon), and draws both
fronts in the accuracy-energy and accuracy-mass planes, the designs of the unconstrained front
that break the limit marked (results/pareto_torque_limit/fronts.png, .pdf). The summary says
how many designs break the limit, where they sit, and what the limit costs in hypervolume.

    python tools/pareto_torque_limit.py [--tau-max 0.07]
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline import toml_write  # noqa: E402
from pipeline.files import write_json_atomic  # noqa: E402
from pipeline.paths import CONFIGS, RESULTS  # noqa: E402
from pipeline.report.plots import save  # noqa: E402
from pipeline.studies import pareto  # noqa: E402

OUT = RESULTS / "pareto_torque_limit"


def front_of(path: Path) -> dict[str, np.ndarray]:
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    header = lines[0].split(",")
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    return {name: rows[:, i] for i, name in enumerate(header)}


def run(base: dict[str, Any], name: str, tau_max: float | None) -> tuple[dict, dict]:
    config = {**base, "output": str(OUT / name), "progress": True}
    config["criticality"] = {**base["criticality"], "enabled": False}
    config["checkpoint"] = {**base["checkpoint"], "every": 0}
    if tau_max is not None:
        config["problem"] = {
            **base["problem"],
            "constraints": [*base["problem"]["constraints"], f"tau_peak <= {tau_max!r}"],
            "constraint_scale": [*base["problem"]["constraint_scale"], 1.0],
        }
    summary = pareto.run(toml_write.write(OUT / f"{name}.toml", config))
    return summary, front_of(OUT / name / "front.csv")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tau-max", type=float, default=0.07, help="peak torque limit [N m]")
    args = parser.parse_args()
    base = tomllib.loads((CONFIGS / "pareto.toml").read_text())
    OUT.mkdir(parents=True, exist_ok=True)
    s_free, free = run(base, "unlimited", None)
    s_lim, limited = run(base, "limited", args.tau_max)
    breaks = free["tau_peak"] > args.tau_max

    fig, axes = plt.subplots(1, 2, figsize=(12, 5), layout="constrained")
    for ax, y, label in ((axes[0], "energy", "energy [N² m² s]"), (axes[1], "mass", "mass [kg]")):
        ax.scatter(free["accuracy"][~breaks], free[y][~breaks], s=3, c="0.7",
                   label="front without the limit", rasterized=True)  # fmt: skip
        ax.scatter(free["accuracy"][breaks], free[y][breaks], s=5, c="tab:red",
                   label=f"... its designs with tau_peak > {args.tau_max:g} N m",
                   rasterized=True)  # fmt: skip
        ax.scatter(limited["accuracy"], limited[y], s=3, c="tab:blue", alpha=0.5,
                   label=f"front with tau_peak <= {args.tau_max:g} N m",
                   rasterized=True)  # fmt: skip
        ax.set_xscale("log")
        if y == "energy":
            ax.set_yscale("symlog", linthresh=1e-6, linscale=0.5)
            top = max(free[y].max(), limited[y].max())
            ax.set_ylim(bottom=0.0, top=2.0 * top)  # symlog's autoscale clips the top point
        ax.set_xlabel("accuracy [-]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8, markerscale=3)
    fig.suptitle(
        f"Pareto front with and without a peak-torque limit of {args.tau_max:g} N m: "
        f"{breaks.sum()} of {len(breaks)} designs break it"
    )
    files = save(fig, OUT / "fronts")
    hv_free, hv_lim = s_free["hypervolume"]["final"], s_lim["hypervolume"]["final"]
    ranged = ("k_b", "k_t", "delta_b", "delta_t", "accuracy", "energy", "mass", "alpha_margin")
    summary = {
        "tau_max": args.tau_max,
        "unlimited": {
            "front_size": len(breaks),
            "hypervolume": hv_free,
            "tau_peak_max": float(free["tau_peak"].max()),
        },
        "limited": {
            "front_size": len(limited["accuracy"]),
            "hypervolume": hv_lim,
            "tau_peak_max": float(limited["tau_peak"].max()),
        },
        "designs_breaking_the_limit": int(breaks.sum()),
        "share_breaking_the_limit": float(breaks.mean()),
        "hypervolume_lost": 1.0 - hv_lim / hv_free,
        "breaking_designs_ranges": {
            k: [float(free[k][breaks].min()), float(free[k][breaks].max())] for k in ranged
        }
        if breaks.any()
        else {},
        "files": [p.name for p in files],
    }
    write_json_atomic(OUT / "summary.json", summary)
    print(summary)


if __name__ == "__main__":
    main()
