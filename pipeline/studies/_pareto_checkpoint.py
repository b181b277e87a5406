"""The Pareto study's checkpoint glue: a new state from the config, what a checkpoint must
match to be resumed (and the hint when it does not), saving and loading one, and the state a
run starts from (`--resume`)."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..runner import StudyRun
from ..search import checkpoint as checkpoints
from ..search.archive import Archive
from ..search.nsga2 import CHECKPOINT_VERSION, State, new_algorithm
from ..search.problem import ProblemSpec
from . import _common as c
from ._pareto_config import NOT_IN_SEARCH_HASH, SCHEMA, columns_of, search_hash


def new_state(config: Mapping[str, Any], problem: ProblemSpec | None = None) -> State:
    """The state of a run that has not started: NSGA-II set up from the config."""
    problem = problem or c.problem_of(config)
    return State(
        algorithm=new_algorithm(problem, config["nsga2"], config["termination"]),
        search_hash=search_hash(config),
        archive=Archive(columns_of(problem, config), len(problem.names), len(problem.objectives)),
    )


def checkpoint_identity(config: Mapping[str, Any], problem: ProblemSpec) -> dict[str, str]:
    """What a checkpoint must match to be resumed: the config tables that decide the
    numbers, the FMU that computed them, the layout of `State`."""
    return {
        "config hash": search_hash(config),
        "FMU SHA-256": problem.fmu.sha256,
        "Pareto state version": str(CHECKPOINT_VERSION),
    }


# the config tables search_hash covers: every table of SCHEMA but NOT_IN_SEARCH_HASH
SEARCH_HASH_TABLES = tuple(k for k in SCHEMA if k not in NOT_IN_SEARCH_HASH)

IDENTITY_HINTS = {
    "config hash": "a config table that decides the numbers differs: "
    f"{', '.join(SEARCH_HASH_TABLES[:-1])} or {SEARCH_HASH_TABLES[-1]}",
    "FMU SHA-256": "the problem's FMU was rebuilt or changed since: resuming would mix the "
    "numbers of two FMUs",
    "Pareto state version": "written by another version of this study",
}


def save_checkpoint(path: Path, state: State, identity: Mapping[str, str]) -> None:
    checkpoints.save(path, state, identity)


def load_checkpoint(
    path: Path, config: Mapping[str, Any], problem: ProblemSpec | None = None
) -> State:
    """The checkpoint at `path`, restored into a fresh state of `config`; a
    `CheckpointError` if it is unreadable, corrupt or of another config or FMU."""
    problem = problem or c.problem_of(config)
    identity = checkpoint_identity(config, problem)
    state = checkpoints.load(path, new_state(config, problem), identity, hints=IDENTITY_HINTS)
    state.sessions += 1
    return state


def start_state(
    study: StudyRun, config: Mapping[str, Any], problem: ProblemSpec
) -> tuple[State, int]:
    """The checkpoint's state where `--resume` finds one (a refused pickle of an older
    version is a CheckpointError), else a new one; and the generation it resumes at (0)."""
    out, ckpt = study.out, study.checkpoint_path
    if study.resume:
        if ckpt.is_file():
            state = load_checkpoint(ckpt, config, problem)
            print(f"resuming from {ckpt} at generation {state.generation}", file=sys.stderr)
            return state, state.generation
        if (out / "checkpoint.pkl").is_file():
            raise checkpoints.CheckpointError(
                f"there is no {ckpt}, only {out / 'checkpoint.pkl'}, a checkpoint of an older "
                "version: a pickle, which is not read (loading it could run any code): run "
                "without --resume to start over"
            )
        print(f"no checkpoint at {ckpt}: starting from the beginning", file=sys.stderr)
    return new_state(config, problem), 0
