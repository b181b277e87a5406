"""The pendubot from its description (configs/mechanisms/pendubot.toml) on the generic kernel:

* its kernel against the two-link arm's Lagrangian in joint angles (tests/support/two_link_arm.py),
  at seeded designs and states: M, n, G, B, f, g, the joint angles, the energies, the
  zero-dynamics terms;
* variants built from the description changed in one place (gravity, a centre of mass off
  the links' lines, the elbow actuated: an acrobot) against the same model;
* the new FMUs (the pendubot's and the generic five-bar's) pass fmpy's validation, and the
  pendubot's run clean under valgrind.

`make test` builds build/fmus/pendubot and build/fmus/fivebar (make mechanism-fmus).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest
from generic_linkage import FMUS, HAND, MODELS, PENDUBOT, ROOT, need, probe
from two_link_arm import arm_minimal_form, arm_of

from pipeline.mechanisms.codegen import write_tables
from pipeline.mechanisms.description import load_description
from pipeline.paths import FMU_DIR

CFLAGS = ["-O2", "-std=c11", "-Wall", "-Wextra", "-Werror"]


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
