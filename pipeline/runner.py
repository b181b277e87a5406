"""One run of a study: what every study does around its own computation.

A study's `run(config_path, resume)` loads its config (validated before anything runs) and
opens a `StudyRun`, which owns

* the output folder: the config's `output`, relative to the results folder (`results/` or
  `$SYNERGY_RESULTS`) unless absolute, created on entry;
* the clock: `wall_time_s` from entry, and `phase_times_s` from `with run.phase("name"):`;
* the files: every write goes through `write_json` / `write_csv` / `write_npz` (atomic,
  with the mode the umask gives: pipeline/files.py) or is registered with `add_files`
  (figures, pages written by their own modules), and the summary lists them;
* provenance: the FMUs a study used (`uses`), the config, its hash, the code and packages;
* resume: `resume` (the CLI's `--resume`) and `checkpoint_path`, the checkpoint file of
  the config's [checkpoint] table in the output folder, for the studies that keep one.

`finish(summary)` adds the clock, the files and the provenance and writes summary.json.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from .files import (
    provenance,
    write_csv_atomic,
    write_json_atomic,
    write_npz_atomic,
)
from .paths import RESULTS


def output_dir(config: Mapping[str, Any]) -> Path:
    """The config's `output` folder: relative to the results folder unless absolute."""
    out = Path(config["output"])
    return out if out.is_absolute() else RESULTS / out


class StudyRun:
    """The output folder, clock, files, provenance and resume flag of one study run."""

    def __init__(self, study: str, config: Mapping[str, Any], resume: bool = False) -> None:
        self.study = study
        self.config = config
        self.resume = resume
        self.out = output_dir(config)
        self.out.mkdir(parents=True, exist_ok=True)
        self.started = time.perf_counter()
        self.phase_times: dict[str, float] = {}
        self.files: list[str] = []
        self.fmus: dict[str, Any] = {}
        self._provenance: dict[str, Any] | None = None

    # ------------------------------------------------------------------------- clock

    def elapsed(self) -> float:
        """Seconds since the run started."""
        return time.perf_counter() - self.started

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        """Time a phase (a phase entered again adds up)."""
        t = time.perf_counter()
        try:
            yield
        finally:
            self.phase_times[name] = self.phase_times.get(name, 0.0) + time.perf_counter() - t

    # ------------------------------------------------------------------------- files

    def path(self, name: str) -> Path:
        return self.out / name

    def add_files(self, paths: Iterable[str | Path]) -> list[str]:
        """Register files written elsewhere (figures, pages); returns their names."""
        names = [Path(p).name for p in paths]
        for n in names:
            if n not in self.files:
                self.files.append(n)
        return names

    def write_json(self, name: str, obj: Any) -> Path:
        write_json_atomic(self.path(name), obj)
        self.add_files([name])
        return self.path(name)

    def write_csv(
        self,
        name: str,
        columns: Mapping[str, Sequence[float] | np.ndarray],
        header: Iterable[str] = (),
    ) -> Path:
        write_csv_atomic(self.path(name), columns, header)
        self.add_files([name])
        return self.path(name)

    def write_npz(self, name: str, arrays: Mapping[str, np.ndarray]) -> Path:
        write_npz_atomic(self.path(name), arrays)
        self.add_files([name])
        return self.path(name)

    # ------------------------------------------------------------------------- provenance

    def uses(self, name: str, fmu: Any) -> None:
        """Record an FMU the results came from (its SHA-256 goes into the provenance)."""
        self.fmus[name] = fmu
        self._provenance = None

    def provenance(self) -> dict[str, Any]:
        """Where the results came from; the same record for every file of the run."""
        if self._provenance is None:
            self._provenance = provenance(self.config, self.fmus)
        return self._provenance

    # ------------------------------------------------------------------------- resume

    @property
    def checkpoint_path(self) -> Path:
        """The checkpoint file of the config's [checkpoint] table, in the output folder."""
        return self.path(self.config["checkpoint"]["file"])

    # ------------------------------------------------------------------------- the end

    def finish(self, summary: dict[str, Any], name: str = "summary.json") -> dict[str, Any]:
        """Complete the summary (study, clock, files, provenance) and write it atomically."""
        summary.setdefault("study", self.study)
        summary["phase_times_s"] = {**summary.get("phase_times_s", {}), **self.phase_times}
        summary["wall_time_s"] = self.elapsed()
        self.add_files([name])
        summary["files"] = list(self.files)
        summary["provenance"] = self.provenance()
        write_json_atomic(self.path(name), summary)
        return summary
