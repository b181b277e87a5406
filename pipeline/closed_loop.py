"""The closed loop of the plant FMU `Mechanism` and the controller FMU `OrbitalStabilizer`.

A fixed-step co-simulation with a zero-order hold: at every communication point t_k the
plant's measured (x, y, xdot, ydot) go to the controller, the controller's u goes to the plant
and is held over [t_k, t_k + h]; both FMUs then step by h. The controller designs itself at
initialisation (orbit, periodic Riccati solution, Floquet multipliers); `design_scalars`
reads what it found.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .fmu import FMU, FMUError, Instance

MEASURED = ["x", "y", "xdot", "ydot"]
PLANT_OUTPUTS = [*MEASURED, "q1", "q2", "q3", "q4"]
CONTROLLER_OUTPUTS = ["u", "e", "edot", "I", "phase", "dist", "tau_0", "v", "x_orbit", "xdot_orbit"]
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
#: the mechanism parameters the plant and the controller share (same names in both FMUs)
DESIGN_KEYS = ("k_b", "k_t", "delta_b", "delta_t")


@dataclass
class ClosedLoopResult:
    """Time series at the communication points (u is the value held from t_k on)."""

    series: dict[str, np.ndarray]
    design: dict[str, float]
    step: float
    period: float
    failure: str = ""
    extra: dict[str, float] = field(default_factory=dict)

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


class ClosedLoop:
    """One plant and one controller instance, reused (fmi2Reset) from run to run."""

    def __init__(self, plant: FMU, controller: FMU) -> None:
        self.plant_fmu = plant
        self.controller_fmu = controller
        self.plant: Instance = plant.instantiate("plant")
        self.controller: Instance = controller.instantiate("controller")

    def close(self) -> None:
        self.plant.close()
        self.controller.close()

    def design(self, controller_parameters: Mapping[str, float]) -> dict[str, float]:
        """Initialise the controller alone and read its design (T_q, P(0), multipliers...)."""
        self.controller.start(controller_parameters)
        return self._design_scalars()

    def _design_scalars(self) -> dict[str, float]:
        values = self.controller.get(DESIGN_SCALARS).tolist()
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
        x0 = dict(zip(["x_start", "y_start", "xdot_start", "ydot_start"], start, strict=True))
        self.plant.start({**plant_parameters, **x0}, tolerance)
        params = dict(controller_parameters)
        if predict_half_step:
            params["delay_compensation"] = h / 2.0
        self.controller.start(params)
        design = self._design_scalars()
        rows: list[np.ndarray] = []
        failure = ""
        try:
            for k in range(n + 1):
                meas = self.plant.get(PLANT_OUTPUTS)
                self.controller.set(MEASURED, meas[:4])
                ctrl = self.controller.get(CONTROLLER_OUTPUTS)
                rows.append(np.concatenate([[k * h], meas, ctrl]))
                if k == n:
                    break
                self.plant.set(["u"], [ctrl[0]])
                self.plant.step(h)
                self.controller.step(h)
        except FMUError as err:
            failure = str(err)
        data = np.array(rows)
        names = ["time", *PLANT_OUTPUTS, *CONTROLLER_OUTPUTS]
        series = {name: data[:, i] for i, name in enumerate(names)}
        return ClosedLoopResult(series, design, h, design["T_q"], failure)


def controller_parameters(
    design: Mapping[str, float], settings: Mapping[str, float]
) -> dict[str, float]:
    """Controller FMU parameters from a design and the [controller] settings."""
    params = {k: float(design[k]) for k in DESIGN_KEYS}
    params.update({k: float(v) for k, v in settings.items()})
    return params
