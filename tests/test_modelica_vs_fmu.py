"""The Modelica sources (rumoca, pipeline/modelica.py) against the C FMUs.

Two independent implementations: the Modelica Mechanism is the constrained index-3 DAE in the
four joint angles (rumoca reduces the index itself), the C FMU the minimal form in (x, y); the
Modelica ZeroDynamics is written from the package's functions. rumoca runs BDF at rtol 1e-12,
atol 1e-14; the FMUs CVODE at rtol 1e-12.

Tolerance 1e-6, relative to each signal's peak over the run (max_t |a - b| / max_t |a|).
Measured at (k_b, k_t) = (0.3, 0.3): mechanism unforced 6.9e-9 (E; the states 1.6e-9, ydot);
zero dynamics at the 2-parameter optimum 2.3e-10 (accuracy).
"""

from __future__ import annotations

import numpy as np
import pytest
from fmu_files import built

from pipeline.fmu import FMU
from pipeline.modelica import simulate

TOL = 1e-6
K_B_OPT = 0.12832292992290736
T_R = 0.4579
MECH = ["x", "y", "xdot", "ydot", "q1", "q2", "q3", "q4", "E"]
ZD = ["x", "xdot", "tau", "r_x", "r_xdot", "accuracy", "energy", "J1", "J2", "Omega", "x0"]


def worst(fmu: dict, modelica, names: list[str]) -> tuple[float, str]:
    np.testing.assert_allclose(modelica.time, fmu["time"], rtol=0, atol=1e-12)
    rel = {}
    for n in names:
        scale = float(np.max(np.abs(fmu[n])))
        rel[n] = float(np.max(np.abs(fmu[n] - modelica[n]))) / (scale if scale > 0 else 1.0)
    name = max(rel, key=rel.__getitem__)
    return rel[name], name


@pytest.mark.parametrize(
    "params",
    [
        {"k_b": 0.3, "k_t": 0.3, "x_start": -0.0125 + 0.002, "y_start": 0.175},
        {"k_b": K_B_OPT, "k_t": 0.0, "x_start": -0.0235, "y_start": 0.176, "ydot_start": -0.01},
    ],
)
def test_mechanism_unforced_agrees_with_the_fmu(params):
    modelica = simulate("MechanismUnforced", 1.0, 0.01, params, component="mechanism")
    inst = FMU(built("Mechanism", 2)).instantiate()
    fmu = inst.trajectory(params, 1.0, 0.01, MECH, tolerance=1e-12)
    inst.close()
    assert np.ptp(fmu["x"]) > 1e-3  # it moves
    deviation, name = worst(fmu, modelica, MECH)
    assert deviation <= TOL, f"{name}: {deviation:.3g}"


@pytest.mark.parametrize(
    "params",
    [
        {"k_b": K_B_OPT, "k_t": 0.0},
        {"k_b": 0.116, "k_t": 0.0, "delta_b": 0.0183, "delta_t": 0.016},
        {"k_b": 0.05, "k_t": 0.08},
    ],
)
def test_zero_dynamics_agrees_with_the_fmu(params):
    modelica = simulate("ZeroDynamics", T_R, T_R / 100, params)
    inst = FMU(built("ZeroDynamics", 2)).instantiate()
    fmu = inst.trajectory(params, T_R, T_R / 100, ZD, tolerance=1e-12)
    inst.close()
    assert fmu["J1"][-1] > 0.01
    deviation, name = worst(fmu, modelica, ZD)
    assert deviation <= TOL, f"{name}: {deviation:.3g}"
