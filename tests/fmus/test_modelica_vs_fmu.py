"""The Modelica library (rumoca, pipeline/crosstools/modelica.py) against the C FMUs: every model
that can be simulated, at its experiment (the examples' designs) and at other designs, and the
domain checks (the same condition ends both runs at the same point).

Two independent implementations: the Modelica Mechanism is the constrained index-3 DAE in the
four joint angles (rumoca reduces the index itself), MechanismMinimalForm and the C FMU the
minimal form in (x, y); the Modelica ZeroDynamics is written from the library's functions.
rumoca runs BDF at rtol 1e-12, atol 1e-14; the FMUs CVODE at rtol 1e-12. The FMU is given
every parameter the model declares (the model's values), so a default that drifted would show.

Tolerance 1e-6, relative to each signal's peak over the run (max_t |a - b| / max_t |a|).
Measured: the unforced mechanism 8.2e-9 (DAE, E) and 1.3e-8 (minimal form, ydot); under the
test torque 1.7e-7 (E; the FMU holds u over 1e-4 s steps at their midpoint values, an O(h^2)
error: 1.7e-5 at 1e-3 s); the zero dynamics 2.0e-10 (accuracy).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import rumoca
from fmu_files import built

from pipeline.crosstools import modelica as mo
from pipeline.fmi.fmu import FMU, FMUError

TOL = 1e-6
K_B_OPT = 0.12832292992290736
BY_MODEL = {c.model: c for c in mo.FMU_COMPARISONS}
# the FMUs' default rest angles, for runs that move the stroke centre or the geometry (the
# library's defaults follow them, the FMUs' do not)
FMU_REST = {"theta4_rest": -1.7122506063179996, "q4_rest": -0.7929773792348672}


def check(comparison: mo.FmuComparison, params=None, **kwargs) -> mo.ComparisonResult:
    result = mo.compare_with_fmu(comparison, built(comparison.fmu, 2), params, **kwargs)
    deviation, name = result.worst
    assert deviation <= TOL, f"{comparison.model}, {name}: {deviation:.3g}"
    return result


@pytest.mark.parametrize("comparison", mo.FMU_COMPARISONS, ids=lambda c: c.model)
def test_every_simulable_model_agrees_with_its_fmu(comparison):
    result = check(comparison)
    exp = mo.experiment(comparison.model)
    assert exp is not None and result.modelica.time[-1] == pytest.approx(exp.stop, abs=1e-12)
    assert len(result.deviations) >= 9  # every output of the FMU that the model has
    if comparison.fmu == "Mechanism":
        assert np.ptp(result.fmu["x"]) > 1e-3  # it moves
        assert result.fmu_parameters["k_b"] == 0.3 and result.fmu_parameters["x_start"] == -0.0105
        if comparison.torque:
            assert np.ptp(result.fmu["E"]) > 5e-4  # the torque does work
    else:
        assert result.fmu["J1"][-1] > 0.01


@pytest.mark.parametrize(
    "model", ["Examples.MechanismUnforced", "Examples.MechanismMinimalFormUnforced"]
)
def test_mechanism_at_the_optimum_with_a_start_velocity(model):
    params = {"k_b": K_B_OPT, "k_t": 0.0, "x_start": -0.0235, "y_start": 0.176, "ydot_start": -0.01}
    check(BY_MODEL[model], params)


@pytest.mark.parametrize(
    "params",
    [
        {"k_b": 0.05, "k_t": 0.08},
        # another geometry, inertia and stroke: every shared parameter reaches both sides
        {"k_b": 0.2, "k_t": 0.05, "A_x": -0.185, "l_3": 0.055, "m_2": 0.2, "Jc_4_ref": 8e-4,
         "x_c": -0.011, "r_y": 0.176, "amplitude": -0.008, "T_r": 0.4, **FMU_REST},
    ],
    ids=["springs", "geometry"],
)  # fmt: skip
def test_zero_dynamics_at_other_designs(params):
    period = params.get("T_r", 0.4579)
    result = check(BY_MODEL["ZeroDynamics"], params, t_end=period, dt=period / 100)
    assert result.fmu_parameters["l_3"] == params.get("l_3", 0.052)


def test_zero_dynamics_rest_angles_follow_the_stroke_centre():
    """With its default rest angles the library's ZeroDynamics has its equilibrium at x_c,
    wherever x_c is; the FMU's rest angles are numbers for the default x_c."""
    run = mo.simulate("ZeroDynamics", 1e-3, 1e-3, {"x_c": -0.009, "r_y": 0.177})
    assert run["x0"][0] == pytest.approx(-0.009, abs=1e-12)
    fmu = FMU(built("ZeroDynamics", 2)).instantiate()
    x0 = fmu.run({"x_c": -0.009, "r_y": 0.177}, 1e-3, ["x0"])[0]
    fmu.close()
    assert abs(x0 - -0.009) > 1e-4


# ---------------------------------------------------------------------------------------
# the domain checks: the same condition stops both


def failure(run) -> str:
    with pytest.raises((rumoca.SimulationError, RuntimeError, FMUError)) as err:
        run()
    return str(err.value)


def test_zero_dynamics_leaving_the_domain_stops_both_at_the_dead_point():
    """Both reject the design where |sin q2| falls below 0.02: Modelica at the crossing (its
    assert), the FMU at the end of the internal step that crossed it, naming the exact
    minimum of |sin q2| over the x the orbit swept."""
    params = {"k_b": 0.2, "delta_b": 0.01, "delta_t": 0.01}
    message_mo = failure(lambda: mo.simulate("ZeroDynamics", 0.4579, 0.004579, params))
    fmu = FMU(built("ZeroDynamics", 2)).instantiate()
    message_fmu = failure(lambda: fmu.run(params, 0.4579, ["J1"]))
    fmu.close()
    for message in (message_mo, message_fmu):
        assert "dyad A-C-D near its dead point at x = -0.0370" in message
    assert "|sin q2| < dyad_margin_min = 0.02" in message_mo
    found = re.search(r"\|sin q2\| = ([0-9.]+) < dyad_margin_min = 0.02", message_fmu)
    sin_q2 = float(found.group(1))
    assert 0.0 < sin_q2 < 0.02
    t_mo = float(re.search(r"assert failed at t=([0-9.]+)", message_mo).group(1))
    t_fmu = float(re.search(r"failed at t = ([0-9.]+)", message_fmu).group(1))
    x_mo = float(re.search(r"at x = ([-0-9.e]+):", message_mo).group(1))
    x_fmu = float(re.search(r"at x = ([-0-9.e]+):", message_fmu).group(1))
    # measured: t 0.111282555 (Modelica) and 0.111652792 (FMU), x 5e-6 m apart
    assert t_mo <= t_fmu < t_mo + 1e-3
    assert x_fmu <= x_mo and x_mo - x_fmu < 2e-5


@pytest.mark.parametrize(
    "model", ["Examples.MechanismTestTorque", "Examples.MechanismMinimalFormTestTorque"]
)
def test_plant_driven_into_the_dead_point_stops_both_at_the_same_point(model):
    """The test torque at 100 times its amplitude (1 N.m) drives the dyad A-C-D into its dead
    point: both runs end where |sin q2| = 0.02, at the same (x, y)."""
    plant = {"k_b": 0.1283, "k_t": 0.0, "x_start": -0.0235, "y_start": 0.175}
    torque = {"u_amplitude": 1.0, "u_period": 0.4}

    def run_mo():
        mo.simulate(model, 0.1, 0.001, plant, component="mechanism", top_params=torque)

    message_mo = failure(run_mo)
    fmu = FMU(built("Mechanism", 2)).instantiate()
    fmu.start(plant, 1e-12)

    def run_fmu():
        for k in range(10_000):
            fmu.set(["u"], [np.sin(2 * np.pi * (k + 0.5) * 1e-5 / 0.4)])
            fmu.step(1e-5)

    message_fmu = failure(run_fmu)
    fmu.close()
    pattern = r"\(x, y\) = \(([-0-9.e]+), ([-0-9.e]+)\) leaves the minimal-form domain N"
    points = [np.array(re.search(pattern, m).groups(), float) for m in (message_mo, message_fmu)]
    assert "dyad A-C-D near singular" in message_mo and "|sin q2| < 0.02" in message_mo
    assert "dyad A-C-D near singular" in message_fmu
    np.testing.assert_allclose(points[0], points[1], rtol=0, atol=1e-6)


@pytest.mark.parametrize(
    ("params", "fmu_message"),
    [
        (
            {"k_b": 0.3, "delta_b": 0.009, "delta_t": 0.03, "amplitude": 0.005},
            "ill-conditioned design: the orbit runs away",
        ),
        ({"amplitude": -0.2}, "outside the domain N: end-effector out of reach of links 1-2"),
        ({"x_c": 0.3, "amplitude": 0.0, **FMU_REST}, "out of reach"),
    ],
    ids=["alpha-zero", "start-out-of-reach", "centre-out-of-reach"],
)
def test_infeasible_zero_dynamics_fails_in_both(params, fmu_message):
    """Where the FMU rejects a design, the Modelica run does not complete either. rumoca
    0.10.2 does not pass every assert's message on: near alpha = 0 its sampler fails before
    the alpha assert is located, and an assert inside a function reports only "function
    assertion failed" (or the NaN it guards against comes first)."""
    failure(lambda: mo.simulate("ZeroDynamics", 0.4579, 0.004579, params))
    fmu = FMU(built("ZeroDynamics", 2)).instantiate()
    assert fmu_message in failure(lambda: fmu.run(params, 0.4579, ["J1"]))
    fmu.close()


@pytest.mark.parametrize(
    "model", ["Examples.MechanismTestTorque", "Examples.MechanismMinimalFormTestTorque"]
)
def test_the_actuator_limit_agrees_with_the_fmu(model):
    """The test torque (amplitude 0.01 N.m) against the limit u_max = 0.006: both clip it
    (Modelica the continuous torque, the FMU the torque held over 1e-4 s steps at their
    midpoint values). The motion and u_energy to TOL; t_saturated to the hold (the FMU counts
    whole steps: at most one step off at each of the crossings of |u| = u_max)."""
    params = {"u_max": 0.006}
    result = mo.compare_with_fmu(BY_MODEL[model], built("Mechanism", 2), params)
    deviations = dict(result.deviations)
    t_sat_fmu, t_sat_mo = result.fmu["t_saturated"], result.modelica["t_saturated"]
    del deviations["t_saturated"]
    worst = max(deviations, key=deviations.__getitem__)
    assert deviations[worst] <= TOL, f"{worst}: {deviations[worst]:.3g}"
    assert "u_energy" in deviations and "x" in deviations
    # |sin| > 0.6 over a fraction 1 - 2 asin(0.6) / pi of each half period: 1 s is five of
    # them, with ten crossings of |u| = u_max
    exact = 1.0 - 2.0 * np.arcsin(0.6) / np.pi
    assert t_sat_mo[-1] == pytest.approx(exact, abs=1e-6)
    assert np.max(np.abs(t_sat_fmu - t_sat_mo)) <= 10 * mo.TORQUE_HOLD_STEP
    assert t_sat_fmu[-1] == pytest.approx(exact, abs=10 * mo.TORQUE_HOLD_STEP)
    assert t_sat_fmu[-1] > 0.3
