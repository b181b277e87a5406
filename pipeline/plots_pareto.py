"""Figures of the Pareto study. A plot function draws what it is given and computes nothing.

Objectives come as rows (accuracy, energy, mass). Accuracy and energy span many orders of
magnitude, so they are drawn on log axes; the energy of designs that hardly move goes down
to ~1e-20, so its axis is logarithmic only above `energy_floor` (symlog; the 3-D figure
draws log10(energy + energy_floor)). Each function writes `<base>.png` and `<base>.pdf`
and returns both paths.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from .plots import save  # noqa: E402

LABELS = (
    "accuracy  $\\int \\epsilon^T Q \\epsilon\\, ds + \\epsilon(T)^T S \\epsilon(T)$",
    "energy  $\\int \\tau^2 ds$  [N$^2$m$^2$s]",
    "mass [kg]",
)
SHORT = ("accuracy", "energy [N$^2$m$^2$s]", "mass [kg]")
REFERENCE_STYLE = {
    "J1": {"marker": "*", "color": "tab:red", "s": 260},
    "J2": {"marker": "D", "color": "darkorange", "s": 110},
}
PICK_STYLES = (
    {"marker": "X", "color": "black", "s": 70},
    {"marker": "s", "color": "tab:green", "s": 90},
)


def _marks(
    references: Mapping[str, np.ndarray], picks: Mapping[str, np.ndarray]
) -> list[tuple[str, np.ndarray, dict]]:
    """(label, points (k, 3), scatter style) of the paper's optima and the picks."""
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
    references: Mapping[str, np.ndarray],
    picks: Mapping[str, np.ndarray],
    energy_floor: float = 1e-6,
) -> list[Path]:
    """The front in 3-D: log10 accuracy, log10(energy + floor), mass; coloured by mass."""
    fig = plt.figure(figsize=(8.5, 7.0), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    lx, ly = np.log10(front[:, 0]), np.log10(front[:, 1] + energy_floor)
    sc = ax.scatter(lx, ly, front[:, 2], c=front[:, 2], cmap="viridis", s=6, alpha=0.75)
    for label, f, style in _marks(references, picks):
        ax.scatter(
            np.log10(f[:, 0]),
            np.log10(f[:, 1] + energy_floor),
            f[:, 2],
            label=label,
            edgecolors="white",
            linewidths=0.6,
            depthshade=False,
            **style,
        )
    ax.set_xlabel("log$_{10}$ accuracy")
    ax.set_ylabel(f"log$_{{10}}$(energy + {energy_floor:g}) [N$^2$m$^2$s]")
    ax.set_zlabel("mass [kg]")
    ax.view_init(elev=22, azim=-128)
    fig.colorbar(sc, ax=ax, label="mass [kg]", shrink=0.6, pad=0.08)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"Pareto front: {len(front)} nondominated designs")
    return save(fig, base)


def projections_figure(
    base: Path,
    front: np.ndarray,
    references: Mapping[str, np.ndarray],
    picks: Mapping[str, np.ndarray],
    energy_floor: float = 1e-6,
) -> list[Path]:
    """The three pairwise projections of the front, coloured by the objective left out."""
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.2), layout="constrained")
    pairs = ((0, 1, 2), (0, 2, 1), (1, 2, 0))
    for ax, (i, j, k) in zip(axes, pairs, strict=True):
        _projection(ax, fig, front, i, j, k, energy_floor)
        for label, f, style in _marks(references, picks):
            ax.scatter(f[:, i], f[:, j], label=label, edgecolors="white", linewidths=0.6, **style)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(
        f"Pairwise projections of the Pareto front ({len(front)} designs; "
        "colour: the objective left out)"
    )
    return save(fig, base)


def _projection(
    ax: Axes, fig: Figure, front: np.ndarray, i: int, j: int, k: int, energy_floor: float
) -> None:
    color = front[:, k]
    norm: Normalize = Normalize()
    extend = "neither"
    if k == 0:
        norm = LogNorm(color.min(), color.max())
    elif k == 1:
        norm = LogNorm(max(color.min(), energy_floor), color.max())
        extend = "min" if color.min() < energy_floor else "neither"
    sc = ax.scatter(front[:, i], front[:, j], c=color, cmap="viridis", norm=norm, s=6)
    fig.colorbar(sc, ax=ax, label=SHORT[k], extend=extend)
    for axis, n in ((ax.xaxis, i), (ax.yaxis, j)):
        setter = ax.set_xscale if axis is ax.xaxis else ax.set_yscale
        if n == 0:
            setter("log")
        elif n == 1:
            setter("symlog", linthresh=energy_floor, linscale=0.5)
    ax.set_xlabel(LABELS[i])
    ax.set_ylabel(LABELS[j])
    ax.grid(True, which="major", alpha=0.3)


def hypervolume_figure(
    base: Path,
    generations: np.ndarray,
    hypervolume: np.ndarray,
    evaluations: np.ndarray,
    front_size: np.ndarray,
    reference: Sequence[float],
) -> list[Path]:
    """Hypervolume of the front per generation (fixed reference point) and the front size."""
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.5), layout="constrained")
    ax.plot(generations, hypervolume, color="tab:blue", lw=1.6)
    ax.set_xlabel("generation")
    ax.set_ylabel("hypervolume (scaled objectives)")
    ref = ", ".join(f"{v:g}" for v in reference)
    ax.set_title(f"Hypervolume, reference point ({ref})")
    ax.grid(True, alpha=0.3)
    top = ax.secondary_xaxis(
        "top",
        functions=(
            lambda g: np.interp(g, generations, evaluations),
            lambda e: np.interp(e, evaluations, generations),
        ),
    )
    top.set_xlabel("evaluations")
    start = len(generations) // 10
    if len(generations) - start >= 3:  # the slow late growth, invisible at full scale
        inset = ax.inset_axes((0.38, 0.1, 0.57, 0.5))
        inset.plot(generations[start:], hypervolume[start:], color="tab:blue", lw=1.2)
        inset.set_title(f"from generation {generations[start]}", fontsize=8)
        inset.tick_params(labelsize=7)
        inset.grid(True, alpha=0.3)
    ax2.plot(generations, front_size, color="tab:green", lw=1.6)
    ax2.set_xlabel("generation")
    ax2.set_ylabel("designs on the front")
    ax2.set_title("Size of the nondominated archive")
    ax2.grid(True, alpha=0.3)
    return save(fig, base)
