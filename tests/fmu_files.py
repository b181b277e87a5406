"""The FMU files of every model in fmus/models, for the tests that run each one."""

from __future__ import annotations

import zipfile
from pathlib import Path

from pipeline.paths import fmu_path

MODELS_DIR = Path(__file__).resolve().parents[1] / "fmus" / "models"
MODELS = sorted(p.parent.name for p in MODELS_DIR.glob("*/model.c"))
VERSIONS = (2, 3)
BINARY_DIR = {2: "linux64", 3: "x86_64-linux"}


def built(name: str, version: int) -> Path:
    """The built FMU; a missing one is a failure that says how to build it."""
    path = fmu_path(name, version)
    assert path.is_file(), f"{path} is missing: build the FMUs with `make fmus`"
    return path


def member(path: Path, name: str) -> bytes:
    with zipfile.ZipFile(path) as z:
        assert name in z.namelist(), f"{path.name} has no {name}; it has {z.namelist()}"
        return z.read(name)
