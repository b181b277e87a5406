"""Shared fixtures: the built FMUs (see `make fmus`) and the reference values of
docs/case_study.md sec. 7. The tests by layer: fmus/ (the FMUs and the C side), orchestration/
(the units of the `pipeline` package; not named pipeline/, which would shadow the package when
tests/ is on sys.path), studies/ (the studies); support/ holds their helpers (imported by name:
it is put on sys.path here) and the reference data (support/data/)."""

import json
import sys
from pathlib import Path

import pytest

from pipeline.fmi.fmu import FMU
from pipeline.paths import fmu_path

SUPPORT = Path(__file__).parent / "support"
sys.path.insert(0, str(SUPPORT))
DATA = SUPPORT / "data"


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
