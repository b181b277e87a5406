"""The main job's config and its first step (the studies it runs have their own tests)."""

import json

import pytest

from pipeline import runner
from pipeline.config import ConfigError
from pipeline.studies import demo


def write(tmp_path, text: str):
    path = tmp_path / "demo.toml"
    path.write_text(text)
    return path


DESIGN = "[design]\nk_b = 0.12832292992290736\nk_t = 0.0\n"


def test_demo_writes_the_orbit_and_its_costs(tmp_path, spec):
    out = tmp_path / "out"
    demo.run(write(tmp_path, f'output = "{out}"\nstudies = []\n{DESIGN}'))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["evaluation"]["J1"] == pytest.approx(spec["optima"]["opt2"]["J1"], rel=1e-6)
    assert summary["center"]["is_center"] and summary["studies"] == {}
    # the orbit's turning point (docs/case_study.md sec. 10)
    assert summary["orbit"]["x_max"] == pytest.approx(-0.0045924, abs=1e-6)
    assert (out / "orbit.png").stat().st_size > 10_000
    rows = (out / "orbit.csv").read_text().splitlines()
    assert (
        rows[0].startswith("# ZeroDynamics FMU") and len(rows) == 2 + 1 + 401
    )  # comments, header, t = 0 and 400 steps


def test_a_relative_output_is_in_the_results_folder(tmp_path, monkeypatch):
    """As for the other studies: relative to SYNERGY_RESULTS (results/ by default)."""
    monkeypatch.setattr(runner, "RESULTS", tmp_path / "elsewhere")
    demo.run(write(tmp_path, f'output = "my_demo"\nstudies = []\n{DESIGN}'))
    summary = json.loads((tmp_path / "elsewhere" / "my_demo" / "summary.json").read_text())
    assert summary["files"] == ["orbit.png", "orbit.pdf", "orbit.csv", "summary.json"]


@pytest.mark.parametrize(
    "text,message",
    [
        ('studies = ["stifness"]\n' + DESIGN, "'stifness' is not one"),
        ("studies = [1]\n" + DESIGN, "studies = \\[1\\] is not allowed"),
        ("[design]\nk_b = -1.0\nk_t = 0.0\n", r"design.k_b = -1.0 is not allowed"),
        ("[design]\nk_b = 0.1\n", "missing key 'design.k_t'"),
        (DESIGN + "[simulation]\nstep = 3\n", "unknown key 'simulation.step'"),
    ],
)
def test_a_bad_demo_config_is_refused_before_anything_runs(tmp_path, text, message):
    out = tmp_path / "out"
    with pytest.raises(ConfigError, match=message):
        demo.run(write(tmp_path, f'output = "{out}"\n' + text))
    assert not out.exists()
