"""Write an FMU's reference result: its default experiment simulated with fmpy, as a CSV.

usage: make_reference.py FMU OUTPUT_CSV

Like the `<Name>_ref.csv` of the Modelica Association's Reference FMUs: a header
`"time","<output>",...` and one row per communication point of the default experiment
(start, stop, step size and tolerance of the model description), every output at full
precision. tests/fmus/test_reference_results.py re-simulates and compares.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from fmpy import read_model_description, simulate_fmu


def default_experiment(fmu: str) -> dict[str, float]:
    """start_time, stop_time, output_interval, relative_tolerance of the model description."""
    experiment = read_model_description(fmu).defaultExperiment
    if experiment is None or experiment.stopTime is None or experiment.stepSize is None:
        raise SystemExit(f"{fmu}: the model description has no complete default experiment")
    return {
        "start_time": float(experiment.startTime or 0.0),
        "stop_time": float(experiment.stopTime),
        "output_interval": float(experiment.stepSize),
        "relative_tolerance": float(experiment.tolerance),
    }


def simulate_default(fmu: str) -> np.ndarray:
    """The default experiment's outputs (a structured array with `time` first)."""
    return simulate_fmu(fmu, fmi_type="CoSimulation", **default_experiment(fmu))


def write_reference(result: np.ndarray, path: Path) -> None:
    names = result.dtype.names
    assert names is not None
    header = ",".join(f'"{n}"' for n in names)
    rows = [",".join(f"{float(row[n]):.17g}" for n in names) for row in result]
    path.write_text(header + "\n" + "\n".join(rows) + "\n")


def main() -> None:
    fmu, output = sys.argv[1:3]
    write_reference(simulate_default(fmu), Path(output))


if __name__ == "__main__":
    main()
