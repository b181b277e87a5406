"""pipeline/cosim/fast_loop.py: the FastMaster (the step loop in C) is the Master bitwise.

Every series (compared as bytes), the rows kept before a failure, the failure text (what the
FMU logged, through its Python logger called from inside the C loop), component and time;
over seeded random closed-loop runs in the design box with both FMI versions, both orders,
three steps, with and without the half-step prediction; runs that fail mid-way in each of the
ways the FMUs can (a plant doStep, a plant set, a controller doStep); a controller kept from
run to run (Master.start's `keep`) against a restarted one.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np
import pytest
from fmu_files import built

from pipeline.cosim import fast_loop
from pipeline.cosim.closed_loop import ClosedLoop, closed_loop_system
from pipeline.cosim.fast_loop import FastMaster
from pipeline.cosim.system import ORDERS, InvalidSystem, Master, System, SystemResult
from pipeline.fmi.fmu import FMUError

DESIGN = {"k_b": 0.128323, "k_t": 0.0, "delta_b": 0.02, "delta_t": 0.02}
CONTROLLER = {"r_y": 0.175, "x_start": -0.0235, "Qc_I": 100.0, "Qc_e": 500.0, "Qc_edot": 100.0,
              "Rc": 1.0}  # fmt: skip
T_Q = 0.4558305  # the default design's orbit period
TOLERANCES = {"plant": 1e-10}
STEPS = (2e-3, 1e-3, 5e-4)
RUNS = 30  # random runs per FMI version and order


def plant_at(design: Mapping[str, float], x: float, y: float, xdot: float = 0.0, ydot: float = 0.0):
    return {**design, "x_start": x, "y_start": y, "xdot_start": xdot, "ydot_start": ydot}


def assert_same(a: SystemResult, b: SystemResult) -> None:
    """Bitwise the same result (NaN-safe, -0.0 told from 0.0)."""
    assert list(a.series) == list(b.series)
    for key in a.series:
        assert a[key].shape == b[key].shape, key
        assert a[key].tobytes() == b[key].tobytes(), key
    assert (a.step, a.order) == (b.step, b.order)
    assert (a.failure, a.failed_component) == (b.failure, b.failed_component)
    assert a.failure_time == b.failure_time or (
        math.isnan(a.failure_time) and math.isnan(b.failure_time)
    )


@pytest.fixture(scope="module", autouse=True)
def library() -> None:
    assert fast_loop.LIBRARY.is_file(), f"{fast_loop.LIBRARY} is missing: run `make cosim`"


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def system(request) -> System:
    v = request.param
    return closed_loop_system(built("Mechanism", v), built("OrbitalStabilizer", v))


@pytest.fixture(scope="module", params=ORDERS)
def masters(request, system) -> Iterator[tuple[Master, FastMaster]]:
    with Master(system, request.param) as slow, FastMaster(system, request.param) as fast:
        yield slow, fast


def random_runs(seed: int) -> Iterator[tuple[dict, dict, float]]:
    """(plant, controller parameters, step): a design of the box, a start a few mm off the
    orbit's, the half-step prediction every other run."""
    rng = np.random.default_rng(seed)
    for i in range(RUNS):
        design = {
            "k_b": rng.uniform(0.0, 1.0),
            "k_t": rng.uniform(0.0, 1.0),
            "delta_b": rng.uniform(0.01, 0.03),
            "delta_t": rng.uniform(0.01, 0.03),
        }
        h = float(rng.choice(STEPS))
        x = -0.0235 + rng.uniform(-3e-3, 3e-3)
        y = 0.175 + rng.uniform(-3e-3, 3e-3)
        controller = {**design, **CONTROLLER}
        if i % 2:
            controller["delay_compensation"] = h / 2.0
        yield plant_at(design, x, y), controller, h


def test_fast_master_is_the_master_bitwise_over_random_runs(masters):
    slow, fast = masters
    seed = 2 * slow.system.components["plant"].fmu.fmi_version + ORDERS.index(slow.order)
    ran = rejected = failed = 0
    for plant, controller, h in random_runs(seed):
        parameters = {"plant": plant, "controller": controller}
        try:
            a = slow.run(T_Q, h, parameters, TOLERANCES)
        except FMUError as err:  # the controller has no design there: both refuse it alike
            with pytest.raises(FMUError) as refused:
                fast.run(T_Q, h, parameters, TOLERANCES)
            assert str(refused.value) == str(err)
            rejected += 1
            continue
        b = fast.run(T_Q, h, parameters, TOLERANCES)
        assert_same(a, b)
        ran += 1
        failed += not a.ok
    print(f"{slow.order}: {ran} runs bitwise the same ({failed} failed mid-way), {rejected} "
          "designs the controller refused")  # fmt: skip
    assert ran >= RUNS // 2


FAILURES = {  # start -> (failing component in gauss-seidel, in jacobi, what the message says)
    "plant doStep": (
        plant_at(DESIGN, -0.0235, 0.175, ydot=0.5),
        "plant",
        "plant",
        "doStep from t = ",
    ),
    "plant set": (plant_at(DESIGN, -0.032, 0.175), "plant", "plant", "setting u failed: [ERROR] "),
    # 1 cm above the orbit: the state leaves the controller's range at t = 0.222 s
    "controller doStep": (
        plant_at(DESIGN, -0.0235, 0.185),
        "controller",
        "controller",
        "doStep from t = ",
    ),
}


@pytest.mark.parametrize("case", list(FAILURES))
def test_a_run_failing_mid_way_fails_alike(masters, case):
    slow, fast = masters
    plant, gauss_seidel, jacobi, said = FAILURES[case]
    component = gauss_seidel if slow.order == "gauss-seidel" else jacobi
    parameters = {"plant": plant, "controller": {**DESIGN, **CONTROLLER}}
    a = slow.run(0.3, 1e-3, parameters, TOLERANCES)
    b = fast.run(0.3, 1e-3, parameters, TOLERANCES)
    assert_same(a, b)
    assert b.failed_component == component and said in b.failure and len(b["time"]) >= 2
    version = slow.system.components[component].fmu.fmi_version
    assert f"[ERROR] fmi{version}" in b.failure  # logged through the callback, inside C
    for m in (slow, fast):  # the logger's count the C loop reads is the log's length
        inst = m.instances[component]
        assert inst.log and inst.log_count.value == len(inst.log) and inst.failed
        assert inst.time == slow.instances[component].time
    # the same instances run again after the failure (Reset)
    good = {"plant": plant_at(DESIGN, -0.0215, 0.176), "controller": {**DESIGN, **CONTROLLER}}
    again = fast.run(0.05, 1e-3, good, TOLERANCES)
    assert again.ok
    assert_same(slow.run(0.05, 1e-3, good, TOLERANCES), again)


def test_raise_on_failure_raises_the_same_error(system):
    parameters = {"plant": FAILURES["plant doStep"][0], "controller": {**DESIGN, **CONTROLLER}}
    errors = []
    for cls in (Master, FastMaster):
        with cls(system, raise_on_failure=True) as m, pytest.raises(FMUError) as err:
            m.run(0.1, 1e-3, parameters, TOLERANCES)
        errors.append(str(err.value))
    assert errors[0] == errors[1] and "leaves the minimal-form domain N" in errors[1]


def test_a_kept_controller_gives_the_series_of_a_restarted_one(system):
    controller = {**DESIGN, **CONTROLLER, "delay_compensation": 5e-4}
    plants = [plant_at(DESIGN, -0.0235 + dx, 0.175 + dy) for dx, dy in
              ((2e-3, 1e-3), (-1e-3, 0.0), (0.0, 0.0), (1.5e-3, -2e-3))]  # fmt: skip
    plants.insert(2, FAILURES["plant doStep"][0])  # a plant failing does not spoil the keep
    held = 0.0
    with Master(system) as slow, FastMaster(system) as fast, FastMaster(system) as kept:
        for i, plant in enumerate(plants):
            restarted = fast.run(T_Q, 1e-3, {"plant": plant, "controller": controller}, TOLERANCES)
            if i == 0:  # the first run also starts the controller it keeps from then on
                got = kept.run(T_Q, 1e-3, {"plant": plant, "controller": controller}, TOLERANCES)
                slow.start({"plant": plant, "controller": controller}, TOLERANCES)
                python = slow.simulate(T_Q, 1e-3)
            else:
                got = kept.run(T_Q, 1e-3, {"plant": plant}, TOLERANCES, keep=["controller"])
                python = slow.run(T_Q, 1e-3, {"plant": plant}, TOLERANCES, keep=["controller"])
                # the kept controller stepped on from where it was
                assert kept.instances["controller"].time > held
            held = kept.instances["controller"].time
            assert_same(restarted, got)
            assert_same(restarted, python)
        # four whole runs and the 32 steps before the plant failed at t = 32 h
        assert held == pytest.approx(4 * T_Q + 32 * T_Q / 456, abs=1e-9)


def test_keep_is_refused_where_it_cannot_hold(system):
    with FastMaster(system) as fast:
        with pytest.raises(RuntimeError, match="'controller' has not been started"):
            fast.start({"plant": plant_at(DESIGN, -0.0215, 0.176)}, keep=["controller"])
        with pytest.raises(InvalidSystem, match="no component 'observer'"):
            fast.start(keep=["observer"])
        parameters = {
            "plant": FAILURES["controller doStep"][0],
            "controller": {**DESIGN, **CONTROLLER},
        }
        result = fast.run(0.3, 1e-3, parameters, TOLERANCES)
        assert result.failed_component == "controller"
        with pytest.raises(ValueError, match="'controller' is kept, it takes no parameters"):
            fast.start(parameters, keep=["controller"])
        with pytest.raises(RuntimeError, match="'controller' failed in the last run"):
            fast.start({"plant": plant_at(DESIGN, -0.0215, 0.176)}, keep=["controller"])
        good = {"plant": plant_at(DESIGN, -0.0215, 0.176), "controller": {**DESIGN, **CONTROLLER}}
        assert fast.run(0.01, 1e-3, good, TOLERANCES).ok  # started again, it can be kept again
        fast.start({"plant": plant_at(DESIGN, -0.0215, 0.176)}, TOLERANCES, keep=["controller"])
        assert fast.simulate(0.01, 1e-3).ok
        # the controller alone started again (ClosedLoop.design's way) can be kept too
        assert fast.run(0.3, 1e-3, parameters, TOLERANCES).failed_component == "controller"
        controller = fast.instances["controller"]
        assert controller.failed and not fast.instances["plant"].failed
        controller.start(system.components["controller"].values({**DESIGN, **CONTROLLER}))
        fast.start({"plant": plant_at(DESIGN, -0.0215, 0.176)}, TOLERANCES, keep=["controller"])
        assert fast.simulate(0.01, 1e-3).ok


def test_closed_loop_takes_either_master(system):
    plant, controller = (system.components[n].fmu for n in ("plant", "controller"))
    start = (-0.0215, 0.176, 0.0, 0.0)
    slow, fast = ClosedLoop(plant, controller), ClosedLoop(plant, controller, fast=True)
    assert type(slow.master) is Master and type(fast.master) is FastMaster
    a = slow.simulate(DESIGN, {**DESIGN, **CONTROLLER}, start, 0.2, 1e-3, predict_half_step=True)
    b = fast.simulate(DESIGN, {**DESIGN, **CONTROLLER}, start, 0.2, 1e-3, predict_half_step=True)
    assert a.ok and b.ok and a.design == b.design and list(a.series) == list(b.series)
    assert all(a.series[k].tobytes() == b.series[k].tobytes() for k in a.series)
    slow.close()
    fast.close()


def test_the_call_times_add_up_to_the_loop(system):
    with FastMaster(system) as fast:
        fast.time_calls = True
        parameters = {"plant": plant_at(DESIGN, -0.0215, 0.176), "controller": DESIGN}
        assert fast.run(0.3, 1e-3, parameters, TOLERANCES).ok
        seconds = fast.call_seconds
        assert seconds.shape == (2, 3) and np.all(seconds >= 0.0)
        assert seconds[:, 1].min() > 0.0 and 0.5 * fast.loop_seconds < seconds.sum()
        assert seconds.sum() <= fast.loop_seconds


def test_a_missing_library_says_how_to_build_it(system, monkeypatch, tmp_path: Path):
    monkeypatch.setattr(fast_loop, "LIBRARY", tmp_path / "libfast_loop.so")
    with pytest.raises(FileNotFoundError, match="so is missing: build it with `make cosim`"):
        FastMaster(system)
