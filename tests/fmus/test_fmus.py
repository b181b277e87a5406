"""The C mechanism library and the Mechanism / ZeroDynamics FMUs against the reference
values of docs/case_study.md sec. 7 and against the independent SciPy model
(tests/support/reference_model.py).

Tolerances are those of docs/case_study.md sec. 7: closed-form quantities 1e-9 relative
(1e-12 absolute at zero), integrated quantities 1e-6 relative at rtol 1e-10.
"""

import numpy as np
import pytest
import reference_model as rm
from mechanism_probe import probe

from pipeline.fmi.fmu import FMUError

CLOSED = dict(rtol=1e-9, atol=1e-12)
P_REF = (0.1283, 0.0, 0.02, 0.02)
P_OPT = 0.12832292992290736


def design_params(p) -> dict:
    return dict(zip(("k_b", "k_t", "delta_b", "delta_t"), p, strict=False))


# ------------------------------------------------------------------ closed form (C kernel)


@pytest.mark.parametrize("row", range(3))
def test_inverse_kinematics_matches_spec(spec, row):
    ref = spec["ik"][row]
    got = probe(*P_REF, *ref["chi"])
    assert got["pose_status"] == 0
    np.testing.assert_allclose(got["q"], ref["q"], **CLOSED)
    np.testing.assert_allclose(got["theta"], ref["theta"], **CLOSED)
    np.testing.assert_allclose(got["C"], ref["C"], **CLOSED)
    np.testing.assert_allclose(got["E"], ref["E"], **CLOSED)
    # J = dq/dchi = S^-1 J_theta
    jth = np.array(got["J_theta"]).reshape(4, 2)
    j = np.vstack([jth[0], np.diff(jth, axis=0)])
    np.testing.assert_allclose(j, ref["J"], **CLOSED)


def test_minimal_form_test_state_matches_spec(spec):
    ref = spec["minimal_test_state"]
    got = probe(*ref["p"], *ref["chi"], *ref["chid"])
    np.testing.assert_allclose(np.reshape(got["M_chi"], (2, 2)), ref["M_chi"], **CLOSED)
    np.testing.assert_allclose(got["n_chi"], ref["n_chi"], **CLOSED)
    np.testing.assert_allclose(got["G_chi"], ref["G_chi"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got["B_chi"], ref["B_chi"], **CLOSED)
    np.testing.assert_allclose(got["omega_q"], ref["omega_q"], **CLOSED)
    np.testing.assert_allclose(got["f"], [ref["f_x"], ref["f_y"]], **CLOSED)
    np.testing.assert_allclose(got["g"], [ref["g_x"], ref["g_y"]], **CLOSED)
    tau0 = -got["f"][1] / got["g"][1]
    np.testing.assert_allclose(tau0, ref["tau0"], **CLOSED)


@pytest.mark.parametrize("row", range(3))
def test_zero_dynamics_coefficients_match_spec(spec, row):
    ref = spec["abc"][row]
    got = probe(*ref["p"], ref["x"], 0.175)
    np.testing.assert_allclose(got["alpha"], ref["alpha"], **CLOSED)
    np.testing.assert_allclose(got["beta"], ref["beta"], **CLOSED)
    np.testing.assert_allclose(got["gamma"], ref["gamma"], **CLOSED)
    alpha = got["alpha"]
    for xd, key in ((0.0, "tau0_xd0"), (0.1, "tau0_xd_0p1")):
        tau0 = (got["tau_a"] * xd**2 + got["tau_b"]) / alpha
        np.testing.assert_allclose(tau0, ref[key], **CLOSED)
    unit_kt = probe(0.0, 1.0, 0.02, 0.02, ref["x"], 0.175)
    np.testing.assert_allclose(unit_kt["gamma"], ref["gamma_unit_kt"], **CLOSED)


@pytest.mark.parametrize(
    "p,key",
    [
        ((0.1283, 0.0), "p_ref"),
        ((1.0, 0.0), "unit_kb"),
        ((0.0, 1.0), "unit_kt"),
        ((0.8, 0.8), "p_0p8_0p8"),
    ],
)
def test_omega_matches_spec(spec, p, key):
    got = probe(*p, 0.02, 0.02, -0.0125, 0.175)
    assert got["center_status"] == 0
    np.testing.assert_allclose(got["Omega"], spec["Omega"][key], **CLOSED)
    np.testing.assert_allclose(got["x0"], spec["Omega"]["x0"], rtol=0, atol=1e-12)


def test_omega_vanishes_without_springs():
    got = probe(0.0, 0.0, 0.02, 0.02, -0.0125, 0.175)
    assert got["Omega"] == 0.0


def test_kernel_matches_scipy_model_off_the_table():
    """A state no table covers: every minimal-form quantity against the SciPy model."""
    design = rm.Design(0.37, 0.21, 0.017, 0.026)
    chi, chid = (-0.006, 0.1735), (-0.08, 0.03)
    got = probe(0.37, 0.21, 0.017, 0.026, *chi, *chid)
    ref = rm.minimal_form(design, chi, chid)
    np.testing.assert_allclose(np.reshape(got["M_chi"], (2, 2)), ref["M_chi"], **CLOSED)
    np.testing.assert_allclose(got["n_chi"], ref["n_chi"], **CLOSED)
    np.testing.assert_allclose(got["G_chi"], ref["G_chi"], **CLOSED)
    np.testing.assert_allclose(got["f"], ref["f"], **CLOSED)
    np.testing.assert_allclose(got["g"], ref["g"], **CLOSED)
    # off the stroke height the equilibrium moves: the SciPy gamma vanishes at the C x0 too
    assert abs(rm.zd_abc(design, got["x0"], chi[1])[2]) < 1e-12
    np.testing.assert_allclose(got["Omega"], rm.omega(design, got["x0"], chi[1]), **CLOSED)
    energy = rm.energy(design, ref["q"], ref["qd"])
    np.testing.assert_allclose(got["kinetic"] + got["potential"], energy, **CLOSED)


# ------------------------------------------------------------------ ZeroDynamics FMU


@pytest.mark.parametrize("row", range(6))
def test_zero_dynamics_fmu_J1_matches_spec(spec, zd, row):
    ref = spec["J1"][row]
    j1, omega = zd.run(design_params(ref["p"]), 0.4579, ["J1", "Omega"])
    np.testing.assert_allclose(j1, ref["J1"], rtol=1e-6)
    np.testing.assert_allclose(omega, rm.omega(rm.Design(*ref["p"])), rtol=1e-9)


@pytest.mark.parametrize("row", range(4))
def test_zero_dynamics_fmu_J2_matches_spec(spec, zd, row):
    ref = spec["J2"][row]
    j1, j2, omega = zd.run(design_params(ref["p"]), 0.4579, ["J1", "J2", "Omega"])
    np.testing.assert_allclose(j1, ref["J1"], rtol=1e-6)
    np.testing.assert_allclose(j2, ref["J2"], rtol=1e-6)
    np.testing.assert_allclose(omega, ref["Omega"], rtol=1e-9)


@pytest.mark.parametrize("name", ["opt4_J1", "opt4_J2"])
def test_zero_dynamics_fmu_masses_at_the_optima(spec, zd, name):
    ref = spec["optima"][name]
    j1, j2, m3, m4, mass = zd.run(design_params(ref["p"]), 0.4579, ["J1", "J2", "m3", "m4", "mass"])
    np.testing.assert_allclose([j1, j2], [ref["J1"], ref["J2"]], rtol=1e-6)
    np.testing.assert_allclose([m3, m4], [ref["m3"], ref["m4"]], rtol=1e-12)
    np.testing.assert_allclose(mass, 0.071 + 0.195 + m3 + m4, rtol=1e-12)


def test_zero_dynamics_fmu_trajectory_matches_spec(spec, zd):
    ref = spec["trajectory_opt2"]
    traj = zd.trajectory(
        {"k_b": P_OPT, "k_t": 0.0}, 0.4579, 0.4579 / 10, ["x", "xdot", "tau", "r_x", "r_xdot"]
    )
    np.testing.assert_allclose(traj["time"], ref["s"], rtol=1e-12)
    np.testing.assert_allclose(traj["x"], ref["xbar"], rtol=1e-6)
    np.testing.assert_allclose(traj["xdot"], ref["xbar_d"], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(traj["tau"], ref["tau"], rtol=1e-6)
    np.testing.assert_allclose(traj["r_x"], ref["r_x"], rtol=1e-12)
    np.testing.assert_allclose(traj["r_xdot"], ref["r_x_d"], rtol=0, atol=1e-12)


def test_zero_dynamics_fmu_costs_split_as_defined(zd):
    """J1 = accuracy + R energy, J2 = J1 + delta' L delta, with the FMU's own weights."""
    p = {"k_b": 0.2, "k_t": 0.1, "delta_b": 0.025, "delta_t": 0.015, "R": 3.0, "L_b": 50.0}
    acc, en, j1, j2 = zd.run(p, 0.4579, ["accuracy", "energy", "J1", "J2"])
    assert j1 == pytest.approx(acc + 3.0 * en, rel=1e-14)
    assert j2 == pytest.approx(j1 + 50.0 * 0.015**2 + 200.0 * 0.005**2, rel=1e-14)
    ref = rm.simulate_zero_dynamics(rm.Design(0.2, 0.1, 0.025, 0.015))
    np.testing.assert_allclose([acc, en], [ref["accuracy"], ref["energy"]], rtol=1e-6)


def test_shiriaev_integral_vanishes_along_the_fmu_orbit(zd):
    """The FMU's orbit conserves Shiriaev's I, computed from the SciPy alpha, beta, gamma."""
    traj = zd.trajectory({"k_b": P_OPT, "k_t": 0.0}, 0.4579, 0.4579 / 8, ["x", "xdot"])
    design = rm.Design(P_OPT, 0.0)
    xs, xds = traj["x"][0], traj["xdot"][0]
    scale = np.max(traj["xdot"] ** 2)
    values = [
        rm.shiriaev_integral(design, x, xd, xs, xds)
        for x, xd in zip(traj["x"], traj["xdot"], strict=True)
    ]
    assert np.max(np.abs(values)) < 1e-8 * scale


# ------------------------------------------------------------------ Mechanism FMU

CHI0, P_PLANT = (-0.0125 + 0.002, 0.175), (0.3, 0.3, 0.02, 0.02)


def plant_params(p=P_PLANT, chi0=CHI0, chid0=(0.0, 0.0)) -> dict:
    out = design_params(p)
    out.update(x_start=chi0[0], y_start=chi0[1], xdot_start=chid0[0], ydot_start=chid0[1])
    return out


def run_plant(mech, params, t_end, h, u_of_t=None):
    mech.start(params)
    names = ["x", "y", "xdot", "ydot", "q1", "q2", "q3", "q4", "E"]
    rows, times = [mech.get(names)], [0.0]
    n = round(t_end / h)
    for k in range(n):
        if u_of_t is not None:
            mech.set(["u"], [u_of_t(k * h)])
        mech.step(h)
        rows.append(mech.get(names))
        times.append((k + 1) * h)
    data = np.array(rows)
    return np.array(times), {name: data[:, i] for i, name in enumerate(names)}


def test_mechanism_start_pose_matches_spec(spec, mech):
    ref = spec["ik"][0]
    mech.start(plant_params(chi0=ref["chi"]))
    np.testing.assert_allclose(mech.get(["q1", "q2", "q3", "q4"]), ref["q"], **CLOSED)


@pytest.mark.parametrize("torque", ["none", "test"])
def test_mechanism_fmu_matches_constrained_dae(mech, torque):
    """Minimal form (C, CVODE) against paper eq. (1) with Lagrange multipliers (SciPy)."""
    h = 0.01
    u_held = (lambda t: 0.0) if torque == "none" else (lambda t: 0.01 * np.sin(2 * np.pi * t / 0.4))
    times, fmu = run_plant(mech, plant_params(), 1.0, h, None if torque == "none" else u_held)
    design = rm.Design(*P_PLANT)
    q_ref = []
    chi, chid = np.array(CHI0), np.zeros(2)
    # the FMU holds u over each communication step: integrate the DAE segment by segment
    q_ref.append(rm.ik(chi)[0])
    for k in range(len(times) - 1):
        u_k = u_held(times[k])
        seg = rm.simulate_constrained(design, chi, chid, lambda t, u=u_k: u, [0.0, h])
        q_end, qd_end = seg["q"][-1], seg["qd"][-1]
        q_ref.append(q_end)
        chi = rm.end_effector(q_end)
        jac = rm.minimal_form(design, chi, np.zeros(2))["J"]
        chid = np.linalg.lstsq(jac, qd_end, rcond=None)[0]
    q_fmu = np.column_stack([fmu[f"q{i}"] for i in range(1, 5)])
    err = np.max(np.abs(q_fmu - np.array(q_ref)))
    assert err < 1e-7, f"max |q_FMU - q_DAE| = {err:.2e} rad"


def test_mechanism_energy_is_conserved_without_input(mech):
    _, out = run_plant(mech, plant_params(chid0=(0.05, -0.02)), 1.0, 0.01)
    drift = np.max(np.abs(out["E"] - out["E"][0])) / out["E"][0]
    assert out["E"][0] > 1e-4
    assert drift < 1e-8, f"relative energy drift {drift:.2e}"


def test_mechanism_energy_balance_with_input(mech):
    """With u held over a step, E changes by the work of u on joint 1: dE = u dq1."""
    _, out = run_plant(mech, plant_params(), 0.2, 0.001, lambda t: 0.005)
    work = 0.005 * (out["q1"] - out["q1"][0])
    np.testing.assert_allclose(out["E"] - out["E"][0], work, rtol=0, atol=1e-10)


def test_zero_dynamics_agrees_with_plant_driven_by_its_feedforward(zd, mech):
    """Open loop: the plant driven by tau(t) of the ZeroDynamics FMU (held over each step)
    stays on y = r_y and x = xbar up to an error that shrinks at least linearly with the
    communication step."""
    period = 0.4579
    errors = []
    for n in (100, 200, 400):
        h = period / n
        orbit = zd.trajectory({"k_b": P_OPT, "k_t": 0.0}, period, h, ["x", "xdot", "tau"])
        # hold each step's torque at its mid-step value: the orbit's tau between samples
        tau_mid = 0.5 * (orbit["tau"][:-1] + orbit["tau"][1:])
        _, out = run_plant(
            mech,
            plant_params((P_OPT, 0.0, 0.02, 0.02), (-0.0235, 0.175)),
            period,
            h,
            lambda t, h=h, tau=tau_mid: tau[min(round(t / h), len(tau) - 1)],
        )
        errors.append((np.max(np.abs(out["y"] - 0.175)), np.max(np.abs(out["x"] - orbit["x"]))))
    errors = np.array(errors)
    assert np.all(errors[:, 0] < 1e-4) and np.all(errors[:, 1] < 1e-3)
    ratios = errors[:-1] / errors[1:]
    assert np.all(ratios > 1.9), f"errors {errors.tolist()} do not shrink linearly with h"


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    "params,expected",
    [
        ({"k_b": -0.1}, "k_b = -0.1 is outside the allowed range [0, 1000]"),
        ({"k_t": -1e-3}, "k_t = -0.001 is outside the allowed range [0, 1000]"),
        ({"delta_b": 0.0}, "delta_b = 0 is outside the allowed range [0.0001, 1]"),
        ({"delta_t": -0.02}, "delta_t = -0.02 is outside the allowed range [0.0001, 1]"),
        ({"T_r": float("nan")}, "T_r = nan is not a finite number"),
        ({"k_x": 1.0}, "has no variable 'k_x'"),
    ],
)
def test_bad_parameters_are_refused_with_their_name(zd, params, expected):
    with pytest.raises(
        (FMUError, KeyError), match=expected.replace("[", r"\[").replace("]", r"\]")
    ):
        zd.start(params)
    j1 = zd.run({"k_b": 0.1283}, 0.4579, ["J1"])[0]  # usable again after Reset
    assert j1 == pytest.approx(0.02051507143558639, rel=1e-6)


@pytest.mark.parametrize(
    "params,expected",
    [
        ({"k_b": 0.2, "delta_b": 0.01, "delta_t": 0.01}, r"\|sin q2\| = 0.01\d+ < dyad_margin_min"),
        ({"k_b": 0.3, "delta_b": 0.009, "delta_t": 0.03, "amplitude": 0.005}, "ill-conditioned"),
        ({"amplitude": -0.2}, "outside the domain N: end-effector out of reach of links 1-2"),
        ({"x_c": 0.3, "amplitude": 0.0}, "out of reach"),
        ({"k_b": 1.0, "k_t": 1.0, "T_r": 1e3, "tolerance": 1e-13}, "work limit"),
    ],
)
def test_infeasible_designs_fail_with_the_condition(zd, params, expected):
    params = dict(params)
    tolerance = params.pop("tolerance", None)
    with pytest.raises(FMUError, match=expected):
        zd.run(params, params.get("T_r", 0.4579), ["J1"], tolerance)
    assert zd.run({"k_b": 0.3, "k_t": 0.2}, 0.4579, ["J1"])[0] == pytest.approx(
        3.589243171240024, rel=1e-6
    )


def test_mechanism_rejects_unreachable_start_and_leaving_the_domain(mech):
    with pytest.raises(FMUError, match=r"x_start, y_start\) = \(0.2, 0.175\) is outside the reach"):
        mech.start(plant_params(chi0=(0.2, 0.175)))
    mech.start(plant_params())
    mech.set(["u"], [1.0])  # a large torque drives dyad A-C-D into its dead point
    with pytest.raises(
        FMUError, match=r"leaves the minimal-form domain N: dyad A-C-D near singular"
    ):
        for _ in range(100):
            mech.step(0.01)
    with pytest.raises(FMUError, match="DoStep is not allowed in Error"):
        mech.step(0.01)
    mech.start(plant_params())
    mech.step(0.01)
    assert np.all(np.isfinite(mech.get(["x", "y", "E"])))


def test_fixed_parameter_refused_after_initialisation_tunable_accepted(mech):
    mech.start(plant_params())
    with pytest.raises(FMUError, match="delta_b is a fixed parameter"):
        mech.set(["delta_b"], [0.03])
    with pytest.raises(FMUError, match="x is an output and cannot be set"):
        mech.set(["x"], [0.0])

    def x_after(retune: bool) -> float:
        mech.start(plant_params())
        mech.step(0.05)
        if retune:
            mech.set(["k_b"], [0.5])  # tunable: the stiffness changes between steps
        mech.step(0.05)
        return mech.get(["x"])[0]

    assert abs(x_after(True) - x_after(False)) > 1e-6


def test_no_memory_growth_over_10000_reset_cycles(zd):
    def rss_kib() -> int:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * 4

    for _ in range(500):
        zd.run({"k_b": 0.2, "k_t": 0.05}, 0.4579, ["J1"])
    before = rss_kib()
    for i in range(10_000):
        zd.run({"k_b": 0.1 + 1e-5 * i, "k_t": 0.05}, 0.4579, ["J1"])
    growth = rss_kib() - before
    assert growth < 256, f"resident memory grew by {growth} KiB over 10000 cycles"


# ------------------------------------------------------------------ packaging


@pytest.mark.parametrize("name", ["Mechanism", "ZeroDynamics"])
def test_fmu_validates_and_is_self_contained(name, tmp_path):
    import subprocess
    import zipfile

    from fmpy.validation import validate_fmu

    from pipeline.paths import fmu_path

    path = fmu_path(name)
    assert validate_fmu(str(path)) == []
    zipfile.ZipFile(path).extractall(tmp_path)
    so = tmp_path / "binaries" / "linux64" / f"{name}.so"
    libs = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    needed = sorted(line.split()[0] for line in libs.splitlines() if "=>" in line)
    assert needed == ["libc.so.6", "libm.so.6"], libs
    nm = subprocess.run(
        ["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True
    ).stdout
    exported = [line.split()[-1] for line in nm.splitlines() if line.strip()]
    assert exported and all(sym.startswith("fmi2") for sym in exported), exported
    assert (tmp_path / "documentation" / "index.html").read_text().count("<tr>") > 20
