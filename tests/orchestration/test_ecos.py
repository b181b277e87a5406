"""The project's FMUs, unchanged, in a second co-simulation engine: Ecos (ecospy), built from
the same `pipeline.cosim.system.System` the pipeline's Master runs.

Tolerance 1e-6, relative to each signal's peak over the run (max_t |a - b| / max_t |a|):
- the ZeroDynamics FMU in Ecos against the fmpy pipeline (`Instance.trajectory`), at the
  same communication step, FMI 2 and FMI 3;
- the closed loop Mechanism + OrbitalStabilizer coupled by Ecos's connections against the
  Master with the same communication step and the same order (Jacobi, Ecos's exchange).
  Measured: 0 (bitwise equal).
The Gauss-Seidel Master exchanges u one step earlier; that it differs from Ecos by O(h), and
less at a smaller step, is checked too.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmu_files import built

from pipeline.cosim import ecos
from pipeline.cosim.closed_loop import closed_loop_system
from pipeline.cosim.ecos import max_relative_deviation
from pipeline.cosim.system import Master, System, component
from pipeline.fmi.fmu import FMU
from pipeline.paths import fmu_path

TOL = 1e-6
K_B_OPT = 0.12832292992290736
T_R = 0.4579
ZD_OUTPUTS = ["x", "xdot", "tau", "r_x", "accuracy", "energy", "J1", "J2"]
DESIGN = {"k_b": K_B_OPT, "k_t": 0.0, "delta_b": 0.02, "delta_t": 0.02}
PLANT_START = {"x_start": -0.02, "y_start": 0.176, "xdot_start": 0.0, "ydot_start": 0.0}


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize(
    "design",
    [{"k_b": K_B_OPT, "k_t": 0.0}, {"k_b": 0.116, "k_t": 0.0, "delta_b": 0.0183, "delta_t": 0.016}],
)
def test_ecos_runs_zero_dynamics_like_fmpy(version, design):
    path = built("ZeroDynamics", version)
    names = [f"zd.{o}" for o in ZD_OUTPUTS]
    system = System("ZeroDynamics", [component("zd", path, design)], [], names)
    got = ecos.simulate(system, T_R, T_R / 100)
    fmpy_run = FMU(path).instantiate().trajectory(design, T_R, T_R / 100, ZD_OUTPUTS)
    fmpy_run = {"time": fmpy_run["time"], **{f"zd.{o}": fmpy_run[o] for o in ZD_OUTPUTS}}
    assert len(got["time"]) == 101
    assert got["time"][-1] == pytest.approx(T_R, rel=1e-12)
    deviation, where = max_relative_deviation(fmpy_run, got, names)
    assert deviation <= TOL, f"{where}: {deviation:.3g}"
    assert got["zd.J1"][-1] > 0.01  # the costs were integrated, the parameters applied
    if design["k_b"] == K_B_OPT:
        # J1 of docs/case_study.md sec. 7.6
        assert got["zd.J1"][-1] == pytest.approx(0.02051491700377638, rel=1e-6)


def loop(version: int) -> System:
    path = fmu_path("OrbitalStabilizer", version)
    if not path.is_file():
        pytest.fail(
            f"{path} does not exist: the closed-loop Ecos test needs the OrbitalStabilizer "
            "FMU (fmus/models/OrbitalStabilizer, built by `make fmus`)"
        )
    system = closed_loop_system(
        built("Mechanism", version), path, {**DESIGN, **PLANT_START}, DESIGN
    )
    return system.recording([f"plant.{v}" for v in ("x", "y", "xdot", "ydot", "u")])


def test_the_ecos_structure_is_the_systems():
    system = loop(2)
    values = ecos.parameter_set(system)
    # every parameter the Master sets: the FMUs' start values, then the system's
    plant, controller = (system.components[n] for n in ("plant", "controller"))
    assert len(values) == len(plant.fmu.parameters) + len(controller.fmu.parameters)
    assert values["plant::x_start"] == -0.02 and values["plant::k_b"] == K_B_OPT
    assert values["plant::Jc_2"] == plant.fmu.parameters["Jc_2"] == 0.001041
    assert values["controller::k_b"] == K_B_OPT
    s = ecos.structure(system)
    s.free()
    with pytest.raises(ValueError, match="cannot set the tolerance 1e-08"):
        ecos.structure(
            System(
                "tight",
                [component("plant", plant.fmu, {}, tolerance=1e-8)],
                [],
                ["plant.x"],
            )
        )


@pytest.mark.parametrize("version", (2, 3))
def test_ecos_closed_loop_matches_the_jacobi_master_at_the_same_step(version):
    system = loop(version)
    got = ecos.simulate(system, 1.0, 1e-3)
    with Master(system, "jacobi") as master:
        ref = master.run(1.0, 1e-3)
    assert ref.ok, ref.failure
    names = [f"plant.{v}" for v in ("x", "y", "xdot", "ydot", "u")]
    deviation, where = max_relative_deviation(ref.series, got, names)
    assert deviation <= TOL, f"{where}: {deviation:.3g}"
    # the controller acts: u varies, and y is pulled from 0.176 towards r_y = 0.175
    assert np.ptp(got["plant.u"]) > 0.01
    assert abs(got["plant.y"][-1] - 0.175) < 0.2 * abs(got["plant.y"][0] - 0.175)


def test_ecos_differs_from_the_gauss_seidel_master_by_the_coupling_delay_only():
    """Ecos's Jacobi exchange delays u by one communication step more than the Gauss-Seidel
    Master: the difference is O(h), shrinking when h is halved."""
    system = loop(2)
    names = [f"plant.{v}" for v in ("x", "y", "xdot", "ydot")]
    deviations = []
    with Master(system, "gauss-seidel") as master:
        for h in (2e-3, 1e-3):
            got = ecos.simulate(system, 0.5, h)
            result = master.run(0.5, h)
            assert result.ok, result.failure
            deviations.append(max_relative_deviation(result.series, got, names)[0])
    # measured: 0.105 at h = 2 ms, 0.053 at h = 1 ms (first order in h)
    assert deviations[1] > 1e-3 and 0.4 < deviations[1] / deviations[0] < 0.6, deviations
