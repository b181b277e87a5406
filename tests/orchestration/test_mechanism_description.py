"""Mechanism descriptions (pipeline/mechanisms/description.py): every kind of bad description
is refused before anything is generated, with the file, the field and what is allowed; the
two descriptions of configs/mechanisms/ load, and the rest angles "at the stroke centre"
are the joint angles there (an independent law-of-cosines computation)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.mechanisms.description import DescriptionError, load_description

ROOT = Path(__file__).resolve().parents[2]
PENDUBOT = (ROOT / "configs" / "mechanisms" / "pendubot.toml").read_text()


def write(tmp_path: Path, text: str, name: str = "bad.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def edited(old: str, new: str, text: str = PENDUBOT) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def refused(tmp_path: Path, text: str) -> str:
    path = write(tmp_path, text)
    with pytest.raises(DescriptionError) as err:
        load_description(path)
    message = str(err.value)
    assert message.startswith(f"{path}: "), message
    return message


# one case per kind of error: (the edit, what the message must say)
CASES = {
    "missing field": (
        ('length = "l_1"\n', ""),
        ["link[1].length: missing", "expected a number or a product/quotient of parameters"],
    ),
    "zero length": (
        ('length = "l_1"', "length = 0.0"),
        ["link[1].length = 0.0", "expected a length in m > 0"],
    ),
    "length parameter allowed down to 0": (
        (
            'min = 1e-4\nmax = 10.0\nunit = "m"\ndescription = "length of link 1',
            'min = 0.0\nmax = 10.0\nunit = "m"\ndescription = "length of link 1',
        ),
        ["link[1].length = 0.2 (parameter l_1 in [0.0, 10.0])", "expected a length in m > 0"],
    ),
    "negative mass": (
        ('mass = "m_1"', "mass = -0.3"),
        ["link[1].mass = -0.3", "expected a mass in kg >= 0"],
    ),
    "negative point mass": (
        ('mass = "m_tip"', "mass = -0.05"),
        ["link[2].point_mass[1].mass = -0.05", "expected a mass in kg >= 0"],
    ),
    "negative inertia": (
        ('inertia = "Jc_2"', 'inertia = "-1 * Jc_2"'),
        ["link[2].inertia", "expected an inertia in kg.m2 >= 0"],
    ),
    "spring on a joint that does not exist": (
        ('angle = "q2"', 'angle = "q3"'),
        [
            "spring[2].angle = 'q3'",
            "no such joint (2 links)",
            "expected q1..q2 (joint angles) or th1..th2",
        ],
    ),
    "actuator on a joint that does not exist": (
        ('actuated = "q1"', 'actuated = "th5"'),
        ["mechanism.actuated = 'th5'", "no such joint"],
    ),
    "stroke out of reach": (
        ("x_c = -0.26", "x_c = -0.37"),
        [
            "task: the stroke",
            "out of reach of dyad[1] (O-E-D) at x = -0.4",
            "reach distances in [0, 0.4] m",
            "allowed: a stroke inside its reach",
        ],
    ),
    "stroke through a dead point": (
        ("x_c = -0.26", "x_c = -0.35729"),
        [
            "task: the stroke",
            "passes through a dead point of dyad[1] (O-E-D)",
            "< singular_min = 0.02",
            "allowed: a stroke where |sin q2| >= singular_min",
        ],
    ),
    "a branch that never closes": (
        (
            'default = 0.2\nmin = 1e-4\nmax = 10.0\nunit = "m"\ndescription = "length of link 2',
            'default = 0.01\nmin = 1e-4\nmax = 10.0\nunit = "m"\ndescription = "length of link 2',
        ),
        [
            "dyad[1] (O-E-D): the branch never closes on the task's stroke",
            "reach distances in [0.19, 0.21] m",
        ],
    ),
    "a branch that is not +-1": (
        ("branch = -1", "branch = 0"),
        [
            "dyad[1].branch = 0 is not allowed",
            "expected -1 (sin of the dyad's joint angle < 0) or +1",
        ],
    ),
    "unknown key": (
        ('effector = "tip D"', 'effector = "tip D"\ncolour = "red"'),
        ["mechanism.colour: unknown key; allowed here:", "effector"],
    ),
    "unknown key in a link": (
        ('com_along = "l_1 / 2"', 'com_along = "l_1 / 2"\nwidth = 0.02'),
        ["link[1].width: unknown key"],
    ),
    "parameter referenced but not declared": (
        ('mass = "m_2"', 'mass = "m_3"'),
        [
            "link[2].mass = 'm_3' references the parameter 'm_3', which is not declared",
            "declared: Jc_1",
        ],
    ),
    "cost term on an undeclared parameter": (
        ('parameter = "m_tip"', 'parameter = "delta_t"'),
        ["structure_cost.term[1].parameter = 'delta_t' is not a declared [[parameter]]"],
    ),
    "default outside its bounds": (
        ("default = 0.05\nmin = 0.0\nmax = 1.0", "default = 2.0\nmin = 0.0\nmax = 1.0"),
        [
            "parameter[3].default = 2.0 is not allowed",
            "expected a number in [min, max] = [0.0, 1.0]",
        ],
    ),
    "a parameter declared twice": (
        ('name = "k_2"', 'name = "k_1"'),
        ["parameter[2].name = 'k_1' is declared twice"],
    ),
    "a malformed expression": (
        ('com_along = "l_1 / 2"', 'com_along = "l_1 + 2"'),
        [
            "link[1].com_along = 'l_1 + 2' is not allowed",
            "a product/quotient of parameters and numbers",
        ],
    ),
    "wrong type": (
        ("T_r = 0.36", 'T_r = "fast"'),
        ["task.T_r = 'fast' is not allowed; expected a number"],
    ),
    "a unit the FMUs do not know": (
        ('unit = "1/kg2"', 'unit = "furlong"'),
        ["structure_cost.parameter[1].unit = 'furlong' is not allowed", "1/kg2"],
    ),
}


@pytest.mark.parametrize("case", CASES)
def test_a_bad_description_is_refused_naming_the_field(case, tmp_path):
    (old, new), expected = CASES[case]
    message = refused(tmp_path, edited(old, new))
    for part in expected:
        assert part in message, f"{part!r} not in {message!r}"


def test_a_file_name_that_would_clash_with_the_build_folders_is_refused(tmp_path):
    path = write(tmp_path, PENDUBOT, "obj.toml")
    with pytest.raises(
        DescriptionError, match=r"obj.toml: the file name 'obj.toml' is not allowed"
    ):
        load_description(path)


def test_more_springs_than_the_kernel_holds_are_refused(tmp_path):
    spring = '\n[[spring]]\nangle = "q2"\nstiffness = "k_2"\nrest = "q2_rest"\n'
    text = edited("# J2 = J1", spring * 3 + "# J2 = J1")
    assert "spring: has 5 entries; expected at most 4" in refused(tmp_path, text)


def test_not_toml_is_refused(tmp_path):
    message = refused(tmp_path, "[mechanism\n")
    assert "not valid TOML" in message


def test_the_command_line_refuses_before_writing_anything(tmp_path):
    path = write(tmp_path, edited('angle = "q2"', 'angle = "q7"'))
    out = tmp_path / "out"
    run = subprocess.run(
        [sys.executable, "-m", "pipeline.mechanisms", str(path), str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert run.returncode == 2
    assert f"bad mechanism description: {path}: spring[2].angle = 'q7'" in run.stderr
    assert not out.exists()


def test_the_two_descriptions_load():
    five = load_description(ROOT / "configs" / "mechanisms" / "fivebar.toml")
    pend = load_description(ROOT / "configs" / "mechanisms" / "pendubot.toml")
    assert (len(five.dyads), len(five.links), len(five.parameters)) == (2, 4, 23)
    assert (len(pend.dyads), len(pend.links)) == (1, 2)
    assert [p.name for p in pend.parameters] == [
        "k_1", "k_2", "m_tip", "O_x", "O_y", "l_1", "l_2", "m_1", "m_2", "Jc_1", "Jc_2",
        "q1_rest", "q2_rest",
    ]  # fmt: skip
    assert [p.name for p in pend.parameters if p.tunable] == ["k_1", "k_2"]
    assert pend.task.x_start == pytest.approx(-0.23, abs=1e-15)


def test_rest_angles_at_the_stroke_centre_are_the_joint_angles_there():
    """Independent: the two-link arm's inverse kinematics by the law of cosines, elbow on
    sin q2 < 0, at (x_c, r_y) = (-0.26, 0.10) with l1 = l2 = 0.2."""
    pend = load_description(ROOT / "configs" / "mechanisms" / "pendubot.toml")
    x, y, l1, l2 = -0.26, 0.10, 0.2, 0.2
    q2 = -math.acos((x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2))
    q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    q1 = math.remainder(q1, 2 * math.pi)
    assert pend.defaults["q1_rest"] == pytest.approx(q1, abs=1e-14)
    assert pend.defaults["q2_rest"] == pytest.approx(q2, abs=1e-14)
