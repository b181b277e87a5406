"""The project's FMUs, unchanged, in a second co-simulation engine: Ecos (ecospy).

Tolerance 1e-6, relative to each signal's peak over the run (max_t |a - b| / max_t |a|):
- the ZeroDynamics FMU in Ecos against the fmpy pipeline (`Instance.trajectory`), at the
  same communication step, FMI 2 and FMI 3;
- the closed loop Mechanism + OrbitalStabilizer coupled by Ecos's connections against the
  fmpy-driven loop with the same communication step and the same master algorithm
  (Ecos's Jacobi exchange, `pipeline.ecos.fmpy_jacobi_loop`). Measured: 0 (bitwise equal).
The pipeline's own Gauss-Seidel loop (`pipeline.closed_loop`) exchanges u one step earlier;
that it differs from Ecos by O(h), and less at a smaller step, is checked too.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmu_files import built

from pipeline.closed_loop import ClosedLoop
from pipeline.ecos import ecos_closed_loop, ecos_single, fmpy_jacobi_loop, max_relative_deviation
from pipeline.fmu import FMU
from pipeline.paths import fmu_path

TOL = 1e-6
K_B_OPT = 0.12832292992290736
T_R = 0.4579
ZD_OUTPUTS = ["x", "xdot", "tau", "r_x", "accuracy", "energy", "J1", "J2"]
LOOP = [f"plant::{n}" for n in ("x", "y", "xdot", "ydot", "u")]
DESIGN = {"k_b": K_B_OPT, "k_t": 0.0, "delta_b": 0.02, "delta_t": 0.02}
PLANT_START = {"x_start": -0.02, "y_start": 0.176, "xdot_start": 0.0, "ydot_start": 0.0}


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize(
    "design",
    [{"k_b": K_B_OPT, "k_t": 0.0}, {"k_b": 0.116, "k_t": 0.0, "delta_b": 0.0183, "delta_t": 0.016}],
)
def test_ecos_runs_zero_dynamics_like_fmpy(version, design):
    path = built("ZeroDynamics", version)
    ecos = ecos_single(path, design, T_R, T_R / 100, ZD_OUTPUTS)
    fmpy_run = FMU(path).instantiate().trajectory(design, T_R, T_R / 100, ZD_OUTPUTS)
    assert len(ecos["time"]) == 101
    assert ecos["time"][-1] == pytest.approx(T_R, rel=1e-12)
    deviation, where = max_relative_deviation(fmpy_run, ecos, ZD_OUTPUTS)
    assert deviation <= TOL, f"{where}: {deviation:.3g}"
    assert ecos["J1"][-1] > 0.01  # the costs were integrated, the parameters applied
    if design["k_b"] == K_B_OPT:
        assert ecos["J1"][-1] == pytest.approx(0.02051491700377638, rel=1e-6)  # SPEC J1


def stabilizer() -> None:
    path = fmu_path("OrbitalStabilizer", 2)
    if not path.is_file():
        pytest.fail(
            f"{path} does not exist: the closed-loop Ecos test needs the OrbitalStabilizer "
            "FMU (fmus/models/OrbitalStabilizer, built by `make fmus`)"
        )


@pytest.mark.parametrize("version", (2, 3))
def test_ecos_closed_loop_matches_fmpy_loop_at_the_same_step(version):
    stabilizer()
    plant, controller = built("Mechanism", version), built("OrbitalStabilizer", version)
    plant_parameters = {**DESIGN, **PLANT_START}
    ecos = ecos_closed_loop(plant, controller, plant_parameters, DESIGN, 1.0, 1e-3)
    loop = fmpy_jacobi_loop(FMU(plant), FMU(controller), plant_parameters, DESIGN, 1.0, 1e-3)
    deviation, where = max_relative_deviation(loop, ecos, LOOP)
    assert deviation <= TOL, f"{where}: {deviation:.3g}"
    # the controller acts: u varies, and y is pulled from 0.176 towards r_y = 0.175
    assert np.ptp(ecos["plant::u"]) > 0.01
    assert abs(ecos["plant::y"][-1] - 0.175) < 0.2 * abs(ecos["plant::y"][0] - 0.175)


def test_ecos_differs_from_the_gauss_seidel_loop_by_the_coupling_delay_only():
    """Ecos's Jacobi exchange delays u by one communication step more than the pipeline's
    loop: the difference is O(h), shrinking when h is halved."""
    stabilizer()
    plant, controller = built("Mechanism", 2), built("OrbitalStabilizer", 2)
    start = tuple(PLANT_START.values())
    deviations = []
    for h in (2e-3, 1e-3):
        ecos = ecos_closed_loop(plant, controller, {**DESIGN, **PLANT_START}, DESIGN, 0.5, h)
        loop = ClosedLoop(FMU(plant), FMU(controller))
        result = loop.simulate(DESIGN, DESIGN, start, 0.5, h)
        loop.close()
        assert result.ok, result.failure
        series = {"time": result.series["time"]}
        series.update({f"plant::{n}": result.series[n] for n in ("x", "y", "xdot", "ydot")})
        deviations.append(max_relative_deviation(series, ecos, LOOP[:4])[0])
    # measured: 0.105 at h = 2 ms, 0.053 at h = 1 ms (first order in h)
    assert deviations[1] > 1e-3 and 0.4 < deviations[1] / deviations[0] < 0.6, deviations
