"""The main job: one design through the ZeroDynamics FMU, its orbit figure and summary."""

from __future__ import annotations

import time
from pathlib import Path

from ..config import integer, load_config, number, string
from ..fmu import FMU
from ..io import provenance, write_csv_atomic, write_json_atomic
from ..paths import ROOT, fmu_path
from ..plots_orbit import orbit_figure

SCHEMA = {
    "output": string("results/demo"),
    "design": {
        "k_b": number(min=0.0, doc="bottom spring stiffness [N m/rad]"),
        "k_t": number(min=0.0, doc="top spring stiffness [N m/rad]"),
        "delta_b": number(0.02, min=1e-4, doc="depth of link 4 [m]"),
        "delta_t": number(0.02, min=1e-4, doc="depth of link 3 [m]"),
    },
    "simulation": {
        "samples": integer(400, min=2, max=100_000),
        "tolerance": number(1e-10, min=1e-14, max=1e-3),
    },
}

OUTPUTS = ["x", "xdot", "tau", "r_x", "r_xdot", "accuracy", "energy", "J1", "J2"]
SCALARS = ["J1", "J2", "accuracy", "energy", "mass", "m3", "m4", "Omega", "x0"]


def run(config_path: Path, resume: bool = False) -> None:
    config = load_config(config_path, SCHEMA)
    out = ROOT / config["output"]
    fmu = FMU(fmu_path("ZeroDynamics"))
    inst = fmu.instantiate()
    period = fmu.parameters["T_r"]
    design = config["design"]
    sim = config["simulation"]
    started = time.perf_counter()
    traj = inst.trajectory(design, period, period / sim["samples"], OUTPUTS, sim["tolerance"])
    end = dict(zip(SCALARS, inst.get(SCALARS).tolist(), strict=True))
    wall = time.perf_counter() - started
    inst.close()

    label = ", ".join(f"{k} = {v:.6g}" for k, v in design.items())
    orbit_figure(
        traj,
        f"Zero dynamics at {label}   (J1 = {end['J1']:.6g}, Omega = {end['Omega']:.5g} 1/s$^2$)",
        out / "orbit.png",
    )
    write_csv_atomic(out / "orbit.csv", traj, header=[f"ZeroDynamics FMU {fmu.sha256}", label])
    summary = {
        "design": design,
        "period_T_r": period,
        "costs_at_T_r": end,
        "center": {"x0": end["x0"], "Omega": end["Omega"], "is_center": end["Omega"] > 0},
        "orbit": {
            "x_min": float(traj["x"].min()),
            "x_max": float(traj["x"].max()),
            "xdot_max": float(traj["xdot"].max()),
            "tau_peak": float(abs(traj["tau"]).max()),
            "end_state": [float(traj["x"][-1]), float(traj["xdot"][-1])],
        },
        "wall_time_s": wall,
        "files": ["orbit.png", "orbit.pdf", "orbit.csv"],
        "provenance": provenance(config, {"ZeroDynamics": fmu}),
    }
    write_json_atomic(out / "summary.json", summary)
    print(
        f"J1 = {end['J1']:.10g}, J2 = {end['J2']:.10g}, Omega = {end['Omega']:.8g}; "
        f"wrote {out.relative_to(ROOT)}/summary.json, orbit.png"
    )
