"""The FMU files of every model in fmus/models, for the tests that run each one."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

from pipeline.paths import fmu_path

ROOT = Path(__file__).resolve().parents[2]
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


# The reference paths beside the fast ones (issue 21): the Mechanism on CVODE Adams, the
# stabilizer's projection by golden section. Built with them, the closed loop is bitwise that
# of commit 97d5b84 (tests/fmus/test_closed_loop_step.py).
REFERENCE_CFLAGS = "-O2 -DPLANT_METHOD=STEP_CVODE_ADAMS -DPROJECTION_GOLDEN"
REFERENCE_DIR = ROOT / "build" / "reference"


def reference_build(name: str) -> Path:
    """build/reference/fmi2/<name>.fmu, the FMU built with REFERENCE_CFLAGS (Linux only; make,
    a no-op when up to date; objects of their own, the main build's are never touched)."""
    import os
    import shutil
    import subprocess
    import sys

    stamp = REFERENCE_DIR / "cflags"
    if not stamp.is_file() or stamp.read_text() != REFERENCE_CFLAGS:
        shutil.rmtree(REFERENCE_DIR, ignore_errors=True)  # make does not see new flags
    REFERENCE_DIR.mkdir(parents=True, exist_ok=True)
    fmu = REFERENCE_DIR / "fmi2" / f"{name}.fmu"
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}
    env["CFLAGS"] = REFERENCE_CFLAGS  # appended to by the Makefile's own flags
    sundials = os.environ.get("SUNDIALS_DIR") or str(ROOT / "build" / "sundials")
    cmd = ["make", "-s", "-C", str(ROOT / "fmus"), f"PYTHON={sys.executable}",
           f"SUNDIALS_DIR={sundials}", "WINDOWS=0", "MACOS=0", f"OUT={REFERENCE_DIR}",
           str(fmu)]  # fmt: skip
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{' '.join(cmd)}:\n{done.stdout[-2000:]}{done.stderr[-2000:]}"
    stamp.write_text(REFERENCE_CFLAGS)
    return fmu
