"""The main job: one design through the ZeroDynamics FMU, its orbit figure and summary, then
the studies the config lists, each on its default config."""

from __future__ import annotations

import importlib
import time
import tomllib
from pathlib import Path

from ..config import choice_list, integer, load_config, number, string
from ..fmi.evaluate import Evaluator
from ..paths import CONFIGS, ROOT, fmu_path
from ..report.plots import orbit_figure
from ..runner import StudyRun, output_dir
from ._common import orbit_trajectory

STUDIES = ("stiffness", "geometry", "pareto", "codesign", "stabilize", "crosscheck")

SCHEMA = {
    "output": string("demo", doc="results folder (relative to results/ or absolute)"),
    "studies": choice_list(
        STUDIES, [], doc="studies run after the orbit, each on its default config"
    ),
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


def _shown(path: Path) -> str:
    """`path` relative to the repository when it is inside it."""
    return str(path.relative_to(ROOT) if path.is_relative_to(ROOT) else path)


def run(config_path: Path, resume: bool = False) -> None:
    config = load_config(config_path, SCHEMA)
    study = StudyRun("demo", config, resume)
    design = config["design"]
    with (
        study.phase("orbit"),
        Evaluator(
            fmu_path("ZeroDynamics"), list(design), tolerance=config["simulation"]["tolerance"]
        ) as ev,
    ):
        study.uses("ZeroDynamics", ev.fmu)
        result = ev(design)
        if not result.feasible:
            raise SystemExit(f"the design {design} is infeasible: {result.reason}")
        traj = orbit_trajectory(ev, design, config["simulation"]["samples"])
        fmu = ev.fmu

    label = ", ".join(f"{k} = {v:.6g}" for k, v in design.items())
    with study.phase("figures"):
        study.add_files(
            orbit_figure(
                study.path("orbit"),
                [("design", traj)],
                f"{label}: J1 = {result.values['J1']:.6g}, "
                f"Omega = {result.values['Omega']:.5g} 1/s²",
            )
        )
    study.write_csv("orbit.csv", traj, header=[f"ZeroDynamics FMU {fmu.sha256}", label])
    summary = {
        "design": design,
        "evaluation": result.as_dict(),
        "center": {"Omega": result.values["Omega"], "is_center": result.values["Omega"] > 0},
        "orbit": {
            "x_min": float(traj["x"].min()),
            "x_max": float(traj["x"].max()),
            "xdot_max": float(traj["xdot"].max()),
            "tau_peak": float(abs(traj["tau"]).max()),
            "end_state": [float(traj["x"][-1]), float(traj["xdot"][-1])],
        },
        "studies": {},
    }
    study.finish(summary)
    print(
        f"J1 = {result.values['J1']:.10g}, J2 = {result.values['J2']:.10g}, "
        f"Omega = {result.values['Omega']:.8g}; "
        f"wrote {_shown(study.out)}/summary.json, orbit.png"
    )

    # the main job grows with the studies: each on its own default config, in order
    for name in config["studies"]:
        print(f"\n=== {name} (configs/{name}.toml) ===", flush=True)
        t = time.perf_counter()
        study_config = CONFIGS / f"{name}.toml"
        importlib.import_module(f"{__package__}.{name}").run(study_config, resume)
        study_out = output_dir(tomllib.loads(study_config.read_text()))
        summary["studies"][name] = {
            "wall_time_s": time.perf_counter() - t,
            "summary": _shown(study_out / "summary.json"),
        }
        study.finish(summary)  # after each study: a stopped demo keeps what it ran
