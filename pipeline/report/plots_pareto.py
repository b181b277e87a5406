"""Figures of the Pareto study. A plot function draws what it is given and computes nothing.

Objectives come as rows, one column per objective of the problem. An objective whose values
span two decades or more (the paper's accuracy and energy) is drawn on a log axis; where it
comes down near zero (the energy of designs that hardly move, ~1e-20) the axis is
logarithmic only above a floor of 1e-8 of its largest value (symlog; the 3-D figure draws
log10 of the values clipped at that floor). Each function writes `<base>.png` and
`<base>.pdf` and returns both paths.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes as MplAxes  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from .plots import save  # noqa: E402

PRETTY = {  # the paper's objectives, written out; any other output is shown by name and unit
    "accuracy": "accuracy  $\\int \\epsilon^T Q \\epsilon\\, ds + \\epsilon(T)^T S \\epsilon(T)$",
    "energy": "energy  $\\int \\tau^2 ds$",
}
UNITS = {"N2.m2.s": "N$^2$m$^2$s", "kg.m2": "kg m$^2$", "N.m": "N m", "1/s2": "1/s$^2$"}
REFERENCE_STYLE = {
    "J1": {"marker": "*", "color": "tab:red", "s": 260},
    "J2": {"marker": "D", "color": "darkorange", "s": 110},
}
PICK_STYLES = (
    {"marker": "X", "color": "black", "s": 70},
    {"marker": "s", "color": "tab:green", "s": 90},
)


@dataclass(frozen=True)
class Axes:
    """What an objective axis shows: its name and its label with the FMU's unit."""

    names: tuple[str, ...]
    labels: tuple[str, ...]
    short: tuple[str, ...]

    @classmethod
    def of(cls, problem: Any) -> Axes:
        labels, short = [], []
        for n in problem.objectives:
            unit = problem.fmu.variables[n].unit or ""
            u = f" [{UNITS.get(unit, unit)}]" if unit else ""
            labels.append(PRETTY.get(n, n) + u)
            short.append(n + u)
        return cls(tuple(problem.objectives), tuple(labels), tuple(short))


def _floor(v: np.ndarray) -> float:
    """Where a log axis of these values starts: 1e-8 of the largest, or the smallest if above."""
    pos = v[np.isfinite(v) & (v > 0.0)]
    return float(max(pos.max() * 1e-8, pos.min())) if len(pos) else 1.0


def _logarithmic(v: np.ndarray) -> bool:
    """Log axes for non-negative values spanning two decades or more above the floor."""
    v = v[np.isfinite(v)]
    return bool(len(v) and v.min() >= 0.0 and v.max() > 0.0 and v.max() / _floor(v) >= 100.0)


def _marks(
    references: Mapping[str, np.ndarray], picks: Mapping[str, np.ndarray]
) -> list[tuple[str, np.ndarray, dict]]:
    """(label, points (k, n_obj), scatter style) of the reference designs and the picks."""
    out = []
    for name, f in references.items():
        style = REFERENCE_STYLE.get(name, {"marker": "P", "color": "tab:red", "s": 120})
        out.append((f"weighted-sum {name} optimum", np.atleast_2d(f), style))
    for (name, f), style in zip(picks.items(), PICK_STYLES, strict=False):
        out.append((name, np.atleast_2d(f), style))
    return out


def front_3d_figure(
    base: Path,
    front: np.ndarray,
    axes: Axes,
    references: Mapping[str, np.ndarray],
    picks: Mapping[str, np.ndarray],
) -> list[Path]:
    """The front in 3-D over the first three objectives (log10 where they span decades),
    coloured by the third."""
    fig = plt.figure(figsize=(8.5, 7.0), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    logs = [_logarithmic(front[:, k]) for k in range(3)]

    floors = [_floor(front[:, k]) for k in range(3)]

    def coord(f: np.ndarray, k: int) -> np.ndarray:
        return np.log10(np.maximum(f[:, k], floors[k])) if logs[k] else f[:, k]

    sc = ax.scatter(
        coord(front, 0), coord(front, 1), coord(front, 2), c=front[:, 2], cmap="viridis", s=6,
        alpha=0.75, rasterized=True,  # thousands of points: a bitmap layer in the PDF
    )  # fmt: skip
    for label, f, style in _marks(references, picks):
        ax.scatter(
            coord(f, 0), coord(f, 1), coord(f, 2), label=label, edgecolors="white",
            linewidths=0.6, depthshade=False, **style,
        )  # fmt: skip
    names = [f"log$_{{10}}$ {axes.short[k]}" if logs[k] else axes.short[k] for k in range(3)]
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    ax.set_zlabel(names[2])
    ax.view_init(elev=22, azim=-128)
    fig.colorbar(sc, ax=ax, label=axes.short[2], shrink=0.6, pad=0.08)
    ax.legend(loc="upper left", fontsize=8)
    more = f" (of {len(axes.names)} objectives)" if len(axes.names) > 3 else ""
    ax.set_title(f"Pareto front: {len(front)} nondominated designs{more}")
    return save(fig, base)


def projections_figure(
    base: Path,
    front: np.ndarray,
    axes: Axes,
    references: Mapping[str, np.ndarray],
    picks: Mapping[str, np.ndarray],
) -> list[Path]:
    """Every pairwise projection of the front, coloured by another objective."""
    n = front.shape[1]
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    cols = 3 if len(pairs) >= 3 else len(pairs)
    rows = math.ceil(len(pairs) / cols)
    fig, grid = plt.subplots(rows, cols, figsize=(5.4 * cols, 5.0 * rows), layout="constrained")
    flat = np.atleast_1d(grid).ravel()
    for ax, (i, j) in zip(flat, pairs, strict=False):
        k = next(m for m in range(n) if m not in (i, j)) if n > 2 else j
        _projection(ax, fig, front, axes, i, j, k)
        for label, f, style in _marks(references, picks):
            ax.scatter(f[:, i], f[:, j], label=label, edgecolors="white", linewidths=0.6, **style)
    for ax in flat[len(pairs) :]:
        ax.set_visible(False)
    flat[0].legend(loc="best", fontsize=8)
    fig.suptitle(f"Pairwise projections of the Pareto front ({len(front)} designs)")
    return save(fig, base)


def _projection(
    ax: MplAxes, fig: Figure, front: np.ndarray, axes: Axes, i: int, j: int, k: int
) -> None:
    color = front[:, k]
    norm: Normalize = Normalize()
    extend = "neither"
    if _logarithmic(color):
        norm = LogNorm(_floor(color), color.max())
        extend = "min" if color.min() < _floor(color) else "neither"
    sc = ax.scatter(
        front[:, i], front[:, j], c=color, cmap="viridis", norm=norm, s=6, rasterized=True
    )
    fig.colorbar(sc, ax=ax, label=axes.short[k], extend=extend)
    for n, setter, limit in ((i, ax.set_xscale, ax.set_xlim), (j, ax.set_yscale, ax.set_ylim)):
        v = front[:, n]
        if _logarithmic(v):
            if v.min() < _floor(v):  # a linear decade from 0 to the floor, then log
                setter("symlog", linthresh=_floor(v), linscale=1.0)
                limit(-0.5 * _floor(v), 2.0 * v.max())  # values are >= 0: no negative half
            else:
                setter("log")
    ax.set_xlabel(axes.labels[i])
    ax.set_ylabel(axes.labels[j])
    ax.grid(True, which="major", alpha=0.3)


def hypervolume_figure(
    base: Path,
    evaluations: np.ndarray,
    hypervolume: np.ndarray,
    front_size: np.ndarray,
    phases: Sequence[str],
    reference: Sequence[float],
) -> list[Path]:
    """Hypervolume of the front against the evaluations spent (fixed reference point), each
    kind of phase in its own colour (NSGA-II's generations; the refinement's rounds and the
    densification's passes, one marker each), and the front size."""
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.5), layout="constrained")
    colors = plt.get_cmap("tab10")
    kinds = [p.split()[0] for p in phases]  # "refine 3" -> "refine"
    names = list(dict.fromkeys(kinds))
    labels = {
        "NSGA-II": "NSGA-II (per generation)",
        "refine": "refinement (per round)",
        "densify": "densification (per pass)",
    }
    markers = {"refine": "o", "densify": "s"}
    # the inset: the late phases (from the first point after the first phase), where the
    # growth is invisible at full scale; a single phase: its last 90 %
    start = next((i for i, k in enumerate(kinds) if k != kinds[0]), len(evaluations) // 10)
    inset = None
    if len(evaluations) - start >= 3:  # the slow late growth, invisible at full scale
        inset = ax.inset_axes((0.38, 0.1, 0.57, 0.5))
    for n, name in enumerate(names):
        idx = np.flatnonzero(np.array(kinds) == name)
        lo = max(idx[0] - 1, 0)  # join the previous phase's last point
        sel = np.r_[lo, idx] if idx[0] > 0 else idx
        style = {"color": colors(n), "lw": 1.6, "marker": markers.get(name), "ms": 3}
        ax.plot(evaluations[sel], hypervolume[sel], label=labels.get(name, name), **style)
        ax2.plot(evaluations[sel], front_size[sel], label=labels.get(name, name), **style)
        if inset is not None:
            late = sel[sel >= start]
            if len(late):
                inset.plot(evaluations[late], hypervolume[late], **{**style, "lw": 1.2})
    if inset is not None:
        inset.set_title(f"from {evaluations[start]} evaluations", fontsize=8)
        inset.tick_params(labelsize=7)
        inset.grid(True, alpha=0.3)
    ax.set_xlabel("evaluations")
    ax.set_ylabel("hypervolume (scaled objectives)")
    ref = ", ".join(f"{v:g}" for v in reference)
    ax.set_title(f"Hypervolume, reference point ({ref})")
    ax.grid(True, alpha=0.3)
    if len(names) > 1:
        ax.legend(loc="upper left", fontsize=8)
        ax2.legend(loc="upper left", fontsize=8)
    ax2.set_xlabel("evaluations")
    ax2.set_ylabel("designs on the front")
    ax2.set_title("Size of the nondominated archive")
    ax2.grid(True, alpha=0.3)
    return save(fig, base)


def margin_figure(
    base: Path,
    accuracy: np.ndarray,
    energy: np.ndarray,
    tau_peak: np.ndarray,
    alpha_margin: np.ndarray,
) -> list[Path]:
    """What a small alpha_margin means on the front: the accuracy-energy projection coloured
    by alpha_margin (log), and tau_peak against alpha_margin (log-log)."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(11.5, 4.8), layout="constrained")
    norm = LogNorm(max(alpha_margin.min(), 1e-3), 1.0)
    order = np.argsort(-alpha_margin)  # the small margins drawn last, on top
    floor = _floor(energy)  # designs that hardly move (energy ~1e-20) drawn at the floor
    sc = left.scatter(
        accuracy[order], np.maximum(energy[order], floor), c=alpha_margin[order], cmap="plasma",
        norm=norm, s=5, rasterized=True,
    )  # fmt: skip
    fig.colorbar(sc, ax=left, label="alpha_margin")
    left.set_xscale("log")
    left.set_yscale("log")
    left.set_xlabel(PRETTY["accuracy"])
    left.set_ylabel(PRETTY["energy"] + f" [N$^2$m$^2$s] (from {floor:.0e})")
    left.set_title(f"front coloured by alpha_margin ({len(accuracy)} designs)")
    right.scatter(alpha_margin, tau_peak, c=alpha_margin, cmap="plasma", norm=norm, s=5,
                  rasterized=True)  # fmt: skip
    right.set_xscale("log")
    right.set_yscale("log")
    right.axvline(0.4, color="grey", lw=0.8, ls="--", label="the former cut (0.4)")
    right.set_xlabel("alpha_margin = min |alpha| / max |alpha| on the orbit")
    right.set_ylabel("tau_peak [N m]")
    right.set_title("peak feedforward torque against the margin")
    right.legend(loc="upper right", fontsize=8)
    right.grid(True, which="major", alpha=0.3)
    return save(fig, base)
