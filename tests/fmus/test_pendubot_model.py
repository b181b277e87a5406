"""The spring pendubot's FMUs (configs/mechanisms/pendubot.toml, issue 22) against the
independent model tests/support/pendubot_model.py: the 2-DOF Lagrangian in joint angles with
ydd = 0 solved together with u, not the minimal form the generated kernel uses.

Tolerances (issue 22): Omega 1e-7 relative (the model's is a complex step, exact to
rounding); accuracy and energy 1e-6 relative (the FMU at tolerance 1e-10, the model by
DOP853 at rtol 1e-12; they agree to ~1e-11 at the designs below); the unforced plant's
energy constant to 1e-8 relative over 1 s.
"""

from __future__ import annotations

import numpy as np
import pendubot_model as pm
import pytest

from pipeline.fmi.fmu import FMU, FMUError
from pipeline.paths import FMU_DIR

OMEGA_REL = 1e-7
COST_REL = 1e-6
FMU_TOL = 1e-10

#: the box's corners and edges (k_1 = 0, k_1 = 2, m_tip = 0 and 1, k_2 = 2) and three seeded
#: designs inside it; k_2 = 0 (no centre: Omega = 0) is tested on its own
BORDER = [(0.0, 2.0, 0.0), (2.0, 2.0, 1.0), (2.0, 0.3, 0.0), (0.0, 0.1, 1.0), (1.1, 1.0, 0.05)]
SEEDED = [
    tuple(float(v) for v in row)
    for row in np.random.default_rng(22).uniform([0.0, 0.05, 0.0], [2.0, 2.0, 1.0], (3, 3))
]
DESIGNS = BORDER + SEEDED


def pendubot_fmu(name: str, version: int = 2) -> FMU:
    path = FMU_DIR / "pendubot" / f"fmi{version}" / f"{name}.fmu"
    assert path.is_file(), (
        f"{path} is missing: build it with `make fmus MECHANISM=configs/mechanisms/pendubot.toml`"
    )
    return FMU(path)


@pytest.fixture(scope="module")
def zd():
    inst = pendubot_fmu("ZeroDynamics").instantiate()
    yield inst
    inst.close()


def params(design: tuple[float, float, float]) -> dict[str, float]:
    return dict(zip(("k_1", "k_2", "m_tip"), design, strict=True))


def rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


@pytest.mark.parametrize(
    "design", DESIGNS, ids=lambda d: "k_1={:.3g},k_2={:.3g},m_tip={:.3g}".format(*d)
)
def test_zero_dynamics_fmu_matches_the_joint_space_model(zd, design):
    model = pm.Pendubot(*design)
    omega, accuracy, energy, mass, x0 = zd.run(
        params(design), model.T_r, ["Omega", "accuracy", "energy", "mass", "x0"], FMU_TOL
    )
    expected = pm.zero_dynamics(model)
    assert rel(omega, pm.omega(model)) < OMEGA_REL
    assert rel(accuracy, expected["accuracy"]) < COST_REL
    assert rel(energy, expected["energy"]) < COST_REL
    assert mass == pytest.approx(model.mass, rel=1e-15)
    assert x0 == pytest.approx(model.x_c, abs=1e-12)


def test_omega_does_not_depend_on_the_spring_of_the_actuated_joint(zd):
    """u takes up the torque of a spring on q1, so the zero dynamics see only k_2 (and the
    FMU's Omega is exactly linear in k_2, with the model's slope); k_2 = 0: no centre."""
    slope = pm.omega(pm.Pendubot(0.0, 1.0))
    for k_1 in (0.0, 0.7, 2.0):
        for k_2 in (0.4, 1.9):
            (omega,) = zd.run(params((k_1, k_2, 0.05)), 1e-3, ["Omega"], FMU_TOL)
            assert rel(omega, k_2 * slope) < OMEGA_REL
    assert pm.omega(pm.Pendubot(1.5, 0.0)) == 0.0
    try:
        (omega,) = zd.run(params((1.5, 0.0, 0.05)), 1e-3, ["Omega"], FMU_TOL)
    except FMUError:
        return  # refused: the zero dynamics have no centre
    assert abs(omega) < 1e-9


def test_the_model_constrained_form_equals_its_direct_joint_space_simulation():
    """The zero dynamics in x (from the 3x3 constrained solve) against the 2-DOF equations
    integrated in (q, qd) with u from the same solve: x(t) agrees and y stays at r_y."""
    model = pm.Pendubot(1.1, 1.0, 0.05)
    t = np.linspace(0.0, model.T_r, 37)
    orbit = pm.zero_dynamics(model)
    joint = pm.joint_space_orbit(model, t)
    assert np.max(np.abs(joint["x"] - orbit["sol"](t)[0])) < 1e-9
    assert np.max(np.abs(joint["y"] - model.r_y)) < 1e-9
    # and Omega (complex step) against a 4th-order central difference of -xdd(x, 0)
    h = 1e-4
    f = [-pm.zd_accel(model, model.x_c + k * h, 0.0)[0] for k in (-2, -1, 1, 2)]
    fd = (f[0] - 8 * f[1] + 8 * f[2] - f[3]) / (12 * h)
    assert rel(fd, pm.omega(model)) < 1e-9


@pytest.mark.parametrize("design", [(0.8, 1.3, 0.2), (0.0, 2.0, 1.0)])
def test_unforced_plant_conserves_energy_and_follows_the_model(design):
    """The Mechanism FMU with u = 0 from a start off the stroke centre: its E (kinetic +
    spring) is constant, equals the model's energy of its state, and its path is the model's."""
    model = pm.Pendubot(*design)
    start = (model.x_c + 0.02, model.r_y + 0.01, 0.1, -0.05)
    inst = pendubot_fmu("Mechanism").instantiate()
    try:
        names = ["x", "y", "xdot", "ydot", "E"]
        starts = dict(zip(("x_start", "y_start", "xdot_start", "ydot_start"), start, strict=True))
        tr = inst.trajectory({**params(design), **starts}, 1.0, 0.01, names, 1e-12)
    finally:
        inst.close()
    e0 = tr["E"][0]
    assert e0 > 0
    assert np.max(np.abs(tr["E"] - e0)) < 1e-8 * e0
    states = zip(tr["x"], tr["y"], tr["xdot"], tr["ydot"], strict=True)
    mine = np.array([pm.energy(model, *pm.joint_state(*s)) for s in states])
    assert np.max(np.abs(mine - tr["E"])) < 1e-9 * e0
    free = pm.unforced(model, start, tr["time"])
    assert np.max(np.abs(free["x"] - tr["x"])) < 1e-7
    assert np.max(np.abs(free["y"] - tr["y"])) < 1e-7
