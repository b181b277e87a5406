"""The FMU files of every model in fmus/models, for the tests that run each one."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

from pipeline.paths import fmu_path

ROOT = Path(__file__).resolve().parents[1]
MODELS_DIR = ROOT / "fmus" / "models"
HEADERS = ROOT / "fmus" / "include"  # the vendored FMI headers
MODELS = sorted(p.parent.name for p in MODELS_DIR.glob("*/model.c"))
VERSIONS = (2, 3)
BINARY_DIR = {2: "linux64", 3: "x86_64-linux"}
WINDOWS_BINARY_DIR = {2: "win64", 3: "x86_64-windows"}

FMI2_MODEL_EXCHANGE_ONLY = {
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates",
}


def co_simulation_functions(version: int) -> set[str]:
    """What a Co-Simulation FMU of this FMI version exports: every function the standard's
    header declares (FMI 3: all of them; FMI 2: the common and the Co-Simulation ones)."""
    header = (HEADERS / f"fmi{version}Functions.h").read_text()
    declared = set(
        re.findall(rf"FMI{version}_Export\s+fmi{version}\w+TYPE\s+(fmi{version}\w+);", header)
    )
    assert len(declared) > 40  # the header parsed: FMI 2 declares 44 functions, FMI 3 75
    return declared - FMI2_MODEL_EXCHANGE_ONLY if version == 2 else declared


def built(name: str, version: int) -> Path:
    """The built FMU; a missing one is a failure that says how to build it."""
    path = fmu_path(name, version)
    assert path.is_file(), f"{path} is missing: build the FMUs with `make fmus`"
    return path


def member(path: Path, name: str) -> bytes:
    with zipfile.ZipFile(path) as z:
        assert name in z.namelist(), f"{path.name} has no {name}; it has {z.namelist()}"
        return z.read(name)
