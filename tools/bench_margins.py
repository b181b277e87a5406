"""`make bench` part 1's cost per alpha_margin band (issue 20 item 4): today's ZeroDynamics
per design over the box's random designs (already timed by part 1) and the border designs of
tests/support/data/zd_border_reference.json, which acceptance by the error estimate solves
again at tighter tolerances when their margin is below 0.4."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.paths import ROOT

BORDER = ROOT / "tests" / "support" / "data" / "zd_border_reference.json"
BANDS = (0.0, 0.01, 0.1, 0.2, 0.4, math.inf)  # alpha_margin bands of the cost per band


def margin_bands(
    timed_rounds: Callable[..., dict[str, Any]],
    today_dir: Path,
    box_margin: np.ndarray,
    box: tuple[np.ndarray, np.ndarray],
    quick: bool,
) -> dict[str, Any]:
    """Today's cost per alpha_margin band: the box's random designs (timed already; margin:
    today's output, NaN where rejected) and the border designs (margin: the table's, from a
    run with every estimate accepted), timed by part 1's `timed_rounds`."""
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
