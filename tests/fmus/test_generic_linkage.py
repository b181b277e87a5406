"""The generic kernel (fmus/generic) on the descriptions of configs/mechanisms/ against
independent computations.

* the five-bar from its description against the hand kernel (fmus/mechanism), through the
  same interface probe (fmus/tests/linkage_probe.c linked with either kernel): every output of
  linkage.h at seeded random states over the workspace and the design box, to 1e-12 of each
  quantity's scale (times (0.02 / |sin q|)^3 at the dead points: the conditioning), and the
  same statuses;
* the generic five-bar's FMUs against today's: the same model descriptions, and the
  ZeroDynamics outputs over the 1000-design box of tests/support/data/zd_box_reference.json;
* the pendubot's kernel against a direct computation in joint angles (numpy, below: the
  two-link arm's mass matrix, Coriolis terms and springs mapped to chi through the forward
  kinematics), and variants built from modified descriptions (gravity, an offset centre of
  mass, the elbow actuated: an acrobot) against the same formulas;
* the new FMUs pass fmpy's validation and run clean under valgrind.

`make test` builds build/fmus/fivebar and build/fmus/pendubot (make mechanism-fmus).
"""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pipeline.fmi.fmu import FMU, FMUError
from pipeline.mechanisms.codegen import write_tables
from pipeline.mechanisms.description import load_description
from pipeline.paths import FMU_DIR

ROOT = Path(__file__).resolve().parents[2]
FMUS = ROOT / "fmus"
HAND = FMU_DIR
FIVEBAR = FMU_DIR / "fivebar"
PENDUBOT = FMU_DIR / "pendubot"
MODELS = ("Mechanism", "ZeroDynamics", "OrbitalStabilizer")
BOX = json.loads((ROOT / "tests" / "support" / "data" / "zd_box_reference.json").read_text())
KERNEL_RTOL = 1e-12
CFLAGS = ["-O2", "-std=c11", "-Wall", "-Wextra", "-Werror"]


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


def test_generic_fivebar_zero_dynamics_over_the_design_box():
    """At the same (default) tolerance: the same verdicts on all 1032 designs; the closed-form
    outputs to 1e-12; the integrated costs at the hand kernel's rounding floor: median 1e-12,
    97 % within 1e-9, all within 1e-7 relative. (The floor: the hand kernel compiled with
    fused multiply-adds, a rounding-only change, differs from itself by up to 5.7e-8 on the
    same box, 22 of 915 designs above 1e-9: an adaptive step accepted or rejected on a
    rounding difference. docs/mechanisms.md sec. 5.)"""
    names = INTEGRATED + CLOSED_FORM
    hand = box_runs(need(HAND / "fmi2" / "ZeroDynamics.fmu"), names)
    generic = box_runs(need(FIVEBAR / "fmi2" / "ZeroDynamics.fmu"), names)
    integrated, closed = [], []
    for a, b in zip(hand, generic, strict=True):
        assert isinstance(a, str) == isinstance(b, str) and (not isinstance(a, str) or a == b), (
            a,
            b,
        )
        if isinstance(a, str) or isinstance(b, str):
            continue
        va, vb = np.array(a), np.array(b)
        rel = np.abs(va - vb) / np.maximum(np.abs(va), 1e-300)
        integrated.append(rel[: len(INTEGRATED)].max())
        closed.append(rel[len(INTEGRATED) :].max())
    integrated_arr = np.array(integrated)
    assert len(integrated) > 900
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


# ------------------------------------------------------------------ the pendubot: kernel level


def e(a: float) -> np.ndarray:
    return np.array([math.cos(a), math.sin(a)])


def perp(v: np.ndarray) -> np.ndarray:
    return np.array([-v[1], v[0]])


def arm_minimal_form(arm: dict, chi, chid) -> dict:
    """A two-link arm in joint angles (q1 absolute, q2 relative), every body of link k a mass
    m at (along, across) in its frame with centroidal inertia J; mapped to chi = the tip:
    M_chi = J^-T M_q J^-1, n_chi = J^-T (c - M_q J^-1 Jdot qdot), G_chi = J^-T dV/dq,
    B_chi = J^-T B_q. Independent of the generic kernel's chain and Kane's equations."""
    l1, l2 = arm["l"]
    P = np.array(arm["pivot"])
    d = np.asarray(chi) - P
    rho = np.hypot(*d)
    c2 = (rho**2 - l1**2 - l2**2) / (2 * l1 * l2)
    q2 = arm["branch"] * math.acos(c2)  # sin q2 has the sign of the branch
    q1 = math.remainder(
        math.atan2(d[1], d[0]) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2)), 2 * math.pi
    )
    jac = np.column_stack([l1 * perp(e(q1)) + l2 * perp(e(q1 + q2)), l2 * perp(e(q1 + q2))])
    qd = np.linalg.solve(jac, chid)
    M = np.zeros((2, 2))
    H = 0.0
    dV = np.zeros(2)
    V = 0.0
    g = np.array(arm["gravity"])
    for link, bodies in enumerate(arm["bodies"]):
        for m, along, across, J in bodies:
            r, phi = math.hypot(along, across), math.atan2(across, along)
            if link == 0:
                M[0, 0] += J + m * r * r
                pos = P + r * e(q1 + phi)
                dpos = [r * perp(e(q1 + phi)), np.zeros(2)]
            else:
                cc, ss = math.cos(q2 + phi), math.sin(q2 + phi)
                M[0, 0] += J + m * (l1 * l1 + r * r + 2 * l1 * r * cc)
                M[0, 1] += J + m * (r * r + l1 * r * cc)
                M[1, 1] += J + m * r * r
                H += m * l1 * r * ss
                pos = P + l1 * e(q1) + r * e(q1 + q2 + phi)
                dpos = [l1 * perp(e(q1)) + r * perp(e(q1 + q2 + phi)), r * perp(e(q1 + q2 + phi))]
            V -= m * g @ pos
            dV -= m * np.array([g @ dpos[0], g @ dpos[1]])
    M[1, 0] = M[0, 1]
    c = np.array([-H * (2 * qd[0] * qd[1] + qd[1] ** 2), H * qd[0] ** 2])
    q = np.array([q1, q2])
    for (k, rest), i in zip(arm["springs"], (0, 1), strict=True):
        w = math.remainder(q[i] - rest, 2 * math.pi)
        dV[i] += k * w
        V += 0.5 * k * w * w
    jd_qd = -(l1 * e(q1) * qd[0] ** 2 + l2 * e(q1 + q2) * (qd[0] + qd[1]) ** 2)
    jinv = np.linalg.inv(jac)
    Mc = jinv.T @ M @ jinv
    n = jinv.T @ (c - M @ jinv @ jd_qd)
    G = jinv.T @ dV
    B = jinv.T @ np.eye(2)[arm["actuated"]]
    f = -np.linalg.solve(Mc, n + G)
    gg = np.linalg.solve(Mc, B)
    return {
        "M": Mc.ravel(),
        "n": n,
        "G": G,
        "B": B,
        "f": f,
        "g": gg,
        "q": [q1, q2],
        "kinetic": 0.5 * qd @ M @ qd,
        "potential": V,
    }


def arm_of(values: dict[str, float], gravity=(0.0, 0.0), across=0.0, actuated=0) -> dict:
    return {
        "l": (values["l_1"], values["l_2"]),
        "pivot": (values["O_x"], values["O_y"]),
        "branch": -1,
        "gravity": gravity,
        "bodies": [
            [(values["m_1"], values["l_1"] / 2, across, values["Jc_1"])],
            [
                (values["m_2"], values["l_2"] / 2, across, values["Jc_2"]),
                (values["m_tip"], values["l_2"], 0.0, 0.0),
            ],
        ],
        "springs": [(values["k_1"], values["q1_rest"]), (values["k_2"], values["q2_rest"])],
        "actuated": actuated,
    }


def pendubot_rows(names: list[str], base: dict[str, float], n: int, seed: int) -> tuple[list, list]:
    """Seeded designs (springs, tip mass, lengths, masses) and states around the stroke."""
    rng = np.random.default_rng(seed)
    rows, designs = [], []
    for _ in range(n):
        v = dict(base)
        v["k_1"], v["k_2"] = rng.uniform(0, 2, 2)
        v["m_tip"] = rng.uniform(0, 1)
        v["l_1"], v["l_2"] = 0.2 * rng.uniform(0.8, 1.2, 2)
        v["m_1"], v["m_2"] = rng.uniform(0.1, 0.5, 2)
        v["Jc_1"], v["Jc_2"] = v["m_1"] * v["l_1"] ** 2 / 12, v["m_2"] * v["l_2"] ** 2 / 12
        x, y = rng.uniform(-0.30, -0.20), rng.uniform(0.05, 0.15)
        rows.append([*(v[k] for k in names), x, y, *rng.normal(0, 0.5, 2), -0.26])
        designs.append(v)
    return rows, designs


def build_probe(toml_text: str, tmp: Path) -> tuple[Path, list[str], dict[str, float]]:
    """linkage_probe on the generic kernel for a description (written to tmp)."""
    toml = tmp / "variant.toml"
    toml.write_text(toml_text)
    desc = load_description(toml)
    write_tables(desc, tmp / "tables")
    exe = tmp / "linkage_probe"
    srcs = [
        FMUS / "tests" / "linkage_probe.c",
        FMUS / "generic" / "generic.c",
        FMUS / "generic" / "generic_cs.c",
        tmp / "tables" / "tables.c",
    ]
    cc = shutil.which("gcc") or pytest.skip("no gcc")
    run = subprocess.run(
        [
            cc,
            *CFLAGS,
            f"-I{FMUS / 'generic'}",
            f"-I{tmp / 'tables'}",
            *map(str, srcs),
            "-lm",
            "-o",
            str(exe),
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    return exe, [p.name for p in desc.parameters], desc.defaults


def check_against_arm(
    results: list[dict], designs: list[dict], arm_kwargs: dict, rows: list
) -> int:
    checked = 0
    for got, v, row in zip(results, designs, rows, strict=True):
        if got["state_status"] != 0:
            continue
        ref = arm_minimal_form(arm_of(v, **arm_kwargs), row[-5:-3], row[-3:-1])
        for key in ("M", "n", "G", "B", "f", "g", "kinetic", "potential", "q"):
            a, b = np.atleast_1d(got[key]), np.atleast_1d(ref[key])
            scale = max(np.max(np.abs(b)), 1e-12)
            assert np.max(np.abs(a - b)) <= 1e-11 * scale, (key, a, b)
        # the zero dynamics (n at chi_d = e1) on the five-bar's scale: B_perp = (B2, -B1)
        z = arm_minimal_form(arm_of(v, **arm_kwargs), row[-5:-3], (1.0, 0.0))
        M, n, G, B = np.reshape(z["M"], (2, 2)), z["n"], z["G"], z["B"]
        zd = [
            B[1] * M[0, 0] - B[0] * M[1, 0],
            B[1] * n[0] - B[0] * n[1],
            B[1] * G[0] - B[0] * G[1],
            M[0, 0] * n[1] - M[1, 0] * n[0],
            M[0, 0] * G[1] - M[1, 0] * G[0],
        ]
        if got["zd_status"] == 0:
            np.testing.assert_allclose(got["zd"], zd, rtol=0, atol=1e-11 * max(map(abs, zd)))
        checked += 1
    return checked


def test_pendubot_kernel_against_the_joint_angle_lagrangian():
    toml = ROOT / "configs" / "mechanisms" / "pendubot.toml"
    desc = load_description(toml)
    names = [p.name for p in desc.parameters]
    rows, designs = pendubot_rows(names, desc.defaults, 300, seed=7)
    results = probe(need(PENDUBOT / "bin" / "linkage_probe"), rows)
    assert check_against_arm(results, designs, {}, rows) > 250


VARIANTS = {
    "gravity": ({"gravity": (0.0, -9.81)}, "gravity = [0.0, -9.81]"),
    "offset_centre": ({"across": 0.01}, None),
    "acrobot": ({"actuated": 1}, 'actuated = "q2"'),
}


@pytest.mark.parametrize("variant", VARIANTS)
def test_description_variants_against_the_joint_angle_lagrangian(variant, tmp_path):
    """Gravity, a centre of mass off the link's line, the elbow actuated (an acrobot): the
    pendubot's description changed in one place, built and checked as above."""
    arm_kwargs, line = VARIANTS[variant]
    text = (ROOT / "configs" / "mechanisms" / "pendubot.toml").read_text()
    if variant == "gravity":
        text = text.replace("gravity = [0.0, 0.0]", line)
    elif variant == "acrobot":
        text = text.replace('actuated = "q1"', line)
    else:
        text = text.replace('com_along = "l_1 / 2"', 'com_along = "l_1 / 2"\ncom_across = 0.01')
        text = text.replace('com_along = "l_2 / 2"', 'com_along = "l_2 / 2"\ncom_across = 0.01')
    assert tomllib.loads(text) != tomllib.loads(
        (ROOT / "configs" / "mechanisms" / "pendubot.toml").read_text()
    )
    exe, names, defaults = build_probe(text, tmp_path)
    rows, designs = pendubot_rows(names, defaults, 150, seed=11)
    for v in designs:  # rest angles stay the description's (at the stroke centre)
        v["q1_rest"], v["q2_rest"] = defaults["q1_rest"], defaults["q2_rest"]
    rows = [[*(v[k] for k in names), *row[-5:]] for v, row in zip(designs, rows, strict=True)]
    assert check_against_arm(probe(exe, rows), designs, arm_kwargs, rows) > 120


# ------------------------------------------------------------------ the new FMUs


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("mechanism", ["pendubot", "fivebar"])
def test_mechanism_fmus_pass_fmi_validation(mechanism, model, version):
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(need(FMU_DIR / mechanism / f"fmi{version}" / f"{model}.fmu")))
    assert problems == []


@pytest.mark.parametrize("model", MODELS)
def test_pendubot_fmus_are_clean_under_valgrind(model, tmp_path):
    """The default experiment, a refused k_1, Reset, the experiment again (identical rows),
    FreeInstance, through the FMI 2 driver fmus/tests/fmi_run.c."""
    if not shutil.which("valgrind"):
        pytest.skip("no valgrind")
    fmu = need(PENDUBOT / "fmi2" / f"{model}.fmu")
    with zipfile.ZipFile(fmu) as z:
        z.extractall(tmp_path)
    run = subprocess.run(
        [
            "valgrind",
            "--quiet",
            "--error-exitcode=3",
            "--leak-check=full",
            "--show-leak-kinds=definite,indirect,possible",
            "--errors-for-leak-kinds=definite,indirect,possible",
            str(need(HAND / "bin" / "fmi_run")),
            str(tmp_path),
            "k_1=-0.1",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    out = json.loads(run.stdout)
    assert out["rerun_identical"] is True and out["bad"]["status"] != 0
    assert len(out["rows"]) > 100
