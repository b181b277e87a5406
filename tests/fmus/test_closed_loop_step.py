"""One closed-loop communication step, fast (issue 21): the Mechanism on an explicit
Runge-Kutta pair (ARKODE ERKStep, Dormand-Prince 5(4), one internal step per 1 ms step),
the stabilizer's projection by an exact nearest-node search over bounding boxes and Newton's
method on the orbit's interpolant, diagnostics computed only when read. Beside them the
reference paths (tests/support/fmu_files.reference_build: the Mechanism on CVODE Adams, the
projection by golden section), which give the closed loop of commit 97d5b84 bit for bit.

The loop is the raw C driver fmus/tests/closed_loop.c (the pipeline's Gauss-Seidel exchange
over the FMI 2 API): the study's step h = 1 ms, plant rtol 1e-10, the default design, the
controller's defaults, the start (x_start + 0.002, r_y + 0.001, 0, 0).

Checked, with the tolerances measured:
* the reference build is the loop of 97d5b84, bitwise (its final d, u and peak |u| copied);
* the fast plant is closer to SciPy (DOP853, rtol 1e-13, held u, one period of the loop's
  torque) than the reference plant: measured 6e-13 against 8.8e-8 relative (ydot, the worst);
* fast against reference over the two stabilize designs and seeded random designs of the box
  k_b, k_t in [0, 1], delta_b, delta_t in [0.01, 0.03], with and without the delay
  compensation, from random starts, where the loop stays near the orbit (d < 0.05; a loop
  that leaves it amplifies any difference): u to 5e-8 of its peak, each state to 1e-6 of
  its peak (measured worst 3.4e-8, 4.5e-7), and the fast loop at least as close to the
  converged one (plant rtol 1e-13) as the reference;
* the projection, fast against golden section, at states around the orbit: the distance to
  rounding, the phase to 2e-9 of the period, u to 5e-8 (measured 7e-10, 2.1e-8: golden
  section resolves a flat minimum only to ~sqrt(eps) of the function's scale);
The step's cost is measured by `make bench` (tools/bench.py, part 5, and docs/speed.md sec. 6),
not asserted here: a shared machine makes a timing bound either loose or flaky.
"""

from __future__ import annotations

import os
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
import reference_model as rm
from fmu_files import built, reference_build
from scipy.integrate import solve_ivp

from pipeline.fmi.fmu import FMU, FMUError
from pipeline.paths import FMU_DIR

DRIVER = FMU_DIR / "bin" / "closed_loop"
H = 1e-3
STEPS = 2280  # 5 periods
DEFAULT = (0.128323, 0.0, 0.02, 0.02)
DESIGN_4P = (0.11421447691156189, 0.0, 0.02076720822554762, 0.013293487256619595)
# commit 97d5b84, closed_loop over 2280 steps: final d, final u, max |u| (%.17g)
LOOP_97D5B84 = {
    0: ("0.0019476763434634482", "-0.058276788006230693", "0.068031153459589627"),
    1: ("8.1334927900336598e-06", "-0.057036932930304693", "0.067423906845354722"),
}


def unzipped(fmu: Path, folder: Path) -> Path:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    return folder


@pytest.fixture(scope="module")
def builds(tmp_path_factory) -> dict[str, tuple[Path, Path]]:
    """Unzipped (plant, controller) of the fast (shipped) and the reference builds."""
    root = tmp_path_factory.mktemp("loop")
    out = {}
    for kind, fmu in (("fast", lambda n: built(n, 2)), ("reference", reference_build)):
        out[kind] = tuple(
            unzipped(fmu(name), root / kind / name) for name in ("Mechanism", "OrbitalStabilizer")
        )
    return out


def loop(
    build,
    steps=STEPS,
    delay=0,
    repeats=1,
    design=DEFAULT,
    start=(0.002, 0.001),
    file=None,
    rtol=None,
):
    """Run the C closed loop: (plant us/step, controller us/step, final d, final u, max |u|)
    as the driver prints them, and the trajectory (t, x, y, xdot, ydot, u, d) if file; rtol:
    the plant's tolerance (default 1e-10)."""
    args = [str(DRIVER), str(build[0]), str(build[1]), str(steps), repr(H), str(delay),
            str(repeats), *(repr(float(v)) for v in (*design, *start))]  # fmt: skip
    if file:
        args.append(str(file))
    env = {**os.environ, "PLANT_RTOL": rtol} if rtol else None
    run = subprocess.run(args, capture_output=True, text=True, timeout=300, env=env)
    if run.returncode != 0:
        return None, run.stderr
    fields = run.stdout.split()
    return fields, np.loadtxt(file) if file else None


@pytest.mark.parametrize("delay", [0, 1], ids=["no-delay-compensation", "delay-h/2"])
def test_the_reference_build_is_the_loop_of_97d5b84(builds, delay):
    fields, _ = loop(builds["reference"], delay=delay)
    assert fields is not None
    assert tuple(fields[2:]) == LOOP_97D5B84[delay]


def test_the_fast_plant_is_closer_to_scipy_than_the_reference(builds, tmp_path):
    """Both plants driven by the same held torque, the loop's first period, against SciPy's
    DOP853 at rtol 1e-13 step by step (the independent minimal form of reference_model)."""
    _, traj = loop(builds["reference"], steps=456, file=tmp_path / "loop.txt")
    us, start = traj[:-1, 5], traj[0, 1:5]
    design = rm.Design(DEFAULT[0], DEFAULT[1])
    z, ref = start.copy(), [start.copy()]
    for u in us:

        def rhs(t, zz, u=u):
            mf = rm.minimal_form(design, zz[0:2], zz[2:4])
            return np.concatenate([zz[2:4], mf["f"] + mf["g"] * u])

        z = solve_ivp(rhs, (0.0, H), z, method="DOP853", rtol=1e-13, atol=1e-16).y[:, -1]
        ref.append(z.copy())
    ref = np.array(ref)
    errors = {}
    for kind, fmu in (("fast", built("Mechanism", 2)), ("reference", reference_build("Mechanism"))):
        inst = FMU(fmu).instantiate()
        inst.start({"k_b": DEFAULT[0], "x_start": start[0], "y_start": start[1]})
        rows = [inst.get(["x", "y", "xdot", "ydot"])]
        for u in us:
            inst.set(["u"], [u])
            inst.step(H)
            rows.append(inst.get(["x", "y", "xdot", "ydot"]))
        inst.close()
        err = np.max(np.abs(np.array(rows) - ref), axis=0) / np.max(np.abs(ref), axis=0)
        errors[kind] = float(np.max(err))
    assert errors["fast"] < 1e-11, errors
    assert errors["fast"] < errors["reference"] / 100, errors
    assert errors["reference"] < 1e-6, errors


def box_designs(n: int, seed: int = 21) -> list[tuple[float, ...]]:
    rng = np.random.default_rng(seed)
    box = [tuple(rng.uniform([0, 0, 0.01, 0.01], [1, 1, 0.03, 0.03])) for _ in range(n)]
    return [DEFAULT, DESIGN_4P, *box]


def deviations(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """max |u_a - u_b| / max |u_b|, and the worst over the four states of the same."""
    u = np.max(np.abs(a[:, 5] - b[:, 5])) / np.max(np.abs(b[:, 5]))
    x = np.max(np.max(np.abs(a[:, 1:5] - b[:, 1:5]), axis=0) / np.max(np.abs(b[:, 1:5]), axis=0))
    return float(u), float(x)


def test_fast_against_reference_over_designs_and_starts(builds, tmp_path):
    """Each loop three times over 1000 steps: fast, reference, and fast at plant rtol 1e-13
    (converged: it and the reference at 1e-13 agree to 1.4e-8 in u, the projection's and
    CVODE's share). The fast loop is at least as close to the converged one as the
    reference (measured: 2.5e-8 against 5.9e-8 in u at the worst design, 1e-10 against 1e-8
    typically), and agrees with the reference to 5e-8 in u and 1e-6 in the states (measured
    3.4e-8, 4.5e-7: the reference's own error)."""
    rng = np.random.default_rng(5)
    compared = refused = 0
    worst = {"fast-reference": (0.0, 0.0), "fast-converged": (0.0, 0.0),
             "reference-converged": (0.0, 0.0)}  # fmt: skip
    for design in box_designs(10):
        start = (rng.uniform(-0.002, 0.002), rng.uniform(-0.001, 0.001))
        for delay in (0, 1):
            runs = {}
            for kind, build, rtol in (("fast", "fast", None), ("reference", "reference", None),
                                      ("converged", "fast", "1e-13")):  # fmt: skip
                fields, traj = loop(builds[build], 1000, delay, design=design, start=start,
                                    file=tmp_path / f"{kind}.txt", rtol=rtol)  # fmt: skip
                runs[kind] = traj if fields is not None else None
            fast, ref, conv = runs["fast"], runs["reference"], runs["converged"]
            assert (fast is None) == (ref is None), (design, delay)
            if ref is None:  # the controller refuses the design, or the loop leaves N: both
                refused += 1
                continue
            if ref[-1, 6] >= 0.05:  # not stabilized: sensitive to any difference
                continue
            assert fast[-1, 6] < 0.05 and conv is not None
            pairs = {"fast-reference": deviations(fast, ref),
                     "fast-converged": deviations(fast, conv),
                     "reference-converged": deviations(ref, conv)}  # fmt: skip
            u, x = pairs["fast-reference"]
            assert u < 5e-8 and x < 1e-6, (design, delay, pairs)
            for i in (0, 1):
                assert pairs["fast-converged"][i] <= pairs["reference-converged"][i] + 1e-9, (
                    design,
                    delay,
                    pairs,
                )
            for key, value in pairs.items():
                worst[key] = (max(worst[key][0], value[0]), max(worst[key][1], value[1]))
            compared += 1
    assert compared >= 16, (compared, refused)
    print(f"{compared} loops compared, {refused} refused; worst (u, state): {worst}")


def test_fast_projection_against_golden_section():
    """The controller alone at states around its orbit: the orbit point of a random state,
    offset by up to d = 0.05 in (x / Delta_1, xdot / Delta_2)."""
    rng = np.random.default_rng(3)
    fast = FMU(built("OrbitalStabilizer", 2)).instantiate()
    ref = FMU(reference_build("OrbitalStabilizer")).instantiate()
    names = ["u", "phase", "dist", "I", "e"]
    try:
        for design in (DEFAULT, DESIGN_4P):
            params = dict(zip(("k_b", "k_t", "delta_b", "delta_t"), design, strict=True))
            for dc in (0.0, H / 2):
                fast.start({**params, "delay_compensation": dc})
                ref.start({**params, "delay_compensation": dc})
                d1, d2 = fast.get(["Delta_1", "Delta_2"])
                for _ in range(100):
                    near = [-0.0235 + rng.uniform(0, 0.019), 0.175, rng.uniform(-0.13, 0.13), 0]
                    fast.set(["x", "y", "xdot", "ydot"], near)
                    xo, vo = fast.get(["x_orbit", "xdot_orbit"])
                    r, a = 10 ** rng.uniform(-6, np.log10(0.05)), rng.uniform(0, 2 * np.pi)
                    state = [xo + r * d1 * np.cos(a), 0.175 + rng.uniform(-1e-3, 1e-3),
                             vo + r * d2 * np.sin(a), rng.uniform(-0.01, 0.01)]  # fmt: skip
                    try:
                        ref.set(["x", "y", "xdot", "ydot"], state)
                        want = ref.get(names)
                    except FMUError:
                        continue  # outside the controller's range: not this test's concern
                    fast.set(["x", "y", "xdot", "ydot"], state)
                    got = fast.get(names)
                    assert abs(got[2] - want[2]) <= 1e-13 * want[2] + 1e-15, (state, got, want)
                    phase = abs(got[1] - want[1])
                    assert min(phase, 1 - phase) < 2e-9, (state, got, want)
                    assert abs(got[0] - want[0]) < 5e-8 * max(abs(want[0]), 1e-3)
                    assert got[3] == want[3] and got[4] == want[4]  # I, e: no projection
    finally:
        fast.close()
        ref.close()
