"""The Chebyshev table behind ZeroDynamics' right-hand side (fmus/core/chebyshev.c), through
fmus/tests/cheb_probe.c: a fit of six closed-form functions, each evaluated at 2001 points
by both paths, the one this CPU takes (four functions at a time with fused multiply-adds
where the CPU has AVX2 and FMA, GCC builds) and the two-at-a-time path every CPU has.

Measured here (AVX2 + FMA): on [-0.5, 0.5] every function within 1.7e-15 of its size on
both paths, the two paths apart by at most 4.5e-16 on every interval; [-1, 1] refused
(1/(1 + x^2) has poles at +-i: the series' tail is 9e-10, above the 1e-12 the fit accepts).
"""

from __future__ import annotations

import json
import platform
import subprocess
from pathlib import Path

import pytest

from pipeline.paths import FMU_DIR

PROBE = FMU_DIR / "bin" / "cheb_probe"
FIT_TOL = 1e-12  # CHEB_REL_TOL: what a fit must reach to be accepted
PATHS_TOL = 2e-15  # the two paths: a few roundings of a 25-term sum
# these functions on these intervals: degree 24 resolves them to rounding, which on [10, 10.5]
# is x's own (sin(5 x) moves by 5 ulp(10) ~ 1e-14 of its size; 1.1e-14 measured)
SMOOTH_TOL = 2e-14


def probe(a: float, b: float, n: int) -> dict:
    out = subprocess.run(
        [str(PROBE), repr(a), repr(b), str(n)], check=True, capture_output=True, text=True
    ).stdout
    return json.loads(out.replace("inf", "Infinity"))


def cpu_flags() -> set[str]:
    text = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


@pytest.mark.parametrize("a,b", [(-0.5, 0.5), (0.0, 0.3), (-2e-3, 4e-2), (10.0, 10.5)])
@pytest.mark.parametrize("n", [1, 5, 6])
def test_both_paths_reproduce_the_functions(a: float, b: float, n: int) -> None:
    r = probe(a, b, n)
    assert r["fit"] == 0 and r["n"] == n
    assert r["max_error"] <= FIT_TOL
    assert max(r["error"]) <= SMOOTH_TOL, r["error"]
    assert max(r["error_pairs"]) <= SMOOTH_TOL, r["error_pairs"]
    assert max(r["paths_differ"]) <= PATHS_TOL, r["paths_differ"]
    assert r["beyond_n"] == 0.0  # the slots from n on are zero on both paths


@pytest.mark.skipif(platform.machine() != "x86_64", reason="the fused path is x86-64 only")
def test_the_cpu_picks_the_path() -> None:
    flags = cpu_flags()
    if not flags:
        pytest.skip("no /proc/cpuinfo flags to compare with")
    assert probe(-0.5, 0.5, 6)["fused"] == int({"avx2", "fma"} <= flags)


def test_unresolved_functions_are_refused() -> None:
    # poles at +-i, one half-width from [-1, 1]: the tail is far above 1e-12
    r = probe(-1.0, 1.0, 6)
    assert r["fit"] != 0 and r["n"] == 0
    assert 1e-11 < r["max_error"] < 1e-6
    # 1/(3 - x) and sqrt(2 + x) cannot be evaluated at every node of [2, 4] or [-3, -1]
    for a, b in [(2.0, 4.0), (-3.0, -1.0)]:
        r = probe(a, b, 6)
        assert r["fit"] != 0 and r["n"] == 0
