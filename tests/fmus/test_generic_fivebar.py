"""The five-bar from its description (configs/mechanisms/fivebar.toml) on the generic kernel
(fmus/generic) against the hand kernel (fmus/mechanism), today's reference:

* kernel level, through the same interface probe (fmus/tests/linkage_probe.c linked with
  either kernel): every output of linkage.h at seeded random states over the workspace and
  the design box, to 1e-12 of each quantity's scale (times (0.02 / |sin q|)^3 at the dead
  points: the conditioning), and the same statuses;
* the description's parameters are the hand kernel's (names, defaults, bounds, units);
* FMU level: the same model descriptions, the ZeroDynamics outputs over the 1032 designs of
  tests/support/data/zd_box_reference.json, the case-study tables, the closed loop.

`make test` builds build/fmus/fivebar (make mechanism-fmus).
"""

from __future__ import annotations

import json
import math
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from generic_linkage import FIVEBAR, FMUS, HAND, MODELS, ROOT, defaults_of, need, probe

from pipeline.fmi.fmu import FMU, FMUError
from pipeline.mechanisms.description import load_description

BOX = json.loads((ROOT / "tests" / "support" / "data" / "zd_box_reference.json").read_text())
KERNEL_RTOL = 1e-12


# ------------------------------------------------------------------ five-bar: kernel level


def fivebar_rows(n: int, seed: int) -> list[list[float]]:
    """Seeded designs over the design box (stiffnesses, depths, and the lengths l_3, l_4 of
    the geometry study) and states over the workspace, some beyond reach or at dead points."""
    rng = np.random.default_rng(seed)
    base = defaults_of(ROOT / "configs" / "mechanisms" / "fivebar.toml")
    rows = []
    for _ in range(n):
        v = list(base)
        v[0], v[1] = rng.uniform(0, 1, 2)
        v[2], v[3] = rng.uniform(0.01, 0.03, 2)
        v[10], v[11] = v[10] * rng.uniform(0.9, 1.1), v[11] * rng.uniform(0.9, 1.1)
        x, y = rng.uniform(-0.06, 0.04), rng.uniform(0.10, 0.25)
        if rng.uniform() < 0.2:  # near a dyad's dead point: |sin q| in (0, 0.04)
            d = int(rng.integers(2))
            la, lb, pivot = v[8 + 2 * d], v[9 + 2 * d], (v[4], v[5]) if d == 0 else (v[6], v[7])
            cq = rng.choice([-1, 1]) * math.sqrt(1 - rng.uniform(0, 0.04) ** 2)
            rho, t = math.sqrt(la * la + lb * lb + 2 * la * lb * cq), rng.uniform(0, 2 * math.pi)
            x, y = pivot[0] + rho * math.cos(t), pivot[1] + rho * math.sin(t)
        rows.append([*v, x, y, *rng.normal(0, 0.5, 2), -0.0125])
    return rows


@pytest.fixture(scope="module")
def fivebar_probes():
    rows = fivebar_rows(400, seed=22)
    hand = probe(need(HAND / "bin" / "linkage_probe"), rows)
    generic = probe(need(FIVEBAR / "bin" / "linkage_probe"), rows)
    return hand, generic


def test_generic_fivebar_kernel_equals_the_hand_kernel(fivebar_probes):
    hand, generic = fivebar_probes
    statuses = {"state": set(), "zd": set(), "center": set()}
    worst: dict[str, float] = {}
    for a, b in zip(hand, generic, strict=True):
        assert a.keys() == b.keys()
        # near a dead point the minimal form has the condition 1/|sin q|^k: the rounding of
        # the two kernels' different sums grows with it (1/|sin q|^3 covers f, g, df/dx)
        amplification = max(1.0, (0.02 / max(abs(a["singular_margin"]), 1e-6)) ** 3)
        for key in a:
            va, vb = (
                np.atleast_1d(np.asarray(a[key], float)),
                np.atleast_1d(np.asarray(b[key], float)),
            )
            if key.endswith("status") or key == "singular_which":
                assert np.array_equal(va, vb), (key, a[key], b[key])
                if key.endswith("status"):
                    statuses[key.removesuffix("_status")].add(int(va[0]))
                continue
            err = float(np.max(np.abs(va - vb)) / max(np.max(np.abs(va)), 1e-300))
            worst[key] = max(worst.get(key, 0.0), err / amplification)
    assert max(worst.values()) < KERNEL_RTOL, worst
    # the sample reaches every kind of pose: inside N, near a dead point, out of reach
    assert {0, 0x100, 0x101, 0x200, 0x201}.issubset(statuses["state"] | statuses["zd"]), statuses
    assert {
        "M",
        "n",
        "G",
        "B",
        "f",
        "g",
        "zd",
        "zd_dx",
        "cs_dfg_dx",
        "Omega",
        "margins",
    } <= worst.keys()


def test_fivebar_description_has_the_hand_kernels_parameters():
    """Names, defaults, bounds, units and texts of fmus/mechanism/linkage_vars.h."""
    desc = load_description(ROOT / "configs" / "mechanisms" / "fivebar.toml")
    header = (FMUS / "mechanism" / "linkage_vars.h").read_text().replace("\\\n", " ")
    block = header[header.index("#define LINKAGE_PARAM_VARS") : header.index("/* The joint angles")]
    entries = re.findall(
        r'\{"(\w+)", CAUS_PARAMETER, (\w+), ([^,]+), ([^,]+), ([^,]+), "([^"]*)",', block
    )
    assert [e[0] for e in entries] == [p.name for p in desc.parameters]
    for (name, var, default, lo, hi, unit), p in zip(entries, desc.parameters, strict=True):
        assert (float(default), float(lo), float(hi), unit) == (p.default, p.min, p.max, p.unit), (
            name
        )
        assert (var == "STIFFNESS") == p.tunable, name


# ------------------------------------------------------------------ five-bar: FMU level


def variables(fmu: Path) -> str:
    """The model description without what identifies the build (token, GUID, date)."""
    with zipfile.ZipFile(fmu) as z:
        xml = z.read("modelDescription.xml").decode()
    return re.sub(r'(guid|instantiationToken|generationDateAndTime)="[^"]*"', "", xml)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", MODELS)
def test_generic_fivebar_fmus_describe_themselves_as_todays(model, version):
    hand = need(HAND / f"fmi{version}" / f"{model}.fmu")
    generic = need(FIVEBAR / f"fmi{version}" / f"{model}.fmu")
    assert variables(generic) == variables(hand)


def box_runs(path: Path, names: list[str]) -> list[list[float] | str]:
    zd = FMU(path).instantiate()
    out: list[list[float] | str] = []
    try:
        for row in BOX["designs"]:
            params = dict(zip(("k_b", "k_t", "delta_b", "delta_t"), row["p"], strict=True))
            try:
                out.append(list(zd.run(params, 0.4579, names)))
            except FMUError as err:
                out.append(err.category)
    finally:
        zd.close()
    return out


INTEGRATED = ["J1", "J2", "accuracy", "energy", "tau_peak"]
CLOSED_FORM = ["mass", "m3", "m4", "Omega", "x0", "alpha_margin", "dyad_margin"]
ACCEPT_ERROR = 1e-6  # the ZeroDynamics FMU's default accept_error
# where the two kernels may decide differently: the accepting one's estimate within this
# factor of accept_error (near it the estimate moves with the last bits of the solution)
EDGE = 10.0


def same_verdict(a: list[float] | str, b: list[float] | str) -> bool:
    """Both rejected alike or both accepted; or one rejected as illConditioned where the other's
    estimated_error (the last output) is at the acceptance edge."""
    if isinstance(a, str) and isinstance(b, str):
        return a == b
    if not isinstance(a, str) and not isinstance(b, str):
        return True
    rejected, accepted = (a, b) if isinstance(a, str) else (b, a)
    return rejected == "illConditioned" and accepted[-1] > ACCEPT_ERROR / EDGE


def test_generic_fivebar_zero_dynamics_over_the_design_box():
    """At the same (default) tolerance, on all 1032 designs: the same verdicts, but at the edge
    of acceptance by the error estimate (one kernel accepts with an estimate within 10x of
    accept_error, the other rejects: at most 2 % of the designs); the closed-form outputs to
    1e-12; the integrated costs, where alpha_margin >= 0.4 (one solution), at the hand kernel's
    rounding floor: median 1e-12, 97 % within 1e-9, all within 1e-7 relative (the floor: the
    hand kernel compiled with fused multiply-adds, a rounding-only change, differs from itself
    by up to 5.7e-8 on the same box: an adaptive step accepted or rejected on a rounding
    difference; docs/mechanisms.md sec. 5); below 0.4, where the costs come from the check
    solutions, within the sum of the two FMUs' own estimates."""
    names = INTEGRATED + CLOSED_FORM + ["estimated_error"]
    margin = len(INTEGRATED) + CLOSED_FORM.index("alpha_margin")
    hand = box_runs(need(HAND / "fmi2" / "ZeroDynamics.fmu"), names)
    generic = box_runs(need(FIVEBAR / "fmi2" / "ZeroDynamics.fmu"), names)
    integrated, closed, at_edge, border = [], [], 0, 0
    for a, b in zip(hand, generic, strict=True):
        assert same_verdict(a, b), (a, b)
        if isinstance(a, str) or isinstance(b, str):
            at_edge += isinstance(a, str) != isinstance(b, str)
            continue
        va, vb = np.array(a[:-1]), np.array(b[:-1])
        rel = np.abs(va - vb) / np.maximum(np.abs(va), 1e-300)
        closed.append(rel[len(INTEGRATED) :].max())
        if a[margin] >= 0.4:
            integrated.append(rel[: len(INTEGRATED)].max())
        else:
            border += 1
            assert rel[: len(INTEGRATED)].max() <= a[-1] + b[-1], (a, b)
    integrated_arr = np.array(integrated)
    assert at_edge <= 0.02 * len(hand)
    assert len(integrated) > 850 and border > 10
    assert max(closed) < 1e-12
    assert np.median(integrated_arr) < 1e-12
    assert np.mean(integrated_arr < 1e-9) > 0.97
    assert integrated_arr.max() < 1e-7


# the tables of docs/case_study.md sec. 7 (tests/support/data/spec_values.json) on the generic FMU
def test_generic_fivebar_meets_the_case_study_tables(spec):
    zd = FMU(need(FIVEBAR / "fmi2" / "ZeroDynamics.fmu")).instantiate()
    try:
        for ref in spec["J1"]:
            (j1,) = zd.run(
                dict(zip(("k_b", "k_t", "delta_b", "delta_t"), ref["p"], strict=False)),
                0.4579,
                ["J1"],
            )
            np.testing.assert_allclose(j1, ref["J1"], rtol=1e-6)
        for ref in spec["J2"]:
            out = zd.run(
                dict(zip(("k_b", "k_t", "delta_b", "delta_t"), ref["p"], strict=False)),
                0.4579,
                ["J1", "J2", "Omega"],
            )
            np.testing.assert_allclose(out, [ref["J1"], ref["J2"], ref["Omega"]], rtol=1e-6)
            np.testing.assert_allclose(out[2], ref["Omega"], rtol=1e-9)
        for name in ("opt4_J1", "opt4_J2"):
            ref = spec["optima"][name]
            out = zd.run(
                dict(zip(("k_b", "k_t", "delta_b", "delta_t"), ref["p"], strict=False)),
                0.4579,
                ["J1", "J2", "m3", "m4"],
            )
            np.testing.assert_allclose(out[:2], [ref["J1"], ref["J2"]], rtol=1e-6)
            np.testing.assert_allclose(out[2:], [ref["m3"], ref["m4"]], rtol=1e-12)
    finally:
        zd.close()


def test_generic_fivebar_closed_loop_equals_todays():
    """Plant + controller (the OrbitalStabilizer's orbit, Riccati solution and Floquet
    multipliers from the kernel's complex-step derivatives) at the paper's 2-parameter design,
    5 periods from a start 2 mm, 1 mm off the orbit: the same run on both kernels (measured:
    the series within 2e-11 of their peaks, the design within 4e-10)."""
    from pipeline.cosim.closed_loop import ClosedLoop

    design = {"k_b": 0.1283, "k_t": 0.0}
    runs = {}
    for tag, folder in (("hand", HAND), ("generic", FIVEBAR)):
        loop = ClosedLoop(
            need(folder / "fmi2" / "Mechanism.fmu"), need(folder / "fmi2" / "OrbitalStabilizer.fmu")
        )
        try:
            runs[tag] = loop.simulate(design, design, (-0.0215, 0.176, 0.0, 0.0), 5 * 0.4579, 1e-3)
        finally:
            loop.close()
    a, b = runs["hand"], runs["generic"]
    assert a.ok and b.ok
    for name in ("x", "y", "xdot", "ydot", "u", "dist", "q1", "q2", "q3", "q4"):
        peak = np.max(np.abs(a.series[name]))
        assert np.max(np.abs(a.series[name] - b.series[name])) <= 1e-9 * peak, name
    for name, value in a.design.items():
        scale = abs(a.design["P0_22"]) if name == "riccati_residual" else abs(value)
        assert abs(b.design[name] - value) <= 1e-8 * scale + 1e-15, name
