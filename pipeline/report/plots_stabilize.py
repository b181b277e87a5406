"""Figures of the stabilization study. Plot functions only draw what they are given.

`closed_loop_figure` is the paper's 8-panel layout (Figs. 6-7): (a) y and r_y, (b) ydot,
(c) the phase plane with the target orbit, (d) x(t), (e) e(t), (f) u(t), (g) d(t), (h) q(t).
Each function writes `<base>.png` and `<base>.pdf` and returns both paths.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..cosim.closed_loop import JOINT_ANGLE  # noqa: E402
from .plots import save  # noqa: E402

PLANT = {"color": "tab:blue", "lw": 1.2}
TARGET = {"color": "tab:red", "lw": 1.2}
Q_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple")


def closed_loop_figure(
    base: Path,
    series: Mapping[str, np.ndarray],
    orbit_x: np.ndarray,
    orbit_xdot: np.ndarray,
    r_y: float,
    title: str,
) -> list[Path]:
    """The 8 panels of the paper's Figs. 6-7 for one closed-loop run."""
    t = series["time"]
    fig, axes = plt.subplots(2, 4, figsize=(16, 7), constrained_layout=True)
    a = axes.ravel()
    a[0].plot(t, 1e3 * series["y"], label="$y$", **PLANT)
    a[0].axhline(1e3 * r_y, label=r"$\bar r_y$", ls="--", **TARGET)
    a[0].set(xlabel="(a) time [s]", ylabel=r"$y$, $\bar r_y$ [mm]")
    a[0].legend(fontsize=8)
    a[1].plot(t, series["ydot"], **PLANT)
    a[1].set(xlabel="(b) time [s]", ylabel=r"$\dot y$ [m/s]")
    a[2].plot(1e3 * series["x"], series["xdot"], label=r"$(x, \dot x)$", **PLANT)
    a[2].plot(
        1e3 * orbit_x, orbit_xdot, label=r"target $(\bar x, \dot{\bar x})$", ls="--", **TARGET
    )
    a[2].plot(1e3 * series["x"][0], series["xdot"][0], "ko", ms=4, label="start")
    a[2].set(xlabel=r"(c) $x$, $\bar x$ [mm]", ylabel=r"$\dot x$, $\dot{\bar x}$ [m/s]")
    a[2].legend(fontsize=8, loc="center")
    a[3].plot(t, 1e3 * series["x"], **PLANT)
    a[3].set(xlabel="(d) time [s]", ylabel="$x$ [mm]")
    a[4].plot(t, 1e3 * series["e"], **PLANT)
    a[4].set(xlabel="(e) time [s]", ylabel="$e$ [mm]")
    a[5].plot(t, series["u"], **PLANT)
    a[5].set(xlabel="(f) time [s]", ylabel="$u$ [N m]")
    a[6].semilogy(t, np.maximum(series["dist"], 1e-12), **PLANT)
    a[6].set(xlabel="(g) time [s]", ylabel=r"$d((x, \dot x), \Gamma_x)$")
    angles = [n for n in series if JOINT_ANGLE.fullmatch(n)]  # the plant's q1, q2, ...
    for i, name in enumerate(angles):
        a[7].plot(
            t, series[name], color=Q_COLORS[i % len(Q_COLORS)], lw=1.2, label=f"$q_{name[1:]}$"
        )
    a[7].set(xlabel="(h) time [s]", ylabel="$q$ [rad]")
    a[7].legend(fontsize=8, ncol=max(1, len(angles)), loc="center")
    for ax in a:
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return save(fig, base)


def step_sweep_figure(
    base: Path,
    runs: Sequence[tuple[str, Mapping[str, np.ndarray]]],
    title: str,
) -> list[Path]:
    """d(t) of several runs (labelled), log scale: the hold offset against the step."""
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    for label, series in runs:
        ax.semilogy(series["time"], np.maximum(series["dist"], 1e-12), lw=1.0, label=label)
    ax.set(xlabel="time [s]", ylabel=r"$d((x, \dot x), \Gamma_x)$", title=title)
    ax.grid(alpha=0.3)
    ax.grid(alpha=0.08, which="minor")
    ax.legend(fontsize=8, ncol=2)
    return save(fig, base)


def robustness_figure(
    base: Path,
    runs: Sequence[Mapping[str, np.ndarray]],
    nominal: Mapping[str, np.ndarray],
    threshold: float,
    title: str,
) -> list[Path]:
    """d(t) of every Monte Carlo run (grey) and of the nominal plant, with the threshold."""
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    for i, series in enumerate(runs):
        ax.semilogy(
            series["time"],
            np.maximum(series["dist"], 1e-12),
            color="0.6",
            lw=0.6,
            label="perturbed plants" if i == 0 else None,
        )
    ax.semilogy(
        nominal["time"],
        np.maximum(nominal["dist"], 1e-12),
        color="tab:blue",
        lw=1.2,
        label="nominal plant",
    )
    ax.axhline(threshold, color="tab:red", ls="--", lw=1.0, label="convergence threshold")
    ax.set(xlabel="time [s]", ylabel=r"$d((x, \dot x), \Gamma_x)$", title=title)
    ax.grid(alpha=0.3)
    ax.grid(alpha=0.08, which="minor")
    ax.legend(fontsize=8)
    return save(fig, base)
