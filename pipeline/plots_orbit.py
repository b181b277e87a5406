"""The zero-dynamics orbit against the reference: xbar and r_x in time, the phase plane, tau.
Plot functions only draw what they are given."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

REF = dict(color="tab:red", lw=1.4, label="reference $r_x$")
ZD = dict(color="tab:blue", lw=1.6, label=r"zero dynamics $\bar x$")


def orbit_figure(traj: dict[str, np.ndarray], title: str, path: Path) -> None:
    """Three panels: xbar vs r_x over time, the phase plane, the feedforward torque."""
    t = traj["time"]
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    ax[0].plot(t, 1e3 * traj["r_x"], **REF)
    ax[0].plot(t, 1e3 * traj["x"], **ZD)
    ax[0].set(xlabel="time [s]", ylabel=r"$\bar x$, $r_x$ [mm]", title="(a) position")
    ax[1].plot(1e3 * traj["r_x"], traj["r_xdot"], **REF)
    ax[1].plot(1e3 * traj["x"], traj["xdot"], **ZD)
    ax[1].plot(1e3 * traj["x"][0], traj["xdot"][0], "ko", ms=4, label="start")
    ax[1].set(
        xlabel=r"$\bar x$, $r_x$ [mm]",
        ylabel=r"$\dot{\bar x}$, $\dot r_x$ [m/s]",
        title="(b) phase plane",
    )
    ax[2].plot(t, traj["tau"], color="tab:green", lw=1.6)
    ax[2].axhline(0.0, color="0.6", lw=0.8)
    ax[2].set(xlabel="time [s]", ylabel=r"$\bar\tau$ [N m]", title="(c) feedforward torque")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(loc="upper left", fontsize=8)
    ax[1].legend(loc="center", fontsize=8)
    fig.suptitle(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    fig.savefig(path.with_suffix(".pdf"))
    plt.close(fig)
