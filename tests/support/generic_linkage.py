"""What the tests of the generic kernel (tests/fmus/test_generic_fivebar.py,
test_generic_pendubot.py) share: where the FMUs of the descriptions are built (make
mechanism-fmus), the interface probe (fmus/tests/linkage_probe.c: a kernel's numbers through
linkage.h, one JSON line per state), a description's defaults."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from pipeline.mechanisms.description import load_description
from pipeline.paths import FMU_DIR

ROOT = Path(__file__).resolve().parents[2]
FMUS = ROOT / "fmus"
HAND = FMU_DIR  # today's FMUs on the hand-written five-bar kernel
FIVEBAR = FMU_DIR / "fivebar"  # configs/mechanisms/fivebar.toml on the generic kernel
PENDUBOT = FMU_DIR / "pendubot"  # configs/mechanisms/pendubot.toml
MODELS = ("Mechanism", "ZeroDynamics", "OrbitalStabilizer")


def need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"{path} is not built (make mechanism-fmus)")
    return path


def probe(exe: Path, rows: list[list[float]]) -> list[dict]:
    """linkage_probe over rows of (parameter values..., x, y, xd, yd, x_guess)."""
    text = "\n".join(" ".join(repr(float(v)) for v in row) for row in rows) + "\n"
    out = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    return [json.loads(line) for line in out.stdout.splitlines()]


def defaults_of(toml: Path) -> list[float]:
    return [p.default for p in load_description(toml).parameters]
