"""The ZeroDynamics FMU's running outputs describe the trajectory on [0, t] only (issue 20,
item 3): tau_peak, alpha_margin and dyad_margin at a communication point take in no internal
step past it, whether the importer defines stopTime (the FMU then steps past communication
points, fmus/core/stepper.h) or not, and whatever the communication grid.

* At tolerance 1e-12, where the FMU's integrations with and without stopTime agree to ~1e-10:
  every output at every communication point within 1e-9 of its peak over the run, for fmpy's
  FMU2Slave called directly and pipeline.fmi.fmu.Instance, stopTime defined or not, over seeded
  random designs of the box and the default design, one doStep or many (regular and irregular
  grids).
* At the default tolerance: with stopTime the internal steps do not depend on the grid, so
  every output agrees at T_r over all grids within 1e-9 of its peak; with and without
  stopTime the margins agree within 1e-9 at every point, tau_peak within 1e-9 of its peak
  plus what the two integrations' |tau| differ by (|max f - max g| <= max |f - g|).
* Against an independent computation: alpha_margin over [0, t] from the SciPy model's orbit
  (DOP853, its turning points) and its |alpha|, at the first communication point (where a
  step past it changed the margin by 0.2 %) and later ones.
* The default experiment through fmus/tests/fmi_run.c (a C importer, stopTime defined, FMI 2
  and FMI 3) against fmpy's simulate_fmu without stopTime: every output within 1e-9 of peak.
Reference-FMUs' fmusim is not used: neither PyPI nor Debian has it here.
"""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
import reference_model as rm
from fmpy import simulate_fmu
from fmpy.fmi2 import FMU2Slave
from scipy.optimize import brentq, minimize_scalar

from pipeline.fmi.fmu import FMU, FMUError, extracted
from pipeline.paths import FMU_DIR, fmu_path

T_R = 0.4579
NAMES = ("k_b", "k_t", "delta_b", "delta_t")
RUNNING = ("tau_peak", "alpha_margin", "dyad_margin")
OUTPUTS = ("x", "xdot", "tau", "accuracy", "energy", "J1", *RUNNING)
REL = 1e-9
TIGHT = 1e-12


def grids() -> dict[str, np.ndarray]:
    """Communication points (ending at T_r): one step, 7, 100, and 23 irregular ones."""
    rng = np.random.default_rng(7)
    irregular = np.sort(rng.uniform(0.0, T_R, 22))
    return {
        "1": np.array([T_R]),
        "7": np.linspace(0.0, T_R, 8)[1:],
        "100": np.linspace(0.0, T_R, 101)[1:],
        "irregular": np.append(irregular, T_R),
    }


GRIDS = grids()


@pytest.fixture(scope="module")
def fmu() -> FMU:
    return extracted(fmu_path("ZeroDynamics"))


@pytest.fixture(scope="module")
def designs(fmu: FMU) -> list[dict[str, float]]:
    """The default design and 8 seeded random designs of the box that the FMU accepts."""
    out = [{n: fmu.parameters[n] for n in NAMES}]
    inst = fmu.instantiate()
    rng = np.random.default_rng(2026)
    while len(out) < 9:
        p = dict(zip(NAMES, rng.uniform([0, 0, 0.01, 0.01], [1, 1, 0.03, 0.03]), strict=True))
        try:
            inst.run(p, T_R, ["J1"])
        except FMUError:
            continue
        out.append({k: float(v) for k, v in p.items()})
    inst.close()
    return out


def slave_run(
    fmu: FMU, params: dict[str, float], points: np.ndarray, stop: bool, tol: float | None
) -> np.ndarray:
    """fmpy's FMU2Slave called directly: stopTime = T_r or not defined."""
    md = fmu.model_description
    refs = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=str(fmu.unzip_dir),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="running",
    )
    slave.instantiate()
    try:
        slave.setupExperiment(tolerance=tol, startTime=0.0, stopTime=T_R if stop else None)
        slave.enterInitializationMode()
        slave.setReal([refs[n] for n in params], list(params.values()))
        slave.exitInitializationMode()
        rows, t = [], 0.0
        for tk in points:
            slave.doStep(t, float(tk) - t)
            t = float(tk)
            rows.append(slave.getReal([refs[n] for n in OUTPUTS]))
        slave.terminate()
    finally:
        slave.freeInstance()
    return np.array(rows)


def instance_run(
    inst, params: dict[str, float], points: np.ndarray, stop: bool, tol: float | None
) -> np.ndarray:
    """pipeline.fmi.fmu.Instance, with stop_time = T_r or without."""
    inst.start(params, tol, stop_time=T_R if stop else None)
    rows = []
    for tk in points:
        inst.step(float(tk) - inst.time)
        rows.append(inst.get(list(OUTPUTS)))
    return np.array(rows)


def worst(a: np.ndarray, b: np.ndarray, peak: np.ndarray) -> np.ndarray:
    return np.max(np.abs(a - b), axis=0) / peak


def test_every_call_pattern_gives_the_same_outputs_at_every_point(fmu, designs):
    """Tolerance 1e-12: FMU2Slave and Instance, stopTime defined or not, every grid: every
    output within 1e-9 of its peak at every point, and at T_r over all grids."""
    inst = fmu.instantiate()
    seen = np.zeros(len(OUTPUTS))
    for params in designs:
        base = slave_run(fmu, params, GRIDS["100"], True, TIGHT)
        peak = np.max(np.abs(base), axis=0)
        peak[peak == 0.0] = 1.0
        for name, points in GRIDS.items():
            runs = {
                "slave, stopTime": slave_run(fmu, params, points, True, TIGHT),
                "slave, no stopTime": slave_run(fmu, params, points, False, TIGHT),
                "Instance, stop_time": instance_run(inst, params, points, True, TIGHT),
                "Instance, no stop_time": instance_run(inst, params, points, False, TIGHT),
            }
            first = runs["slave, stopTime"]
            for how, rows in runs.items():
                err = worst(rows, first, peak)
                seen = np.maximum(seen, err)
                assert np.all(err <= REL), (params, name, how, dict(zip(OUTPUTS, err, strict=True)))
                err = worst(rows[-1:], base[-1:], peak)  # at T_r, against the 100-step run
                seen = np.maximum(seen, err)
                assert np.all(err <= REL), (params, name, how, dict(zip(OUTPUTS, err, strict=True)))
    inst.close()
    print("worst / peak:", {n: f"{v:.1e}" for n, v in zip(OUTPUTS, seen, strict=True)})


def test_at_the_default_tolerance(fmu, designs):
    """With stopTime, any grid: all outputs at T_r within 1e-9 of peak (the same internal
    steps). With or without stopTime: margins within 1e-9 at every point, tau_peak within
    1e-9 of peak plus the largest difference of |tau| at the grid's points."""
    seen = dict.fromkeys(RUNNING, 0.0)
    i_tau, i_peak = OUTPUTS.index("tau"), OUTPUTS.index("tau_peak")
    for params in designs:
        base = slave_run(fmu, params, GRIDS["100"], True, None)
        peak = np.max(np.abs(base), axis=0)
        for name, points in GRIDS.items():
            with_stop = slave_run(fmu, params, points, True, None)
            err = worst(with_stop[-1:], base[-1:], peak)
            assert np.all(err <= REL), (params, name, dict(zip(OUTPUTS, err, strict=True)))
            without = slave_run(fmu, params, points, False, None)
            for n in ("alpha_margin", "dyad_margin"):
                i = OUTPUTS.index(n)
                e = float(np.max(np.abs(with_stop[:, i] - without[:, i])))
                seen[n] = max(seen[n], e)
                assert e <= REL, (params, name, n, e)
            tau_diff = float(np.max(np.abs(abs(with_stop[:, i_tau]) - abs(without[:, i_tau]))))
            e = float(np.max(np.abs(with_stop[:, i_peak] - without[:, i_peak])))
            seen["tau_peak"] = max(seen["tau_peak"], e / peak[i_peak])
            assert e <= REL * peak[i_peak] + 2.0 * tau_diff, (params, name, e, tau_diff)
    print("with vs without stopTime:", {n: f"{v:.1e}" for n, v in seen.items()})


def _independent_margin(design: rm.Design, sol, t: float) -> float:
    """min |alpha| / max |alpha| over the x the SciPy orbit sweeps on [0, t]: its ends are
    x(0), x(t) and the turning points before t (xd = 0, by Brent on the dense output)."""
    ts = np.linspace(0.0, t, 801)
    xd = sol(ts)[1]
    xs = [float(sol(0.0)[0]), float(sol(t)[0])]
    for a, b, fa, fb in zip(ts[:-1], ts[1:], xd[:-1], xd[1:], strict=True):
        if a > 0.0 and fa * fb < 0.0:
            xs.append(float(sol(brentq(lambda s: sol(s)[1], a, b, xtol=1e-15))[0]))
    lo, hi = min(xs), max(xs)

    def f(x: float) -> float:
        return abs(rm.zd_abc(design, x)[0])

    grid = np.linspace(lo, hi, 121)
    values = np.array([f(x) for x in grid])

    def extreme(sign: float) -> float:
        k = int(np.argmin(sign * values))
        a, b = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
        best = sign * values[k]
        if b > a:
            res = minimize_scalar(
                lambda x: sign * f(x), bounds=(a, b), method="bounded", options={"xatol": 1e-13}
            )
            best = min(best, float(res.fun))
        return sign * best

    return extreme(1.0) / extreme(-1.0)


@pytest.mark.parametrize("stop", [True, False], ids=["stopTime", "no stopTime"])
def test_alpha_margin_is_the_margin_of_the_orbit_so_far(fmu, designs, stop):
    """alpha_margin at the points of the 100-step grid (the first, where a step past it used
    to change the margin by 0.2 %, and three later ones) against the independent margin of the
    SciPy orbit on [0, t], within 1e-8 (the FMU at its default tolerance)."""
    points = GRIDS["100"]
    picked = [0, 9, 37, 99]
    i = OUTPUTS.index("alpha_margin")
    seen = 0.0
    for params in designs[:3]:
        design = rm.Design(*(params[n] for n in NAMES))
        sol = rm.simulate_zero_dynamics(design, rtol=1e-12, atol=1e-15)["sol"]
        rows = slave_run(fmu, params, points, stop, None)
        for k in picked:
            ref = _independent_margin(design, sol, float(points[k]))
            err = abs(rows[k, i] - ref)
            seen = max(seen, err)
            assert err <= 1e-8, (params, float(points[k]), rows[k, i], ref)
    print(f"alpha_margin against the SciPy orbit's: worst {seen:.1e}")


@pytest.mark.parametrize("version", [2, 3])
def test_a_c_importer_with_stop_time_and_fmpy_without_agree(version):
    """fmus/tests/fmi_run.c (stopTime defined) and fmpy.simulate_fmu without stopTime, the
    default experiment: every output at every point within 1e-9 of its peak."""
    path = fmu_path("ZeroDynamics", version)
    unzipped = extracted(path).unzip_dir
    done = subprocess.run(
        [str(FMU_DIR / "bin" / "fmi_run"), str(unzipped)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    c_run = json.loads(done.stdout)
    assert c_run["status"] == 0, done.stderr
    names = c_run["names"]
    rows = np.array(c_run["rows"], dtype=float)
    result = simulate_fmu(str(path), set_stop_time=False, output=names[1:])
    assert len(result) == len(rows)
    other = np.array([[row[n] for n in names] for row in result])
    peak = np.max(np.abs(rows), axis=0)
    peak[peak == 0.0] = 1.0
    err = np.max(np.abs(rows - other), axis=0) / peak
    bad = {n: float(e) for n, e in zip(names, err, strict=True) if e > REL}
    assert not bad, bad
    assert {"tau_peak", "alpha_margin", "dyad_margin"} <= set(names)
