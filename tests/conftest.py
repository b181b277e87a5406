"""Shared fixtures: the built FMUs (see `make fmus`) and the reference values of
docs/case_study.md sec. 7."""

import json
import subprocess
from pathlib import Path

import pytest

from pipeline.fmi.fmu import FMU
from pipeline.paths import FMU_DIR, fmu_path

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def spec() -> dict:
    return json.loads((DATA / "spec_values.json").read_text())


@pytest.fixture(scope="session")
def zd_fmu() -> FMU:
    return FMU(fmu_path("ZeroDynamics"))


@pytest.fixture(scope="session")
def mech_fmu() -> FMU:
    return FMU(fmu_path("Mechanism"))


@pytest.fixture(scope="session")
def zd(zd_fmu):
    inst = zd_fmu.instantiate()
    yield inst
    inst.close()


@pytest.fixture(scope="session")
def mech(mech_fmu):
    inst = mech_fmu.instantiate()
    yield inst
    inst.close()


def probe(k_b, k_t, delta_b, delta_t, x, y, xd=0.0, yd=0.0) -> dict:
    """The C mechanism library's closed-form values (fmus/tests/mechanism_probe.c)."""
    exe = FMU_DIR / "bin" / "mechanism_probe"
    args = [str(v) for v in (k_b, k_t, delta_b, delta_t, x, y, xd, yd)]
    out = subprocess.run([str(exe), *args], check=True, capture_output=True, text=True).stdout
    return json.loads(out)
