"""Each FMU's reference result (documentation/<Name>_ref.csv, written at build time by
tools/make_reference.py like the Reference FMUs' `_ref.csv`) is reproduced by re-simulating
the default experiment with fmpy: same columns (time and every output), same time grid,
values within 1e-12 relative (the CSV holds 17 significant digits and the FMUs are
deterministic, so in practice they are identical).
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
