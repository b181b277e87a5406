"""The OrbitalStabilizer FMU against docs/case_study.md sec. 10, an independent SciPy design
of the same controller (tests/support/reference_stabilizer.py), and the closed loop with the
Mechanism FMU.

Reference values copied from docs/case_study.md sec. 10 (computed by an independent
continuous-time implementation); the printed digits set the tolerances.
"""

from __future__ import annotations

import numpy as np
import pytest
import reference_model as rm
import reference_stabilizer as rs

from pipeline.cosim.closed_loop import ClosedLoop, ClosedLoopResult
from pipeline.fmi.fmu import FMU, FMUError
from pipeline.paths import fmu_path

DESIGN = {"k_b": 0.128323, "k_t": 0.0, "delta_b": 0.02, "delta_t": 0.02}
# docs/case_study.md sec. 10: 2 mm in x, 1 mm in y from the orbit start
PERTURBED = (-0.0215, 0.176, 0.0, 0.0)
ON_ORBIT = (-0.0235, 0.175, 0.0, 0.0)

# docs/case_study.md sec. 10
SPEC_T_Q = 0.4558305
SPEC_T_TURN = 0.2279152
SPEC_X_TURN = -0.0045924
SPEC_DELTA_1 = 0.0189076
SPEC_DELTA_2 = 0.2539960
# phase: (t, x, xd, g_e, g_ed, g_v, alpha)
SPEC_TABLE = {
    0.0: (0.0, -0.0235, 0.0, 144.08479, 0.0, -5.4808256, -0.80614381),
    0.2: (0.0911661, -0.0160132, 0.1262338, -209.58453, 0.6311337, -4.2122419, -0.64801242),
    0.4: (0.1823322, -0.0061626, 0.0670539, -226.71459, -0.6986382, -3.4696858, -0.52441423),
}
SPEC_P0 = np.array(
    [
        [7.207902, 14.806330, -3.660831],
        [14.806330, 633.421930, 18.535235],
        [-3.660831, 18.535235, 16.966284],
    ]
)
SPEC_P_MIN_EIG = 3.336
SPEC_MULTIPLIERS = np.array([-0.025252 + 0.012843j, -0.025252 - 0.012843j, 0.049249])
SPEC_D_PERIOD_ENDS_CONTINUOUS = [1.8e-2, 8.2e-4, 3.4e-5, 1.0e-6, 2.7e-8]
SPEC_D_SETTLED_1MS = 1.95e-3
SPEC_PEAK_D_PERIOD5 = {2e-3: 5.8e-3, 1e-3: 2.9e-3, 5e-4: 1.4e-3}

P_NAMES = ["P_11", "P_12", "P_13", "P_22", "P_23", "P_33"]
P0_NAMES = ["P0_11", "P0_12", "P0_13", "P0_22", "P0_23", "P0_33"]
FLOQUET = [f"floquet_{i}_{part}" for i in (1, 2, 3) for part in ("re", "im")]
IU = np.triu_indices(3)


def _sym(p: np.ndarray) -> np.ndarray:
    return np.array([[p[0], p[1], p[2]], [p[1], p[3], p[4]], [p[2], p[4], p[5]]])


@pytest.fixture(scope="module")
def controller_fmu() -> FMU:
    return FMU(fmu_path("OrbitalStabilizer"))


@pytest.fixture(scope="module")
def controller(controller_fmu):
    inst = controller_fmu.instantiate()
    inst.start(DESIGN)
    yield inst
    inst.close()


@pytest.fixture(scope="module")
def scipy_design() -> rs.StabilizerDesign:
    return rs.design_stabilizer(rm.Design(DESIGN["k_b"], DESIGN["k_t"]))


@pytest.fixture(scope="module")
def loop(controller_fmu):
    cl = ClosedLoop(FMU(fmu_path("Mechanism")), controller_fmu)
    yield cl
    cl.close()


@pytest.fixture(scope="module")
def runs(loop) -> dict[tuple[str, float, bool], ClosedLoopResult]:
    """The closed-loop runs the tests look at, each computed once: 5 periods."""
    out = {}
    t_end = 5 * SPEC_T_Q
    for h in (2e-3, 1e-3, 5e-4, 2.5e-4):
        out[("perturbed", h, False)] = loop.simulate(DESIGN, DESIGN, PERTURBED, t_end, h)
    for h in (1e-3, 2.5e-4):
        out[("perturbed", h, True)] = loop.simulate(
            DESIGN, DESIGN, PERTURBED, t_end, h, predict_half_step=True
        )
    out[("on_orbit", 1e-4, True)] = loop.simulate(
        DESIGN, DESIGN, ON_ORBIT, 2 * SPEC_T_Q, 1e-4, predict_half_step=True
    )
    return out


def evaluate(inst, state) -> dict[str, float]:
    names = ["u", "phase", "dist", "I", "e", "g_e", "g_edot", "g_v", "alpha", *P_NAMES]
    inst.set(["x", "y", "xdot", "ydot"], list(state))
    return dict(zip(names, inst.get(names).tolist(), strict=True))


# ------------------------------------------- design values (docs/case_study.md sec. 10)


def test_orbit_period_turning_point_and_ranges(controller, scipy_design):
    t_q, t_turn, x_turn, d1, d2 = controller.get(["T_q", "t_turn", "x_turn", "Delta_1", "Delta_2"])
    # sec. 10 prints 7 digits: within half a unit of the last digit
    assert abs(t_q - SPEC_T_Q) < 5e-8
    assert abs(t_turn - SPEC_T_TURN) < 5e-8
    assert abs(x_turn - SPEC_X_TURN) < 5e-8
    assert abs(d1 - SPEC_DELTA_1) < 5e-8
    assert abs(d2 - SPEC_DELTA_2) < 5e-7
    # the independent SciPy orbit (solve_ivp events) to 1e-9 relative
    assert t_q == pytest.approx(scipy_design.T, rel=1e-9)
    assert t_turn == pytest.approx(scipy_design.t_turn, rel=1e-9)
    assert x_turn == pytest.approx(scipy_design.x_turn, rel=1e-9)
    assert d1 == pytest.approx(scipy_design.delta_1, rel=1e-9)
    assert d2 == pytest.approx(scipy_design.delta_2, rel=1e-9)
    # the time-reversal symmetry of the zero dynamics: the turn is at half the period
    assert t_turn == pytest.approx(t_q / 2, rel=1e-9)


@pytest.mark.parametrize("phase", sorted(SPEC_TABLE))
def test_transverse_terms_table(controller, scipy_design, phase):
    t, x, xd, g_e, g_ed, g_v, alpha = SPEC_TABLE[phase]
    xo, vo = scipy_design.orbit(phase * scipy_design.T)
    assert xo == pytest.approx(x, abs=5e-8) and vo == pytest.approx(xd, abs=5e-8)
    out = evaluate(controller, (xo, rm.RY, vo, 0.0))
    assert out["phase"] == pytest.approx(phase, abs=1e-9)
    assert out["dist"] < 1e-9
    # sec. 10's 8 significant digits (g_ed in absolute terms: it vanishes at the turning points)
    assert out["g_e"] == pytest.approx(g_e, rel=5e-8)
    assert out["g_edot"] == pytest.approx(g_ed, abs=5e-8)
    assert out["g_v"] == pytest.approx(g_v, rel=5e-8)
    assert out["alpha"] == pytest.approx(alpha, rel=5e-8)
    # complex step (FMU) against finite differences of the independent model (SciPy)
    ref = rs.transverse_terms(rm.Design(DESIGN["k_b"], DESIGN["k_t"]), float(xo), float(vo))
    assert out["g_e"] == pytest.approx(ref["g_e"], rel=1e-9)
    assert out["g_edot"] == pytest.approx(ref["g_ed"], abs=1e-9)
    assert out["g_v"] == pytest.approx(ref["g_v"], rel=1e-10)
    assert out["alpha"] == pytest.approx(ref["alpha"], rel=1e-10)


def test_riccati_P0_residual_and_positive_definite(controller, scipy_design):
    p0 = _sym(controller.get(P0_NAMES))
    # sec. 10 prints 7 significant digits
    np.testing.assert_allclose(p0, SPEC_P0, rtol=1e-6, atol=0)
    residual, passes, p_min = controller.get(["riccati_residual", "riccati_passes", "P_min_eig"])
    assert residual <= 1e-9
    assert passes <= 8  # sec. 10: 5 passes to 1e-10
    assert p_min == pytest.approx(SPEC_P_MIN_EIG, abs=5e-4)
    assert p_min == pytest.approx(scipy_design.P_min_eig, rel=1e-6)
    np.testing.assert_allclose(p0, scipy_design.P0, rtol=1e-8)


def test_floquet_multipliers(controller, scipy_design):
    v = controller.get([*FLOQUET, "floquet_max_abs"])
    fmu = np.sort_complex(v[0:6:2] + 1j * v[1:6:2])
    np.testing.assert_allclose(fmu, np.sort_complex(SPEC_MULTIPLIERS), atol=1e-6)
    np.testing.assert_allclose(fmu, np.sort_complex(scipy_design.multipliers), atol=1e-9)
    assert v[-1] == pytest.approx(np.max(np.abs(fmu)), rel=1e-12)
    assert v[-1] < 1.0


@pytest.mark.parametrize("phase", [0.0, 0.1, 0.25, 0.5, 0.63, 0.9])
def test_P_against_scipy_at_phases(controller, scipy_design, phase):
    xo, vo = scipy_design.orbit(phase * scipy_design.T)
    out = evaluate(controller, (xo, rm.RY, vo, 0.0))
    p_fmu = _sym(np.array([out[n] for n in P_NAMES]))
    p_ref = scipy_design.P(out["phase"] * scipy_design.T)
    np.testing.assert_allclose(p_fmu, p_ref, rtol=1e-6, atol=1e-6 * np.max(np.abs(p_ref)))


# ------------------------------------------------------------------ the law off and on the orbit


@pytest.mark.parametrize(
    "state", [(-0.0215, 0.176, 0.0, 0.0), (-0.012, 0.1745, 0.1, 0.01), (-0.008, 0.175, -0.09, 0.0)]
)
def test_integral_and_distance_off_orbit(controller, scipy_design, state):
    out = evaluate(controller, state)
    design = rm.Design(DESIGN["k_b"], DESIGN["k_t"])
    xs = rm.XC + rm.AMP
    i_ref = rm.shiriaev_integral(design, state[0], state[2], xs, 0.0)
    assert out["I"] == pytest.approx(i_ref, abs=1e-9 * 0.127**2)
    assert out["e"] == pytest.approx(state[1] - rm.RY, abs=1e-15)
    assert out["dist"] == pytest.approx(scipy_design.distance(state[0], state[2]), rel=1e-7)


def test_on_the_orbit_u_is_the_feedforward_of_the_zero_dynamics(controller):
    """Fed the ZeroDynamics FMU's orbit, the controller sees zeta = 0 and returns tau_0."""
    zd = FMU(fmu_path("ZeroDynamics")).instantiate()
    tr = zd.trajectory(DESIGN, SPEC_T_Q, SPEC_T_Q / 200, ["x", "xdot", "tau"])
    zd.close()
    for x, xd, tau in zip(tr["x"], tr["xdot"], tr["tau"], strict=True):
        out = evaluate(controller, (x, rm.RY, xd, 0.0))
        assert abs(out["u"] - tau) < 1e-9
        assert out["dist"] < 1e-8
        assert abs(out["I"]) < 1e-10


def test_the_law_is_orbital_not_clocked(controller_fmu):
    """Same measured state, different controller times: the same u."""
    inst = controller_fmu.instantiate()
    inst.start(DESIGN)
    state = (-0.018, 0.1752, 0.05, -0.01)
    u0 = evaluate(inst, state)["u"]
    for _ in range(3):
        inst.step(0.1234)
        assert evaluate(inst, state)["u"] == u0
    inst.close()


# ------------------------------------------------------------------ the closed loop


def test_zero_perturbation_stays_on_the_orbit(runs, controller_fmu):
    # with a 0.1 ms step and the half-step prediction the hold leaves d ~ 1e-7 (at 0.25 ms
    # the offset is ~1e-6: it is second order in the step with the prediction)
    r = runs[("on_orbit", 1e-4, True)]
    assert r.ok, r.failure
    assert np.max(r.series["dist"]) < 1e-6
    assert np.max(np.abs(r.series["e"])) < 1e-8
    # the torque held over [t_k, t_k + h] is the feedforward tau of the ZeroDynamics FMU at
    # the middle of the hold interval (the law is evaluated half a step ahead)
    zd = FMU(fmu_path("ZeroDynamics")).instantiate()
    t_end = r.series["time"][-1]
    tr = zd.trajectory(DESIGN, t_end, r.step / 2, ["tau"])
    zd.close()
    assert np.max(np.abs(r.series["u"][:-1] - tr["tau"][1::2])) < 1e-6


def test_perturbed_start_converges_at_quarter_millisecond(runs):
    r = runs[("perturbed", 2.5e-4, False)]
    assert r.ok, r.failure
    d = r.at_period_ends("dist", 5)
    assert abs(r.series["e"][-1]) < 1e-5
    assert d[-1] < 1e-3
    # d shrinks period over period until it reaches the hold's offset, where it stays
    assert d[0] == pytest.approx(SPEC_D_PERIOD_ENDS_CONTINUOUS[0], rel=0.05)
    assert d[1] < d[0] / 10 and d[2] < d[1] / 2
    assert d[4] == pytest.approx(d[3], rel=0.02)
    # with the half-step prediction the offset is ~1000x smaller: d follows the continuous-time
    # reference of docs/case_study.md sec. 10 for three periods, then stays at the
    # (second-order) offset ~5e-7
    p = runs[("perturbed", 2.5e-4, True)]
    assert p.ok, p.failure
    dp = p.at_period_ends("dist", 5)
    np.testing.assert_allclose(dp[:3], SPEC_D_PERIOD_ENDS_CONTINUOUS[:3], rtol=0.05)
    assert np.all(dp[3:] < 1e-6) and np.all(dp[3:] > 1e-7), dp
    assert abs(p.series["e"][-1]) < 1e-7
    assert np.max(np.abs(p.series["u"])) == pytest.approx(0.0674, abs=1e-4)


def test_hold_offset_shrinks_with_the_step(runs):
    steps = (2e-3, 1e-3, 5e-4, 2.5e-4)
    d_end = [runs[("perturbed", h, False)].series["dist"][-1] for h in steps]
    assert all(runs[("perturbed", h, False)].ok for h in steps)
    assert np.all(np.diff(d_end) < 0), d_end
    # first order in the step: halving it halves the offset
    np.testing.assert_allclose(np.array(d_end[:-1]) / np.array(d_end[1:]), 2.0, rtol=0.05)
    assert d_end[1] == pytest.approx(SPEC_D_SETTLED_1MS, rel=0.03)
    for h, peak in SPEC_PEAK_D_PERIOD5.items():
        assert runs[("perturbed", h, False)].peak_in_period("dist", 5) == pytest.approx(
            peak, rel=0.04
        )


def test_half_step_prediction_reduces_the_offset_at_1ms(runs):
    plain = runs[("perturbed", 1e-3, False)].series["dist"][-1]
    predicted = runs[("perturbed", 1e-3, True)].series["dist"][-1]
    assert predicted < plain / 100


# ------------------------------------------------------------------ initialisation failures


@pytest.mark.parametrize(
    "parameters, message",
    [
        ({"k_b": 0.0, "k_t": 0.0}, "no centre: Omega = 0"),
        ({"x_start": 0.2}, "outside the domain N"),
        ({"x_start": -0.035}, "leaves the domain N"),
        ({"x_start": 0.0}, "reaches alpha = 0"),
        ({"x_start": -0.0125}, "is the centre x0"),
        ({"max_passes": 2}, "did not converge in max_passes = 2"),
        ({"Qc_e": 0.0}, "Qc_e = 0 must be > 0"),
    ],
)
def test_initialisation_failures_are_errors_with_a_message(controller_fmu, parameters, message):
    inst = controller_fmu.instantiate()
    with pytest.raises(FMUError, match="exitInitializationMode failed") as err:
        inst.start({**DESIGN, **parameters})
    assert message in str(err.value)
    # the instance works again after Reset
    inst.start(DESIGN)
    assert inst.get(["T_q"])[0] == pytest.approx(SPEC_T_Q, abs=5e-8)
    inst.close()


def test_controller_fmu_is_clean_under_valgrind():
    """The raw C driver fmus/tests/stabilizer_loop.c: designs with Reset, error paths, the
    prediction, FreeInstance; valgrind reports no error and no leak."""
    import subprocess
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "tools" / "valgrind_stabilizer.sh"
    run = subprocess.run(["bash", str(script)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "no errors, no leaks" in run.stdout
    u, t_q, errors = run.stdout.split()[:3]
    assert float(t_q) == pytest.approx(SPEC_T_Q, abs=5e-8)
    assert errors == "5"  # the five error paths, each an fmi2Error with a log line
    assert abs(float(u) + 0.0430) < 1e-3  # u at the perturbed start (cf. the closed loop)
