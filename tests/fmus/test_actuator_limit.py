"""The Mechanism FMU's actuator limit (issue 21): the fixed parameter `u_max` clips the torque
applied to the plant to [-u_max, u_max] (0, the default, is no limit), and the outputs
`u_applied` (the torque applied over the last communication step), `t_saturated` (the time
the demanded |u| exceeded u_max) and `u_energy` (the integral of u_applied^2), both exact
sums over the held input's communication steps.

Checked: a binding limit drives the plant exactly as the limit itself does (bitwise); the
three outputs against independent Python sums over a run with varying u and varying step
lengths (1e-12 relative); no limit is the plant of old bit for bit (numbers of commit
97d5b84, before the limit, copied here, against the build with the old integrator; the
shipped build integrates with ERK since, and agrees to 1e-7); bad values are errors that
name u_max.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmu_files import built, reference_build

from pipeline.fmi.fmu import FMU, FMUError

STATE = ["x", "y", "xdot", "ydot", "q1", "q2", "q3", "q4", "E"]
LIMIT = ["u_applied", "t_saturated", "u_energy"]
DESIGN = {"k_b": 0.128323}

# x, y, xdot, ydot, q1..q4, E after 300 steps of 1 ms of u_k = 0.01 sin(2 pi (k + 1/2) h / 0.4)
# with k_b = 0.128323, from the Mechanism FMU of commit 97d5b84 (FMI 2; the FMI 3 build is
# the same), before the actuator limit existed
BEFORE_THE_LIMIT = [
    "-0x1.df17383c3e6dep-6",
    "0x1.463d55d99957cp-3",
    "-0x1.4e1c0894ef3a1p-7",
    "-0x1.9f06390a7e856p-4",
    "0x1.5c891308c0c3ap+1",
    "-0x1.6934fe58db1e2p+1",
    "-0x1.a25493c6788fap-2",
    "-0x1.2f000bbbb45dep+0",
    "0x1.3baa3b6399c56p-11",
]


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def plant(request):
    inst = FMU(built("Mechanism", request.param)).instantiate()
    yield inst
    inst.close()


def test_u_max_and_the_new_outputs_are_declared():
    fmu = FMU(built("Mechanism", 2))
    md = {v.name: v for v in fmu.model_description.modelVariables}
    u_max = md["u_max"]
    assert (u_max.causality, u_max.variability) == ("parameter", "fixed")
    assert float(u_max.start) == 0.0 and (float(u_max.min), float(u_max.max)) == (0.0, 1e4)
    assert u_max.unit == "N.m"
    units = {"u_applied": "N.m", "t_saturated": "s", "u_energy": "N2.m2.s"}
    for name, unit in units.items():
        assert md[name].causality == "output" and md[name].unit == unit


def sine_run(inst, params, n=300, h=1e-3):
    inst.start({**DESIGN, **params})
    for k in range(n):
        inst.set(["u"], [0.01 * math.sin(2 * math.pi * (k + 0.5) * h / 0.4)])
        inst.step(h)
    return inst.get(STATE + LIMIT)


@pytest.mark.parametrize("params", [{}, {"u_max": 0.0}], ids=["default", "u_max=0"])
def test_no_limit_is_the_plant_of_old_bit_for_bit(params):
    """The plant of old: the build with its integrator (CVODE Adams, the reference build of
    tests/fmus/test_closed_loop_step.py)."""
    inst = FMU(reference_build("Mechanism")).instantiate()
    try:
        out = sine_run(inst, params)
    finally:
        inst.close()
    assert [float(v).hex() for v in out[: len(STATE)]] == BEFORE_THE_LIMIT
    applied, saturated, energy = out[len(STATE) :]
    assert applied == 0.01 * math.sin(2 * math.pi * 299.5e-3 / 0.4)  # the last step's u
    assert saturated == 0.0
    assert energy > 0.0


def test_no_limit_in_the_shipped_build(plant):
    """u_max = 0 and u_max unset: the same run bit for bit; and the plant of old to its
    integrator's accuracy (the shipped ERK is the closer to SciPy, test_closed_loop_step)."""
    default, zero = sine_run(plant, {}), sine_run(plant, {"u_max": 0.0})
    np.testing.assert_array_equal(default, zero)
    old = np.array([float.fromhex(v) for v in BEFORE_THE_LIMIT])
    np.testing.assert_allclose(default[: len(STATE)], old, rtol=1e-7, atol=0)


def constant_run(inst, params, u, n=200, h=1e-3):
    inst.start({**DESIGN, **params})
    inst.set(["u"], [u])
    rows = [inst.get(STATE + LIMIT)]
    for _ in range(n):
        inst.step(h)
        rows.append(inst.get(STATE + LIMIT))
    return np.array(rows)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_binding_limit_drives_the_plant_as_the_limit_itself(plant, sign):
    """u = 0.05 (and -0.05) against u_max = 0.004: the plant moves as under u = +-0.004,
    bitwise, whether that torque comes with the limit or without it."""
    u_max = 0.004
    limited = constant_run(plant, {"u_max": u_max}, sign * 0.05)
    at_limit = constant_run(plant, {"u_max": u_max}, sign * u_max)
    unlimited = constant_run(plant, {}, sign * u_max)
    s = len(STATE)
    np.testing.assert_array_equal(limited[:, :s], at_limit[:, :s])
    np.testing.assert_array_equal(limited[:, :s], unlimited[:, :s])
    assert np.ptp(limited[:, 0]) > 1e-3  # it moves
    # from the first step on (at t = 0: the clipped u of the initialisation, 0 here)
    assert limited[0, s] == 0.0 and np.all(limited[1:, s] == sign * u_max)
    # t_saturated: every step, 1 ms each; at the limit itself |u| does not exceed it
    np.testing.assert_allclose(limited[:, s + 1], np.arange(201) * 1e-3, rtol=1e-12, atol=0)
    assert np.all(at_limit[:, s + 1] == 0.0) and np.all(unlimited[:, s + 1] == 0.0)
    np.testing.assert_array_equal(limited[:, s + 2], at_limit[:, s + 2])
    np.testing.assert_array_equal(limited[:, s + 2], unlimited[:, s + 2])
    np.testing.assert_allclose(limited[:, s + 2], u_max**2 * np.arange(201) * 1e-3, rtol=1e-12)


def test_the_sums_against_python_over_varying_u_and_steps(plant):
    """u varies every step around the limit, the steps vary between 0.3 and 1.7 ms: at every
    communication point u_applied is the clipped u of the last step, t_saturated the sum of
    the steps with |u| > u_max, u_energy the sum of u_applied^2 h; they describe [0, t] only
    (setting the next u changes none of them until the step)."""
    rng = np.random.default_rng(21)
    u_max = 0.006
    plant.start({**DESIGN, "u_max": u_max})
    u0 = 0.0
    got = [plant.get(LIMIT)]
    want = [(u0, 0.0, 0.0)]
    t_sat = energy = 0.0
    t = 0.0
    for _ in range(400):
        u = float(rng.uniform(-0.012, 0.012))
        h = float(rng.uniform(0.3e-3, 1.7e-3))
        plant.set(["u"], [u])
        # the outputs are still those of [0, t]
        np.testing.assert_array_equal(plant.get(LIMIT), got[-1])
        plant.step(h)
        applied = min(max(u, -u_max), u_max)
        dt = (t + h) - t  # the step as the FMU's time represents it
        t += h
        t_sat += dt if abs(u) > u_max else 0.0
        energy += applied * applied * dt
        got.append(plant.get(LIMIT))
        want.append((applied, t_sat, energy))
    got, want = np.array(got), np.array(want)
    np.testing.assert_array_equal(got[:, 0], want[:, 0])
    np.testing.assert_allclose(got[:, 1], want[:, 1], rtol=1e-12, atol=0)
    np.testing.assert_allclose(got[:, 2], want[:, 2], rtol=1e-12, atol=0)
    assert 0.2 * t < t_sat < 0.8 * t  # both sides of the limit are exercised


def test_the_limit_and_the_clipped_input_drive_the_same_plant(plant):
    """Driven by u and by u clipped (no limit): the same motion to the integrator's accuracy
    (not bitwise: the integrator restarts where an input changes, and consecutive clipped
    values are equal where u is not)."""
    rng = np.random.default_rng(5)
    us = rng.uniform(-0.01, 0.01, 300)
    runs = []
    for params, values in (({"u_max": 0.005}, us), ({}, np.clip(us, -0.005, 0.005))):
        plant.start({**DESIGN, **params})
        rows = []
        for u in values:
            plant.set(["u"], [float(u)])
            plant.step(1e-3)
            rows.append(plant.get(STATE + LIMIT))
        runs.append(np.array(rows))
    limited, clipped = runs
    s = len(STATE)
    scale = np.max(np.abs(clipped[:, :4]), axis=0)
    assert np.max(np.abs(limited[:, :4] - clipped[:, :4]) / scale) < 1e-8
    np.testing.assert_array_equal(limited[:, s], clipped[:, s])
    np.testing.assert_allclose(limited[:, s + 2], clipped[:, s + 2], rtol=1e-13)
    assert limited[-1, s + 1] > 0.1 and clipped[-1, s + 1] == 0.0


@pytest.mark.parametrize("value", [-1.0, -5e-324, math.nan, math.inf, -math.inf, 2e4])
def test_a_bad_u_max_is_an_error_that_names_it(plant, value):
    with pytest.raises(FMUError, match="u_max") as err:
        plant.start({"u_max": value})
    assert err.value.category == "badParameter"
    text = str(err.value)
    assert "not a finite number" in text or "outside the allowed range [0, 10000] N.m" in text
    # the instance works again
    plant.start({"u_max": 0.01})
    plant.step(1e-3)


def test_u_max_is_fixed_after_initialisation(plant):
    plant.start({"u_max": 0.01})
    with pytest.raises(FMUError, match="u_max is a fixed parameter") as err:
        plant.set(["u_max"], [0.02])
    assert err.value.category == "badCallSequence"


def test_a_limited_controller_torque_in_the_closed_loop():
    """The closed loop of the study with the torque limited below the controller's peak
    (0.0674 N.m from the perturbed start): it saturates at the start and still converges."""
    from pipeline.cosim.closed_loop import ClosedLoop, controller_parameters

    design = {"k_b": 0.128323, "k_t": 0.0, "delta_b": 0.02, "delta_t": 0.02}
    settings = {"r_y": 0.175, "x_start": -0.0235, "Qc_I": 100.0, "Qc_e": 500.0,
                "Qc_edot": 100.0, "Rc": 1.0}  # fmt: skip
    start = (-0.0215, 0.176, 0.0, 0.0)
    loop = ClosedLoop(built("Mechanism", 2), built("OrbitalStabilizer", 2))
    try:
        cparams = controller_parameters(design, settings)
        free = loop.simulate(design, cparams, start, 5 * 0.4558305, 1e-3)
        limited = loop.simulate({**design, "u_max": 0.04}, cparams, start, 5 * 0.4558305, 1e-3)
    finally:
        loop.close()
    assert free.ok and limited.ok, (free.failure, limited.failure)
    assert np.max(np.abs(free.series["u"])) > 0.06
    assert limited.series["dist"][-1] < 5e-3
    assert not np.array_equal(free.series["x"], limited.series["x"])
