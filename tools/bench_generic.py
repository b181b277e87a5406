"""`make bench` part 6: the five-bar from configs/mechanisms/fivebar.toml on the generic kernel
(build/fmus/fivebar, make mechanism-fmus) against the hand kernel's FMU, side by side in the
raw C loop (fmus/tests/zd_designs.c) at the study tolerance: the default design and the
median of the 1000 random box designs, whether their outputs are equal (the issue's bar for
replacing the hand kernel: within 1.2x and equal), and one call of lk_zd, lkcs_zd, lk_state
on each kernel (fmus/tests/linkage_probe.c --time)."""

from __future__ import annotations

import json
import subprocess
from collections.abc import Sequence
from typing import Any

import numpy as np

from pipeline.fmi.fmu import extracted
from pipeline.mechanisms.description import load_description
from pipeline.paths import CONFIGS, FMU_DIR, fmu_path
from tools.bench_common import TOLERANCE
from tools.bench_integrators import BOX, COMPARED, NAMES, OUTPUTS, timed_rounds

GENERIC_FIVEBAR = FMU_DIR / "fivebar" / "fmi2" / "ZeroDynamics.fmu"
GENERIC_RATIO_MAX = 1.2  # the "as fast": the generic path within 1.2x of the hand one


def kernel_calls(design: Sequence[float]) -> dict[str, dict[str, float]]:
    """ns per call of lk_zd, lkcs_zd, lk_state on each kernel (fmus/tests/linkage_probe.c
    --time) at the start of the paper's stroke, the five-bar's default parameters with the
    design's springs and depths."""
    base = [p.default for p in load_description(CONFIGS / "mechanisms" / "fivebar.toml").parameters]
    row = [*design, *base[len(design) :], -0.0235, 0.175, 0.1, 0.2, -0.0125]
    text = " ".join(repr(float(v)) for v in row) + "\n"
    out = {}
    for name, folder in (("hand kernel", FMU_DIR), ("generic kernel", FMU_DIR / "fivebar")):
        run = subprocess.run(
            [str(folder / "bin" / "linkage_probe"), "--time", "200000"],
            input=text, capture_output=True, text=True, check=True,
        )  # fmt: skip
        out[name] = json.loads(run.stdout)
    return out


def generic_kernel(quick: bool) -> dict[str, Any] | None:
    """The hand kernel's ZeroDynamics FMU against the generic five-bar's, side by side."""
    if not GENERIC_FIVEBAR.exists():
        print(f"\n6. generic kernel: {GENERIC_FIVEBAR} not built (make mechanism-fmus): skipped")
        return None
    rows = [r for r in json.loads(BOX.read_text())["designs"] if r["kind"] == "random"]
    rows = rows[:50] if quick else rows
    builds = {"hand kernel": fmu_path("ZeroDynamics"), "generic kernel": GENERIC_FIVEBAR}
    dirs = {k: extracted(p).unzip_dir for k, p in builds.items()}
    hand_fmu = extracted(builds["hand kernel"])
    default = [[hand_fmu.parameters[n] for n in NAMES]]
    repeats, rounds = (101, 3) if quick else (201, 5)
    print(
        f"\n6. generic kernel vs hand kernel, ZeroDynamics raw C loop (zd_designs), tolerance "
        f"{TOLERANCE:g}: default design, {len(rows)} random box designs ...",
        flush=True,
    )
    at_default = timed_rounds(dirs, default, repeats, rounds)
    box = timed_rounds(dirs, [r["p"] for r in rows], 5, 3)
    hand_status, hand_values = box["hand kernel"][1:]
    gen_status, gen_values = box["generic kernel"][1:]
    both = (hand_status == 0) & (gen_status == 0)
    rel = np.abs(gen_values[both] - hand_values[both]) / np.maximum(
        np.abs(hand_values[both]), 1e-300
    )
    costs = rel[:, [OUTPUTS.index(n) for n in COMPARED]].max(axis=1)
    out: dict[str, Any] = {
        "fmus": {k: str(p) for k, p in builds.items()},
        "default_design_s": {k: float(at_default[k][0][0]) for k in dirs},
        "random_median_s": {k: float(np.median(box[k][0])) for k in dirs},
        "same_verdicts": bool(np.array_equal(hand_status, gen_status)),
        "bitwise_equal_designs": int(np.sum(costs == 0.0)),
        "designs_compared": int(both.sum()),
        "costs_rel_diff_median": float(np.median(costs)),
        "costs_rel_diff_max": float(costs.max()),
        "costs_within_1e-9": float(np.mean(costs <= 1e-9)),
    }
    ratio = {
        "default": out["default_design_s"]["generic kernel"]
        / out["default_design_s"]["hand kernel"],
        "random_median": out["random_median_s"]["generic kernel"]
        / out["random_median_s"]["hand kernel"],
    }
    out["ratio_generic_vs_hand"] = ratio
    out["kernel_calls_ns"] = kernel_calls(default[0])
    fast = max(ratio.values()) <= GENERIC_RATIO_MAX
    equal = out["same_verdicts"] and out["costs_rel_diff_max"] <= 1e-7
    out["within_1.2x_and_equal"] = bool(fast and equal)
    print(f"{'per design, us':26s} {'hand':>8s} {'generic':>8s} ratio")
    for label, key, rkey in (
        ("default design", "default_design_s", "default"),
        ("random: median", "random_median_s", "random_median"),
    ):
        t = out[key]
        print(
            f"{label:26s} {1e6 * t['hand kernel']:8.1f} {1e6 * t['generic kernel']:8.1f} "
            f"{ratio[rkey]:5.2f}"
        )
    calls = out["kernel_calls_ns"]
    for fn in ("lk_zd", "lkcs_zd", "lk_state"):
        hand, gen = calls["hand kernel"][f"{fn}_ns"], calls["generic kernel"][f"{fn}_ns"]
        print(f"{'one ' + fn + ', ns':26s} {hand:8.1f} {gen:8.1f} {gen / hand:5.2f}")
    print(
        f"outputs on the {out['designs_compared']} designs both accept: same verdicts "
        f"{out['same_verdicts']}, costs' relative difference median "
        f"{out['costs_rel_diff_median']:.1e}, max {out['costs_rel_diff_max']:.1e}, "
        f"{100 * out['costs_within_1e-9']:.1f} % within 1e-9"
    )
    print(
        "the generic five-bar is within 1.2x of the hand kernel and equal (to the FMUs' "
        "rounding floor): it may replace it"
        if out["within_1.2x_and_equal"]
        else "the generic five-bar is not within 1.2x and equal: the hand kernel stays"
    )
    return out
