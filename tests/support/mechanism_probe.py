"""The C mechanism library's closed-form values through fmus/tests/mechanism_probe.c."""

import json
import subprocess

from pipeline.paths import FMU_DIR


def probe(k_b, k_t, delta_b, delta_t, x, y, xd=0.0, yd=0.0) -> dict:
    """The C mechanism library's closed-form values (fmus/tests/mechanism_probe.c)."""
    exe = FMU_DIR / "bin" / "mechanism_probe"
    args = [str(v) for v in (k_b, k_t, delta_b, delta_t, x, y, xd, yd)]
    out = subprocess.run([str(exe), *args], check=True, capture_output=True, text=True).stdout
    return json.loads(out)
