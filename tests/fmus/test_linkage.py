"""The linkage interface (fmus/linkage/linkage.h): the FMUs and the controller's units are
written against it, so a second mechanism only adds a kernel.

* the layering: core links nothing case-specific and owns `time`, the models and the
  controller's units use the five-bar kernel only through the interface, the controller
  integrates only through core's stepper;
* a second kernel (fmus/tests/toy_linkage: a point mass on two springs, whose zero dynamics
  is a harmonic oscillator) builds every FMU from the same model sources, each with its
  models/<Name>/sources.mk (the kernel's sources swapped), and the FMUs run: the numbers
  are the toy's closed forms.
"""

from __future__ import annotations

import math
import re
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pipeline.fmi.fmu import FMU

ROOT = Path(__file__).resolve().parents[2]
FMUS = ROOT / "fmus"
TOY = FMUS / "tests" / "toy_linkage"
SUNDIALS = ROOT / "build" / "sundials"
MODELS = ("Mechanism", "ZeroDynamics", "OrbitalStabilizer")
CFLAGS = ["-O2", "-std=c11", "-Wall", "-Wextra", "-Werror", "-fPIC", "-fvisibility=hidden"]
SUNDIALS_LIBS = (
    "cvode",
    "arkode",
    "nvecserial",
    "sunmatrixdense",
    "sunlinsoldense",
    "sunnonlinsolnewton",
    "sunnonlinsolfixedpoint",
    "generic",
)


def sources_mk(model: str) -> dict[str, list[str]]:
    """The make variables of models/<model>/sources.mk (':=' assignments, '\\' continuations)."""
    text = (FMUS / "models" / model / "sources.mk").read_text().replace("\\\n", " ")
    out = {}
    for line in text.splitlines():
        m = re.match(r"^(\w+)\s*:=\s*(.*)$", line)
        if m:
            out[m.group(1)] = m.group(2).split()
    return out


def includes(path: Path) -> list[str]:
    return re.findall(r'^#include\s+"([^"]+)"', path.read_text(), flags=re.M)


# ------------------------------------------------------------------ the layering


def test_core_links_nothing_case_specific_and_owns_time():
    for f in sorted((FMUS / "core").glob("*.[ch]")):
        text = f.read_text()
        for inc in includes(f):
            assert "/" not in inc or inc.startswith("../include"), f"{f.name} includes {inc}"
        assert not re.search(r"\b(mech|lk|lkcs)_\w+\(|MechParams|LinkageParams", text), f.name
    model_h = (FMUS / "core" / "model.h").read_text()
    assert "VR_TIME = 0" in model_h
    # no model declares time (or any independent variable) itself
    for model in MODELS:
        assert "CAUS_INDEPENDENT" not in (FMUS / "models" / model / "model.c").read_text()


def test_models_and_control_use_the_kernel_only_through_the_interface():
    for f in sorted([*(FMUS / "control").glob("*.[ch]"), *(FMUS / "models").glob("*/model.c")]):
        text = f.read_text()
        for inc in includes(f):
            assert "mechanism/" not in inc, f"{f} includes {inc}"
        assert not re.search(
            r"\bmech(cs)?_\w+|\bMech(Params|Pose|Dynamics|Status|ZD)|MECH_\w+", text
        ), f
    # the controller integrates through core's stepper only, with no SUNDIALS of its own
    for f in sorted(
        [*(FMUS / "control").glob("*.[ch]"), FMUS / "models/OrbitalStabilizer/model.c"]
    ):
        assert not re.search(
            r"#include\s+<(cvode|nvector|sundials|sunnonlinsol|arkode)", f.read_text()
        ), f


def test_each_model_lists_its_kernel_and_what_it_links():
    for model in MODELS:
        mk = sources_mk(model)
        assert mk["LINKAGE"] == ["mechanism"]
        assert (FMUS / "mechanism" / "linkage_vars.h").exists()
        for src in mk["SOURCES"]:
            assert (FMUS / src).exists(), f"{model}: {src}"
        assert "core/instance.c" in mk["SOURCES"]
        control = [s for s in mk["SOURCES"] if s.startswith("control/")]
        assert bool(control) == (model == "OrbitalStabilizer"), model


# ------------------------------------------------------------------ a second kernel


@pytest.fixture(scope="module")
def toy_fmus(tmp_path_factory) -> dict[str, Path]:
    """Every model built on the toy kernel, FMI 2, Linux: its own sources.mk with the
    five-bar's sources replaced by the toy's."""
    libs = [str(SUNDIALS / "lib" / f"libsundials_{name}.a") for name in SUNDIALS_LIBS]
    if not all(Path(lib).exists() for lib in libs):
        pytest.skip("no SUNDIALS in build/sundials (make setup builds it)")
    work = tmp_path_factory.mktemp("toy")
    cppflags = [f"-I{FMUS / 'include'}", f"-I{SUNDIALS / 'include'}"]
    objects: dict[str, Path] = {}

    def compile_(src: Path, extra: list[str]) -> Path:
        obj = work / "obj" / (str(src.relative_to(FMUS)).replace("/", "_") + f"{len(extra)}.o")
        if obj not in objects.values():
            obj.parent.mkdir(parents=True, exist_ok=True)
            run = subprocess.run(
                ["gcc", *cppflags, *extra, *CFLAGS, "-c", str(src), "-o", str(obj)],
                capture_output=True,
                text=True,
            )
            assert run.returncode == 0, run.stderr
            objects[str(obj)] = obj
        return obj

    fmus = {}
    for model in MODELS:
        mk = sources_mk(model)
        kernel = mk["LINKAGE"][0] + "/"
        sources = [s for s in mk["SOURCES"] if not s.startswith(kernel)] + [
            "tests/toy_linkage/toy.c"
        ]
        objs = [compile_(FMUS / s, []) for s in sources]
        model_o = compile_(FMUS / "models" / model / "model.c", [f"-I{TOY}"])
        so = work / model / f"{model}.so"
        so.parent.mkdir(parents=True)
        link = [
            "gcc",
            "-shared",
            "-Wl,-z,defs",
            str(model_o),
            str(compile_(FMUS / "core/fmi2_glue.c", [])),
            *map(str, objs),
            *libs,
            "-lm",
            "-o",
            str(so),
        ]
        run = subprocess.run(link, capture_output=True, text=True)
        assert run.returncode == 0, run.stderr
        describe = work / model / "describe"
        run = subprocess.run(
            [
                "gcc",
                str(model_o),
                str(compile_(FMUS / "core/describe.c", [])),
                *map(str, objs),
                *libs,
                "-lm",
                "-o",
                str(describe),
            ],
            capture_output=True,
            text=True,
        )
        assert run.returncode == 0, run.stderr
        xml = subprocess.run(
            [str(describe), "2"], capture_output=True, text=True, check=True
        ).stdout
        fmu = work / f"{model}.fmu"
        with zipfile.ZipFile(fmu, "w") as z:
            z.writestr("modelDescription.xml", xml)
            z.write(so, f"binaries/linux64/{model}.so")
        fmus[model] = fmu
    return fmus


def test_a_second_kernel_builds_every_fmu_with_its_own_variables(toy_fmus):
    xml = zipfile.ZipFile(toy_fmus["ZeroDynamics"]).read("modelDescription.xml").decode()
    names = re.findall(r'name="([^"]+)" valueReference="(\d+)"', xml)
    assert names[0] == ("time", "0")
    assert [n for n, _ in names[1:8]] == ["m", "k_x", "k_y", "x_r", "y_r", "b", "R_disc"]
    assert "toy point mass" in xml and "k_b" not in xml
    assert "stiffness_ratio" in dict(names) and "L_m" in dict(names)


def test_zero_dynamics_on_the_toy_is_its_harmonic_oscillator(toy_fmus):
    zd = FMU(toy_fmus["ZeroDynamics"]).instantiate()
    m, kx, ky, b, ry = 1.0, 39.47841760435743, 10.0, 0.1, 0.1
    names = ["Omega", "x0", "alpha_margin", "stiffness_ratio", "x", "xdot", "tau", "J1", "J2"]
    out = dict(zip(names, zd.run({}, 1.0, names), strict=True))
    zd.close()
    assert out["Omega"] == pytest.approx(kx / m, rel=1e-12)
    x0 = b * ky * ry / kx
    assert out["x0"] == pytest.approx(x0, rel=1e-12)
    assert (
        out["alpha_margin"] == pytest.approx(1.0, rel=1e-12) and out["stiffness_ratio"] == ky / kx
    )
    # one period of omega = sqrt(k_x / m) = 2 pi: back at the start (x_c + A, 0)
    assert out["x"] == pytest.approx(-0.2, abs=1e-8) and abs(out["xdot"]) < 1e-7
    assert out["tau"] == pytest.approx(ky * ry, rel=1e-12)  # u = k_y (r_y - y_r) holds y
    assert math.isfinite(out["J1"]) and out["J2"] == out["J1"]  # m = 1: no structure cost


def test_mechanism_on_the_toy_conserves_energy_and_oscillates(toy_fmus):
    plant = FMU(toy_fmus["Mechanism"]).instantiate()
    tr = plant.trajectory({"y_start": 0.0}, 1.0, 1e-2, ["x", "y", "E"])
    plant.close()
    e = np.asarray(tr["E"])
    assert np.max(np.abs(e - e[0])) < 1e-8 * e[0]
    assert e[0] == pytest.approx(0.5 * 39.47841760435743 * 0.2**2, rel=1e-12)
    assert tr["x"][-1] == pytest.approx(-0.2, abs=1e-7)  # period 1 s
    assert np.max(np.abs(tr["y"])) < 1e-12  # no force along y at y = y_r


def test_orbital_stabilizer_on_the_toy_finds_the_period_and_a_stable_loop(toy_fmus):
    ctl = FMU(toy_fmus["OrbitalStabilizer"]).instantiate()
    ctl.start({})
    t_q, dx, floq = ctl.get(["T_q", "Delta_1", "floquet_max_abs"])
    ctl.close()
    assert t_q == pytest.approx(1.0, rel=1e-9)  # 2 pi sqrt(m / k_x)
    assert dx == pytest.approx(2 * abs(-0.2 - 0.1 * 10 * 0.1 / 39.47841760435743), rel=1e-9)
    assert floq < 1.0
