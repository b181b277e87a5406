"""One design of the closed-loop co-design: its structure and controller weights, run in
closed loop (plant FMU + controller FMU) under every scenario, reduced to the objectives.

A design is a point in the search space: the structure (parameters the plant, the
controller and the ZeroDynamics FMU share, e.g. k_b, k_t, delta_b, delta_t) and the
controller's weights, some searched as log10 of the FMU value (`RobustSpec.log10`). For
each design, on this process's instances (reused from design to design):

1. the ZeroDynamics FMU gives the structure's open-loop `accuracy`, `energy`, `tau_peak`
   and its `mass` (read after initialisation, so known even where the orbit is rejected);
2. the controller designs itself once from the nominal model (orbit, periodic Riccati
   solution); a design it rejects is infeasible with its reason;
3. the nominal plant and each scenario's perturbed plant run from the documented start
   (x_start + dx, r_y + dy, 0, 0) for `periods` orbit periods at a fixed step under the
   actuator limit `u_max`. The controller is started once and kept across the runs (it has
   no states: tests/studies/test_codesign.py checks a kept controller against a restarted one);
4. the objectives are means over the scenarios: `accuracy_cl` (the accuracy functional on
   the closed loop's end-effector, pipeline/cosim/closed_loop_costs.py) and `energy_cl`
   (int u_applied^2 dt over the whole horizon, the plant's own `u_energy`), with `mass`;
   a scenario converged when its run completed and the orbital distance d stayed below
   `converged_distance` over the last period; `worst_distance` is the largest such d
   (infinite where a run stopped early), the study's constraint.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..fmi.evaluate import Evaluation
from ..fmi.failures import words
from ..fmi.fmu import FMUError, process_instance
from ..fmi.rule import Rule
from .closed_loop import PLANT_START, closed_loop_system
from .closed_loop_costs import Task, accuracy, last_period_max
from .scenarios import Scenario
from .system import Master, SystemResult

#: what each run records: the end-effector for the accuracy, u for its peak, d for convergence
RECORD = ("plant.x", "plant.xdot", "controller.u", "controller.dist")
#: what the plant reports at the end of a run
PLANT_TOTALS = ("u_energy", "t_saturated")
#: what the ZeroDynamics FMU reports of the structure in open loop
OPEN_LOOP = ("accuracy", "energy", "tau_peak", "Omega")
#: the outputs of one design, in front.csv's order after the variables
OUTPUTS = (
    "accuracy_cl",
    "energy_cl",
    "mass",
    "converged",
    "worst_distance",
    "u_peak",
    "saturated",
    "accuracy",
    "energy",
    "nominal_energy_cl",
    "nominal_distance",
    "tau_peak",
    "Omega",
    "T_q",
    "floquet_max_abs",
    "closed_loop_runs",
)


@dataclass(frozen=True)
class RobustSpec:
    """Everything a worker needs to evaluate designs (small and picklable)."""

    plant_fmu: str
    controller_fmu: str
    zd_fmu: str
    names: tuple[str, ...]  # the search variables, in order
    log10: tuple[bool, ...]  # per variable: searched as log10 of the FMU value
    structure: tuple[str, ...]  # the variables the plant, controller and ZeroDynamics share
    controller_fixed: tuple[tuple[str, float], ...]  # r_y, x_start, fixed weights, ...
    zd_fixed: tuple[tuple[str, float], ...]  # the cost weights of the open-loop accuracy
    scenarios: tuple[Scenario, ...]
    start_offset: tuple[float, float]
    step: float
    periods: int
    tolerance: float
    zd_tolerance: float | None
    u_max: float
    predict_half_step: bool
    converged_distance: float
    rule: Rule
    fast: bool = True

    def values(self, point: Sequence[float]) -> dict[str, float]:
        """FMU parameter values of a search point (10 ** x for the log10 variables)."""
        if len(point) != len(self.names):
            raise ValueError(f"a design has {len(self.names)} values {self.names}, got {point!r}")
        return {
            n: 10.0 ** float(v) if lg else float(v)
            for n, v, lg in zip(self.names, point, self.log10, strict=True)
        }


def master_class(fast: bool) -> type[Master]:
    """The C step loop (pipeline/cosim/fast_loop.py) or the Python reference Master."""
    if not fast:
        return Master
    from .fast_loop import FastMaster

    return FastMaster


_masters: dict[tuple[int, str, str, bool], Master] = {}


def process_master(spec: RobustSpec) -> Master:
    """This process's closed loop of the spec's FMUs (one per process, reused)."""
    key = (os.getpid(), spec.plant_fmu, spec.controller_fmu, spec.fast)
    master = _masters.get(key)
    if master is None:
        system = closed_loop_system(Path(spec.plant_fmu), Path(spec.controller_fmu))
        master = master_class(spec.fast)(system.recording(list(RECORD)), order="gauss-seidel")
        _masters[key] = master
    return master


@dataclass
class Run:
    """One closed-loop run reduced to what the objectives need."""

    completed: bool
    failure: str
    accuracy: float
    energy: float
    distance: float  # max d over the last period (inf where the run stopped early)
    u_peak: float
    saturated: float  # fraction of the horizon at the limit
    series: dict[str, np.ndarray] | None = None


def run_scenario(
    spec: RobustSpec,
    master: Master,
    plant: Mapping[str, float],
    controller: Mapping[str, float],
    task: Task,
    t_end: float,
    period: float,
    restart_controller: bool,
    keep_series: bool = False,
) -> Run:
    """One run from the spec's start; the controller restarted or kept (see module doc),
    and restarted anyway where one of its calls failed in the run before (an FMU that
    reported an error is started again before it is used). A run the FMUs end early (the
    plant leaving its domain, the state leaving the controller's range, a start the plant
    rejects) is a Run that did not complete, never an exception."""
    dx, dy = spec.start_offset
    c = dict(controller)
    start = (c["x_start"] + dx, c["r_y"] + dy, 0.0, 0.0)
    params = {"plant": {**plant, **dict(zip(PLANT_START, start, strict=True))}}
    restart = restart_controller or master.instances["controller"].failed
    if restart:
        params["controller"] = c
    try:
        master.start(params, {"plant": spec.tolerance}, keep=() if restart else ("controller",))
    except FMUError as err:
        return Run(False, str(err), math.nan, math.nan, math.inf, math.nan, math.nan)
    result: SystemResult = master.simulate(t_end, spec.step)
    s = result.series
    t = s["time"]
    ok = result.ok and len(t) == round(t_end / result.step) + 1
    u_energy = t_sat = math.nan
    if ok:
        u_energy, t_sat = (float(v) for v in master.instances["plant"].get(list(PLANT_TOTALS)))
    return Run(
        completed=ok,
        failure=result.failure,
        accuracy=accuracy(task, t, s["plant.x"], s["plant.xdot"]) if ok else math.nan,
        energy=u_energy,
        distance=last_period_max(t, s["controller.dist"], period) if ok else math.inf,
        u_peak=float(np.max(np.abs(s["controller.u"][:-1]))) if len(t) > 1 else math.nan,
        saturated=t_sat / t_end if ok else math.nan,
        series=dict(s) if keep_series else None,
    )


def _open_loop(spec: RobustSpec, structure: Mapping[str, float]) -> dict[str, float]:
    """The structure in open loop (ZeroDynamics FMU): NaN where its orbit is rejected; the
    mass is read after initialisation, so it is known for every design the FMU accepts."""
    inst = process_instance(spec.zd_fmu)
    out = dict.fromkeys([*OPEN_LOOP, "mass"], math.nan)
    horizon = float(dict(spec.zd_fixed).get("T_r", inst.fmu.parameters["T_r"]))
    try:
        inst.start({**dict(spec.zd_fixed), **structure}, spec.zd_tolerance, stop_time=horizon)
        out["mass"] = float(inst.get(["mass"])[0])
        inst.step(horizon)
        out.update(zip(OPEN_LOOP, (float(v) for v in inst.get(list(OPEN_LOOP))), strict=True))
    except FMUError:
        pass
    return out


def task_of(spec: RobustSpec) -> Task:
    """The reference motion and weights of the accuracy functional: the ZeroDynamics FMU's
    defaults updated by the spec's fixed values."""
    inst = process_instance(spec.zd_fmu)
    return Task.from_parameters({**inst.fmu.parameters, **dict(spec.zd_fixed)})


@dataclass
class DesignRuns:
    """A design's closed loop: the controller's design and the nominal run, then one run
    per scenario."""

    T_q: float
    floquet_max_abs: float
    runs: list[Run]


def design_runs(
    spec: RobustSpec, values: Mapping[str, float], keep_series: bool = False
) -> DesignRuns:
    """The controller designed once (FMUError if it rejects the design), then the nominal
    plant and every scenario's against it."""
    structure = {k: values[k] for k in spec.structure}
    controller = {**dict(spec.controller_fixed), **values}
    if spec.predict_half_step:
        controller["delay_compensation"] = spec.step / 2.0
    master = process_master(spec)
    plant_defaults = master.system.components["plant"].fmu.parameters
    plant = {**structure, "u_max": spec.u_max}
    task = task_of(spec)
    inst = master.instances["controller"]
    inst.start(master.system.components["controller"].values(controller))
    period, floquet = (float(v) for v in inst.get(["T_q", "floquet_max_abs"]))
    t_end = spec.periods * period
    runs = [
        run_scenario(
            spec,
            master,
            scenario.plant(plant, plant_defaults),
            controller,
            task,
            t_end,
            period,
            restart_controller=False,
            keep_series=keep_series,
        )
        for scenario in (Scenario(), *spec.scenarios)
    ]
    return DesignRuns(period, floquet, runs)


def evaluate_design(spec: RobustSpec, point: Sequence[float]) -> Evaluation:
    """One design (a search point) under every scenario: an `Evaluation`."""
    point = tuple(float(v) for v in point)
    values = spec.values(point)
    out: dict[str, float] = dict.fromkeys(OUTPUTS, math.nan)
    out.update(_open_loop(spec, {k: values[k] for k in spec.structure}))
    try:
        d = design_runs(spec, values)
    except FMUError as err:
        reason = str(err).split(" failed: ", 1)[-1].removeprefix("[ERROR] ").strip()
        out["closed_loop_runs"] = 0.0
        return Evaluation(
            point, out, False, False, f"controller: {reason}", kind=words(err.category)
        )
    out["T_q"], out["floquet_max_abs"] = d.T_q, d.floquet_max_abs
    nominal, perturbed = d.runs[0], d.runs[1:]
    out["nominal_energy_cl"] = nominal.energy
    out["nominal_distance"] = nominal.distance
    out["accuracy_cl"] = float(np.mean([r.accuracy for r in perturbed]))
    out["energy_cl"] = float(np.mean([r.energy for r in perturbed]))
    out["converged"] = float(
        np.mean([r.completed and r.distance < spec.converged_distance for r in perturbed])
    )
    out["worst_distance"] = max(r.distance for r in perturbed)
    out["u_peak"] = _largest([r.u_peak for r in d.runs])
    out["saturated"] = _largest([r.saturated for r in d.runs])
    out["closed_loop_runs"] = float(len(d.runs))
    ok, kind, why = spec.rule.verdict(out)
    failed = [r.failure for r in d.runs if not r.completed]
    if failed and not ok:
        why, kind = failed[0].split(" failed: ", 1)[-1], kind or "run stopped early"
    return Evaluation(point, out, True, ok, why, kind=kind)


def _largest(values: Sequence[float]) -> float:
    """The largest of the known values (NaN where a run knew none)."""
    known = [v for v in values if not math.isnan(v)]
    return max(known) if known else math.nan


def evaluate_batch(spec: RobustSpec, points: Sequence[Sequence[float]]) -> list[Evaluation]:
    """A batch of designs in one process (the unit of work a backend ships to a worker)."""
    return [evaluate_design(spec, p) for p in points]
