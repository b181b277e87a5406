"""Tests of the independent SciPy reference model against the reference values of
docs/case_study.md sec. 7 (tests/support/data/spec_values.json).

Tolerances (docs/case_study.md sec. 7):
* closed-form quantities (kinematics, Jacobians, minimal form, alpha/beta/gamma, Omega):
  1e-9 relative, 1e-12 absolute where the reference value is zero (|value| < 1e-14, i.e.
  a round-off zero such as G_chi at the spring rest pose);
* integrated quantities (J1, J2, trajectory samples): 1e-6 relative.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import reference_model as rm
from scipy.optimize import brentq

SPEC = json.loads((Path(__file__).parents[1] / "support" / "data" / "spec_values.json").read_text())

REL_CLOSED = 1e-9
REL_INTEGRATED = 1e-6
ABS_ZERO = 1e-12
ZERO_LIKE = 1e-14


def assert_close(actual, expected, rel, abs_zero=ABS_ZERO, what=""):
    """Elementwise: relative error <= rel, or absolute error <= abs_zero for zero values."""
    a = np.asarray(actual, dtype=float)
    e = np.asarray(expected, dtype=float)
    assert a.shape == e.shape, f"{what}: shape {a.shape} != {e.shape}"
    zero = np.abs(e) < ZERO_LIKE
    err_abs = np.abs(a - e)
    err_rel = np.where(zero, 0.0, err_abs / np.where(zero, 1.0, np.abs(e)))
    bad = np.where(zero, err_abs > abs_zero, err_rel > rel)
    assert not bad.any(), (
        f"{what}: max rel err {err_rel.max():.3e} (tol {rel:g}), "
        f"max abs err on zeros {np.where(zero, err_abs, 0.0).max():.3e}\n"
        f"actual   {a.ravel().tolist()}\nexpected {e.ravel().tolist()}"
    )


def design_of(p):
    return rm.Design(*[float(v) for v in p])


# ---------------------------------------------------------------------------------------
# Independent transcriptions of the formulas of docs/case_study.md (used only as cross-checks)
# ---------------------------------------------------------------------------------------


def spec_c_matrix(design):
    """c_jk = sum_i m_i a_ij a_ik + delta_jk J_j (docs/case_study.md sec. 4)."""
    m, jc, ln = rm.link_masses(design), rm.link_inertias(design), rm.LENGTHS
    a = np.zeros((4, 4))
    for i in range(4):
        for j in range(4):
            a[i, j] = ln[j] if j < i else (ln[i] / 2 if j == i else 0.0)
    return np.einsum("i,ij,ik->jk", m, a, a) + np.diag(jc)


def spec_mass_matrix(design, q):
    th = rm.S_MAT @ q
    c = spec_c_matrix(design)
    return rm.S_MAT.T @ (c * np.cos(th[:, None] - th[None, :])) @ rm.S_MAT


def spec_coriolis(design, q, qd):
    th, thd = rm.S_MAT @ q, rm.S_MAT @ qd
    c = spec_c_matrix(design)
    c_th = c * np.sin(th[:, None] - th[None, :]) * thd[None, :]
    return rm.S_MAT.T @ c_th @ rm.S_MAT


def spec_dyad_jacobian(theta, chid):
    """J_th = [K1^-1; K2^-1] and omega_th (docs/case_study.md sec. 1), mapped to q."""
    ln = rm.LENGTHS

    def e(t):
        return np.array([math.cos(t), math.sin(t)])

    def ep(t):
        return np.array([-math.sin(t), math.cos(t)])

    k1 = np.column_stack([ln[0] * ep(theta[0]), ln[1] * ep(theta[1])])
    k2 = -np.column_stack([ln[2] * ep(theta[2]), ln[3] * ep(theta[3])])
    j_th = np.vstack([np.linalg.inv(k1), np.linalg.inv(k2)])
    thd = j_th @ chid
    w12 = np.linalg.solve(k1, ln[0] * e(theta[0]) * thd[0] ** 2 + ln[1] * e(theta[1]) * thd[1] ** 2)
    w34 = np.linalg.solve(
        k2, -ln[2] * e(theta[2]) * thd[2] ** 2 - ln[3] * e(theta[3]) * thd[3] ** 2
    )
    s_inv = np.linalg.inv(rm.S_MAT)
    return s_inv @ j_th, s_inv @ np.concatenate([w12, w34])


def sample_poses():
    """Joint poses along and around the stroke (through the model's own IK)."""
    poses = []
    for x in np.linspace(-0.026, 0.0, 5):
        for y in (0.170, 0.175, 0.180):
            poses.append(rm.ik((x, y))[0])
    return poses


# ---------------------------------------------------------------------------------------
# Constants and case
# ---------------------------------------------------------------------------------------


def test_case_constants_match_spec():
    case, conv = SPEC["case"], SPEC["conventions"]
    assert (rm.XC, rm.RY, rm.AMP, rm.TR) == (case["xc"], case["ry"], case["A"], case["Tr"])
    assert case["variant"] == "E"
    assert rm.A_PIVOT.tolist() == conv["A_pivot"]
    assert rm.B_PIVOT.tolist() == conv["B_pivot"]
    # rest angles: the pose at the stroke centre (docs/case_study.md sec. 3 prints ...996, the
    # JSON ...999)
    assert_close(rm.TH4_REST, conv["rest_angles"]["th4_0"], 1e-15)
    assert_close(rm.Q4_REST, conv["rest_angles"]["q4_0"], 1e-15)
    q, th, _, _ = rm.ik((rm.XC, rm.RY))
    assert abs(th[3] - rm.TH4_REST) <= 1e-15
    assert abs(q[3] - rm.Q4_REST) <= 1e-15


def test_masses():
    nominal = rm.Design(0.0, 0.0)
    assert rm.mass(nominal) == pytest.approx(0.071 + 0.195 + 0.049 + 0.115, rel=1e-15)
    for key in ("opt4_J1", "opt4_J2"):
        opt = SPEC["optima"][key]
        d = design_of(opt["p"])
        assert_close(rm.m3(d), opt["m3"], REL_CLOSED, what=f"{key} m3")
        assert_close(rm.m4(d), opt["m4"], REL_CLOSED, what=f"{key} m4")
        assert_close(
            rm.mass(d), 0.071 + 0.195 + opt["m3"] + opt["m4"], REL_CLOSED, what=f"{key} mass"
        )


# ---------------------------------------------------------------------------------------
# Kinematics
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("row", SPEC["ik"], ids=lambda r: f"chi={r['chi']}")
def test_ik_table(row):
    q, th, c_pt, e_pt = rm.ik(row["chi"])
    assert_close(q, row["q"], REL_CLOSED, what="q")
    assert_close(th, row["theta"], REL_CLOSED, what="theta")
    assert_close(c_pt, row["C"], REL_CLOSED, what="C")
    assert_close(e_pt, row["E"], REL_CLOSED, what="E")
    mf = rm.minimal_form(rm.Design(0.0, 0.0), row["chi"], (0.0, 0.0))
    assert_close(mf["J"], row["J"], REL_CLOSED, what="J")
    # the pose closes the loop and puts D at chi
    assert np.max(np.abs(rm.constraint(q))) < 1e-15
    assert np.max(np.abs(rm.end_effector(q) - np.asarray(row["chi"]))) < 1e-15
    # branch of Fig. 1: the chain turns clockwise at C, D and E
    assert (q[1:] < 0).all()


def test_ik_failure_raises():
    with pytest.raises(rm.IKError):
        rm.ik((0.3, 0.3))


def test_jacobian_and_omega_q_against_spec_dyad_formulas():
    """Stacked-constraint J and omega_q == the K1/K2 closed forms of docs/case_study.md sec. 1."""
    chid = np.array([0.1, -0.05])
    for x in np.linspace(-0.0245, -0.0005, 7):
        chi = (x, 0.175)
        mf = rm.minimal_form(rm.Design(0.0, 0.0), chi, chid)
        j_spec, w_spec = spec_dyad_jacobian(mf["theta"], chid)
        assert_close(mf["J"], j_spec, 1e-12, what="J vs dyads")
        assert_close(mf["omega_q"], w_spec, 1e-11, what="omega_q vs dyads")
        # the columns of J are in the null space of phi_q
        assert np.max(np.abs(rm.constraint_jacobian(mf["q"]) @ mf["J"])) < 1e-12


def test_omega_q_against_finite_differences():
    """omega_q = (dJ/dt) chid, by a 4th-order central difference of J along chid."""
    chi, chid = np.array([-0.0125, 0.175]), np.array([0.1, -0.05])
    d = rm.Design(0.0, 0.0)
    h = 1e-3

    def jac(s):
        return rm.minimal_form(d, chi + s * chid, (0.0, 0.0))["J"]

    jdot = (-jac(2 * h) + 8 * jac(h) - 8 * jac(-h) + jac(-2 * h)) / (12 * h)
    assert_close(rm.minimal_form(d, chi, chid)["omega_q"], jdot @ chid, 1e-8, what="omega_q")


# ---------------------------------------------------------------------------------------
# Joint-coordinate model
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("design", [rm.Design(0.3, 0.3), rm.Design(0.1, 0.7, 0.013, 0.027)])
def test_mass_matrix_equals_spec_form(design):
    """M from link kinematics == S^T M_th S with the c_jk formula; symmetric, PD."""
    rng = np.random.default_rng(1)
    poses = sample_poses() + [rng.uniform(-math.pi, math.pi, 4) for _ in range(10)]
    for q in poses:
        mm = rm.joint_mass_matrix(design, q)
        assert_close(mm, spec_mass_matrix(design, q), 1e-12, abs_zero=1e-17, what="M")
        assert np.max(np.abs(mm - mm.T)) <= 1e-14 * np.max(np.abs(mm))
        assert np.linalg.eigvalsh(mm).min() > 0


def test_coriolis_against_spec_and_christoffel():
    design = rm.Design(0.3, 0.3, 0.017, 0.024)
    rng = np.random.default_rng(2)
    h = 1e-6
    for q in sample_poses()[::3]:
        qd = rng.normal(size=4)
        cc = rm.coriolis(design, q, qd)
        assert_close(cc, spec_coriolis(design, q, qd), 1e-12, abs_zero=1e-17, what="C vs SPEC")
        # Christoffel: (C qd)_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) qd_j qd_k
        dm = np.array(
            [
                (
                    rm.joint_mass_matrix(design, q + h * np.eye(4)[k])
                    - rm.joint_mass_matrix(design, q - h * np.eye(4)[k])
                )
                / (2 * h)
                for k in range(4)
            ]
        )  # dm[k] = dM/dq_k
        cq = np.einsum("kij,j,k->i", dm, qd, qd) - 0.5 * np.einsum("ijk,j,k->i", dm, qd, qd)
        assert_close(cc @ qd, cq, 1e-7, what="C qd vs Christoffel")
        # M_dot - 2C is skew-symmetric
        mdot = np.einsum("kij,k->ij", dm, qd)
        skew = mdot - 2 * cc
        assert np.max(np.abs(skew + skew.T)) < 1e-7 * np.max(np.abs(mdot))  # FD of M


def test_spring_gradient_against_finite_differences():
    design = rm.Design(0.37, 0.81)
    h = 1e-5
    for q in sample_poses():
        fd = np.array(
            [
                (
                    rm.spring_potential(design, q + h * np.eye(4)[k])
                    - rm.spring_potential(design, q - h * np.eye(4)[k])
                )
                / (2 * h)
                for k in range(4)
            ]
        )
        assert_close(rm.spring_gradient(design, q), fd, 1e-8, abs_zero=1e-11, what="G")
    # unloaded at the stroke centre
    q0 = rm.ik((rm.XC, rm.RY))[0]
    assert np.max(np.abs(rm.spring_gradient(design, q0))) < ABS_ZERO


def test_energy_is_quadratic_form():
    design = rm.Design(0.3, 0.3)
    rng = np.random.default_rng(3)
    for q in sample_poses()[::2]:
        qd = rng.normal(size=4)
        expected = 0.5 * qd @ spec_mass_matrix(design, q) @ qd + rm.spring_potential(design, q)
        assert_close(rm.energy(design, q, qd), expected, 1e-13, what="energy")


# ---------------------------------------------------------------------------------------
# Minimal form
# ---------------------------------------------------------------------------------------


def test_minimal_test_state():
    ref = SPEC["minimal_test_state"]
    design = design_of(ref["p"])
    mf = rm.minimal_form(design, ref["chi"], ref["chid"])
    for key in ("M_chi", "n_chi", "G_chi", "B_chi", "omega_q"):
        assert_close(mf[key], ref[key], REL_CLOSED, what=key)
    assert_close(mf["f"], [ref["f_x"], ref["f_y"]], REL_CLOSED, what="f")
    assert_close(mf["g"], [ref["g_x"], ref["g_y"]], REL_CLOSED, what="g")
    assert_close(mf["tau0"], ref["tau0"], REL_CLOSED, what="tau0")
    # M_chi = J_th^T M_th J_th with the c_jk formula of docs/case_study.md sec. 4
    j_th = rm.S_MAT @ mf["J"]
    th = mf["theta"]
    m_th = spec_c_matrix(design) * np.cos(th[:, None] - th[None, :])
    assert_close(mf["M_chi"], j_th.T @ m_th @ j_th, 1e-12, what="M_chi vs J_th^T M_th J_th")


# ---------------------------------------------------------------------------------------
# Zero dynamics: alpha, beta, gamma, tau0, Omega
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("row", SPEC["abc"], ids=lambda r: f"x={r['x']:.4f}")
def test_abc_table(row):
    design = design_of(row["p"])
    x = row["x"]
    alpha, beta, gamma = rm.zd_abc(design, x)
    assert_close(alpha, row["alpha"], REL_CLOSED, what="alpha")
    assert_close(beta, row["beta"], REL_CLOSED, what="beta")
    assert_close(gamma, row["gamma"], REL_CLOSED, what="gamma")
    assert_close(beta / alpha, row["beta_over_alpha"], REL_CLOSED, what="beta/alpha")
    assert_close(gamma / alpha, row["gamma_over_alpha"], REL_CLOSED, what="gamma/alpha")
    gamma_kt = rm.zd_abc(rm.Design(0.0, 1.0, design.delta_b, design.delta_t), x)[2]
    assert_close(gamma_kt, row["gamma_unit_kt"], REL_CLOSED, what="gamma unit kt")
    tau0_0 = rm.zd_tau0(design, x, 0.0)
    tau0_1 = rm.zd_tau0(design, x, 0.1)
    assert_close(tau0_0, row["tau0_xd0"], REL_CLOSED, what="tau0(xd=0)")
    assert_close(tau0_1, row["tau0_xd_0p1"], REL_CLOSED, what="tau0(xd=0.1)")
    # the ZD torque is the input-output linearising torque -f_y/g_y at y_d = 0
    for xd, tau in ((0.0, tau0_0), (0.1, tau0_1)):
        mf_tau = rm.minimal_form(design, (x, rm.RY), (xd, 0.0))["tau0"]
        assert abs(mf_tau - tau) <= 1e-12 * max(1.0, abs(tau))
    # g_y = alpha / det M_chi
    mf = rm.minimal_form(design, (x, rm.RY), (0.0, 0.0))
    assert_close(mf["g"][1], alpha / np.linalg.det(mf["M_chi"]), 1e-12, what="g_y")


@pytest.mark.parametrize("design", [rm.Design(0.1283, 0.0), rm.Design(0.3, 0.7, 0.015, 0.025)])
@pytest.mark.parametrize("x", [-0.0235, -0.0125, -0.0015])
def test_gamma_prime_against_finite_differences(design, x):
    """Analytic gamma' == 8th-order central difference of gamma (h = 2.5e-4)."""
    h = 2.5e-4
    coef = (4 / 5, -1 / 5, 4 / 105, -1 / 280)
    fd = sum(
        c * (rm.zd_abc(design, x + (i + 1) * h)[2] - rm.zd_abc(design, x - (i + 1) * h)[2])
        for i, c in enumerate(coef)
    )
    assert_close(rm.zd_gamma_prime(design, x), fd / h, REL_CLOSED, what="gamma'")


def test_omega_table():
    ref = SPEC["Omega"]
    assert abs(ref["x0"] - rm.XC) < 1e-15
    assert_close(rm.omega(rm.Design(0.1283, 0.0)), ref["p_ref"], REL_CLOSED, what="Omega p_ref")
    assert_close(rm.omega(rm.Design(1.0, 0.0)), ref["unit_kb"], REL_CLOSED, what="unit kb")
    assert_close(rm.omega(rm.Design(0.0, 1.0)), ref["unit_kt"], REL_CLOSED, what="unit kt")
    assert_close(rm.omega(rm.Design(0.8, 0.8)), ref["p_0p8_0p8"], REL_CLOSED, what="(0.8, 0.8)")
    assert abs(rm.omega(rm.Design(0.0, 0.0))) <= ABS_ZERO
    # linear in (kb, kt)
    assert_close(
        rm.omega(rm.Design(0.37, 0.61)),
        0.37 * ref["unit_kb"] + 0.61 * ref["unit_kt"],
        REL_CLOSED,
        what="linearity",
    )
    # x0 = x_c: gamma vanishes there for any stiffness and depth
    for d in (rm.Design(1.0, 0.0), rm.Design(0.0, 1.0), rm.Design(0.5, 0.5, 0.012, 0.029)):
        assert abs(rm.zd_abc(d, rm.XC)[2]) <= ABS_ZERO


def test_omega_against_finite_difference_of_gamma_over_alpha():
    design = rm.Design(0.1283, 0.0)
    h = 2.5e-4

    def ratio(x):
        a, _, g = rm.zd_abc(design, x)
        return g / a

    coef = (4 / 5, -1 / 5, 4 / 105, -1 / 280)
    fd = sum(
        c * (ratio(rm.XC + (i + 1) * h) - ratio(rm.XC - (i + 1) * h)) for i, c in enumerate(coef)
    )
    assert_close(rm.omega(design), fd / h, REL_CLOSED, what="Omega vs FD")


def test_box4_feasible_fraction():
    """Omega > 0 on the 41x41 delta grid (kb = 1, kt = 0; the sign is stiffness-free)."""
    grid = np.linspace(0.01, 0.03, 41)
    feasible = np.array([[rm.omega(rm.Design(1.0, 0.0, db, dt)) > 0 for dt in grid] for db in grid])
    assert feasible.mean() == pytest.approx(SPEC["box4_feasible_fraction_delta"], abs=1e-15)


# ---------------------------------------------------------------------------------------
# Costs J1 and J2 (integrated: 1e-6 relative)
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("row", SPEC["J1"], ids=lambda r: f"p={r['p'][:2]}")
def test_j1_table(row):
    res = rm.simulate_zero_dynamics(design_of(row["p"]))
    assert_close(res["J1"], row["J1"], REL_INTEGRATED, what="J1")
    assert res["mass_penalty"] == pytest.approx(0.04, rel=1e-12)
    assert res["J2"] == pytest.approx(res["J1"] + 0.04, rel=1e-14)


@pytest.mark.parametrize("row", SPEC["J2"], ids=lambda r: f"p={r['p']}")
def test_j2_table(row):
    design = design_of(row["p"])
    res = rm.simulate_zero_dynamics(design)
    assert_close(res["J1"], row["J1"], REL_INTEGRATED, what="J1")
    assert_close(res["mass_penalty"], row["mass_penalty"], 1e-12, what="delta^T L delta")
    assert_close(res["J2"], row["J2"], REL_INTEGRATED, what="J2")
    assert_close(rm.omega(design), row["Omega"], REL_CLOSED, what="Omega")


OPTIMA_ROWS = [(k, v) for k, v in SPEC["optima"].items()]


@pytest.mark.parametrize("key,opt", OPTIMA_ROWS, ids=[k for k, _ in OPTIMA_ROWS])
def test_optima_costs(key, opt):
    p = list(opt["p"]) + ([0.02, 0.02] if len(opt["p"]) == 2 else [])
    res = rm.simulate_zero_dynamics(design_of(p))
    assert_close(res["J1"], opt["J1"], REL_INTEGRATED, what=f"{key} J1")
    if "J2" in opt:
        assert_close(res["J2"], opt["J2"], REL_INTEGRATED, what=f"{key} J2")


# ---------------------------------------------------------------------------------------
# Trajectory at the unrounded 2-p optimum
# ---------------------------------------------------------------------------------------

TRAJ = SPEC["trajectory_opt2"]


@pytest.fixture(scope="module")
def opt2_orbit():
    return rm.simulate_zero_dynamics(design_of(TRAJ["p"]), t_eval=TRAJ["s"])


def test_trajectory_samples(opt2_orbit):
    res = opt2_orbit
    assert_close(res["t"], TRAJ["s"], 1e-15, what="s")
    assert_close(res["r_x"], TRAJ["r_x"], 1e-12, what="r_x")
    assert_close(res["r_x_d"], TRAJ["r_x_d"], 1e-12, what="r_x_d")
    for key in ("xbar", "xbar_d", "tau"):
        assert_close(res[key], TRAJ[key], REL_INTEGRATED, what=key)
    assert_close(res["J1"], SPEC["optima"]["opt2"]["J1"], REL_INTEGRATED, what="J1")
    # the running-cost split is consistent: J1 = accuracy + R energy
    assert res["J1"] == pytest.approx(res["accuracy"] + 10.0 * res["energy"], rel=1e-14)


def test_orbit_period_section10():
    """docs/case_study.md sec. 10 (printed digits): T_q, turning point, alpha and g_v along the
    orbit."""
    design = rm.Design(0.128323, 0.0)
    sol = rm.simulate_zero_dynamics(design)["sol"]
    t_turn = brentq(lambda t: sol(t)[1], 0.2, 0.25, xtol=1e-14)
    t_q = brentq(lambda t: sol(t)[1], 0.44, rm.TR, xtol=1e-14)
    assert abs(t_turn - 0.2279152) <= 5e-8
    assert abs(sol(t_turn)[0] - (-0.0045924)) <= 5e-8
    assert abs(t_q - 0.4558305) <= 5e-8
    # time reversibility of the ZD: the period is twice the time to the turning point
    assert abs(t_q - 2 * t_turn) <= 1e-9
    for phase, x_ref, xd_ref, g_v_ref, alpha_ref in (
        (0.0, -0.0235, 0.0, -5.4808256, -0.80614381),
        (0.2, -0.0160132, 0.1262338, -4.2122419, -0.64801242),
        (0.4, -0.0061626, 0.0670539, -3.4696858, -0.52441423),
    ):
        x, xd = sol(phase * t_q)[:2]
        assert abs(x - x_ref) <= 5e-8 and abs(xd - xd_ref) <= 5e-8
        alpha = rm.zd_abc(design, x)[0]
        g = rm.minimal_form(design, (x, rm.RY), (xd, 0.0))["g"]
        assert abs(alpha - alpha_ref) <= 5e-9
        assert abs(alpha * g[0] / g[1] - g_v_ref) <= 5e-7


def test_shiriaev_integral_along_orbit(opt2_orbit):
    design = design_of(TRAJ["p"])
    xs, xds = rm.XC + rm.AMP, 0.0
    xbar, xbar_d = opt2_orbit["xbar"], opt2_orbit["xbar_d"]
    scale = float(np.max(xbar_d**2))
    values = [
        rm.shiriaev_integral(design, x, xd, xs, xds) for x, xd in zip(xbar, xbar_d, strict=True)
    ]
    assert np.max(np.abs(values)) < 1e-8 * scale
    # and it measures the distance to the orbit: off the orbit, I = xd'^2 - xd^2
    x, xd = float(xbar[2]), float(xbar_d[2])
    off = rm.shiriaev_integral(design, x, 1.01 * xd, xs, xds)
    assert_close(off, (1.01**2 - 1.0) * xd**2, 1e-6, what="I off the orbit")


def test_infeasible_design_raises():
    # light links 3 and 4: Omega < 0 and the orbit runs into the dyad-1 singularity
    design = rm.Design(0.2, 0.0, 0.01, 0.01)
    assert rm.omega(design) < 0
    with pytest.raises(rm.InfeasibleDesign):
        rm.simulate_zero_dynamics(design)


# ---------------------------------------------------------------------------------------
# Constrained DAE vs minimal-form ODE, energy
# ---------------------------------------------------------------------------------------

DAE_DESIGN = rm.Design(0.3, 0.3, 0.02, 0.02)
DAE_CHI0 = (-0.0125, 0.175)
DAE_CHID0 = (0.05, 0.0)
DAE_T = np.linspace(0.0, 1.0, 201)
INPUTS = {
    "u0": lambda t: 0.0,
    "usin": lambda t: 0.01 * math.sin(2 * math.pi * t / 0.4),
}


@pytest.fixture(scope="module")
def dae_runs():
    runs = {}
    for name, u in INPUTS.items():
        dae = rm.simulate_constrained(DAE_DESIGN, DAE_CHI0, DAE_CHID0, u, DAE_T)
        mini = rm.simulate_minimal(DAE_DESIGN, DAE_CHI0, DAE_CHID0, u, DAE_T)
        runs[name] = (dae, mini)
    return runs


@pytest.mark.parametrize("name", list(INPUTS))
def test_dae_matches_minimal_form(dae_runs, name):
    dae, mini = dae_runs[name]
    q_min = np.array([rm.ik(c)[0] for c in mini["chi"]])
    dq = dae["q"] - q_min
    dq[:, 1:] = (dq[:, 1:] + math.pi) % (2 * math.pi) - math.pi
    assert np.max(np.abs(dq)) < 1e-9
    chi_dae = np.array([rm.end_effector(q) for q in dae["q"]])
    assert np.max(np.abs(chi_dae - mini["chi"])) < 1e-11
    qd_min = np.array(
        [
            rm.minimal_form(DAE_DESIGN, c, cd)["qd"]
            for c, cd in zip(mini["chi"], mini["chid"], strict=True)
        ]
    )
    assert np.max(np.abs(dae["qd"] - qd_min)) < 1e-8
    assert np.max(np.abs(dae["phi"])) < 1e-13
    # the motion is not trivial
    assert np.ptp(mini["chi"][:, 0]) > 5e-3


def test_energy_conservation_unforced(dae_runs):
    dae, mini = dae_runs["u0"]
    e_dae = np.array(
        [rm.energy(DAE_DESIGN, q, qd) for q, qd in zip(dae["q"], dae["qd"], strict=True)]
    )
    assert np.max(np.abs(e_dae - e_dae[0])) < 1e-9 * e_dae[0]
    e_min = np.array(
        [
            rm.energy(DAE_DESIGN, mf["q"], mf["qd"])
            for mf in (
                rm.minimal_form(DAE_DESIGN, c, cd)
                for c, cd in zip(mini["chi"], mini["chid"], strict=True)
            )
        ]
    )
    assert np.max(np.abs(e_min - e_min[0])) < 1e-9 * e_min[0]
    # initial energy is purely kinetic (springs unloaded at the centre)
    m_chi = rm.minimal_form(DAE_DESIGN, DAE_CHI0, DAE_CHID0)["M_chi"]
    chid0 = np.asarray(DAE_CHID0)
    assert_close(e_dae[0], 0.5 * chid0 @ m_chi @ chid0, 1e-13, what="E(0)")
    # with the input switched on, energy is not conserved (the check above is not vacuous)
    dae_u, _ = dae_runs["usin"]
    e_u = np.array(
        [rm.energy(DAE_DESIGN, q, qd) for q, qd in zip(dae_u["q"], dae_u["qd"], strict=True)]
    )
    assert np.max(np.abs(e_u - e_u[0])) > 1e-3 * e_u[0]
