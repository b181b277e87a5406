"""`python -m pipeline <study> [--config FILE] [--resume]`: run one study.

Each study is a module pipeline/studies/<study>.py with `run(config: Path, resume: bool)`;
its default config is configs/<study>.toml. Exit codes: 0 done; 2 a config error, or a
checkpoint that cannot be resumed from (corrupt, another config); 3 evaluations stopped
because workers kept dying (resume from the last checkpoint).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from pathlib import Path

from . import studies
from .config import ConfigError
from .fmi.backends import WorkerLostError
from .paths import CONFIGS
from .search.checkpoint import CheckpointError


def available() -> list[str]:
    return sorted(
        m.name for m in pkgutil.iter_modules(studies.__path__) if not m.name.startswith("_")
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline", description=__doc__)
    parser.add_argument("study", choices=available())
    parser.add_argument("--config", type=Path, help="TOML config (default configs/<study>.toml)")
    parser.add_argument("--resume", action="store_true", help="continue from the last checkpoint")
    args = parser.parse_args(argv)
    module = importlib.import_module(f"{studies.__name__}.{args.study}")
    try:
        module.run(args.config or CONFIGS / f"{args.study}.toml", args.resume)
    except ConfigError as err:
        print(f"config error: {err}", file=sys.stderr)
        return 2
    except CheckpointError as err:
        print(f"checkpoint error: {err}", file=sys.stderr)
        return 2
    except WorkerLostError as err:
        print(
            f"evaluation stopped: {err}\nwhat was computed up to the last checkpoint is kept: "
            "run again with --resume (make ... RESUME=1) to continue from it",
            file=sys.stderr,
        )
        return 3
    return 0
