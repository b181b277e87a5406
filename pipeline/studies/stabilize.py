"""`make stabilize`: the orbital stabilizer of paper Sec. 4 in closed loop with the plant.

For each design (the 2-parameter and the J2 4-parameter optimum), from the perturbed start:
the controller's design (T_q, P(0), Floquet multipliers), the closed loop at the configured
communication step with a zero-order hold (and with the half-step prediction), the step
sweep, the paper's 8-panel figure, the time series as CSV, and a seeded Monte Carlo run with
masses, inertias and stiffnesses of the plant perturbed (the controller stays nominal).
Everything lands in the output folder (relative to the results folder, `SYNERGY_RESULTS`
or results/, as for the other studies; summary.json lists the files).

The plant and the controller are the FMUs named by `plant_fmu` and `controller_fmu` (empty:
the built FMI 2 Mechanism and OrbitalStabilizer), so another plant with the same interface
(the FMI 3 build, a Mechanism with other defaults, a user's own) can be swapped in. Each is
checked before anything runs: the file exists and is an FMU, it has every variable the
closed loop connects or records and every parameter the study sets; an error names the key,
the missing variable and what the FMU has. The plant runs with its own parameter defaults
(its model description's start values), the Monte Carlo perturbs those.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from ..config import ConfigError, boolean, integer, load_config, number, string, vector
from ..cosim.closed_loop import (
    DESIGN_KEYS,
    PLANT_START,
    ClosedLoop,
    ClosedLoopResult,
    closed_loop_system,
    controller_parameters,
)
from ..cosim.scenarios import PERTURBED  # the Monte Carlo's masses, inertias, stiffnesses
from ..cosim.system import InvalidSystem
from ..files import write_csv_atomic
from ..fmi.fmu import FMU
from ..paths import ROOT, fmu_path
from ..report.plots_stabilize import closed_loop_figure, robustness_figure, step_sweep_figure
from ..runner import StudyRun


def _design_schema(label: str, k_b: float, k_t: float, db: float, dt: float) -> dict[str, Any]:
    return {
        "label": string(label),
        "k_b": number(k_b, min=0.0, doc="bottom spring stiffness [N m/rad]"),
        "k_t": number(k_t, min=0.0, doc="top spring stiffness [N m/rad]"),
        "delta_b": number(db, min=1e-4, doc="depth of link 4 [m]"),
        "delta_t": number(dt, min=1e-4, doc="depth of link 3 [m]"),
    }


SCHEMA = {
    "output": string("stabilize", doc="results folder (relative to results/ or absolute)"),
    "progress": boolean(True),
    "plant_fmu": string("", doc="plant FMU (relative to the repository); empty: the FMI 2 build"),
    "controller_fmu": string("", doc="controller FMU; empty: the FMI 2 OrbitalStabilizer build"),
    "design_2p": _design_schema("2-parameter optimum", 0.128323, 0.0, 0.02, 0.02),
    "design_4p": _design_schema(
        "4-parameter J2 optimum",
        0.11421447691156189,
        0.0,
        0.02076720822554762,
        0.013293487256619595,
    ),
    "controller": {
        "r_y": number(0.175, doc="height of the virtual constraint [m]"),
        "x_start": number(-0.0235, doc="orbit start x = r_x(t*) at zero velocity [m]"),
        "Qc_I": number(100.0, min=0.0),
        "Qc_e": number(500.0, min=0.0),
        "Qc_edot": number(100.0, min=0.0),
        "Rc": number(1.0, min=0.0),
    },
    "simulation": {
        "step": number(1e-3, min=1e-6, max=0.05, doc="communication step [s] (zero-order hold)"),
        "periods": integer(5, min=1, max=200, doc="simulated time in orbit periods T_q"),
        "perturbation": vector(2, [0.002, 0.001], doc="start offset (dx, dy) from the orbit [m]"),
        "tolerance": number(1e-10, min=1e-14, max=1e-3, doc="plant CVODE relative tolerance"),
        "sweep_steps": vector(None, [2e-3, 1e-3, 5e-4, 2.5e-4], doc="steps of the sweep [s]"),
    },
    "robustness": {
        "samples": integer(40, min=0, max=10_000, doc="Monte Carlo runs per design"),
        "seed": integer(2024, min=0),
        "spread": number(0.05, min=0.0, max=0.5, doc="uniform relative perturbation (+-)"),
        "predict_half_step": boolean(True, doc="runs with the half-step prediction"),
        "converged_distance": number(
            0.05, min=0.0, doc="converged: max d over the last period below this"
        ),
    },
}

#: role -> (config key, the built FMU used when the key is empty)
FMU_KEYS = {
    "plant": ("plant_fmu", "Mechanism"),
    "controller": ("controller_fmu", "OrbitalStabilizer"),
}


def fmu_file(config: dict[str, Any], role: str) -> Path:
    """The FMU file of `role` ("plant", "controller"): the config's path (relative to the
    repository root) or, when empty, the built FMI 2 FMU."""
    key, default = FMU_KEYS[role]
    if not config[key]:
        return fmu_path(default)
    path = Path(config[key])
    return path if path.is_absolute() else ROOT / path


def _check(config: dict[str, Any]) -> None:
    steps = config["simulation"]["sweep_steps"]
    if not steps or any(not (1e-6 <= h <= 0.05) for h in steps):
        raise ConfigError(f"simulation.sweep_steps = {steps} must be steps in [1e-6, 0.05] s")
    _check_fmus(config)


def _check_fmus(config: dict[str, Any]) -> None:
    """The plant and controller FMUs fit the closed loop and the parameters the study sets."""
    needs = {
        "plant": [*DESIGN_KEYS, *PLANT_START, *PERTURBED],
        "controller": [*DESIGN_KEYS, *config["controller"], "delay_compensation"],
    }
    try:
        system = closed_loop_system(fmu_file(config, "plant"), fmu_file(config, "controller"))
        for role, names in needs.items():
            system.check_parameters(role, names)
    except InvalidSystem as err:
        roles = [err.component] if err.component in FMU_KEYS else list(FMU_KEYS)
        keys = ", ".join(
            f"{FMU_KEYS[r][0]} = {config[FMU_KEYS[r][0]]!r} ({fmu_file(config, r)})" for r in roles
        )
        raise ConfigError(f"{keys}: {err}") from None


def _metrics(r: ClosedLoopResult, periods: int) -> dict[str, Any]:
    s = r.series
    t = s["time"]
    last = t >= (periods - 1) * r.period - 1e-12
    return {
        "completed": r.ok,
        "failure": r.failure,
        "step_s": r.step,
        "final_abs_e_m": float(abs(s["e"][-1])),
        "final_d": float(s["dist"][-1]),
        "d_at_period_ends": [float(v) for v in r.at_period_ends("dist", periods)] if r.ok else [],
        "max_d_last_period": float(np.max(s["dist"][last])) if r.ok else math.nan,
        "max_abs_e_last_period_m": float(np.max(np.abs(s["e"][last]))) if r.ok else math.nan,
        "peak_abs_u_Nm": float(np.max(np.abs(s["u"]))),
        "rms_u_Nm": float(np.sqrt(np.mean(s["u"] ** 2))),
    }


def _controller_summary(d: dict[str, float]) -> dict[str, Any]:
    mult = [complex(d[f"floquet_{i}_re"], d[f"floquet_{i}_im"]) for i in (1, 2, 3)]
    p0 = [
        [d["P0_11"], d["P0_12"], d["P0_13"]],
        [d["P0_12"], d["P0_22"], d["P0_23"]],
        [d["P0_13"], d["P0_23"], d["P0_33"]],
    ]
    return {
        "T_q_s": d["T_q"],
        "t_turn_s": d["t_turn"],
        "x_turn_m": d["x_turn"],
        "Delta_1_m": d["Delta_1"],
        "Delta_2_m_per_s": d["Delta_2"],
        "Omega_1_per_s2": d["Omega"],
        "P0": p0,
        "P_min_eigenvalue": d["P_min_eig"],
        "riccati_residual": d["riccati_residual"],
        "riccati_passes": int(d["riccati_passes"]),
        "floquet_multipliers": [[m.real, m.imag] for m in mult],
        "floquet_moduli": [abs(m) for m in mult],
        "floquet_max_modulus": d["floquet_max_abs"],
    }


def _target_orbit(zd: FMU, design: dict[str, float], x_start: float, period: float) -> Any:
    inst = zd.instantiate("orbit")
    x_c = inst.fmu.parameters["x_c"]
    params = {**design, "amplitude": x_start - x_c}
    traj = inst.trajectory(params, period, period / 400, ["x", "xdot"])
    inst.close()
    return traj


def _series_csv(path: Path, r: ClosedLoopResult, header: list[str]) -> None:
    write_csv_atomic(path, r.series, header=header)


def run(config_path: Path, resume: bool = False) -> None:
    config = load_config(config_path, SCHEMA, _check)
    study = StudyRun("stabilize", config, resume)
    out = study.out
    sim, rob, ctrl = config["simulation"], config["robustness"], config["controller"]
    loop = ClosedLoop(fmu_file(config, "plant"), fmu_file(config, "controller"))
    fmus = {
        "plant": loop.plant_fmu,
        "controller": loop.controller_fmu,
        "ZeroDynamics": FMU(fmu_path("ZeroDynamics")),
    }
    for role, fmu in fmus.items():
        study.uses(role, fmu)
    summary: dict[str, Any] = {
        "fmus": {role: str(fmus[role].path) for role in FMU_KEYS},
        "designs": {},
    }
    files: list[str] = []
    rng = np.random.default_rng(rob["seed"])
    nominal_plant = loop.plant_fmu.parameters

    for key in ("design_2p", "design_4p"):
        entry = config[key]
        design = {k: entry[k] for k in DESIGN_KEYS}
        cparams = controller_parameters(design, ctrl)
        cdesign = loop.design(cparams)
        period = cdesign["T_q"]
        t_end = sim["periods"] * period
        dx, dy = sim["perturbation"]
        start = (ctrl["x_start"] + dx, ctrl["r_y"] + dy, 0.0, 0.0)

        def simulate(
            h: float,
            predict: bool,
            plant: dict[str, float] = design,
            cparams: dict[str, float] = cparams,
            start: tuple[float, ...] = start,
            t_end: float = t_end,
        ) -> ClosedLoopResult:
            return loop.simulate(
                plant, cparams, start, t_end, h, sim["tolerance"], predict_half_step=predict
            )

        main = simulate(sim["step"], False)
        predicted = simulate(sim["step"], True)
        sweep = []
        sweep_runs = []
        for h in sim["sweep_steps"]:
            for predict in (False, True):
                r = simulate(h, predict)
                sweep.append(
                    {"step_s": h, "predict_half_step": predict, **_metrics(r, sim["periods"])}
                )
                label = f"h = {1e3 * h:g} ms" + (", half-step prediction" if predict else "")
                sweep_runs.append((label, r.series))

        plain_d = main.series["dist"][-1]
        pred_d = predicted.series["dist"][-1]
        orbit = _target_orbit(fmus["ZeroDynamics"], design, ctrl["x_start"], period)
        label = (
            f"{entry['label']}: k_b = {design['k_b']:.6g}, k_t = {design['k_t']:.3g}, "
            f"delta_b = {design['delta_b']:.4g}, delta_t = {design['delta_t']:.4g}"
        )
        h_ms = f"{1e3 * main.step:.3g} ms"
        tag = key.removeprefix("design_")
        for run_, suffix, what in (
            (main, "", "zero-order hold"),
            (predicted, "_predicted", "hold + half-step prediction"),
        ):
            base = out / f"closed_loop_{tag}{suffix}"
            closed_loop_figure(
                base,
                run_.series,
                orbit["x"],
                orbit["xdot"],
                ctrl["r_y"],
                f"{label}\ncommunication step {h_ms}, {what}",
            )
            _series_csv(
                out / f"closed_loop_{tag}{suffix}.csv",
                run_,
                [
                    label,
                    f"communication step {run_.step:.9g} s, {what}",
                    *(f"{r} {fmus[r].path.name} {fmus[r].sha256}" for r in FMU_KEYS),
                ],
            )
            files += [f"{base.name}.png", f"{base.name}.pdf", f"{base.name}.csv"]
        base = out / f"step_sweep_{tag}"
        step_sweep_figure(base, sweep_runs, f"{entry['label']}: distance to the orbit vs step")
        files += [f"{base.name}.png", f"{base.name}.pdf"]

        # Monte Carlo: the plant perturbed, the controller nominal
        mc_runs = []
        mc_series = []
        bar = tqdm(range(rob["samples"]), desc=f"robustness {tag}", disable=not config["progress"])
        for _ in bar:
            factors = rng.uniform(1 - rob["spread"], 1 + rob["spread"], len(PERTURBED))
            plant = dict(design)
            for name, f in zip(PERTURBED, factors, strict=True):
                plant[name] = (design[name] if name in design else nominal_plant[name]) * f
            r = simulate(sim["step"], rob["predict_half_step"], plant)
            m = _metrics(r, sim["periods"])
            m["converged"] = bool(r.ok and m["max_d_last_period"] < rob["converged_distance"])
            m["factors"] = dict(zip(PERTURBED, factors.tolist(), strict=True))
            mc_runs.append(m)
            mc_series.append(r.series)
        nominal_mc = predicted if rob["predict_half_step"] else main
        base = out / f"robustness_{tag}"
        robustness_figure(
            base,
            mc_series,
            nominal_mc.series,
            rob["converged_distance"],
            f"{entry['label']}: {rob['samples']} plants with masses, inertias, stiffness "
            f"+-{100 * rob['spread']:g} %",
        )
        files += [f"{base.name}.png", f"{base.name}.pdf"]
        finals = [m["max_d_last_period"] for m in mc_runs if m["completed"]]
        summary["designs"][tag] = {
            "label": entry["label"],
            "design": design,
            "start": list(start),
            "controller": _controller_summary(cdesign),
            "closed_loop": _metrics(main, sim["periods"]),
            "closed_loop_half_step_prediction": _metrics(predicted, sim["periods"]),
            "half_step_prediction_improvement": {
                "step_s": main.step,
                "final_d_hold": float(plain_d),
                "final_d_predicted": float(pred_d),
                "factor": float(plain_d / pred_d) if pred_d > 0 else math.inf,
            },
            "step_sweep": sweep,
            "robustness": {
                "samples": rob["samples"],
                "seed": rob["seed"],
                "spread": rob["spread"],
                "perturbed_parameters": list(PERTURBED),
                "predict_half_step": rob["predict_half_step"],
                "converged_distance": rob["converged_distance"],
                "converged_share": (
                    sum(m["converged"] for m in mc_runs) / len(mc_runs) if mc_runs else math.nan
                ),
                "failed_runs": sum(not m["completed"] for m in mc_runs),
                "worst_max_d_last_period": max(finals) if finals else math.nan,
                "median_max_d_last_period": float(np.median(finals)) if finals else math.nan,
                "worst_final_d": max((m["final_d"] for m in mc_runs), default=math.nan),
                "runs": mc_runs,
            },
        }
        s = summary["designs"][tag]
        print(
            f"{tag}: T_q = {cdesign['T_q']:.7f} s, multipliers max |.| = "
            f"{cdesign['floquet_max_abs']:.4g}; final d = {plain_d:.3g} (hold), "
            f"{pred_d:.3g} (half-step prediction); robustness: "
            f"{100 * s['robustness']['converged_share']:.0f} % converged, worst d = "
            f"{s['robustness']['worst_max_d_last_period']:.3g}"
        )
    loop.close()
    study.add_files(files)
    study.finish(summary)
    print(f"wrote {out.relative_to(ROOT) if out.is_relative_to(ROOT) else out}/summary.json")
