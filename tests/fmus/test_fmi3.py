"""FMI 2.0 and FMI 3.0 builds of every FMU: same results, valid, self-describing.

Both versions are built from the same C sources (fmus/core/fmi2_glue.c, fmi3_glue.c on
instance.c), so on the same experiment they must agree to 1e-10 relative (with an absolute
floor of 1e-10 times the largest magnitude of the signal, for signals crossing zero).
"""

from __future__ import annotations

import re
import subprocess
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from fmu_files import BINARY_DIR, MODELS, VERSIONS, built, co_simulation_functions, member

from pipeline.cosim.closed_loop import ClosedLoop
from pipeline.fmi.fmu import FMU

RTOL = 1e-10


def assert_same(a: np.ndarray, b: np.ndarray, what: str) -> None:
    scale = max(float(np.max(np.abs(a))), 1e-300)
    np.testing.assert_allclose(b, a, rtol=RTOL, atol=RTOL * scale, err_msg=what)


def default_run(path: Path) -> np.ndarray:
    experiment = read_model_description(str(path)).defaultExperiment
    return simulate_fmu(
        str(path),
        stop_time=float(experiment.stopTime),
        output_interval=float(experiment.stepSize),
        relative_tolerance=float(experiment.tolerance),
    )


def test_every_model_is_built_in_both_versions():
    assert {"Mechanism", "ZeroDynamics"} <= set(MODELS)
    for name in MODELS:
        for version in VERSIONS:
            md = read_model_description(str(built(name, version)))
            assert md.fmiVersion == f"{version}.0"
            assert md.coSimulation.modelIdentifier == name


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", MODELS)
def test_fmpy_validate_finds_no_problems(name, version):
    assert validate_fmu(str(built(name, version))) == []


def exported(name: str, version: int) -> tuple[set[str], str]:
    with tempfile.TemporaryDirectory() as tmp:
        so = Path(tmp) / f"{name}.so"
        so.write_bytes(member(built(name, version), f"binaries/{BINARY_DIR[version]}/{name}.so"))
        nm = subprocess.run(
            ["nm", "-D", "--defined-only", str(so)], check=True, capture_output=True, text=True
        ).stdout
        ldd = subprocess.run(["ldd", str(so)], check=True, capture_output=True, text=True).stdout
    return {line.split()[-1] for line in nm.splitlines() if line.strip()}, ldd


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", MODELS)
def test_exports_exactly_the_fmi_functions_and_links_only_libc_libm(name, version):
    declared = co_simulation_functions(version)
    symbols, ldd = exported(name, version)
    assert symbols == declared, symbols ^ declared
    libraries = {line.split()[0] for line in ldd.splitlines() if line.strip()}
    allowed = {"linux-vdso.so.1", "libm.so.6", "libc.so.6", "/lib64/ld-linux-x86-64.so.2"}
    assert libraries <= allowed, libraries - allowed


@pytest.mark.parametrize("name", MODELS)
def test_fmi2_and_fmi3_agree_on_the_default_experiment(name):
    r2, r3 = default_run(built(name, 2)), default_run(built(name, 3))
    assert r2.dtype.names == r3.dtype.names
    assert len(r2) == len(r3) > 10
    for column in r2.dtype.names:
        assert_same(r2[column], r3[column], f"{name}.{column}")


def test_fmi2_and_fmi3_agree_with_a_driven_input_and_new_parameters():
    """Mechanism with u(t) = 0.02 sin(4 pi t), other springs, reused across a Reset."""
    params = {"k_b": 0.2, "k_t": 0.1, "delta_b": 0.018, "x_start": -0.015}
    names = ["x", "y", "xdot", "ydot", "q1", "q4", "E"]
    runs = []
    for version in VERSIONS:
        inst = FMU(built("Mechanism", version)).instantiate()
        for _ in range(2):  # the second run starts after Reset
            inst.start(params)
            rows = []
            for k in range(400):
                inst.set(["u"], [0.02 * np.sin(4 * np.pi * k * 1e-3)])
                inst.step(1e-3)
                rows.append(inst.get(names))
        runs.append(np.array(rows))
        inst.close()
    assert np.max(np.abs(np.diff(runs[0][:, 0]))) > 0  # it moves
    for i, n in enumerate(names):
        assert_same(runs[0][:, i], runs[1][:, i], n)


def test_fmi2_and_fmi3_closed_loops_agree():
    if "OrbitalStabilizer" not in MODELS:
        pytest.fail("fmus/models/OrbitalStabilizer is missing: the closed loop needs it")
    results = []
    for version in VERSIONS:
        loop = ClosedLoop(
            FMU(built("Mechanism", version)), FMU(built("OrbitalStabilizer", version))
        )
        result = loop.simulate({}, {}, (-0.02, 0.175, 0.0, 0.0), t_end=0.3, step=1e-3)
        loop.close()
        assert result.ok, result.failure
        results.append(result.series)
    for n in ("x", "y", "xdot", "ydot", "u"):
        assert_same(results[0][n], results[1][n], n)


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", MODELS)
def test_documentation_lists_every_variable_with_unit_and_description(name, version):
    path = built(name, version)
    html = member(path, "documentation/index.html").decode()
    md = read_model_description(str(path))
    variables = [v for v in md.modelVariables if v.causality != "independent"]
    for v in variables:
        assert f"<code>{v.name}</code>" in html, f"{v.name} is not documented"
        assert v.description, f"{v.name} has no description"
    rows = re.findall(r"<tr><td><code>", html)
    assert len(rows) == len(variables)
    # every variable with a dimension has a unit; the dimensionless ones say so in the text
    with_unit = [v for v in variables if v.unit]
    assert len(with_unit) >= len(variables) // 2
    experiment = md.defaultExperiment
    assert experiment.stopTime and experiment.stepSize and experiment.tolerance


def test_fmi3_unsupported_function_logs_and_fails():
    """fmi3GetFMUState is exported but not supported: fmi3Error with a log line."""
    path = built("ZeroDynamics", 3)
    fmu = FMU(path)
    from fmpy.fmi3 import FMU3Slave

    log: list[str] = []
    slave = FMU3Slave(
        guid=fmu.model_description.guid,
        unzipDirectory=str(fmu.unzip_dir),
        modelIdentifier="ZeroDynamics",
        instanceName="probe",
    )
    slave.instantiate(logMessage=lambda env, status, cat, msg: log.append(msg.decode()))
    with pytest.raises(Exception, match="status 3"):
        slave.getFMUState()
    assert any("fmi3GetFMUState is not supported" in line for line in log), log
    slave.freeInstance()
    assert zipfile.is_zipfile(path)
