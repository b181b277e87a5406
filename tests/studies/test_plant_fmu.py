"""The closed-loop study with a plant FMU named in its config (issue 11 item 6): the FMI 3
build, and a copy of the Mechanism FMU whose modelDescription.xml gives the four link
inertias other start values (made here by rewriting the XML in the zip; the binary is the
same). The pipeline runs a plant with its own parameter defaults, so the copy must behave
exactly like the default FMU with those inertias set explicitly, and like a heavier plant:
slower from rest under the same controller, and, the controller being designed for the
nominal plant, farther from the orbit at the end. A plant that does not fit the loop is
refused before anything runs, with the key, the missing variable and what the FMU has.
"""

from __future__ import annotations

import json
import re
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from fmu_files import built

from pipeline.config import ConfigError, load_config
from pipeline.cosim.closed_loop import ClosedLoop, closed_loop_system, controller_parameters
from pipeline.fmi.fmu import FMU
from pipeline.paths import CONFIGS
from pipeline.studies import stabilize

INERTIAS = ("Jc_1", "Jc_2", "Jc_3_ref", "Jc_4_ref")
HEAVIER = 1.2  # every link inertia +20 %
DESIGN = {"k_b": 0.128323, "k_t": 0.0, "delta_b": 0.02, "delta_t": 0.02}
SETTINGS = {"r_y": 0.175, "x_start": -0.0235, "Qc_I": 100.0, "Qc_e": 500.0, "Qc_edot": 100.0,
            "Rc": 1.0}  # fmt: skip
START = (-0.0235 + 0.002, 0.175 + 0.001, 0.0, 0.0)  # as the study: [controller] + perturbation
T_Q = 0.4558305


def edited_copy(source: Path, target: Path, edit: Callable[[str], str]) -> Path:
    """`source` with its modelDescription.xml passed through `edit`, every other member as is."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as z:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            z.writestr(item, data)
    return target


def with_start(xml: str, name: str, value: float) -> str:
    pattern = rf'(<ScalarVariable name="{name}"[^>]*>\s*<Real[^>]*start=")([^"]+)(")'
    new, count = re.subn(pattern, lambda m: f"{m[1]}{value!r}{m[3]}", xml)
    assert count == 1, f"{name} has no start value in the model description"
    return new


@pytest.fixture(scope="module")
def nominal() -> dict[str, float]:
    return FMU(built("Mechanism", 2)).parameters


@pytest.fixture(scope="module")
def heavier(tmp_path_factory, nominal) -> Path:
    """A copy of the FMI 2 Mechanism whose XML defaults have every link inertia x 1.2."""

    def edit(xml: str) -> str:
        for name in INERTIAS:
            xml = with_start(xml, name, nominal[name] * HEAVIER)
        return xml

    folder = tmp_path_factory.mktemp("plants")
    return edited_copy(built("Mechanism", 2), folder / "HeavierMechanism.fmu", edit)


def closed_loop(plant: Path | str, plant_parameters: dict[str, float], t_end: float, h: float):
    loop = ClosedLoop(plant, built("OrbitalStabilizer", 2))
    try:
        cparams = controller_parameters(DESIGN, SETTINGS)
        return loop.simulate({**DESIGN, **plant_parameters}, cparams, START, t_end, h)
    finally:
        loop.close()


def test_the_copy_has_other_defaults_and_the_same_binary(heavier, nominal):
    copy = FMU(heavier)
    for name in INERTIAS:
        assert copy.parameters[name] == nominal[name] * HEAVIER
    assert {k: v for k, v in copy.parameters.items() if k not in INERTIAS} == {
        k: v for k, v in nominal.items() if k not in INERTIAS
    }
    with zipfile.ZipFile(heavier) as a, zipfile.ZipFile(built("Mechanism", 2)) as b:
        so = "binaries/linux64/Mechanism.so"
        assert a.read(so) == b.read(so)


def test_the_closed_loop_runs_a_plant_with_its_own_defaults(heavier, nominal):
    t_end, h = 5 * T_Q, 1e-3
    default = closed_loop(built("Mechanism", 2), {}, t_end, h)
    copy = closed_loop(heavier, {}, t_end, h)
    explicit = closed_loop(
        built("Mechanism", 2), {n: nominal[n] * HEAVIER for n in INERTIAS}, t_end, h
    )
    assert default.ok and copy.ok and explicit.ok, (default.failure, copy.failure)
    # the copy's XML defaults are what the run uses: the same as setting them explicitly
    assert list(copy.series) == list(explicit.series)
    for name in copy.series:
        np.testing.assert_array_equal(copy.series[name], explicit.series[name], err_msg=name)
    # ... and a heavier plant: from rest, the same torque moves it more slowly (measured:
    # xdot at 10 ms 0.01527 vs 0.01640 m/s) and its first swing takes longer (it turns,
    # xdot = 0, at 0.265 s instead of 0.242 s)
    s, d = copy.series, default.series
    assert s["u"][0] == d["u"][0]  # the same state at t = 0: the same controller output
    assert 0.85 < s["xdot"][10] / d["xdot"][10] < 0.97

    def first_turn(series: dict[str, np.ndarray]) -> float:
        v = series["xdot"]
        return float(series["time"][np.argmax((v[1:] <= 0) & (v[:-1] > 0)) + 1])

    assert first_turn(d) == pytest.approx(0.242, abs=2e-3)
    assert first_turn(s) > first_turn(d) + 0.01
    # the controller is designed for the nominal plant: the heavier one ends farther from
    # the orbit (measured: d after 5 periods 0.046 vs the hold's 0.00195)
    assert d["dist"][-1] == pytest.approx(1.95e-3, rel=0.03)
    assert s["dist"][-1] > 10 * d["dist"][-1]


def study_config(tmp_path: Path, output: Path, **keys: str) -> Path:
    """configs/stabilize.toml, shortened (2 periods at 2 ms, one sweep step, one Monte Carlo
    plant), with `keys` (plant_fmu, controller_fmu) set."""
    values = {"output": str(output), "progress": "false", "periods": "2", "step": "2e-3",
              "sweep_steps": "[2e-3]", "samples": "1", **keys}  # fmt: skip
    lines = []
    for line in (CONFIGS / "stabilize.toml").read_text().splitlines():
        key = line.split("=")[0].strip()
        if key in values and not line.startswith("#"):
            value = values[key]
            line = f'{key} = "{value}"' if key in ("output", *keys) else f"{key} = {value}"
        lines.append(line)
    path = tmp_path / f"stabilize_{output.name}.toml"
    path.write_text("\n".join(lines))
    return path


def test_the_closed_loop_runs_the_fmi3_build_like_the_fmi2_build():
    fmi2 = closed_loop(built("Mechanism", 2), {}, 2 * T_Q, 1e-3)
    fmi3 = closed_loop(built("Mechanism", 3), {}, 2 * T_Q, 1e-3)
    assert fmi3.ok and list(fmi3.series) == list(fmi2.series)
    for name in fmi2.series:
        np.testing.assert_array_equal(fmi3.series[name], fmi2.series[name], err_msg=name)


def test_the_study_runs_the_fmus_its_config_names(tmp_path, heavier, nominal):
    """plant_fmu: the heavier copy, controller_fmu: the FMI 3 build."""
    keys = {"plant_fmu": str(heavier), "controller_fmu": str(built("OrbitalStabilizer", 3))}
    stabilize.run(study_config(tmp_path, tmp_path / "heavier", **keys))
    summary = json.loads((tmp_path / "heavier" / "summary.json").read_text())
    assert summary["fmus"] == {"plant": keys["plant_fmu"], "controller": keys["controller_fmu"]}
    assert summary["provenance"]["fmu_sha256"]["plant"] == FMU(heavier).sha256
    # the study's closed loop (2 periods at 2 ms) equals the ClosedLoop run of the FMI 2
    # builds with the copy's inertias set explicitly
    design = summary["designs"]["2p"]
    t_end = 2 * design["controller"]["T_q_s"]
    explicit = {n: nominal[n] * HEAVIER for n in INERTIAS}
    expected = closed_loop(built("Mechanism", 2), explicit, t_end, 2e-3)
    assert design["closed_loop"] == json.loads(json.dumps(stabilize._metrics(expected, 2)))
    nominal_run = closed_loop(built("Mechanism", 2), {}, t_end, 2e-3)
    assert design["closed_loop"]["final_d"] > 2 * nominal_run.series["dist"][-1]
    # the Monte Carlo perturbs the copy's defaults: its first plant is the copy's inertias
    # times the seeded factors
    mc = design["robustness"]["runs"][0]
    mc_plant = {n: nominal[n] * HEAVIER * mc["factors"][n] for n in INERTIAS}
    mc_plant.update({n: nominal[n] * mc["factors"][n] for n in stabilize.PERTURBED
                     if n not in INERTIAS and n not in DESIGN})  # fmt: skip
    mc_plant.update({n: DESIGN[n] * mc["factors"][n] for n in ("k_b", "k_t")})
    loop = ClosedLoop(built("Mechanism", 2), built("OrbitalStabilizer", 2))
    cparams = controller_parameters(DESIGN, SETTINGS)
    mc_run = loop.simulate({**DESIGN, **mc_plant}, cparams, START, t_end, 2e-3,
                           predict_half_step=True)  # fmt: skip
    loop.close()
    assert mc["final_d"] == float(mc_run.series["dist"][-1])


def misfit(kind: str, folder: Path) -> Path:
    """A plant FMU file that does not fit the closed loop, `kind` saying how."""
    mechanism = built("Mechanism", 2)

    def renamed(old: str, new: str, file: str) -> Path:
        edit = lambda xml: xml.replace(f'name="{old}"', f'name="{new}"', 1)  # noqa: E731
        return edited_copy(mechanism, folder / file, edit)

    if kind == "missing":
        return folder / "missing.fmu"
    if kind == "text":
        (folder / "plant.fmu").write_text("not a zip")
        return folder / "plant.fmu"
    if kind == "ZeroDynamics":
        return built("ZeroDynamics", 2)
    if kind == "no ydot":
        return renamed("ydot", "ydot_renamed", "NoYdot.fmu")
    if kind == "no Jc_3_ref":
        return renamed("Jc_3_ref", "Jc3", "NoJc3.fmu")
    return renamed("q4", "theta4", "NoQ4.fmu")


@pytest.mark.parametrize(
    "plant, message",
    [
        ("missing", r"plant_fmu = '.*missing.fmu' \(.*\): .*missing.fmu does not exist"),
        ("text", r"not an FMU \(a zip archive with a modelDescription.xml\)"),
        ("ZeroDynamics", r"connection plant.y -> controller.y: plant \(ZeroDynamics.fmu\) has no "
                         r"output 'y'; its outputs: x, xdot, tau, "),
        ("no ydot", r"plant \(NoYdot.fmu\) has no output 'ydot'; its outputs: x, y, xdot, "
                    r"ydot_renamed, q1, q2, q3, q4, E, u_applied, t_saturated, u_energy$"),
        ("no Jc_3_ref", r"plant \(NoJc3.fmu\) has no parameter 'Jc_3_ref'; its parameters: k_b,"),
    ],
)  # fmt: skip
def test_a_plant_that_does_not_fit_is_refused_before_anything_runs(tmp_path, plant, message):
    out = tmp_path / "out"
    path = study_config(tmp_path, out, plant_fmu=str(misfit(plant, tmp_path)))
    with pytest.raises(ConfigError, match=message):
        stabilize.run(path)
    assert not out.exists()


def test_the_default_config_names_the_fmi2_builds():
    config = load_config(CONFIGS / "stabilize.toml", stabilize.SCHEMA, stabilize._check)
    assert config["plant_fmu"] == config["controller_fmu"] == ""
    assert stabilize.fmu_file(config, "plant") == built("Mechanism", 2)
    assert stabilize.fmu_file(config, "controller") == built("OrbitalStabilizer", 2)


def test_the_loop_records_the_joint_angles_the_plant_has(tmp_path):
    """The figure's q panel shows the plant's own q1, q2, ... (a pendubot has two): a plant
    without q4 records q1..q3 and nothing in its place."""
    for plant, angles in ((built("Mechanism", 2), 4), (misfit("no q4", tmp_path), 3)):
        system = closed_loop_system(plant, built("OrbitalStabilizer", 2))
        recorded = [v for c, v in system.record if c == "plant" and re.fullmatch(r"q\d+", v)]
        assert recorded == [f"q{i}" for i in range(1, angles + 1)], plant
