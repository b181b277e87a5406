"""What a closed-loop run costs, from its series at the communication points.

The paper's cost is stated for the open loop (the ZeroDynamics FMU integrates it with the
orbit); here the same functionals are taken on a co-simulated closed loop, whose plant
output is known only at the communication points t_k = k h:

* `accuracy`: the paper's accuracy functional on the end-effector's x over one reference
  period, int_0^T_r Q_x eps1^2 + Q_v eps2^2 dt + S_x eps1(T_r)^2 + S_v eps2(T_r)^2 with
  eps1 = x - r_x, eps2 = xdot - r_xdot and r_x = x_c + A cos(2 pi t / T_r). The integral is
  the trapezoid rule on the samples (the last, partial interval up to T_r and the terminal
  values by linear interpolation), an error O(h^2) next to the zero-order hold's O(h).
  With no perturbation, no limit and a start on the orbit it is the ZeroDynamics FMU's
  `accuracy` up to the hold error (tests/studies/test_codesign.py shows it shrink with h).
* `held_energy`: int u^2 dt of a zero-order-held input, exact: sum of u_k^2 h over the
  steps inside [t0, t1] (a step cut by t1 counts the part inside).
* `last_period_max`: the largest value of a signal over the last `period` of the run (the
  convergence measure of the orbital distance d).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Task:
    """The reference motion and the weights of the paper's accuracy functional."""

    x_c: float
    amplitude: float
    T_r: float
    Q_x: float
    Q_v: float
    S_x: float
    S_v: float

    @classmethod
    def from_parameters(cls, values: Mapping[str, float]) -> Task:
        """From FMU parameter values named as the ZeroDynamics FMU names them."""
        return cls(
            *(float(values[k]) for k in ("x_c", "amplitude", "T_r", "Q_x", "Q_v", "S_x", "S_v"))
        )

    def reference(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """r_x(t), r_xdot(t)."""
        w = 2.0 * math.pi / self.T_r
        return self.x_c + self.amplitude * np.cos(w * t), -self.amplitude * w * np.sin(w * t)


def _interp_at(t: np.ndarray, v: np.ndarray, at: float) -> float:
    return float(np.interp(at, t, v))


def accuracy(task: Task, t: np.ndarray, x: np.ndarray, xdot: np.ndarray) -> float:
    """The accuracy functional over [0, T_r] from samples (t must reach T_r); NaN if not."""
    t = np.asarray(t, dtype=float)
    if len(t) < 2 or t[-1] < task.T_r * (1 - 1e-12):
        return math.nan
    r, rd = task.reference(t)
    running = task.Q_x * (x - r) ** 2 + task.Q_v * (xdot - rd) ** 2
    inside = t <= task.T_r
    ti, fi = t[inside], running[inside]
    total = float(np.sum(0.5 * (fi[1:] + fi[:-1]) * np.diff(ti)))
    e1 = _interp_at(t, x, task.T_r) - float(task.reference(np.array([task.T_r]))[0][0])
    e2 = _interp_at(t, xdot, task.T_r) - float(task.reference(np.array([task.T_r]))[1][0])
    if ti[-1] < task.T_r:
        f_end = _interp_at(t, running, task.T_r)
        total += 0.5 * (fi[-1] + f_end) * (task.T_r - ti[-1])
    return total + task.S_x * e1**2 + task.S_v * e2**2


def held_energy(t: np.ndarray, u: np.ndarray, t0: float = 0.0, t1: float = math.inf) -> float:
    """int_{t0}^{t1} u^2 dt where u[k] is held over [t[k], t[k+1]] (the last sample is not
    applied)."""
    t = np.asarray(t, dtype=float)
    lo = np.clip(t[:-1], t0, t1)
    hi = np.clip(t[1:], t0, t1)
    return float(np.sum(np.asarray(u[:-1], dtype=float) ** 2 * (hi - lo)))


def last_period_max(t: np.ndarray, v: np.ndarray, period: float) -> float:
    """max of v over the last `period` of the run (t >= t_end - period)."""
    t = np.asarray(t, dtype=float)
    return float(np.max(np.asarray(v)[t >= t[-1] - period - 1e-12]))
