"""The Modelica package modelica/SynergisticDesign, compiled and simulated with rumoca.

Reference numbers are copied at full precision from tests/support/data/spec_values.json (the
reference values of docs/case_study.md sec. 7); nothing here reads them at run time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rumoca

from pipeline.crosstools.modelica import classes, load_file, load_model, simulate

# ---------------------------------------------------------------------------------------
# reference values (docs/case_study.md sec. 7)

# 2-parameter optimum (kb, kt) and the zero-dynamics trajectory there
# (docs/case_study.md sec. 7.6-7.7)
K_B_OPT = 0.12832292992290736
T_R = 0.4579
S_SAMPLES = np.arange(11) * 0.04579
XBAR = np.array([
    -0.0235, -0.021182707934949394, -0.015960986092944655, -0.010322053962604605,
    -0.006107568743324567, -0.004593225750392141, -0.006246886626131072,
    -0.0105580922915149, -0.016221962701032783, -0.02137133380832495, -0.023494793181532674,
])  # fmt: skip
XBAR_D = np.array([
    0.0, 0.0925969182855408, 0.12630683838623133, 0.11335071304635326, 0.06596432149366059,
    -0.0016063354588507078, -0.06867528866539793, -0.1147618573090953, -0.12590413070944834,
    -0.08968235197313908, 0.005031126015856694,
])  # fmt: skip
TAU = np.array([
    -0.06737386881786149, -0.03129644584534886, 0.002548532089829115, 0.021237239548977407,
    0.03313629613765752, 0.03748418215083858, 0.032741344688496966, 0.02055567400568778,
    0.0014590739283525693, -0.033383057406145174, -0.06725767665943849,
])  # fmt: skip
J1_OPT = 0.02051491700377638

OMEGA_0P1283_0 = 200.50818728037703
OMEGA_0P8_0P8 = 3577.7918025509907

# J2 at the paper's 4-parameter optimum (kb, kt, delta_b, delta_t) = (0.116, 0, 0.0183, 0.016)
J2_CASE = {"k_b": 0.116, "k_t": 0.0, "delta_b": 0.0183, "delta_t": 0.016}
J2_CASE_J1 = 0.2554655288215567
J2_CASE_J2 = 0.2764435288215567
J2_CASE_OMEGA = 254.05973440986074

# inverse kinematics at chi = (-0.0235, 0.175)
Q_LEFT = np.array(
    [2.5833972297744445, -2.6573903117989963, -0.8134236036538595, -0.7525733746609004]
)
TH4_LEFT = -1.6399900603393118
THETA4_REST = -1.7122506063179996
Q4_REST = -0.7929773792348672

# minimal form at p = (0.1283, 0, 0.02, 0.02), chi = (-0.0125, 0.175), chid = (0.1, -0.05)
M_CHI = np.array(
    [[0.522673986998069, -0.10370545394665631], [-0.10370545394665642, 0.20873290075874987]]
)
N_CHI = np.array([-0.06378327214174015, 0.016245427973234167])
B_CHI = np.array([-19.954591616926844, 2.823296955362417])
F_XY = np.array([0.11824693263298966, -0.01907977195858311])
G_XY = np.array([-39.37577605601194, -6.037312615535816])
TAU0_TEST_STATE = -0.0031603087621278935

# alpha, beta, gamma, tau0(xd = 0), tau0(xd = 0.1) at p = (0.1283, 0, 0.02, 0.02)
ABC = {
    -0.0235: (-0.8061438130841387, -57.971187538933286, 1.9604357755872988,
              -0.067361829834503, -0.03936318818504558),
    -0.0015000000000000013: (-0.4911948518099911, -3.954564567218407, -1.0527331171338457,
                             0.05130102068131431, 0.0552895100308222),
}  # fmt: skip

CLOSED_FORM_RTOL = 1e-9  # docs/case_study.md sec. 7: closed-form quantities

# ---------------------------------------------------------------------------------------
# (a) every model of the package compiles and is balanced

CONCRETE_MODELS = {
    # model: number of continuous states after rumoca's index reduction and state selection
    # q[4], qd[4], rD[2] (array states, 10 scalars before the constraints), and the actuator
    # limit's integrals t_saturated, u_energy
    "Mechanism": 5,
    "MechanismMinimalForm": 6,  # x, y, xdot, ydot, t_saturated, u_energy
    "ZeroDynamics": 4,  # x, xdot, accuracy, energy
    "Examples.MechanismUnforced": 5,
    "Examples.MechanismTestTorque": 5,
    "Examples.MechanismMinimalFormUnforced": 6,
    "Examples.MechanismMinimalFormTestTorque": 6,
    "Examples.ZeroDynamicsOptimum": 4,
    "Examples.ZeroDynamicsJ2Design": 4,
}
PARTIAL_MODELS = {
    "OrbitalStabilizerInterface",
    "Interfaces.PartialMechanism",
    "Interfaces.PartialMechanismParameters",
}

MECHANISM_PARAMETERS = (
    "k_b k_t delta_b delta_t theta4_rest q4_rest x_start y_start xdot_start ydot_start".split()
)
MECHANISM_OUTPUTS = ["x", "y", "xdot", "ydot", "q1", "q2", "q3", "q4", "E", "u_applied"]
MECHANISM_STATE_OUTPUTS = ["t_saturated", "u_energy"]  # outputs that are states
ZD_PARAMETERS = "k_b k_t delta_b delta_t x_c amplitude T_r r_y Q_x Q_v R S_x S_v L_b L_t".split()
ZD_PARAMETERS += ["delta_min", "theta4_rest", "q4_rest"]
ZD_OUTPUTS = "x xdot tau r_x r_xdot accuracy energy J1 J2 mass m3 m4 Omega x0".split()


def test_package_lists_exactly_the_models_checked_here() -> None:
    declared = {n: c for n, c in classes().items() if not n.startswith("Icons.")}
    assert {n for n, c in declared.items() if not c.partial} == set(CONCRETE_MODELS)
    assert {n for n, c in declared.items() if c.partial} == PARTIAL_MODELS


@pytest.mark.parametrize("name", sorted(CONCRETE_MODELS))
def test_model_compiles_balanced(name: str) -> None:
    model = load_model(name)
    structure = model.structure()
    assert structure.is_balanced
    assert structure.n_equations == structure.n_unknowns > 0
    assert len(model.states) == CONCRETE_MODELS[name]


def test_interfaces_use_the_fmu_names_and_si_units() -> None:
    mechanism = load_model("Mechanism")
    assert set(MECHANISM_PARAMETERS) <= set(mechanism.parameters.names)
    assert mechanism.inputs.names == ["u"]
    assert mechanism.outputs.names == MECHANISM_OUTPUTS
    # rumoca lists an output that is also a state among the states only
    assert set(MECHANISM_STATE_OUTPUTS) <= set(mechanism.states.names)
    assert mechanism.parameters["u_max"].unit == "N.m"
    assert mechanism.parameters["u_max"].value == 0.0
    assert mechanism.parameters["k_b"].unit == "N.m/rad"
    assert mechanism.inputs["u"].unit == "N.m"
    assert [mechanism.outputs[n].unit for n in ("x", "xdot", "q1", "E")] == ["m", "m/s", "rad", "J"]

    zd = load_model("ZeroDynamics")
    assert set(ZD_PARAMETERS) <= set(zd.parameters.names)
    assert zd.inputs.names == []
    # rumoca lists an output that is also a state among the states only
    assert set(zd.outputs.names) | set(zd.states.names) == set(ZD_OUTPUTS)
    assert zd.outputs["Omega"].unit == "s-2"
    assert [zd.parameters[n].unit for n in ("Q_x", "Q_v", "R")] == [
        "m-2.s-1",
        "s.m-2",
        "N-2.m-2.s-1",
    ]
    assert zd.parameters["T_r"].unit == "s"
    # the rest angles are computed from (x_c, r_y) (test_modelica_library evaluates them)
    computed = ("theta4_rest", "q4_rest")
    assert [zd.parameters[name].value for name in computed] == [None, None]
    defaults = {name: zd.parameters[name].value for name in ZD_PARAMETERS if name not in computed}
    assert defaults == {
        "k_b": 0.1283,
        "k_t": 0.0,
        "delta_b": 0.02,
        "delta_t": 0.02,
        "x_c": -0.0125,
        "amplitude": -0.011,
        "T_r": 0.4579,
        "r_y": 0.175,
        "Q_x": 100.0,
        "Q_v": 100.0,
        "R": 10.0,
        "S_x": 10.0,
        "S_v": 10.0,
        "L_b": 200.0,
        "L_t": 200.0,
        "delta_min": 0.01,
    }


def test_stabilizer_interface_needs_exactly_its_seven_outputs(tmp_path: Path) -> None:
    interface = load_model("OrbitalStabilizerInterface")
    assert interface.inputs.names == ["x", "y", "xdot", "ydot"]
    assert interface.outputs.names == ["u", "e", "edot", "I", "phase", "dist", "T_q"]
    weights = {n: interface.parameters[n].value for n in ("Qc_I", "Qc_e", "Qc_edot", "Rc")}
    assert weights == {"Qc_I": 100.0, "Qc_e": 500.0, "Qc_edot": 100.0, "Rc": 1.0}
    structure = interface.structure()
    assert (structure.is_balanced, structure.n_equations, structure.n_unknowns) == (False, 0, 7)

    # an implementation that supplies the seven outputs is balanced
    path = tmp_path / "PDStabilizer.mo"
    path.write_text(
        "block PDStabilizer\n"
        "  extends SynergisticDesign.OrbitalStabilizerInterface;\n"
        "equation\n"
        "  e = y - r_y; edot = ydot; u = -Qc_e*e - Qc_edot*edot;\n"
        "  I = xdot^2; phase = 0; dist = 0; T_q = 0.4558305;\n"
        "end PDStabilizer;\n"
    )
    assert load_file(path, "PDStabilizer").structure().is_balanced


# ---------------------------------------------------------------------------------------
# closed-form functions against docs/case_study.md sec. 7


def test_functions_match_spec_closed_form(tmp_path: Path) -> None:
    path = tmp_path / "FunctionsProbe.mo"
    path.write_text(
        "model FunctionsProbe\n"
        "  extends SynergisticDesign.Interfaces.PartialMechanismParameters;\n"
        "  import SynergisticDesign.Functions;\n"
        "  parameter Real x = -0.0235;\n"
        "  output Real M_chi[2, 2], n_chi[2], G_chi[2], B_chi[2], q[4];\n"
        "  output Real alpha, beta, gamma, tau0, tau0_moving;\n"
        "equation\n"
        "  (M_chi, n_chi, G_chi, B_chi) = Functions.minimalForm({-0.0125, 0.175}, {0.1, -0.05},\n"
        "    rA, rB, l, c, 0.1283, 0, theta4_rest, q4_rest);\n"
        "  q = Functions.jointAngles(Functions.inverseKinematics({-0.0235, 0.175}, rA, rB, l));\n"
        "  (alpha, beta, gamma) = Functions.zeroDynamicsCoefficients(x, 0.175, rA, rB, l, c,\n"
        "    0.1283, 0, theta4_rest, q4_rest);\n"
        "  tau0 = Functions.zeroDynamicsTorque(x, 0, 0.175, rA, rB, l, c, 0.1283, 0,\n"
        "    theta4_rest, q4_rest);\n"
        "  tau0_moving = Functions.zeroDynamicsTorque(x, 0.1, 0.175, rA, rB, l, c, 0.1283, 0,\n"
        "    theta4_rest, q4_rest);\n"
        "end FunctionsProbe;\n"
    )
    model = load_file(path, "FunctionsProbe")
    at_test_state = simulate(model, 1e-3, 1e-3)

    def value(name: str) -> float:
        return float(at_test_state[name][0])

    m_chi = np.array([[value(f"M_chi[{i},{j}]") for j in (1, 2)] for i in (1, 2)])
    n_chi = np.array([value("n_chi[1]"), value("n_chi[2]")])
    g_chi = np.array([value("G_chi[1]"), value("G_chi[2]")])
    b_chi = np.array([value("B_chi[1]"), value("B_chi[2]")])
    np.testing.assert_allclose(m_chi, M_CHI, rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(n_chi, N_CHI, rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(g_chi, 0.0, atol=1e-12)  # the springs rest at the centre
    np.testing.assert_allclose(b_chi, B_CHI, rtol=CLOSED_FORM_RTOL)
    f = -np.linalg.solve(m_chi, n_chi + g_chi)
    g = np.linalg.solve(m_chi, b_chi)
    np.testing.assert_allclose(f, F_XY, rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(g, G_XY, rtol=CLOSED_FORM_RTOL)
    assert -f[1] / g[1] == pytest.approx(TAU0_TEST_STATE, rel=CLOSED_FORM_RTOL)
    q = np.array([value(f"q[{i}]") for i in range(1, 5)])
    np.testing.assert_allclose(q, Q_LEFT, rtol=CLOSED_FORM_RTOL)

    for x, expected in ABC.items():
        at_x = simulate(model, 1e-3, 1e-3, {"x": x})
        got = [float(at_x[n][0]) for n in ("alpha", "beta", "gamma", "tau0", "tau0_moving")]
        np.testing.assert_allclose(got, expected, rtol=CLOSED_FORM_RTOL, err_msg=f"x = {x}")


# ---------------------------------------------------------------------------------------
# (b) the constrained mechanism: initial pose, energy conservation, minimal form


def test_mechanism_starts_on_the_spec_branch() -> None:
    """The DAE is initialised in chi; q and the spring energy must be those of
    docs/case_study.md sec. 7.1."""
    run = simulate(
        "Examples.MechanismUnforced",
        0.01,
        0.01,
        {"k_b": 0.3, "k_t": 0.3, "x_start": -0.0235, "y_start": 0.175},
        component="mechanism",
    )
    q0 = np.array([run[f"q{i}"][0] for i in range(1, 5)])
    np.testing.assert_allclose(q0, Q_LEFT, rtol=1e-9)
    assert (run["x"][0], run["y"][0]) == (
        pytest.approx(-0.0235, abs=1e-15),
        pytest.approx(0.175, abs=1e-15),
    )
    spring_energy = (
        0.5 * 0.3 * (TH4_LEFT - THETA4_REST) ** 2 + 0.5 * 0.3 * (Q_LEFT[3] - Q4_REST) ** 2
    )
    assert run["E"][0] == pytest.approx(spring_energy, rel=1e-9)


def test_mechanism_unforced_conserves_energy() -> None:
    """u = 0, p = (0.3, 0.3), released at rest from chi = (x_c + 0.002, r_y): E is constant.

    Measured with bdf, rtol 1e-12, atol 1e-14: max |E - E(0)| = 2e-13 J over 2 s with
    E(0) = 2.7e-5 J, i.e. 8e-9 relative (the test torque below changes E by 7e-4 J)."""
    params = {"k_b": 0.3, "k_t": 0.3, "x_start": -0.0125 + 0.002, "y_start": 0.175}
    run = simulate("Examples.MechanismUnforced", 2.0, 0.002, params, component="mechanism")
    energy = run["E"]
    assert np.ptp(run["x"]) > 3e-3  # it does oscillate: x swings through the stroke centre
    assert np.max(np.abs(run["xdot"])) > 5e-3  # 1.0e-2 m/s
    assert np.max(np.abs(energy - energy[0])) < 5e-12


def test_constrained_and_minimal_form_agree_under_test_torque() -> None:
    """Mechanism (index-3 DAE, index-reduced by rumoca) against MechanismMinimalForm (ODE in
    chi) for u = 0.01 sin(2 pi t / 0.4). Measured over 1 s: |dchi| <= 1.3e-11 m,
    |dchid| <= 8e-11 m/s, |dq| <= 1.2e-10 rad, |dE| <= 4e-13 J."""
    params = {"k_b": 0.3, "k_t": 0.3, "x_start": -0.0105}
    dae = simulate("Examples.MechanismTestTorque", 1.0, 0.01, params, component="mechanism")
    ode = simulate(
        "Examples.MechanismMinimalFormTestTorque", 1.0, 0.01, params, component="mechanism"
    )
    for name, atol in (("x", 1e-9), ("y", 1e-9), ("xdot", 1e-9), ("ydot", 1e-9)):
        np.testing.assert_allclose(dae[name], ode[name], rtol=0, atol=atol, err_msg=name)
    for i in range(1, 5):
        np.testing.assert_allclose(dae[f"q{i}"], ode[f"q{i}"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(dae["E"], ode["E"], rtol=1e-8)
    assert np.ptp(dae["E"]) > 5e-4  # the torque does work: the comparison is not trivial


# ---------------------------------------------------------------------------------------
# (c) zero dynamics at the 2-parameter optimum against the trajectory table of
# docs/case_study.md sec. 7.7


def test_zero_dynamics_reproduces_the_spec_trajectory_and_j1() -> None:
    """bdf at rtol 1e-12 (tighter changes nothing): x, xdot and tau agree to 2e-10 (relative,
    xdot and tau to their maxima) and J1 to 3e-10, the accuracy of the DOP853 reference
    itself; docs/case_study.md sec. 7 asks for 1e-6."""
    run = simulate("ZeroDynamics", T_R, 0.04579, {"k_b": K_B_OPT, "k_t": 0.0})
    np.testing.assert_allclose(run.time, S_SAMPLES, rtol=0, atol=1e-12)
    np.testing.assert_allclose(run["x"], XBAR, rtol=1e-8)
    np.testing.assert_allclose(run["xdot"], XBAR_D, rtol=0, atol=1e-8 * np.max(np.abs(XBAR_D)))
    np.testing.assert_allclose(run["tau"], TAU, rtol=0, atol=1e-8 * np.max(np.abs(TAU)))
    r_x = -0.0125 - 0.011 * np.cos(2 * np.pi * S_SAMPLES / T_R)
    np.testing.assert_allclose(run["r_x"], r_x, rtol=0, atol=1e-15)
    assert run.final("J1") == pytest.approx(J1_OPT, rel=1e-8)
    j1_parts = run.final("accuracy") + 10 * run.final("energy")  # R = 10
    assert run.final("J1") == pytest.approx(j1_parts, rel=1e-14)
    assert run["accuracy"][0] == 0.0 and run["energy"][0] == 0.0
    assert run.final("J2") == pytest.approx(J1_OPT + 2 * 200 * 0.01**2, rel=1e-8)


@pytest.mark.parametrize(
    ("k_b", "k_t", "omega"), [(0.1283, 0.0, OMEGA_0P1283_0), (0.8, 0.8, OMEGA_0P8_0P8)]
)
def test_zero_dynamics_omega(k_b: float, k_t: float, omega: float) -> None:
    run = simulate("ZeroDynamics", 0.01, 0.01, {"k_b": k_b, "k_t": k_t})
    assert run["Omega"][0] == pytest.approx(omega, rel=CLOSED_FORM_RTOL)
    assert run["x0"][0] == pytest.approx(-0.0125, abs=1e-15)


def test_zero_dynamics_j2_with_link_depths() -> None:
    """The depths scale links 3 and 4 (mass, inertia) and enter J2's penalty."""
    run = simulate("ZeroDynamics", T_R, T_R / 10, J2_CASE)
    assert run.final("J1") == pytest.approx(J2_CASE_J1, rel=1e-8)
    assert run.final("J2") == pytest.approx(J2_CASE_J2, rel=1e-8)
    assert run["Omega"][0] == pytest.approx(J2_CASE_OMEGA, rel=CLOSED_FORM_RTOL)
    assert run["m3"][0] == pytest.approx(0.049 * 0.016 / 0.02, rel=1e-14)
    assert run["m4"][0] == pytest.approx(0.115 * 0.0183 / 0.02, rel=1e-14)
    assert run["mass"][0] == pytest.approx(0.071 + 0.195 + 0.0392 + 0.105225, rel=1e-14)


def test_zero_dynamics_equilibrium_follows_the_rest_angles(tmp_path: Path) -> None:
    """x0 is found by Newton on gamma: with the springs at rest at chi = (-0.01, r_y) it
    moves there from the stroke centre; without springs it stays at x_c with Omega = 0."""
    path = tmp_path / "RestPose.mo"
    path.write_text(
        "model RestPose\n"
        "  extends SynergisticDesign.Interfaces.PartialMechanismParameters;\n"
        "  output Real th[4], q[4];\n"
        "equation\n"
        "  th = SynergisticDesign.Functions.inverseKinematics({-0.01, 0.175}, rA, rB, l);\n"
        "  q = SynergisticDesign.Functions.jointAngles(th);\n"
        "end RestPose;\n"
    )
    pose = simulate(load_file(path, "RestPose"), 1e-3, 1e-3)
    rest = {"theta4_rest": pose["th[4]"][0], "q4_rest": pose["q[4]"][0]}
    for k_b, k_t in ((0.3, 0.3), (0.3, 0.0), (0.0, 0.5)):
        run = simulate("ZeroDynamics", 1e-3, 1e-3, {"k_b": k_b, "k_t": k_t, **rest})
        assert run["x0"][0] == pytest.approx(-0.01, abs=1e-12)
        assert run["Omega"][0] > 100.0
    unsprung = simulate("ZeroDynamics", 1e-3, 1e-3, {"k_b": 0.0, "k_t": 0.0, **rest})
    assert (unsprung["x0"][0], unsprung["Omega"][0]) == (-0.0125, 0.0)


# ---------------------------------------------------------------------------------------
# (d) broken models fail to compile and rumoca's message reaches the caller


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("  der(x) = -k_undefined*x;\n  y = x;\n", "unresolved component reference: 'k_undefined'"),
        ("  der(x) = -x;\n", "unbalanced model: 1 equations, 2 unknowns"),
    ],
    ids=["undefined-name", "missing-equation"],
)
def test_broken_model_reports_rumoca_error(tmp_path: Path, body: str, message: str) -> None:
    path = tmp_path / "Broken.mo"
    path.write_text(
        "model Broken\n  Real x(start = 1, fixed = true);\n  Real y;\nequation\n"
        + body
        + "end Broken;\n"
    )
    with pytest.raises(rumoca.CompileError) as failure:
        load_file(path, "Broken")
    assert message in str(failure.value)


def test_mechanism_rest_angles_follow_the_geometry() -> None:
    """By default both springs are unloaded at the stroke centre (-0.0125, 0.175), whatever
    the geometry: released at rest there, the spring energy is 0 and nothing moves."""
    params = {"k_b": 0.3, "k_t": 0.3, "l_1": 0.082, "A_y": 0.151, "x_start": -0.0125}
    run = simulate(
        "Examples.MechanismMinimalFormUnforced", 0.05, 0.05, params, component="mechanism"
    )
    assert np.max(np.abs(run["E"])) < 1e-20
    assert np.max(np.abs(run["x"] + 0.0125)) < 1e-15
