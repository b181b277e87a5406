"""Figures of the studies. A plot function draws what it is given and computes nothing.

Each function writes `<base>.png` and `<base>.pdf` and returns both paths.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from io import BytesIO
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..files import write_bytes_atomic  # noqa: E402

REFERENCE_COLOR = "tab:red"
DESIGN_COLORS = ("tab:blue", "goldenrod", "tab:green", "tab:purple")


def save(fig: Figure, base: Path) -> list[Path]:
    """Write `base`.png and `base`.pdf (atomically, with the umask's mode: `io`) and close
    the figure. The dpi of the PDF is that of its rasterized layers (large scatters)."""
    paths = [base.with_suffix(".png"), base.with_suffix(".pdf")]
    for path, options in zip(paths, ({"dpi": 150}, {"dpi": 200}), strict=True):
        buffer = BytesIO()
        fig.savefig(buffer, format=path.suffix[1:], **options)
        write_bytes_atomic(path, buffer.getvalue())
    plt.close(fig)
    return paths


def math_name(name: str) -> str:
    """A variable name as TeX math: k_b -> k_b, m_tip -> m_{tip}."""
    stem, _, sub = name.partition("_")
    return f"{stem}_{{{sub}}}" if len(sub) > 1 else name


def axis_label(name: str, unit: str = "") -> str:
    """`$name$ [unit]`, the unit without FMI's multiplication dots (N.m/rad -> Nm/rad)."""
    label = f"${math_name(name)}$"
    return f"{label} [{unit.replace('.', '')}]" if unit else label


def cost_map_figure(
    base: Path,
    k_b: np.ndarray,
    k_t: np.ndarray,
    cost: np.ndarray,
    optimum: Sequence[float],
    path: np.ndarray,
    zoom: Sequence[Sequence[float]],
    local_minima: np.ndarray | None = None,
    names: Sequence[str] = ("k_b", "k_t"),
    units: Sequence[str] = ("N.m/rad", "N.m/rad"),
) -> list[Path]:
    """Paper Fig. 3: the map J1(p_1, p_2) with the global minimum (red triangle) and a local
    solver's path (blue, start square, end triangle); a 3-D surface of the map in `zoom`.

    `cost[i, j]` belongs to (k_b[i], k_t[j]), the two design variables `names` (with their
    `units`, the axis labels); NaN marks infeasible designs. `local_minima` (rows: the two
    variables) are drawn as small white dots.
    """
    xlabel, ylabel = (axis_label(n, u) for n, u in zip(names, units, strict=True))
    cost_label = f"$J({math_name(names[0])}, {math_name(names[1])})$"
    fig = plt.figure(figsize=(12, 5.0), layout="constrained")
    ax = fig.add_subplot(1, 2, 1)
    finite = cost[np.isfinite(cost) & (cost > 0)]
    norm = LogNorm(vmin=finite.min(), vmax=finite.max())
    mesh = ax.pcolormesh(k_b, k_t, cost.T, norm=norm, cmap="viridis", shading="auto")
    fig.colorbar(mesh, ax=ax, label=f"{cost_label} (log scale)")
    levels = np.geomspace(finite.min(), finite.max(), 30)
    ax.contour(k_b, k_t, cost.T, levels=levels, colors="white", linewidths=0.35, alpha=0.7)
    if local_minima is not None and len(local_minima):
        ax.plot(
            local_minima[:, 0],
            local_minima[:, 1],
            "o",
            color="white",
            ms=2.5,
            mec="black",
            mew=0.3,
            clip_on=False,
            label=f"grid-local minima ({len(local_minima)})",
        )
    ax.plot(path[:, 0], path[:, 1], "-", color="tab:blue", lw=1.5, label="trust-constr path")
    marks = {"ms": 9, "mec": "white", "clip_on": False, "zorder": 5}
    ax.plot(path[0, 0], path[0, 1], "s", color="tab:blue", label="start", **marks)
    ax.plot(path[-1, 0], path[-1, 1], "^", color="tab:blue", label="end", **marks)
    ax.plot(optimum[0], optimum[1], "^", color="red", label="global minimum", **marks)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_xlim(k_b[0], k_b[-1])
    ax.set_ylim(k_t[0], k_t[-1])
    ax.legend(loc="upper left", fontsize=8, framealpha=0.8)
    ax.set_title("Cost map and local solver path")

    (b0, b1), (t0, t1) = zoom
    ib = (k_b >= b0) & (k_b <= b1)
    it = (k_t >= t0) & (k_t <= t1)
    kb, kt = np.meshgrid(k_b[ib], k_t[it], indexing="ij")
    window = cost[np.ix_(ib, it)]
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    ax3.plot_surface(kb, kt, window, cmap="viridis", linewidth=0, antialiased=True, alpha=0.9)
    j_opt = np.nanmin(window)
    ax3.scatter(
        [optimum[0]], [optimum[1]], [j_opt], color="red", marker="^", s=60, depthshade=False
    )
    ax3.set_xlabel(xlabel)
    ax3.set_ylabel(ylabel)
    ax3.set_zlabel(cost_label)
    ax3.view_init(elev=28, azim=-125)
    ax3.set_title("Surface around the global minimum")
    return save(fig, base)


def orbit_figure(
    base: Path,
    designs: Sequence[tuple[str, Mapping[str, np.ndarray]]],
    title: str = "",
) -> list[Path]:
    """Paper Fig. 4/5 layout: (a) xbar vs r_x, (b) xbar' vs r_x', (c) phase plane,
    (d) eps_1, (e) eps_2, (f) tau, for one or more designs (reference in red, from the first).

    Each design maps time, x, xdot, r_x, r_xdot, eps1, eps2, tau to arrays.
    """
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), layout="constrained")
    (a, b, cph), (d, e, f) = axes
    ref = designs[0][1]
    a.plot(ref["time"], ref["r_x"], color=REFERENCE_COLOR, lw=1.5, label=r"$r_x$")
    b.plot(ref["time"], ref["r_xdot"], color=REFERENCE_COLOR, lw=1.5, label=r"$\dot r_x$")
    cph.plot(ref["r_x"], ref["r_xdot"], color=REFERENCE_COLOR, lw=1.5, label="target orbit")
    for (label, tr), color in zip(designs, DESIGN_COLORS, strict=False):
        t = tr["time"]
        a.plot(t, tr["x"], color=color, label=rf"$\bar x$ ({label})")
        b.plot(t, tr["xdot"], color=color, label=rf"$\dot{{\bar x}}$ ({label})")
        cph.plot(tr["x"], tr["xdot"], color=color, label=label)
        d.plot(t, tr["eps1"], color=color, label=label)
        e.plot(t, tr["eps2"], color=color, label=label)
        f.plot(t, tr["tau"], color=color, label=label)
    labels = [
        (a, "(a) time [s]", r"$\bar x$, $r_x$ [m]"),
        (b, "(b) time [s]", r"$\dot{\bar x}$, $\dot r_x$ [m/s]"),
        (cph, r"(c) $\bar x$, $r_x$ [m]", r"$\dot{\bar x}$, $\dot r_x$ [m/s]"),
        (d, "(d) time [s]", r"$\epsilon_1$ [m]"),
        (e, "(e) time [s]", r"$\epsilon_2$ [m/s]"),
        (f, "(f) time [s]", r"$\bar\tau$ [Nm]"),
    ]
    for ax, xl, yl in labels:
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
    for ax in (d, e):
        ax.axhline(0.0, color="0.5", lw=0.6)
    a.legend(fontsize=7)
    cph.legend(fontsize=7)
    if len(designs) > 1:
        f.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    return save(fig, base)
