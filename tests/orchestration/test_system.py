"""pipeline/cosim/system.py: the System is checked against the FMUs' model descriptions, and the
Master runs it like the loops it replaced.

The two reference loops below are the project's previous master loops, kept verbatim in
algorithm: `old_gauss_seidel` was `pipeline.cosim.closed_loop.ClosedLoop.simulate`,
`old_jacobi` was `pipeline.cosim.ecos.fmpy_jacobi_loop` (and, at the same exchange,
`pipeline.cosim.ssp.simulate`). The Master must reproduce them bitwise (measured: every
signal identical; the Jacobi loop summed its time as t += h, the Master records k h, which
differ by 8e-16 s).
"""

from __future__ import annotations

import numpy as np
import pytest
from fmu_files import built

from pipeline.cosim.closed_loop import closed_loop_system
from pipeline.cosim.system import Connection, InvalidSystem, Master, System, component
from pipeline.fmi.fmu import FMU, FMUError

DESIGN = {"k_b": 0.12832292992290736, "k_t": 0.0, "delta_b": 0.02, "delta_t": 0.02}
START = {"x_start": -0.02, "y_start": 0.176, "xdot_start": 0.0, "ydot_start": 0.0}
MEASURED = ["x", "y", "xdot", "ydot"]
PLANT_OUT = [*MEASURED, "q1", "q2", "q3", "q4"]
CONTROLLER_OUT = ["u", "e", "edot", "I", "phase", "dist", "tau_0", "v", "x_orbit", "xdot_orbit"]


@pytest.fixture(scope="module")
def fmus() -> tuple[FMU, FMU]:
    return FMU(built("Mechanism", 2)), FMU(built("OrbitalStabilizer", 2))


@pytest.fixture(scope="module")
def loop(fmus):
    plant, controller = fmus
    return closed_loop_system(plant, controller, {**DESIGN, **START}, DESIGN)


def old_gauss_seidel(plant: FMU, controller: FMU, t_end: float, h: float) -> np.ndarray:
    p, c = plant.instantiate("plant"), controller.instantiate("controller")
    p.start({**DESIGN, **START}, 1e-10)
    c.start(DESIGN)
    rows = []
    n = round(t_end / h)
    for k in range(n + 1):
        meas = p.get(PLANT_OUT)
        c.set(MEASURED, meas[:4])
        ctrl = c.get(CONTROLLER_OUT)
        rows.append(np.concatenate([[k * h], meas, ctrl]))
        if k == n:
            break
        p.set(["u"], [ctrl[0]])
        p.step(h)
        c.step(h)
    p.close()
    c.close()
    return np.array(rows)


def old_jacobi(plant: FMU, controller: FMU, t_end: float, h: float) -> np.ndarray:
    p, c = plant.instantiate("plant"), controller.instantiate("controller")
    p.start({**DESIGN, **START})
    c.start(DESIGN)
    c.set(MEASURED, p.get(MEASURED))
    u = float(c.get(["u"])[0])
    p.set(["u"], [u])
    rows = [[0.0, *p.get(MEASURED), u]]
    t = 0.0
    for _ in range(round(t_end / h)):
        p.step(h)
        c.step(h)
        t += h
        u = float(c.get(["u"])[0])
        measured = p.get(MEASURED)
        c.set(MEASURED, measured)
        p.set(["u"], [u])
        rows.append([t, *measured, u])
    p.close()
    c.close()
    return np.array(rows)


# ------------------------------------------------------------------ the System's checks


def test_connections_parse_and_print():
    c = Connection.parse(" plant.xdot ->controller.xdot ")
    assert (c.source, c.output, c.target, c.input) == ("plant", "xdot", "controller", "xdot")
    assert str(c) == "plant.xdot -> controller.xdot"
    with pytest.raises(InvalidSystem, match="is not of the form 'a.y -> b.u'"):
        Connection.parse("plant.x => controller.x")


def test_the_closed_loop_connections_come_from_the_model_descriptions(loop):
    assert [str(c) for c in loop.connections] == [
        *(f"plant.{m} -> controller.{m}" for m in MEASURED),
        "controller.u -> plant.u",
    ]
    assert loop.inputs("controller") == MEASURED == loop.outputs("plant")
    assert loop.connectors("plant") == ["u", *PLANT_OUT]
    assert loop.source("plant", "u") == ("controller", "u")
    assert loop.source("plant", "x") is None


@pytest.mark.parametrize(
    "connection, message",
    [
        ("plant.ydot2 -> controller.ydot",
         "connection plant.ydot2 -> controller.ydot: plant \\(Mechanism.fmu\\) has no output "
         "'ydot2'; its outputs: x, y, xdot, ydot, q1, q2, q3, q4, E, u_applied, t_saturated, "
         "u_energy$"),
        ("controller.u -> plant.x", "plant \\(Mechanism.fmu\\) has no input 'x'; its inputs: u$"),
        ("plant.x -> controller.xdot", "unit 'm' to unit 'm/s'"),
        ("plant.x -> observer.x", "no component 'observer'; the system has: plant, controller"),
        ("plant.y -> controller.x", "controller.x is fed twice: plant.x -> controller.x and "
         "plant.y -> controller.x"),
    ],
)  # fmt: skip
def test_a_connection_the_fmus_do_not_have_is_refused(fmus, connection, message):
    plant, controller = fmus
    comps = [component("plant", plant), component("controller", controller)]
    with pytest.raises(InvalidSystem, match=message):
        System("s", comps, ["plant.x -> controller.x", connection])


def test_parameters_and_records_are_checked(fmus):
    plant, controller = fmus
    with pytest.raises(InvalidSystem, match="has no parameter 'Jc_5'; its parameters: k_b, k_t,"):
        System("s", [component("plant", plant, {"Jc_5": 1.0})], [])
    with pytest.raises(InvalidSystem, match="record plant.tau: plant .* has no output or input"):
        System("s", [component("plant", plant)], [], ["plant.tau"])
    system = System("s", [component("plant", plant, {"Jc_2": 2e-3})], [], ["plant.x"])
    values = system.components["plant"].values({"k_b": 0.2})
    assert values["Jc_2"] == 2e-3 and values["k_b"] == 0.2
    assert values["Jc_1"] == plant.parameters["Jc_1"] and len(values) == len(plant.parameters)
    with Master(system) as master, pytest.raises(InvalidSystem, match="no parameter 'Jc_6'"):
        master.run(0.01, 1e-3, {"plant": {"Jc_6": 1.0}})
    with pytest.raises(ValueError, match="order 'newton' is not one of"):
        Master(system, order="newton")


# ------------------------------------------------------------------ the Master


def test_gauss_seidel_master_is_the_old_closed_loop_bitwise(fmus, loop):
    plant, controller = fmus
    old = old_gauss_seidel(plant, controller, 0.5, 1e-3)
    with Master(loop, "gauss-seidel") as master:
        new = master.run(0.5, 1e-3, tolerances={"plant": 1e-10})
    assert new.ok and new.order == "gauss-seidel" and new.step == 1e-3
    names = [
        "time",
        *(f"plant.{n}" for n in PLANT_OUT),
        *(f"controller.{n}" for n in CONTROLLER_OUT),
    ]
    assert list(new.series) == names
    np.testing.assert_array_equal(np.column_stack([new[n] for n in names]), old)


def test_jacobi_master_is_the_old_fmpy_loop_bitwise(fmus, loop):
    plant, controller = fmus
    old = old_jacobi(plant, controller, 0.5, 1e-3)
    system = loop.recording([f"plant.{n}" for n in [*MEASURED, "u"]])
    with Master(system, "jacobi") as master:
        new = master.run(0.5, 1e-3)
    got = np.column_stack([new[f"plant.{n}"] for n in [*MEASURED, "u"]])
    np.testing.assert_array_equal(got, old[:, 1:])
    np.testing.assert_allclose(new["time"], old[:, 0], rtol=0, atol=1e-15)
    # the two orders differ by the one-step delay of u, 0.054 of ydot's peak at 1 ms
    with Master(system, "gauss-seidel") as master:
        gs = master.run(0.5, 1e-3)
    assert gs["plant.u"][0] == new["plant.u"][0]  # the same initial exchange
    assert (
        1e-3
        < np.max(np.abs(gs["plant.ydot"] - new["plant.ydot"])) / np.max(np.abs(gs["plant.ydot"]))
        < 0.2
    )


@pytest.mark.parametrize("order", ["gauss-seidel", "jacobi"])
def test_initial_exchange_feeds_the_controller_the_plants_initial_state(fmus, loop, order):
    plant, controller = fmus
    c = controller.instantiate("check")
    c.start(DESIGN)
    c.set(MEASURED, list(START.values()))
    u0 = float(c.get(["u"])[0])
    c.close()
    system = loop.recording(["plant.u", "controller.x", "controller.y", "controller.u"])
    with Master(system, order) as master:
        result = master.run(0.01, 1e-3)
    assert result["controller.x"][0] == -0.02 and result["controller.y"][0] == 0.176
    assert result["controller.u"][0] == u0 == result["plant.u"][0]
    assert abs(u0) > 1e-3  # the plant starts off the orbit: the controller acts at once


def test_a_failure_is_recorded_with_the_fmus_message_and_time(fmus, loop):
    # a fast vertical start: the plant leaves its domain (|sin q4| < 0.02) at t = 0.03296 s
    leaving = {"plant": {"x_start": -0.0235, "y_start": 0.175, "ydot_start": 0.5}}
    with Master(loop, "gauss-seidel") as master:
        result = master.run(1.0, 1e-3, leaving)
        assert not result.ok and result.failed_component == "plant"
        assert result.failure_time == pytest.approx(0.032, abs=1e-12)
        assert "doStep from t = 0.032 failed" in result.failure
        assert "stopped at t = 0.0329649" in result.failure and "|sin q4| < 0.02" in result.failure
        # the rows before it are kept: t = 0 .. 0.032
        assert len(result["time"]) == 33 and result["time"][-1] == pytest.approx(0.032)
        assert np.all(np.isfinite(result["plant.q4"]))
        # the same instances run again (Reset) after the failure
        again = master.run(0.05, 1e-3)
        assert again.ok and len(again["time"]) == 51
    with Master(loop, raise_on_failure=True) as master:
        with pytest.raises(FMUError, match="leaves the minimal-form domain N"):
            master.run(1.0, 1e-3, leaving)


def test_a_failure_in_the_initial_exchange_leaves_an_empty_series(loop):
    # the controller refuses the plant's initial state: x = -0.033 m is outside its range
    with Master(loop) as master:
        result = master.run(0.1, 1e-3, {"plant": {"x_start": -0.033}})
    assert result.failed_component == "controller" and result.failure_time == 0.0
    assert "x = -0.033 is outside the controller's range" in result.failure
    assert list(result.series) == ["time", *(f"{c}.{v}" for c, v in loop.record)]
    assert all(len(v) == 0 for v in result.series.values())
