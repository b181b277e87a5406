"""Where the pipeline finds the FMUs and puts results (override with environment variables)."""

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FMU_DIR = Path(os.environ.get("SYNERGY_FMU_DIR", ROOT / "build" / "fmus"))
RESULTS = Path(os.environ.get("SYNERGY_RESULTS", ROOT / "results"))
CONFIGS = ROOT / "configs"


def fmu_path(name: str, fmi_version: int = 2) -> Path:
    """The built FMU `name` (e.g. "ZeroDynamics") for FMI 2 or 3."""
    return FMU_DIR / f"fmi{fmi_version}" / f"{name}.fmu"


def in_repository(path: str | Path) -> Path:
    """A config's path: relative to the repository root unless absolute."""
    path = Path(path)
    return path if path.is_absolute() else ROOT / path


def configured_fmu(value: str, default: str) -> Path:
    """A config's FMU key: a path (relative to the repository root unless absolute), or,
    when empty, the built FMI 2 FMU `default`."""
    return in_repository(value) if value else fmu_path(default)
