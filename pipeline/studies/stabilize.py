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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from ..config import (
    ConfigError,
    boolean,
    integer,
    load_config,
    number,
    string,
    string_list,
    vector,
)
from ..config import design as design_table
from ..cosim.closed_loop import (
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
from ..paths import ROOT, configured_fmu
from ..report.plots_stabilize import closed_loop_figure, robustness_figure, step_sweep_figure
from ..runner import StudyRun

#: significant digits of a design parameter in the figure titles and CSV headers (the
#: five-bar's as they were); any other parameter gets DEFAULT_DIGITS
DISPLAY_DIGITS = {"k_b": 6, "k_t": 3, "delta_b": 4, "delta_t": 4}
DEFAULT_DIGITS = 6

SCHEMA = {
    "output": string("stabilize", doc="results folder (relative to results/ or absolute)"),
    "progress": boolean(True),
    "plant_fmu": string("", doc="plant FMU (relative to the repository); empty: the FMI 2 build"),
    "controller_fmu": string("", doc="controller FMU; empty: the FMI 2 OrbitalStabilizer build"),
    "zd_fmu": string("", doc="ZeroDynamics FMU of the target orbit; empty: the FMI 2 build"),
    # [design_<tag>] tables, in order: a label and the mechanism parameters the design sets
    "design_*": design_table(doc="a label and the mechanism parameters it sets"),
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
        "perturbed": string_list(list(PERTURBED), doc="the plant parameters perturbed"),
        "converged_distance": number(
            0.05, min=0.0, doc="converged: max d over the last period below this"
        ),
    },
}

#: role -> (config key, the built FMU used when the key is empty)
FMU_KEYS = {
    "plant": ("plant_fmu", "Mechanism"),
    "controller": ("controller_fmu", "OrbitalStabilizer"),
    "ZeroDynamics": ("zd_fmu", "ZeroDynamics"),
}
#: the closed loop's two FMUs (the ZeroDynamics FMU only draws the target orbit)
LOOP_ROLES = ("plant", "controller")


def fmu_file(config: dict[str, Any], role: str) -> Path:
    """The FMU file of `role` ("plant", "controller"): the config's path (relative to the
    repository root) or, when empty, the built FMI 2 FMU."""
    key, default = FMU_KEYS[role]
    return configured_fmu(config[key], default)


def designs(config: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The config's [design_<tag>] tables by tag, in order."""
    return {k.removeprefix("design_"): v for k, v in config.items() if k.startswith("design_")}


def design_parameters(config: dict[str, Any]) -> list[str]:
    """Every mechanism parameter a design of the config sets, in order of appearance."""
    names = (n for d in designs(config).values() for n in d if n != "label")
    return list(dict.fromkeys(names))


def _check(config: dict[str, Any]) -> None:
    steps = config["simulation"]["sweep_steps"]
    if not steps or any(not (1e-6 <= h <= 0.05) for h in steps):
        raise ConfigError(f"simulation.sweep_steps = {steps} must be steps in [1e-6, 0.05] s")
    _check_fmus(config)


def _check_fmus(config: dict[str, Any]) -> None:
    """The plant and controller FMUs fit the closed loop and the parameters the study sets."""
    design = design_parameters(config)
    needs = {
        "plant": [*design, *PLANT_START, *config["robustness"]["perturbed"]],
        "controller": [*design, *config["controller"], "delay_compensation"],
    }
    try:
        system = closed_loop_system(fmu_file(config, "plant"), fmu_file(config, "controller"))
        for role, names in needs.items():
            system.check_parameters(role, names)
    except InvalidSystem as err:
        roles = [err.component] if err.component in FMU_KEYS else list(LOOP_ROLES)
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


@dataclass
class Context:
    """What every phase of one run shares: the config's tables, the output folder, the loop
    and its FMUs, the Monte Carlo's generator (one stream over both designs, in order) and
    the files written so far."""

    config: dict[str, Any]
    out: Path
    loop: ClosedLoop
    fmus: dict[str, FMU]
    rng: np.random.Generator
    files: list[str] = field(default_factory=list)

    @property
    def sim(self) -> dict[str, Any]:
        return self.config["simulation"]


@dataclass
class Design:
    """One design of the study: its structure, the controller's parameters and design, the
    horizon and the start off the orbit."""

    tag: str
    entry: dict[str, Any]
    design: dict[str, float]
    cparams: dict[str, float]
    cdesign: dict[str, float]
    t_end: float
    start: tuple[float, ...]

    @property
    def label(self) -> str:
        values = ", ".join(
            f"{n} = {v:.{DISPLAY_DIGITS.get(n, DEFAULT_DIGITS)}g}" for n, v in self.design.items()
        )
        return f"{self.entry['label']}: {values}"


def _design(ctx: Context, tag: str) -> Design:
    """The design [design_<tag>], with the controller designed for it."""
    entry, ctrl = designs(ctx.config)[tag], ctx.config["controller"]
    design = {k: v for k, v in entry.items() if k != "label"}
    cparams = controller_parameters(design, ctrl)
    cdesign = ctx.loop.design(cparams)
    dx, dy = ctx.sim["perturbation"]
    start = (ctrl["x_start"] + dx, ctrl["r_y"] + dy, 0.0, 0.0)
    return Design(tag, entry, design, cparams, cdesign, ctx.sim["periods"] * cdesign["T_q"], start)


def _simulate(
    ctx: Context, d: Design, h: float, predict: bool, plant: dict[str, float] | None = None
) -> ClosedLoopResult:
    return ctx.loop.simulate(
        d.design if plant is None else plant, d.cparams, d.start, d.t_end, h,
        ctx.sim["tolerance"], predict_half_step=predict,
    )  # fmt: skip


def _closed_loops(ctx: Context, d: Design) -> tuple[ClosedLoopResult, ClosedLoopResult]:
    """The loop at the configured step, with and without the half-step prediction: their
    figures (paper Figs. 6-7) and series."""
    main = _simulate(ctx, d, ctx.sim["step"], False)
    predicted = _simulate(ctx, d, ctx.sim["step"], True)
    ctrl = ctx.config["controller"]
    orbit = _target_orbit(ctx.fmus["ZeroDynamics"], d.design, ctrl["x_start"], d.cdesign["T_q"])
    h_ms = f"{1e3 * main.step:.3g} ms"
    for run_, suffix, what in (
        (main, "", "zero-order hold"),
        (predicted, "_predicted", "hold + half-step prediction"),
    ):
        base = ctx.out / f"closed_loop_{d.tag}{suffix}"
        closed_loop_figure(
            base, run_.series, orbit["x"], orbit["xdot"], ctrl["r_y"],
            f"{d.label}\ncommunication step {h_ms}, {what}",
        )  # fmt: skip
        _series_csv(
            ctx.out / f"closed_loop_{d.tag}{suffix}.csv",
            run_,
            [
                d.label,
                f"communication step {run_.step:.9g} s, {what}",
                *(f"{r} {ctx.fmus[r].path.name} {ctx.fmus[r].sha256}" for r in LOOP_ROLES),
            ],
        )
        ctx.files += [f"{base.name}.png", f"{base.name}.pdf", f"{base.name}.csv"]
    return main, predicted


def _step_sweep(ctx: Context, d: Design) -> list[dict[str, Any]]:
    """The distance to the orbit against the communication step, with and without the
    prediction, and its figure."""
    sweep, runs = [], []
    for h in ctx.sim["sweep_steps"]:
        for predict in (False, True):
            r = _simulate(ctx, d, h, predict)
            sweep.append(
                {"step_s": h, "predict_half_step": predict, **_metrics(r, ctx.sim["periods"])}
            )
            label = f"h = {1e3 * h:g} ms" + (", half-step prediction" if predict else "")
            runs.append((label, r.series))
    base = ctx.out / f"step_sweep_{d.tag}"
    step_sweep_figure(base, runs, f"{d.entry['label']}: distance to the orbit vs step")
    ctx.files += [f"{base.name}.png", f"{base.name}.pdf"]
    return sweep


def _monte_carlo(ctx: Context, d: Design, nominal: ClosedLoopResult) -> dict[str, Any]:
    """The plant perturbed, the controller nominal: the runs, their figure, the summary."""
    rob = ctx.config["robustness"]
    perturbed = rob["perturbed"]
    defaults = ctx.loop.plant_fmu.parameters
    runs, series = [], []
    bar = tqdm(
        range(rob["samples"]), desc=f"robustness {d.tag}", disable=not ctx.config["progress"]
    )
    for _ in bar:
        factors = ctx.rng.uniform(1 - rob["spread"], 1 + rob["spread"], len(perturbed))
        plant = dict(d.design)
        for name, f in zip(perturbed, factors, strict=True):
            plant[name] = (d.design[name] if name in d.design else defaults[name]) * f
        r = _simulate(ctx, d, ctx.sim["step"], rob["predict_half_step"], plant)
        m = _metrics(r, ctx.sim["periods"])
        m["converged"] = bool(r.ok and m["max_d_last_period"] < rob["converged_distance"])
        m["factors"] = dict(zip(perturbed, factors.tolist(), strict=True))
        runs.append(m)
        series.append(r.series)
    base = ctx.out / f"robustness_{d.tag}"
    robustness_figure(
        base, series, nominal.series, rob["converged_distance"],
        f"{d.entry['label']}: {rob['samples']} plants with masses, inertias, stiffness "
        f"+-{100 * rob['spread']:g} %",
    )  # fmt: skip
    ctx.files += [f"{base.name}.png", f"{base.name}.pdf"]
    finals = [m["max_d_last_period"] for m in runs if m["completed"]]
    return {
        "samples": rob["samples"],
        "seed": rob["seed"],
        "spread": rob["spread"],
        "perturbed_parameters": list(perturbed),
        "predict_half_step": rob["predict_half_step"],
        "converged_distance": rob["converged_distance"],
        "converged_share": (sum(m["converged"] for m in runs) / len(runs) if runs else math.nan),
        "failed_runs": sum(not m["completed"] for m in runs),
        "worst_max_d_last_period": max(finals) if finals else math.nan,
        "median_max_d_last_period": float(np.median(finals)) if finals else math.nan,
        "worst_final_d": max((m["final_d"] for m in runs), default=math.nan),
        "runs": runs,
    }


def _design_summary(ctx: Context, d: Design) -> dict[str, Any]:
    """One design through every phase: its entry in summary.json."""
    periods = ctx.sim["periods"]
    main, predicted = _closed_loops(ctx, d)
    sweep = _step_sweep(ctx, d)
    nominal = predicted if ctx.config["robustness"]["predict_half_step"] else main
    robustness = _monte_carlo(ctx, d, nominal)
    plain_d, pred_d = main.series["dist"][-1], predicted.series["dist"][-1]
    print(
        f"{d.tag}: T_q = {d.cdesign['T_q']:.7f} s, multipliers max |.| = "
        f"{d.cdesign['floquet_max_abs']:.4g}; final d = {plain_d:.3g} (hold), "
        f"{pred_d:.3g} (half-step prediction); robustness: "
        f"{100 * robustness['converged_share']:.0f} % converged, worst d = "
        f"{robustness['worst_max_d_last_period']:.3g}"
    )
    return {
        "label": d.entry["label"],
        "design": d.design,
        "start": list(d.start),
        "controller": _controller_summary(d.cdesign),
        "closed_loop": _metrics(main, periods),
        "closed_loop_half_step_prediction": _metrics(predicted, periods),
        "half_step_prediction_improvement": {
            "step_s": main.step,
            "final_d_hold": float(plain_d),
            "final_d_predicted": float(pred_d),
            "factor": float(plain_d / pred_d) if pred_d > 0 else math.inf,
        },
        "step_sweep": sweep,
        "robustness": robustness,
    }


def run(config_path: Path, resume: bool = False) -> None:
    config = load_config(config_path, SCHEMA, _check)
    study = StudyRun("stabilize", config, resume)
    loop = ClosedLoop(fmu_file(config, "plant"), fmu_file(config, "controller"))
    fmus = {
        "plant": loop.plant_fmu,
        "controller": loop.controller_fmu,
        "ZeroDynamics": FMU(fmu_file(config, "ZeroDynamics")),
    }
    for role, fmu in fmus.items():
        study.uses(role, fmu)
    ctx = Context(
        config, study.out, loop, fmus, np.random.default_rng(config["robustness"]["seed"])
    )
    summary: dict[str, Any] = {
        "fmus": {role: str(fmus[role].path) for role in LOOP_ROLES},
        "designs": {},
    }
    for tag in designs(config):
        d = _design(ctx, tag)
        summary["designs"][d.tag] = _design_summary(ctx, d)
    loop.close()
    study.add_files(ctx.files)
    study.finish(summary)
    out = study.out
    print(f"wrote {out.relative_to(ROOT) if out.is_relative_to(ROOT) else out}/summary.json")
