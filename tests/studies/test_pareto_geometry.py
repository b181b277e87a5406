"""A co-design question posed by config alone: configs/pareto_geometry.toml (four objectives,
accuracy, energy, mass and peak torque, over six variables, the four of the paper and the
lengths of links 3 and 4) through the unchanged Pareto study, on a reduced budget.

The reduced run: population 40, 12 generations, one refinement round of 8 inner weights, two
densification passes of 150 designs (the front's tetrahedra in four objectives).
"""

from __future__ import annotations

import tomllib

import numpy as np
import pandas as pd
import pytest
from pymoo.indicators.hv import HV

from pipeline import toml_write
from pipeline.fmi.evaluate import Evaluator
from pipeline.paths import CONFIGS, fmu_path
from pipeline.studies import pareto

CONFIG = CONFIGS / "pareto_geometry.toml"
NAMES = ["k_b", "k_t", "delta_b", "delta_t", "l_3", "l_4"]
OBJ = ["accuracy", "energy", "mass", "tau_peak"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    root = tmp_path_factory.mktemp("pareto_geometry")
    config = tomllib.loads(CONFIG.read_text())
    config.update(output=str(root / "out"), progress=False, workers=2)
    config["nsga2"]["pop_size"] = 40
    config["termination"]["n_gen"] = 12
    config["refine"].update(rounds=1, inside=8, maxiter=4, max_evals_per_solve=40)
    config["densify"].update(passes=2, evaluations=300)
    config["checkpoint"]["every"] = 0
    path = toml_write.write(root / "reduced.toml", config)
    summary = pareto.run(path)
    front = pd.read_csv(root / "out" / "front.csv", comment="#")
    return {"summary": summary, "front": front, "config": config, "out": root / "out"}


def test_the_config_poses_six_variables_and_four_objectives(run):
    s, front = run["summary"], run["front"]
    assert s["design_variables"] == NAMES and s["objectives"] == OBJ
    assert list(front.columns[:10]) == [*NAMES, *OBJ]
    assert {"estimated_error", "reverified_error", "criticality", "alpha_margin"} <= set(
        front.columns
    )
    assert front["estimated_error"].between(0, 1e-6, inclusive="right").all()
    assert len(front) >= 10
    bounds = run["config"]["problem"]["variables"]
    for n in NAMES:
        lo, hi = bounds[n]
        assert front[n].between(lo, hi).all(), n
    # the link lengths are searched, not held: the front spans part of their ranges
    assert front["l_3"].nunique() > 5 and front["l_4"].nunique() > 5
    header = (run["out"] / "front.csv").read_text()
    assert "Pareto front of (accuracy, energy, mass, tau_peak) over (k_b, k_t, delta_b, " in header
    assert "FMU SHA-256 = " in header and "config hash = " in header


def test_rows_are_nondominated_in_four_objectives_and_reproduce(run):
    front = run["front"]
    f = front[OBJ].to_numpy()
    le = np.all(f[:, None, :] <= f[None, :, :], axis=2)
    lt = np.any(f[:, None, :] < f[None, :, :], axis=2)
    np.fill_diagonal(le, False)
    assert not np.any(le & lt)
    # a fresh evaluator with the six parameters set by name reproduces the rows
    tolerance = run["config"]["problem"]["tolerance"]
    fixed = run["config"]["problem"]["fixed"]
    with Evaluator(fmu_path("ZeroDynamics"), NAMES, fixed, tolerance=tolerance) as ev:
        again = ev.evaluate_many(front[NAMES].to_numpy()[:40], workers=1)
    assert all(e.feasible for e in again)
    for o in OBJ:
        np.testing.assert_allclose(
            [e.values[o] for e in again], front[o].to_numpy()[:40], rtol=1e-9, err_msg=o
        )
    assert np.all(front["tau_peak"] > 0)


def test_the_four_objective_hypervolume(run):
    """The history never decreases; pymoo's hypervolume of front.csv in the config's scaled
    space (log(1 + f/s) per objective) is the summary's exported one, at most the archive's
    (the re-verification drops designs whose tau_peak is not resolved to 1e-6)."""
    s, front = run["summary"], run["front"]
    hv = np.array(s["hypervolume"]["history"])
    assert np.all(np.diff(hv) >= 0) and hv[-1] > 0
    # the densification in four objectives: 150 designs a pass, of which about half land on
    # this coarse front (measured 75 and 84), each pass adding hypervolume (+7 % and +1 %)
    phases = s["hypervolume"]["phase_history"]
    assert phases[-3:] == ["refine 1", "densify 1", "densify 2"]
    assert [p["designs"] for p in s["densify"].values()] == [150, 150]
    assert all(p["on_front"] > 0.4 * p["designs"] for p in s["densify"].values())
    assert hv[-3] < hv[-2] < hv[-1]
    scale = np.array(run["config"]["problem"]["log_scale"])

    def scaled(f):
        return np.where(scale > 0, np.log1p(f / np.where(scale > 0, scale, 1.0)), f)

    ref = scaled(np.array(run["config"]["hypervolume"]["reference"]))
    exported = HV(ref_point=ref)(scaled(front[OBJ].to_numpy()))
    assert exported == pytest.approx(s["hypervolume"]["exported"], rel=1e-12)
    assert exported <= hv[-1] * (1 + 1e-12)
    assert s["verification"]["dropped"] < 0.1 * s["verification"]["designs"]
    assert len(s["reference_designs"]) == 2 and s["reference_designs"]["J2"]["feasible"]
