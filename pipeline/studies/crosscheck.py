"""`make crosscheck`: every comparison of the project's FMUs with other tools, as one table.

  tool                          model                            max deviation  tolerance  pass
  FMI 2 vs FMI 3 (fmpy)         Mechanism, ZeroDynamics, the closed loop            1e-10
  Ecos vs fmpy                  ZeroDynamics (FMI 2, 3), the closed loop (FMI 2, 3)  1e-6
  rumoca Modelica vs C FMU      every simulable model of the library (the examples:     1e-6
                                the DAE and the minimal form, unforced and under the
                                test torque; ZeroDynamics at the config's design)
  SSP file (pipeline/cosim/ssp.py)    the closed loop exported, read back by fmpy.ssp and   1e-6
                                run by the Master, and run by Ecos, vs the System
  Ecos vs Gauss-Seidel Master   the closed loop: Jacobi vs Gauss-Seidel exchange     info (O(h))
(the closed loop = Mechanism + OrbitalStabilizer at the design of the config, one
`pipeline.cosim.system.System` that the Master, Ecos and the SSP export all run)

Deviation = max over the compared signals of max_t |a - b| / max_t |a|. A comparison that
raises is a failed row carrying the error. Writes <output>/summary.json (relative to the
results folder, `SYNERGY_RESULTS` or results/); exits 1 if any row fails.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import integer, load_config, number, string, vector
from ..cosim import ecos as ecos_engine
from ..cosim.closed_loop import PLANT_START, closed_loop_system
from ..cosim.ecos import max_relative_deviation
from ..cosim.system import Master, System, component
from ..crosstools.modelica import FMU_COMPARISONS, FmuComparison
from ..fmi.fmu import FMU
from ..paths import ROOT, fmu_path
from ..runner import StudyRun

SCHEMA = {
    "output": string("crosscheck", doc="results folder (relative to results/ or absolute)"),
    "design": {
        "k_b": number(min=0.0),
        "k_t": number(min=0.0),
        "delta_b": number(0.02, min=1e-4),
        "delta_t": number(0.02, min=1e-4),
    },
    "closed_loop": {
        "t_end": number(1.0, min=1e-3, max=100.0),
        "step": number(1e-3, min=1e-5, max=0.1),
        "start": vector(4, [-0.02, 0.176, 0.0, 0.0]),
    },
    "mechanism_unforced": {
        "k_b": number(0.3, min=0.0),
        "k_t": number(0.3, min=0.0),
        "x_start": number(-0.0105),
        "y_start": number(0.175),
        "t_end": number(1.0, min=1e-3, max=100.0),
        "dt": number(0.01, min=1e-5, max=1.0),
    },
    "zero_dynamics": {"samples": integer(100, min=2, max=100_000)},
    "modelica": {"hold_step": number(1e-4, min=1e-7, max=1e-2)},
    "tolerances": {
        "fmi2_vs_fmi3": number(1e-10, min=0.0),
        "ecos_vs_fmpy": number(1e-6, min=0.0),
        "modelica_vs_fmu": number(1e-6, min=0.0),
        "integration_rtol": number(1e-12, min=1e-14, max=1e-6),
    },
}

MECH = ["x", "y", "xdot", "ydot", "q1", "q2", "q3", "q4", "E"]
ZD = ["x", "xdot", "tau", "r_x", "r_xdot", "accuracy", "energy", "J1", "J2", "Omega", "x0"]


@dataclass
class Row:
    tool: str
    model: str
    max_deviation: float
    worst_signal: str
    tolerance: float | None  # None: reported, not judged
    passed: bool | None
    seconds: float
    error: str = ""

    @property
    def verdict(self) -> str:
        if self.passed is None:
            return "info"
        return "pass" if self.passed else "FAIL"


Comparison = Callable[[], tuple[float, str]]


def _row(tool: str, model: str, tolerance: float | None, compare: Comparison) -> Row:
    started = time.perf_counter()
    try:
        deviation, where = compare()
        error = ""
    except Exception as err:  # a comparison that cannot run is a failed row, not a crash
        deviation, where, error = float("inf"), "", f"{type(err).__name__}: {err}"
    passed = None if tolerance is None else bool(not error and deviation <= tolerance)
    seconds = time.perf_counter() - started
    return Row(tool, model, deviation, where, tolerance, passed, seconds, error)


def _trajectory(
    path: Path,
    params: Mapping[str, float],
    t_end: float,
    step: float,
    names: list[str],
    tolerance: float | None = None,
) -> dict[str, np.ndarray]:
    inst = FMU(path).instantiate()
    try:
        return inst.trajectory(params, t_end, step, names, tolerance)
    finally:
        inst.close()


def _loop(version: int, design: Mapping[str, float], start: Sequence[float]) -> System:
    """The closed loop of the FMI `version` builds at the design, from the plant state
    `start`, recording the plant's connectors (x, y, xdot, ydot, u)."""
    plant_parameters = {**design, **dict(zip(PLANT_START, start, strict=True))}
    plant, controller = fmu_path("Mechanism", version), fmu_path("OrbitalStabilizer", version)
    system = closed_loop_system(plant, controller, plant_parameters, design)
    return system.recording([f"plant.{v}" for v in system.connectors("plant")])


def _master(system: System, order: str, t_end: float, step: float) -> dict[str, np.ndarray]:
    with Master(system, order, raise_on_failure=True) as master:
        return master.run(t_end, step).series


@dataclass(frozen=True)
class Setup:
    """What the comparisons share, from the config: the design, the closed loop's run, the
    unforced Mechanism's experiment, the zero dynamics' period and sampling step."""

    config: Mapping[str, Any]
    design: Mapping[str, float]
    loop: Mapping[str, Any]
    mech: Mapping[str, float]  # the unforced Mechanism's parameters (t_end and dt apart)
    mech_t: float
    mech_dt: float
    period: float
    zd_step: float

    @property
    def t_end(self) -> float:
        return self.loop["t_end"]

    @property
    def step(self) -> float:
        return self.loop["step"]


def setup_of(config: Mapping[str, Any]) -> Setup:
    mech = dict(config["mechanism_unforced"])
    mech_t, mech_dt = mech.pop("t_end"), mech.pop("dt")
    zd_fmu = FMU(fmu_path("ZeroDynamics"))
    period = zd_fmu.parameters["T_r"]
    zd_step = period / config["zero_dynamics"]["samples"]
    return Setup(
        config, config["design"], config["closed_loop"], mech, mech_t, mech_dt, period, zd_step
    )


def fmi_versions(model: str, params: Mapping[str, float], t_end: float, step: float,
                 names: list[str]) -> Comparison:  # fmt: skip
    """The FMI 2 and FMI 3 builds of `model`, run by fmpy."""
    return lambda: max_relative_deviation(
        _trajectory(fmu_path(model, 2), params, t_end, step, names),
        _trajectory(fmu_path(model, 3), params, t_end, step, names),
        names,
    )


def fmi_loop(s: Setup) -> Comparison:
    """The closed loop of the FMI 2 builds against that of the FMI 3 builds."""

    def compare() -> tuple[float, str]:
        systems = [_loop(v, s.design, s.loop["start"]) for v in (2, 3)]
        runs = [_master(system, "gauss-seidel", s.t_end, s.step) for system in systems]
        return max_relative_deviation(*runs, [k for k in runs[0] if k != "time"])

    return compare


def ecos_zd(s: Setup, version: int) -> Comparison:
    """The ZeroDynamics FMU at the design, run by Ecos and by fmpy."""
    path = fmu_path("ZeroDynamics", version)

    def compare() -> tuple[float, str]:
        names = [f"model.{n}" for n in ZD]
        system = System("ZeroDynamics", [component("model", path, s.design)], [], names)
        traj = _trajectory(path, s.design, s.period, s.zd_step, ZD)
        fmpy_run = {"time": traj["time"], **{f"model.{n}": traj[n] for n in ZD}}
        ecos_run = ecos_engine.simulate(system, s.period, s.zd_step)
        return max_relative_deviation(fmpy_run, ecos_run, names)

    return compare


def ecos_loop(s: Setup, version: int, order: str) -> Comparison:
    """The closed loop run by Ecos and by the Master with the `order` exchange."""

    def compare() -> tuple[float, str]:
        system = _loop(version, s.design, s.loop["start"])
        ecos_run = ecos_engine.simulate(system, s.t_end, s.step)
        names = [k for k in ecos_run if k != "time"]
        if order == "gauss-seidel":  # the plant's state (u is one step earlier by design)
            names = [f"plant.{m}" for m in system.outputs("plant")]
        return max_relative_deviation(_master(system, order, s.t_end, s.step), ecos_run, names)

    return compare


def ssp_run(s: Setup, engine: str) -> Comparison:
    """The closed loop exported as an SSP file, run by `engine` ("fmpy": fmpy.ssp read, the
    Master run; else Ecos), against the System run by the Master."""

    def compare() -> tuple[float, str]:
        import tempfile

        from ..cosim.ssp import export, simulate

        system = _loop(2, s.design, s.loop["start"])
        ref = _master(system, "jacobi", s.t_end, s.step)
        names = [k for k in ref if k != "time"]
        with tempfile.TemporaryDirectory() as tmp:
            path = export(Path(tmp) / "ClosedLoop.ssp", system, s.t_end, s.step)
            if engine == "fmpy":
                got = simulate(path, step=s.step)
            else:
                from ecospy import EcosSimulation

                sim = EcosSimulation(ssp_path=str(path), step_size=s.step)
                got = ecos_engine.run(sim, round(s.t_end / s.step), names, system.name)
        return max_relative_deviation(ref, got, names)

    return compare


def modelica(s: Setup, comparison: FmuComparison) -> Comparison:
    """One model of the Modelica library, simulated by rumoca, against its C FMU."""

    def compare() -> tuple[float, str]:
        from ..crosstools.modelica import compare_with_fmu

        t_end: float | None
        dt: float | None
        if comparison.fmu == "Mechanism":  # the examples' plant at the config's start
            params, t_end, dt = s.mech, s.mech_t, s.mech_dt
        elif comparison.model == "ZeroDynamics":  # the config's design
            params, t_end, dt = s.design, s.period, s.zd_step
        else:  # the zero-dynamics examples at their own designs and experiments
            params, t_end, dt = {}, None, None
        hold = s.config["modelica"]["hold_step"]
        rtol = s.config["tolerances"]["integration_rtol"]
        result = compare_with_fmu(comparison, fmu_path(comparison.fmu), params, t_end=t_end,
                                  dt=dt, rtol=rtol, hold_step=hold)  # fmt: skip
        return result.worst

    return compare


def comparisons(config: Mapping[str, Any]) -> list[tuple[str, str, float | None, Comparison]]:
    """Every row of the table: (tool, model, tolerance or None, the comparison)."""
    s = setup_of(config)
    tol = config["tolerances"]
    f23, ecos, mo = "FMI 2 vs FMI 3 (fmpy)", "Ecos vs fmpy", "rumoca Modelica vs C FMU"
    loop_label = f"closed loop, h = {s.step:g} s"
    return [
        (f23, "Mechanism (default experiment)", tol["fmi2_vs_fmi3"],
         fmi_versions("Mechanism", {}, 1.0, 1e-3, MECH)),
        (f23, "ZeroDynamics", tol["fmi2_vs_fmi3"],
         fmi_versions("ZeroDynamics", s.design, s.period, s.zd_step, ZD)),
        (f23, loop_label, tol["fmi2_vs_fmi3"], fmi_loop(s)),
        (ecos, "ZeroDynamics (FMI 2)", tol["ecos_vs_fmpy"], ecos_zd(s, 2)),
        (ecos, "ZeroDynamics (FMI 3)", tol["ecos_vs_fmpy"], ecos_zd(s, 3)),
        (ecos, loop_label + " (FMI 2)", tol["ecos_vs_fmpy"], ecos_loop(s, 2, "jacobi")),
        (ecos, loop_label + " (FMI 3)", tol["ecos_vs_fmpy"], ecos_loop(s, 3, "jacobi")),
        ("SSP file: read by fmpy.ssp, run by the Master vs the System", loop_label,
         tol["ecos_vs_fmpy"], ssp_run(s, "fmpy")),
        ("SSP file: Ecos vs fmpy", loop_label, tol["ecos_vs_fmpy"], ssp_run(s, "ecos")),
        ("Ecos vs the Gauss-Seidel Master", loop_label + ": Jacobi vs Gauss-Seidel",
         None, ecos_loop(s, 2, "gauss-seidel")),
        *((mo, c.model, tol["modelica_vs_fmu"], modelica(s, c)) for c in FMU_COMPARISONS),
    ]  # fmt: skip


def table(rows: list[Row]) -> str:
    head = ("tool", "model", "max deviation", "tolerance", "pass/fail")
    body = [
        (
            r.tool,
            r.model,
            f"{r.max_deviation:.3g}" + (f" ({r.worst_signal})" if r.max_deviation else ""),
            "-" if r.tolerance is None else f"{r.tolerance:g}",
            r.verdict,
        )
        for r in rows
    ]
    widths = [max(len(line[i]) for line in [head, *body]) for i in range(len(head))]
    fmt = " | ".join(f"{{:<{w}}}" for w in widths)
    lines = [fmt.format(*head), "-+-".join("-" * w for w in widths)]
    lines += [fmt.format(*line) for line in body]
    lines += [f"  {r.tool} / {r.model}: {r.error}" for r in rows if r.error]
    return "\n".join(lines)


def run(config_path: Path, resume: bool = False) -> dict[str, Any]:
    config = load_config(config_path, SCHEMA)
    study = StudyRun("crosscheck", config, resume)
    out = study.out
    rows = [_row(*c) for c in comparisons(config)]
    print(table(rows))
    names = ("Mechanism", "ZeroDynamics", "OrbitalStabilizer")
    fmus = {
        f"{n} (FMI {v})": FMU(fmu_path(n, v))
        for n in names
        for v in (2, 3)
        if fmu_path(n, v).is_file()
    }
    for name, fmu in fmus.items():
        study.uses(name, fmu)
    summary = study.finish(
        {
            "deviation": "max over the signals of max_t |a - b| / max_t |a|",
            "rows": [{**asdict(r), "verdict": r.verdict} for r in rows],
            "all_passed": all(r.passed is not False for r in rows),
        }
    )
    print(f"wrote {out.relative_to(ROOT) if out.is_relative_to(ROOT) else out}/summary.json")
    if not summary["all_passed"]:
        raise SystemExit(1)
    return summary
