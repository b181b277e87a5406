"""Each FMU's reference result (documentation/<Name>_ref.csv, written at build time by
tools/make_reference.py like the Reference FMUs' `_ref.csv`) is reproduced by re-simulating
the default experiment with fmpy: same columns (time and every output), same time grid,
values within 1e-12 relative (the CSV holds 17 significant digits and the FMUs are
deterministic, so in practice they are identical): the archive's CSV is its binary's.
That alone would only re-run the code that wrote the CSV, so the plant's and the zero
dynamics' references are also held against the independent SciPy model
(tests/support/reference_model.py), to the FMUs' stated accuracy.
"""

from __future__ import annotations

import io
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmu_files import MODELS, VERSIONS, built, member

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
from make_reference import default_experiment, simulate_default  # noqa: E402

RTOL = 1e-12


def parse_csv(text: str) -> dict[str, np.ndarray]:
    lines = text.splitlines()
    names = [n.strip('"') for n in lines[0].split(",")]
    data = np.loadtxt(io.StringIO("\n".join(lines[1:])), delimiter=",", ndmin=2)
    return {n: data[:, i] for i, n in enumerate(names)}


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", MODELS)
def test_reference_result_is_reproduced(name, version):
    path = built(name, version)
    reference = parse_csv(member(path, f"documentation/{name}_ref.csv").decode())
    md = read_model_description(str(path))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert list(reference) == ["time", *outputs]
    experiment = default_experiment(str(path))
    n = round((experiment["stop_time"] - experiment["start_time"]) / experiment["output_interval"])
    assert len(reference["time"]) == n + 1
    np.testing.assert_allclose(reference["time"][-1], experiment["stop_time"], rtol=1e-12)
    result = simulate_default(str(path))
    moving = 0
    for column in reference:
        ref = reference[column]
        scale = max(float(np.max(np.abs(ref))), 1e-300)
        np.testing.assert_allclose(
            result[column], ref, rtol=RTOL, atol=RTOL * scale, err_msg=column
        )
        moving += int(np.ptp(ref) > 0)
    # time, and for a model without inputs (a plant) at least one output, change along the
    # experiment; a controller's outputs are constant under its constant start inputs
    has_inputs = any(v.causality == "input" for v in md.modelVariables)
    assert moving >= (1 if has_inputs else 2)


# ------------------------------------------------------------- against an independent model


def _defaults(path: Path) -> dict[str, float]:
    md = read_model_description(str(path))
    return {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}


def test_the_plant_reference_is_the_independent_minimal_form():
    """Mechanism_ref.csv (u = 0 from the default start) against the SciPy minimal form of
    tests/support/reference_model.py (DOP853, rtol 1e-12), written from the case study, not
    from the C kernel: x, y, xdot, ydot to 1e-7 of their peaks over the 1 s experiment."""
    import reference_model as rm

    path = built("Mechanism", 2)
    ref = parse_csv(member(path, "documentation/Mechanism_ref.csv").decode())
    p = _defaults(path)
    assert p["u_max"] == 0.0  # the plant's default: no limit
    design = rm.Design(p["k_b"], p["k_t"], p["delta_b"], p["delta_t"])
    sim = rm.simulate_minimal(
        design, (p["x_start"], p["y_start"]), (p["xdot_start"], p["ydot_start"]),
        lambda t: 0.0, ref["time"], rtol=1e-12, atol=1e-15,
    )  # fmt: skip
    got = {"x": sim["chi"][:, 0], "y": sim["chi"][:, 1], "xdot": sim["chid"][:, 0],
           "ydot": sim["chid"][:, 1]}  # fmt: skip
    for name, values in got.items():
        scale = float(np.max(np.abs(ref[name])))
        np.testing.assert_allclose(ref[name], values, rtol=0, atol=1e-7 * scale, err_msg=name)


def test_the_zero_dynamics_reference_is_the_independent_model():
    """ZeroDynamics_ref.csv (the default design over T_r) against the SciPy zero dynamics of
    tests/support/reference_model.py (DOP853, rtol 1e-12): x, xdot to 1e-7 of their peaks,
    the accuracy and energy at T_r to 1e-6 relative (the FMU's stated accuracy)."""
    import reference_model as rm

    path = built("ZeroDynamics", 2)
    ref = parse_csv(member(path, "documentation/ZeroDynamics_ref.csv").decode())
    p = _defaults(path)
    design = rm.Design(p["k_b"], p["k_t"], p["delta_b"], p["delta_t"])
    sim = rm.simulate_zero_dynamics(design, t_eval=ref["time"], rtol=1e-12, atol=1e-15)
    for name, values in (("x", sim["xbar"]), ("xdot", sim["xbar_d"])):
        scale = float(np.max(np.abs(ref[name])))
        np.testing.assert_allclose(ref[name], values, rtol=0, atol=1e-7 * scale, err_msg=name)
    for name in ("accuracy", "energy"):
        assert ref[name][-1] == pytest.approx(sim[name], rel=1e-6), name
