"""The closed loop System exported as SSP (pipeline/cosim/ssp.py): fmpy's SSP support loads it
(schema validation), it reads back as the same System, the pipeline's Master runs it, and
Ecos runs the same file; both agree with the Jacobi Master on the System to 1e-6 relative to
each signal's peak (measured: 0, bitwise equal)."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from fmu_files import built

from pipeline.cosim import ecos
from pipeline.cosim.closed_loop import closed_loop_system
from pipeline.cosim.ecos import max_relative_deviation
from pipeline.cosim.ssp import export, load, read_system, simulate
from pipeline.cosim.system import Master

TOL = 1e-6
DESIGN = {"k_b": 0.12832292992290736, "k_t": 0.0, "delta_b": 0.02, "delta_t": 0.02}
PLANT = {**DESIGN, "x_start": -0.02, "y_start": 0.176}
SIGNALS = ("x", "y", "xdot", "ydot", "u")


@pytest.fixture(scope="module")
def system():
    plant, controller = built("Mechanism", 2), built("OrbitalStabilizer", 2)
    return closed_loop_system(plant, controller, PLANT, DESIGN)


@pytest.fixture(scope="module")
def ssp(tmp_path_factory, system):
    path = tmp_path_factory.mktemp("ssp") / "ClosedLoop.ssp"
    return export(path, system, stop_time=0.5, step=1e-3)


@pytest.fixture(scope="module")
def reference(system):
    """The System itself, Jacobi order, every connector of the SSP file recorded."""
    connectors = [f"{c}.{v}" for c in system.components for v in system.connectors(c)]
    with Master(system.recording(connectors), "jacobi") as master:
        result = master.run(0.5, 1e-3)
    assert result.ok, result.failure
    return result.series


def test_ssp_holds_the_structure_fmus_and_parameter_set(ssp, system):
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
    # connectors: the connected and the recorded variables, with causality and unit
    plant = next(c for c in ssd.system.elements if c.name == "plant")
    kinds = {c.name: c.kind for c in plant.connectors}
    assert kinds == {"u": "input", **dict.fromkeys(["x", "y", "xdot", "ydot"], "output"),
                     **dict.fromkeys(["q1", "q2", "q3", "q4"], "output")}  # fmt: skip
    with zipfile.ZipFile(ssp) as z:
        ssd_text = z.read("SystemStructure.ssd").decode()
    assert '<ssd:Connector name="u" kind="input"><ssc:Real unit="N.m"/>' in ssd_text
    assert '<ssd:Connector name="xdot" kind="output"><ssc:Real unit="m/s"/>' in ssd_text
    # the parameter set: every value the Master sets (start values, then the system's)
    values = {p.name: float(p.value) for p in parameters.parameters}
    assert values["plant.x_start"] == -0.02 and values["plant.y_start"] == 0.176
    assert values["controller.k_b"] == DESIGN["k_b"] == values["plant.k_b"]
    assert values["plant.Jc_2"] == 0.001041 and values["plant.xdot_start"] == 0.0
    plant_c, controller_c = system.components["plant"], system.components["controller"]
    assert len(values) == len(plant_c.fmu.parameters) + len(controller_c.fmu.parameters)


def test_the_ssp_file_reads_back_as_the_system(ssp, system):
    back = read_system(ssp)
    assert back.name == "ClosedLoop" == system.name
    assert back.connections == system.connections
    for name, c in system.components.items():
        assert back.components[name].fmu.sha256 == c.fmu.sha256
        assert back.components[name].values() == c.values()
    assert [f"{c}.{v}" for c, v in back.record] == [
        f"{c}.{v}" for c in system.components for v in system.connectors(c)
    ]


def test_the_master_runs_the_ssp_file_like_the_system(ssp, reference):
    result = simulate(ssp, step=1e-3)  # default experiment: 0.5 s
    assert len(result["time"]) == 501
    assert result["plant.x"][0] == -0.02 and result["plant.y"][0] == 0.176  # parameters applied
    names = [k for k in reference if k != "time"]
    assert set(names) == set(result) - {"time"}
    deviation, where = max_relative_deviation(reference, result, names)
    assert deviation <= TOL, f"{where}: {deviation:.3g}"
    np.testing.assert_array_equal(result["controller.x"], result["plant.x"])  # connected
    assert np.ptp(result["controller.u"]) > 0.01


def test_ecos_runs_the_same_ssp_file(ssp, reference):
    from ecospy import EcosSimulation

    names = [f"plant.{s}" for s in SIGNALS]
    got = ecos.run(EcosSimulation(ssp_path=str(ssp), step_size=1e-3), 500, names, "ClosedLoop")
    assert got["plant.x"][0] == -0.02
    deviation, where = max_relative_deviation(reference, got, names)
    assert deviation <= TOL, f"{where}: {deviation:.3g}"


def test_plain_simulate_ssp_starts_the_connectors_at_zero_and_fails(ssp, tmp_path, monkeypatch):
    """Why the Master's initial exchange matters: fmpy's simulate_ssp feeds the controller
    (x, y) = (0, 0) on the first step, outside the workspace."""
    import tempfile

    from fmpy.ssp.simulation import simulate_ssp

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # its extractions, left on failure

    _, parameters = load(ssp)
    with pytest.raises(Exception, match="fmi2DoStep failed"):
        simulate_ssp(str(ssp), stop_time=0.01, step_size=1e-3, parameter_set=parameters)
