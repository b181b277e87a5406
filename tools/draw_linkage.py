"""The five-bar of the case study, drawn from the project's own numbers (docs/linkage.png).

The pivots and link lengths are the Mechanism FMU's parameter defaults (its model description,
i.e. fmus/mechanism/linkage_vars.h); the joints C and E at each end-effector position come from
the C kernel itself (fmus/tests/mechanism_probe). Drawn: the pose at the stroke centre
(x_c, r_y), where both springs are unloaded, and, dashed, the poses at the two ends of the
reference stroke r_x on y = r_y. See docs/case_study.md sec. 1.

    python tools/draw_linkage.py [--out docs/linkage.png]      (after `make fmus`)
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from fmpy import read_model_description  # noqa: E402
from matplotlib.patches import FancyArrowPatch  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline.paths import FMU_DIR, fmu_path  # noqa: E402

X_C, AMPLITUDE, R_Y = -0.0125, -0.011, 0.175  # the default task (docs/case_study.md sec. 6)


def defaults() -> dict[str, float]:
    """The Mechanism FMU's parameter start values."""
    md = read_model_description(str(fmu_path("Mechanism")))
    return {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}


def pose(x: float, y: float, p: dict[str, float]) -> dict:
    """Joints C and E and the joint angles at D = (x, y), from the C kernel."""
    exe = FMU_DIR / "bin" / "mechanism_probe"
    args = [p["k_b"], p["k_t"], p["delta_b"], p["delta_t"], x, y, 0.0, 0.0]
    out = subprocess.run(
        [str(exe), *map(str, args)], check=True, capture_output=True, text=True
    ).stdout
    got = json.loads(out)
    if got["pose_status"] != 0:
        raise SystemExit(f"mechanism_probe: pose status {got['pose_status']} at ({x}, {y})")
    return got


MM = 1e3  # the figure's unit


def draw_poses(ax: Any, p: dict[str, float]) -> dict:
    """The stroke's end poses dashed, the pose at the stroke centre, the ground pivots;
    returns the centre pose (mechanism_probe's)."""
    a, b = (p["A_x"], p["A_y"]), (p["B_x"], p["B_y"])
    mm = MM
    for x in (X_C + AMPLITUDE, X_C - AMPLITUDE):  # the stroke's ends
        g = pose(x, R_Y, p)
        pts = [a, g["C"], (x, R_Y), g["E"], b]
        ax.plot(*zip(*[(u * mm, v * mm) for u, v in pts], strict=True), "--", color="0.6", lw=1)

    g = pose(X_C, R_Y, p)
    c, d, e = tuple(g["C"]), (X_C, R_Y), tuple(g["E"])
    chain = [a, c, d, e, b]
    xs, ys = zip(*[(u * mm, v * mm) for u, v in chain], strict=True)
    ax.plot(xs, ys, "-", color="C0", lw=3, solid_capstyle="round", zorder=2)
    ax.plot(xs, ys, "o", ms=8, mfc="white", mec="k", zorder=3)
    for pivot in (a, b):  # ground pivots
        px, py = pivot[0] * mm, pivot[1] * mm
        ax.plot([px - 8, px + 8], [py - 7, py - 7], "k-", lw=1.5)
        for k in range(5):
            ax.plot([px - 8 + 4 * k, px - 12 + 4 * k], [py - 7, py - 11], "k-", lw=0.8)
        ax.plot([px - 4, px, px + 4], [py - 7, py, py - 7], "k-", lw=1)
    return g


def label_joints_and_links(ax: Any, p: dict[str, float], g: dict) -> None:
    a, b = (p["A_x"], p["A_y"]), (p["B_x"], p["B_y"])
    c, d, e = tuple(g["C"]), (X_C, R_Y), tuple(g["E"])
    mm = MM
    names = {"A": (a, (-14, 6)), "C": (c, (-10, 8)), "D": (d, (-6, 10)),
             "E": (e, (8, 2)), "B": (b, (8, -4))}  # fmt: skip
    for n, (pt, off) in names.items():
        ax.annotate(n, (pt[0] * mm, pt[1] * mm), xytext=off, textcoords="offset points",
                    fontsize=13, weight="bold")  # fmt: skip
    links = [
        (a, c, f"link 1 (crank, actuated)\n$l_1$ = {p['l_1']:.3f} m", (-115, -40)),
        (c, d, f"link 2 (coupler)\n$l_2$ = {p['l_2']:.3f} m", (-40, 26)),
        (d, e, f"link 3 (top, depth $\\delta_t$)\n$l_3$ = {p['l_3']:.3f} m", (10, 8)),
        (e, b, f"link 4 (bottom, depth $\\delta_b$)\n$l_4$ = {p['l_4']:.3f} m", (12, -6)),
    ]
    for p0, p1, text, off in links:
        mid = ((p0[0] + p1[0]) / 2 * mm, (p0[1] + p1[1]) / 2 * mm)
        ax.annotate(text, mid, xytext=off, textcoords="offset points", fontsize=9, color="C0")


def draw_loads_and_stroke(ax: Any, p: dict[str, float], g: dict) -> None:
    """The torque u on joint 1 at A, the springs k_b (link 4 to the frame, at B) and k_t (at
    E), and the reference stroke on y = r_y."""
    a, b, e = (p["A_x"], p["A_y"]), (p["B_x"], p["B_y"]), tuple(g["E"])
    mm = MM
    ax.add_patch(FancyArrowPatch((a[0] * mm + 14, a[1] * mm - 4), (a[0] * mm - 4, a[1] * mm + 14),
                                 connectionstyle="arc3,rad=0.6", arrowstyle="-|>",
                                 mutation_scale=14, color="C3", lw=1.5))  # fmt: skip
    ax.annotate("u", (a[0] * mm + 12, a[1] * mm + 10), color="C3", fontsize=13)
    for pt, label, off in ((b, "$k_b$ on $\\theta_4$", (14, 12)), (e, "$k_t$ on $q_4$", (10, -18))):
        t = [2 * math.pi * k / 40 for k in range(0, 81)]
        r = [2.0 + 4.0 * k / 80 for k in range(81)]
        ax.plot([pt[0] * mm + rr * math.cos(tt) for rr, tt in zip(r, t, strict=True)],
                [pt[1] * mm + rr * math.sin(tt) for rr, tt in zip(r, t, strict=True)],
                color="C2", lw=1)  # fmt: skip
        ax.annotate(label, (pt[0] * mm, pt[1] * mm), xytext=off, textcoords="offset points",
                    color="C2", fontsize=11)  # fmt: skip

    lo, hi = (X_C + AMPLITUDE) * mm, (X_C - AMPLITUDE) * mm
    ax.annotate("", (hi, R_Y * mm + 7), (lo, R_Y * mm + 7),
                arrowprops=dict(arrowstyle="<->", color="C1", lw=1.5))  # fmt: skip
    ax.annotate(f"stroke $r_x$ = {lo:.1f} ... {hi:.1f} mm\non $y = r_y$ = {R_Y * mm:.0f} mm",
                (lo, R_Y * mm + 9), xytext=(-20, 30), textcoords="offset points",
                color="C1", fontsize=9)  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "linkage.png")
    args = ap.parse_args()
    p = defaults()
    fig, ax = plt.subplots(figsize=(9.0, 6.6))
    g = draw_poses(ax, p)
    label_joints_and_links(ax, p, g)
    draw_loads_and_stroke(ax, p, g)
    q = g["q"]
    ax.set_title(
        f"Five-bar A-C-D-E-B at the stroke centre D = ({X_C:.4f}, {R_Y:.3f}) m (dashed: the "
        f"stroke's ends)\nq = ({q[0]:.2f}, {q[1]:.2f}, {q[2]:.2f}, {q[3]:.2f}) rad: the chain "
        "turns clockwise at C, D and E",
        fontsize=10,
    )
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3)
    ax.set_xlim(-290, 60)
    ax.set_ylim(-25, 265)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(args.out)


if __name__ == "__main__":
    main()
