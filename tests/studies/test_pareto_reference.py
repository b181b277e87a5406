"""The project's convergence check: the default Pareto study (configs/pareto.toml as shipped,
seed 1) against the best-known front that `make pareto-reference` built with ~20x its budget
(tests/support/data/pareto_reference.json: its hypervolume and best values;
pareto_reference_front.csv: its extremes and a seeded sample, for IGD+ and the additive epsilon).

Issue 10's targets, held here: hypervolume >= 0.998 of the best-known (measured 0.99859 for
seed 1; 0.99763-0.99860 over seeds 1-5, results/pareto_reference), best accuracy within 2 %,
best mass within 0.1 %, at most 60 000 evaluations. Only the criticality probes are switched
off here (they do not change the front).
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline import toml_write
from pipeline.paths import CONFIGS
from pipeline.search import indicators
from pipeline.studies import _common, pareto

DATA = Path(__file__).parents[1] / "support" / "data"
HV_RATIO_MIN = 0.998  # the target; measured 0.99859
ACCURACY_MARGIN = 0.02
MASS_MARGIN = 0.001
MAX_EVALUATIONS = 60_000


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("pareto_default")
    config = tomllib.loads((CONFIGS / "pareto.toml").read_text())
    config.update(output=str(out / "run"), progress=False)
    config["criticality"]["enabled"] = False
    path = toml_write.write(out / "default.toml", config)
    summary = pareto.run(path)
    front = pd.read_csv(out / "run" / "front.csv", comment="#")
    return {"summary": summary, "front": front, "config": pareto.load(path)}


@pytest.fixture(scope="module")
def reference():
    meta = json.loads((DATA / "pareto_reference.json").read_text())
    front = pd.read_csv(DATA / "pareto_reference_front.csv", comment="#")
    return meta, front


def test_the_reference_is_consistent_with_its_own_file(reference, default_run):
    """The stored sample holds the extremes (its minima are the reference's best values), it
    was built for this study's space (log scales, hypervolume reference point), and its
    hypervolume is at most the whole front's."""
    meta, front = reference
    problem = _common.problem_of(default_run["config"])
    assert meta["log_scale"] == list(problem.log_scale)
    assert meta["hypervolume_reference_point"] == default_run["config"]["hypervolume"]["reference"]
    for o in problem.objectives:
        assert front[o].min() == meta["best"][o]
    sample = indicators.compare(
        front[list(problem.objectives)].to_numpy(),
        front[list(problem.objectives)].to_numpy(),
        meta["hypervolume_reference_point"],
        problem.scaled,
    )
    assert sample["hypervolume"] <= meta["hypervolume"] * (1 + 1e-12)
    assert meta["front_size"] > 5 * len(default_run["front"])


def test_default_front_reaches_the_best_known_front(default_run, reference):
    meta, ref_front = reference
    s, front = default_run["summary"], default_run["front"]
    problem = _common.problem_of(default_run["config"])
    objectives = list(problem.objectives)
    assert s["evaluations"] <= MAX_EVALUATIONS
    got = indicators.compare(
        front[objectives].to_numpy(),
        ref_front[objectives].to_numpy(),
        meta["hypervolume_reference_point"],
        problem.scaled,
        reference_hypervolume=meta["hypervolume"],
    )
    # the study's own hypervolume of front.csv is the same number
    assert got["hypervolume"] == pytest.approx(s["hypervolume"]["exported"], rel=1e-9)
    assert got["hypervolume_ratio"] >= HV_RATIO_MIN, got
    assert front["accuracy"].min() <= (1 + ACCURACY_MARGIN) * meta["best"]["accuracy"]
    assert front["mass"].min() <= (1 + MASS_MARGIN) * meta["best"]["mass"]  # measured 4.4e-6
    # IGD+ and the additive epsilon, normalized by the reference's ideal and nadir: measured
    # 9.0e-4 and 0.0085 (seeds 1-5: up to 1.12e-3 and 0.021); a regression shows as a jump
    assert got["igd_plus"] < 1.5e-3 and got["additive_epsilon"] < 0.025, got


def test_the_phases_show_in_the_history(default_run):
    """NSGA-II's generations, the refinement's rounds (as many as its budget allows), the
    densification's passes, each adding to the front."""
    config, h = default_run["config"], default_run["summary"]["hypervolume"]
    phases = h["phase_history"]
    generations = config["termination"]["n_gen"]
    rounds = sum(p.startswith("refine ") for p in phases)
    passes = config["densify"]["passes"]
    assert 1 <= rounds <= config["refine"]["rounds"]
    assert phases == (
        ["NSGA-II"] * generations
        + [f"refine {r + 1}" for r in range(rounds)]
        + [f"densify {p + 1}" for p in range(passes)]
    )
    hv = np.array(h["history"])
    assert np.all(np.diff(hv) >= 0.0)
    ends = np.cumsum([generations, rounds, passes]) - 1
    assert hv[ends[0]] < hv[ends[1]] < hv[ends[2]]  # each phase adds
