"""The closed loop exported as SSP (pipeline/ssp.py): fmpy's SSP support loads it (schema
validation), its simulation machinery runs it, and Ecos runs the same file; both agree with
the fmpy-driven Jacobi loop (pipeline.ecos) to 1e-6 relative to each signal's peak
(measured: 0, bitwise equal)."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from fmu_files import built

from pipeline.ecos import fmpy_jacobi_loop, max_relative_deviation
from pipeline.fmu import FMU
from pipeline.ssp import export, load, simulate

TOL = 1e-6
DESIGN = {"k_b": 0.12832292992290736, "k_t": 0.0, "delta_b": 0.02, "delta_t": 0.02}
PLANT = {**DESIGN, "x_start": -0.02, "y_start": 0.176}
SIGNALS = ("x", "y", "xdot", "ydot", "u")


@pytest.fixture(scope="module")
def ssp(tmp_path_factory):
    path = tmp_path_factory.mktemp("ssp") / "ClosedLoop.ssp"
    plant, controller = built("Mechanism", 2), built("OrbitalStabilizer", 2)
    return export(path, plant, controller, PLANT, DESIGN, stop_time=0.5, step=1e-3)


@pytest.fixture(scope="module")
def reference():
    plant, controller = FMU(built("Mechanism", 2)), FMU(built("OrbitalStabilizer", 2))
    return fmpy_jacobi_loop(plant, controller, PLANT, DESIGN, 0.5, 1e-3)


def test_ssp_holds_the_structure_fmus_and_parameter_set(ssp):
    with zipfile.ZipFile(ssp) as z:
        names = set(z.namelist())
    assert {
        "SystemStructure.ssd",
        "resources/Mechanism.fmu",
        "resources/OrbitalStabilizer.fmu",
        "resources/plant.ssv",
        "resources/controller.ssv",
    } <= names
    ssd, parameters = load(ssp)  # fmpy's reader, validated against the SSP 1.0 schema
    components = {c.name: c.source for c in ssd.system.elements}
    assert components == {
        "plant": "resources/Mechanism.fmu",
        "controller": "resources/OrbitalStabilizer.fmu",
    }
    connections = {
        (c.startElement, c.startConnector, c.endElement, c.endConnector)
        for c in ssd.system.connections
    }
    assert connections == {
        *(("plant", m, "controller", m) for m in ("x", "y", "xdot", "ydot")),
        ("controller", "u", "plant", "u"),
    }
    values = {p.name: float(p.value) for p in parameters.parameters}
    assert values["plant.x_start"] == -0.02 and values["plant.y_start"] == 0.176
    assert values["controller.k_b"] == DESIGN["k_b"] == values["plant.k_b"]
    assert len(values) == len(PLANT) + len(DESIGN)


def test_fmpy_ssp_machinery_simulates_it_like_the_fmpy_loop(ssp, reference):
    result = simulate(ssp, step=1e-3)  # default experiment: 0.5 s
    assert len(result["time"]) == 501
    assert result["plant.x"][0] == -0.02 and result["plant.y"][0] == 0.176  # parameters applied
    ours = {"time": result["time"], **{f"plant::{s}": result[f"plant.{s}"] for s in SIGNALS}}
    deviation, where = max_relative_deviation(reference, ours, [f"plant::{s}" for s in SIGNALS])
    assert deviation <= TOL, f"{where}: {deviation:.3g}"
    np.testing.assert_array_equal(result["controller.x"], result["plant.x"])  # connected
    assert np.ptp(result["controller.u"]) > 0.01


def test_ecos_runs_the_same_ssp_file(ssp, reference):
    from ecospy import EcosSimulation

    with EcosSimulation(ssp_path=str(ssp), step_size=1e-3) as sim:
        sim.init(parameter_set="ClosedLoop")
        assert sim.get_real("plant::x") == -0.02
        sim.step(500)
        final = [sim.get_real(f"plant::{s}") for s in SIGNALS]
        sim.terminate()
    for s, value in zip(SIGNALS, final, strict=True):
        ref = reference[f"plant::{s}"]
        assert abs(value - ref[-1]) <= TOL * np.max(np.abs(ref)), s


def test_plain_simulate_ssp_starts_the_connectors_at_zero_and_fails(ssp, tmp_path, monkeypatch):
    """Why pipeline.ssp.simulate adds the initial exchange: fmpy's simulate_ssp feeds the
    controller (x, y) = (0, 0) on the first step, outside the workspace."""
    import tempfile

    from fmpy.ssp.simulation import simulate_ssp

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # its extractions, left on failure

    _, parameters = load(ssp)
    with pytest.raises(Exception, match="fmi2DoStep failed"):
        simulate_ssp(str(ssp), stop_time=0.01, step_size=1e-3, parameter_set=parameters)
