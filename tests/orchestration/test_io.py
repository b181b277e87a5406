"""Results files honour the user's umask (issue 12, item 7): what goes through pipeline/files.py
(atomic writes from a 0600 temporary file) gets 0666 & ~umask, like a plain open(), so
colleagues sharing a results folder can read it; no temporary file is left behind.
"""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest
from reduced_pareto import reduced, write_config

from pipeline import files
from pipeline.studies import pareto

MODES = {0o022: 0o644, 0o077: 0o600, 0o002: 0o664, 0o027: 0o640}


@pytest.fixture
def umask(request):
    old = os.umask(request.param)
    try:
        yield request.param
    finally:
        os.umask(old)


def mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.mark.parametrize("umask", sorted(MODES), indirect=True, ids=oct)
def test_every_writer_gives_the_umask_mode(umask, tmp_path):
    assert files.umask() == umask
    files.write_json_atomic(tmp_path / "a.json", {"x": 1})
    files.write_csv_atomic(tmp_path / "b.csv", {"x": [1.0, 2.0]}, ["a comment"])
    files.write_bytes_atomic(tmp_path / "c.bin", b"\x00\x01")
    files.write_npz_atomic(tmp_path / "d.npz", {"x": np.arange(3.0)})
    (tmp_path / "e.txt").write_text("plain open()")  # the reference
    assert {p.name: mode(p) for p in tmp_path.iterdir()} == {
        name: MODES[umask] for name in ("a.json", "b.csv", "c.bin", "d.npz", "e.txt")
    }
    assert json.loads((tmp_path / "a.json").read_text()) == {"x": 1}
    with np.load(tmp_path / "d.npz", allow_pickle=False) as npz:
        np.testing.assert_array_equal(npz["x"], [0.0, 1.0, 2.0])


def test_replacing_a_file_gives_the_current_umask_mode(tmp_path):
    path = tmp_path / "summary.json"
    old = os.umask(0o077)
    try:
        files.write_json_atomic(path, {"run": 1})
        assert mode(path) == 0o600
        os.umask(0o022)
        files.write_json_atomic(path, {"run": 2})
        assert mode(path) == 0o644 and json.loads(path.read_text()) == {"run": 2}
    finally:
        os.umask(old)


STUDY_FILES = {
    "front.csv",
    "picks.json",
    "summary.json",
    "checkpoint.npz",
    "front.html",
    *(
        f"{base}.{ext}"
        for base in ("front_3d", "front_projections", "hypervolume")
        for ext in ("png", "pdf")
    ),
}


@pytest.mark.parametrize("umask", [0o022, 0o077], indirect=True, ids=oct)
def test_pareto_results_folder_has_the_umask_modes(umask, tmp_path):
    """A small Pareto run: every file of its results folder (CSV, JSON, the checkpoint,
    the PNG and PDF figures, front.html) and the folder itself follow the umask."""
    out = tmp_path / "out"
    config = reduced(out, workers=1)
    config["nsga2"]["pop_size"] = 16
    config["termination"]["n_gen"] = 3
    config["checkpoint"]["every"] = 1
    summary = pareto.run(write_config(tmp_path / "c.toml", config))
    assert summary["front_size"] >= 2  # so that the figures are drawn
    files = {p.name: mode(p) for p in out.iterdir()}
    assert set(files) == STUDY_FILES  # and no temporary file left
    assert files == dict.fromkeys(STUDY_FILES, MODES[umask])
    assert mode(out) == 0o777 & ~umask
