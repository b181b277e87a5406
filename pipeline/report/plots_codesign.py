"""Figures of the closed-loop co-design (`make codesign`). They draw what they are given."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .plots import save  # noqa: E402


def fronts_figure(
    base: Path,
    open_loop: Mapping[str, np.ndarray],
    closed_loop: Mapping[str, np.ndarray],
    audit: Mapping[str, np.ndarray],
    periods: int,
    title: str,
    marks: Sequence[tuple[str, float, float]] = (),
) -> list[Path]:
    """Accuracy against energy per period: the open-loop front (the structure alone, tau_0
    on the orbit over T_r), the closed-loop front (energy_cl / periods: u applied, feedback
    included, under the scenarios) coloured by mass, and the open-loop sample in closed loop
    with the nominal weights."""
    fig, ax = plt.subplots(figsize=(8.0, 5.6), layout="constrained")
    ax.scatter(
        open_loop["accuracy"], open_loop["energy"], s=2, c="0.75", rasterized=True,
        label=f"open-loop front ({len(open_loop['accuracy'])} designs): accuracy, energy over T_r",
    )  # fmt: skip
    ok = np.isfinite(audit["accuracy_cl"]) & (audit["converged"] == 1.0)
    ax.scatter(
        audit["accuracy_cl"][ok], audit["energy_cl"][ok] / periods, s=28, facecolors="none",
        edgecolors="k", linewidths=0.8,
        label=f"{int(ok.sum())} of {len(ok)} sampled open-loop designs, nominal weights, "
        "in closed loop",
    )  # fmt: skip
    sc = ax.scatter(
        closed_loop["accuracy_cl"], closed_loop["energy_cl"] / periods,
        c=closed_loop["mass"], cmap="viridis", s=6,
        label=f"closed-loop front ({len(closed_loop['mass'])} designs): mean over the scenarios",
    )  # fmt: skip
    for (label, acc, energy), marker in zip(marks, ("*", "D", "P"), strict=False):
        ax.scatter([acc], [energy / periods], marker=marker, s=160, c="tab:red",
                   edgecolors="k", zorder=5, label=label)  # fmt: skip
    fig.colorbar(sc, ax=ax, label="moving mass [kg]")
    ax.set_xscale("log")
    ax.set_yscale("log")
    # the axes span what a closed loop reaches: the open-loop front also holds machines that
    # hardly move (springs off, accuracy ~0.5, energy down to 1e-30), which no loop tracks
    shown = np.concatenate([closed_loop["energy_cl"], audit["energy_cl"][ok]]) / periods
    shown = shown[np.isfinite(shown) & (shown > 0)]
    if len(shown):
        low, high = shown.min() / 4, shown.max() * 4
        hidden = int(np.sum((open_loop["energy"] < low) | (open_loop["energy"] > high)))
        ax.set_ylim(low, high)
        ax.text(
            0.01, 0.99, f"{hidden} open-loop designs lie outside these energy axes",
            va="top",
            transform=ax.transAxes, fontsize=7, color="0.4",
        )  # fmt: skip
    ax.set_xlabel("accuracy functional over T_r (closed loop: accuracy_cl)")
    ax.set_ylabel("input energy per period [N^2 m^2 s] (closed loop: energy_cl / periods)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title(title, fontsize=9)
    return save(fig, base)


def scenarios_figure(
    base: Path,
    runs: Sequence[tuple[str, Mapping[str, np.ndarray]]],
    converged_distance: float,
    u_max: float,
    title: str,
) -> list[Path]:
    """The orbital distance d and the demanded torque u of one design under every scenario."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8.0, 6.4), sharex=True, layout="constrained")
    for i, (label, s) in enumerate(runs):
        style = {"color": "k", "lw": 1.6} if i == 0 else {"lw": 0.8, "alpha": 0.8}
        a1.semilogy(s["time"], np.maximum(s["controller.dist"], 1e-12), label=label, **style)
        a2.plot(s["time"][:-1], s["controller.u"][:-1], **style)
    a1.axhline(converged_distance, color="tab:red", ls="--", lw=1, label="converged below")
    if u_max > 0:
        for sign in (1, -1):
            a2.axhline(sign * u_max, color="tab:red", ls="--", lw=1)
    a1.set_ylabel("orbital distance d")
    a2.set_ylabel("demanded torque u [N m]")
    a2.set_xlabel("t [s]")
    a1.grid(True, which="both", alpha=0.3)
    a2.grid(True, alpha=0.3)
    a1.legend(fontsize=7, ncol=3)
    a1.set_title(title, fontsize=8, wrap=True)
    return save(fig, base)


def robustness_cost_figure(
    base: Path,
    spreads: Sequence[float],
    spread_energy: Sequence[float],
    spread_converged: Sequence[float],
    limits: Sequence[float],
    limit_energy: Sequence[float],
    limit_converged: Sequence[float],
    unlimited_energy: float,
    title: str,
) -> list[Path]:
    """energy_cl (and the converged share) of one design against the spread of the plant
    perturbation and against the actuator limit (the dotted line: no limit)."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10.0, 4.2), layout="constrained")
    for ax, x, e, conv, xlabel in (
        (a1, 100 * np.asarray(spreads), spread_energy, spread_converged, "spread [+- %]"),
        (a2, limits, limit_energy, limit_converged, "u_max [N m]"),
    ):
        ax.plot(x, e, "o-", color="tab:blue")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("energy_cl [N^2 m^2 s]", color="tab:blue")
        ax.grid(True, alpha=0.3)
        twin = ax.twinx()
        twin.plot(x, 100 * np.asarray(conv), "s--", color="tab:green")
        twin.set_ylabel("scenarios converged [%]", color="tab:green")
        twin.set_ylim(-5, 105)
    a2.axhline(unlimited_energy, color="tab:blue", ls=":", lw=1, label="no limit")
    a2.legend(fontsize=7, loc="center right")
    fig.suptitle(title, fontsize=9)
    return save(fig, base)
