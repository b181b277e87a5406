"""The closed loop of a plant FMU (the `Mechanism`, or any FMU with its interface) and the
controller FMU `OrbitalStabilizer`, as a `pipeline.cosim.system.System` run by its Gauss-Seidel
`Master`.

The connections come from the FMUs' model descriptions: every input of the controller (the
measured x, y, xdot, ydot) from the plant output of the same name, every input of the plant
(u) from the controller output of the same name; the plant must have an input u. At every
communication point t_k the controller's u(plant(t_k)) is held over [t_k, t_k + h]. The
controller designs itself at initialisation (orbit, periodic Riccati solution, Floquet
multipliers); `design_scalars` reads what it found.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..fmi.fmu import FMU
from .system import InvalidSystem, Master, System, SystemResult, component

#: what the loop records besides the measured signals: the plant's joint angles q1, q2, ...
#: (whichever it has: the figure's last panel) and the controller's signals
JOINT_ANGLE = re.compile(r"q[1-9][0-9]*")
CONTROLLER_RECORD = ("u", "e", "edot", "I", "phase", "dist", "tau_0", "v", "x_orbit", "xdot_orbit")
#: the controller's output that drives the plant
ACTUATION = "u"
#: the plant parameters that set its initial state (x, y, xdot, ydot)
PLANT_START = ("x_start", "y_start", "xdot_start", "ydot_start")
DESIGN_SCALARS = [
    "T_q",
    "t_turn",
    "x_turn",
    "Delta_1",
    "Delta_2",
    "Omega",
    "x0",
    "P0_11",
    "P0_12",
    "P0_13",
    "P0_22",
    "P0_23",
    "P0_33",
    "P_min_eig",
    "riccati_residual",
    "riccati_passes",
    "floquet_1_re",
    "floquet_1_im",
    "floquet_2_re",
    "floquet_2_im",
    "floquet_3_re",
    "floquet_3_im",
    "floquet_max_abs",
]


def closed_loop_system(
    plant: FMU | str | Path,
    controller: FMU | str | Path,
    plant_parameters: Mapping[str, float] | None = None,
    controller_parameters: Mapping[str, float] | None = None,
    name: str = "ClosedLoop",
) -> System:
    """The plant + controller System (see the module docstring); `InvalidSystem` names what
    an FMU lacks (a missing file, a variable the connections or the record need)."""
    p = component("plant", plant, plant_parameters)
    c = component("controller", controller, controller_parameters)
    measured = c.fmu.inputs
    actuation = list(dict.fromkeys([ACTUATION, *p.fmu.inputs]))
    connections = [
        *(f"plant.{m} -> controller.{m}" for m in measured),
        *(f"controller.{a} -> plant.{a}" for a in actuation),
    ]
    angles = [n for n in p.fmu.outputs if JOINT_ANGLE.fullmatch(n)]
    plant_record = list(dict.fromkeys([*measured, *sorted(angles, key=lambda n: int(n[1:]))]))
    twice = sorted(set(plant_record) & set(CONTROLLER_RECORD))
    if twice:
        raise InvalidSystem(f"plant and controller both record {twice[0]!r}", "controller")
    record = [
        *(f"plant.{m}" for m in plant_record),
        *(f"controller.{s}" for s in CONTROLLER_RECORD),
    ]
    return System(name, [p, c], connections, record)


@dataclass
class ClosedLoopResult:
    """Time series at the communication points (u is the value held from t_k on)."""

    series: dict[str, np.ndarray]
    design: dict[str, float]
    step: float
    period: float
    failure: str = ""
    extra: dict[str, float] = field(default_factory=dict)
    failure_time: float = float("nan")

    @property
    def ok(self) -> bool:
        return not self.failure

    def at_period_ends(self, name: str, periods: int) -> np.ndarray:
        """`name` at t = k T_q, k = 1..periods (nearest communication point)."""
        t = self.series["time"]
        idx = [int(np.argmin(np.abs(t - k * self.period))) for k in range(1, periods + 1)]
        return self.series[name][idx]

    def peak_in_period(self, name: str, k: int) -> float:
        """max |name| over period k (1-based)."""
        t = self.series["time"]
        sel = (t >= (k - 1) * self.period) & (t <= k * self.period)
        return float(np.max(np.abs(self.series[name][sel])))


def _unprefixed(result: SystemResult) -> dict[str, np.ndarray]:
    """'plant.x' -> 'x', 'controller.u' -> 'u' (no name is recorded twice)."""
    series = {"time": result.series["time"]}
    for key, values in result.series.items():
        if key != "time":
            series[key.partition(".")[2]] = values
    return series


class ClosedLoop:
    """One plant and one controller instance, reused (Reset) from run to run. `fast` runs the
    steps in C (`pipeline.cosim.fast_loop.FastMaster`, bitwise the same results; needs
    `make cosim`) instead of the Python `Master`."""

    def __init__(
        self, plant: FMU | str | Path, controller: FMU | str | Path, fast: bool = False
    ) -> None:
        self.system = closed_loop_system(plant, controller)
        self.plant_fmu = self.system.components["plant"].fmu
        self.controller_fmu = self.system.components["controller"].fmu
        if fast:
            from .fast_loop import FastMaster  # only then is the library needed

            self.master: Master = FastMaster(self.system, order="gauss-seidel")
        else:
            self.master = Master(self.system, order="gauss-seidel")

    def close(self) -> None:
        self.master.close()

    def design(self, controller_parameters: Mapping[str, float]) -> dict[str, float]:
        """Initialise the controller alone and read its design (T_q, P(0), multipliers...)."""
        c = self.system.components["controller"]
        self.system.check_parameters("controller", controller_parameters)
        self.master.instances["controller"].start(c.values(controller_parameters))
        return self._design_scalars()

    def _design_scalars(self) -> dict[str, float]:
        values = self.master.instances["controller"].get(DESIGN_SCALARS).tolist()
        return dict(zip(DESIGN_SCALARS, values, strict=True))

    def simulate(
        self,
        plant_parameters: Mapping[str, float],
        controller_parameters: Mapping[str, float],
        start: Sequence[float],
        t_end: float,
        step: float,
        tolerance: float = 1e-10,
        predict_half_step: bool = False,
    ) -> ClosedLoopResult:
        """Run the loop from the plant state `start` = (x, y, xdot, ydot) for `t_end` seconds.

        The communication step is `step` rounded so that a whole number of steps fits in
        `t_end`. `predict_half_step` sets the controller's `delay_compensation` to half of it:
        the law is then evaluated at the state predicted to the middle of the hold interval.

        An FMU error (the plant leaving its domain, the state leaving the controller's range)
        ends the run early: the series stop there and `failure` says why.
        """
        n = max(1, round(t_end / step))
        h = t_end / n
        x0 = dict(zip(PLANT_START, start, strict=True))
        params = dict(controller_parameters)
        if predict_half_step:
            params["delay_compensation"] = h / 2.0
        self.master.start(
            {"plant": {**plant_parameters, **x0}, "controller": params}, {"plant": tolerance}
        )
        design = self._design_scalars()
        result = self.master.simulate(t_end, step)
        return ClosedLoopResult(
            _unprefixed(result),
            design,
            result.step,
            design["T_q"],
            result.failure,
            failure_time=result.failure_time,
        )


def controller_parameters(
    design: Mapping[str, float], settings: Mapping[str, float]
) -> dict[str, float]:
    """Controller FMU parameters from a design (the mechanism parameters it sets, which the
    plant and the controller share by name, e.g. the five-bar's k_b, k_t) and the
    [controller] settings."""
    params = {k: float(v) for k, v in design.items()}
    params.update({k: float(v) for k, v in settings.items()})
    return params
