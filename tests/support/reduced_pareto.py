"""The Pareto study on a reduced config (tests/studies/test_pareto.py and the orchestration tests
that run a small study: checkpoints, faults, file modes)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pandas as pd

from pipeline import toml_write
from pipeline.paths import CONFIGS

POP, GENS, ROUNDS, PASSES = 60, 30, 2, 2
DENSIFY = 1000  # designs the reduced study's densification passes evaluate
NSGA_EVALS = POP * GENS


def write_config(path: Path, config: dict) -> Path:
    return toml_write.write(path, config)


def reduced(out: Path, **tables) -> dict:
    """The default config, reduced: population POP, GENS generations, checkpoint every 4,
    ROUNDS refinement rounds of 10 inner weights and 6 SLSQP iterations without a budget,
    PASSES densification passes of DENSIFY designs in all."""
    config = tomllib.loads((CONFIGS / "pareto.toml").read_text())
    config.update(output=str(out), progress=False, workers=2)
    config["nsga2"]["pop_size"] = POP
    config["termination"]["n_gen"] = GENS
    config["checkpoint"]["every"] = 4
    # no study budget: the passes then evaluate densify.evaluations designs
    config["refine"].update(
        rounds=ROUNDS, inside=10, maxiter=6, max_evals_per_solve=60, max_evaluations=0
    )
    config["densify"].update(passes=PASSES, evaluations=DENSIFY)
    for table, values in tables.items():
        if isinstance(values, dict):
            config[table] = {**config.get(table, {}), **values}
        else:
            config[table] = values
    return config


def read_front(out: Path) -> pd.DataFrame:
    return pd.read_csv(out / "front.csv", comment="#")
