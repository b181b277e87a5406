"""The study runner (pipeline/runner.py): output folder, clock, files, provenance, resume."""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

import numpy as np
import pytest

from pipeline import runner
from pipeline.fmi.fmu import FMU
from pipeline.paths import fmu_path


def test_a_relative_output_is_in_the_results_folder_and_an_absolute_one_as_given(
    tmp_path, monkeypatch
):
    monkeypatch.setattr(runner, "RESULTS", tmp_path / "results")
    assert runner.StudyRun("x", {"output": "a/b"}).out == tmp_path / "results" / "a" / "b"
    assert (tmp_path / "results" / "a" / "b").is_dir()  # created on entry
    absolute = tmp_path / "elsewhere"
    assert runner.StudyRun("x", {"output": str(absolute)}).out == absolute


def test_phases_add_up_and_the_wall_time_covers_them(tmp_path):
    run = runner.StudyRun("x", {"output": str(tmp_path)})
    for _ in range(2):
        with run.phase("a"):
            time.sleep(0.05)
    with pytest.raises(RuntimeError), run.phase("b"):  # a failed phase is timed too
        time.sleep(0.02)
        raise RuntimeError
    summary = run.finish({"phase_times_s": {"figures": 1.5}})
    a, b = summary["phase_times_s"]["a"], summary["phase_times_s"]["b"]
    # each phase at least its sleeps; together within the wall time (no bound that a loaded
    # machine could break: timings are make bench's, not a test's)
    assert a >= 0.1 and b >= 0.02 and a + b <= summary["wall_time_s"]
    assert summary["phase_times_s"]["figures"] == 1.5  # a study's own phases are kept


def test_the_summary_lists_every_file_and_the_provenance_names_the_fmu(tmp_path):
    fmu = FMU(fmu_path("ZeroDynamics"))
    config = {"output": str(tmp_path), "checkpoint": {"file": "state.npz"}}
    run = runner.StudyRun("x", config, resume=True)
    run.uses("ZeroDynamics", fmu)
    run.write_json("a.json", {"v": 1})
    run.write_csv("b.csv", {"t": [0.0, 1.0]}, header=["hello"])
    run.write_npz("c.npz", {"x": np.arange(3.0)})
    (tmp_path / "d.png").write_bytes(b"png")
    assert run.add_files([tmp_path / "d.png", "d.png"]) == ["d.png", "d.png"]
    summary = run.finish({"study": "kept", "value": 2})
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk == json.loads(json.dumps(summary))
    assert summary["files"] == ["a.json", "b.csv", "c.npz", "d.png", "summary.json"]
    assert sorted(summary["files"]) == sorted(p.name for p in tmp_path.iterdir())
    assert summary["study"] == "kept" and summary["value"] == 2
    sha = hashlib.sha256(Path(fmu.path).read_bytes()).hexdigest()
    assert summary["provenance"]["fmu_sha256"] == {"ZeroDynamics": sha}
    assert summary["provenance"]["config"] == config
    assert run.resume and run.checkpoint_path == tmp_path / "state.npz"
    assert (tmp_path / "b.csv").read_text().splitlines()[:2] == ["# hello", "t"]
