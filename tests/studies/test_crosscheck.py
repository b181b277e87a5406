"""`make crosscheck` (pipeline/studies/crosscheck.py): the table and summary.json (in the
results folder the other studies use), and a tolerance it cannot meet turning into a failed
row and exit status 1."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pipeline import runner
from pipeline.paths import CONFIGS
from pipeline.studies import crosscheck


def config(tmp_path: Path, output: str | None = None, **tolerances: float) -> Path:
    text = (CONFIGS / "crosscheck.toml").read_text()
    values = {"output": f'"{output or tmp_path}"', **{k: repr(v) for k, v in tolerances.items()}}
    for key, value in values.items():
        lines = [
            f"{key} = {value}" if line.startswith(f"{key} =") else line
            for line in text.splitlines()
        ]
        text = "\n".join(lines)
    path = tmp_path / "crosscheck.toml"
    path.write_text(text)
    return path


def test_crosscheck_passes_and_writes_the_table(tmp_path, capsys, monkeypatch):
    # a relative output is in the results folder (SYNERGY_RESULTS), as for the other studies
    monkeypatch.setattr(runner, "RESULTS", tmp_path / "results")
    crosscheck.run(config(tmp_path, output="cc"))
    printed = capsys.readouterr().out
    assert "tool" in printed and "max deviation" in printed and "pass/fail" in printed
    summary = json.loads((tmp_path / "results" / "cc" / "summary.json").read_text())
    rows = summary["rows"]
    tools = {r["tool"] for r in rows}
    assert {"FMI 2 vs FMI 3 (fmpy)", "Ecos vs fmpy", "rumoca Modelica vs C FMU"} <= tools
    assert summary["all_passed"] is True
    for r in rows:
        assert r["error"] == ""
        if r["tolerance"] is not None:
            assert r["passed"] is True and r["max_deviation"] <= r["tolerance"], r
    modelica = [r for r in rows if r["tool"] == "rumoca Modelica vs C FMU"]
    assert len(modelica) == 7 and all(0 < r["max_deviation"] < 1e-6 for r in modelica)
    # Ecos, the SSP file and the Jacobi Master run the same System: bitwise equal
    same = [r for r in rows if r["tool"].startswith(("Ecos vs fmpy", "SSP file", "FMI 2"))]
    assert len(same) == 9
    for r in same:
        # Ecos defines no stopTime: ZeroDynamics then ends each internal step at every
        # communication point, fmpy's run steps on to the stop time (measured 7e-11)
        zd = r["tool"] == "Ecos vs fmpy" and r["model"].startswith("ZeroDynamics")
        assert r["max_deviation"] <= (1e-9 if zd else 0.0), r
    # the Jacobi vs Gauss-Seidel row shows the coupling delay, O(h): 0.054 at h = 1 ms
    info = [r for r in rows if r["passed"] is None]
    assert len(info) == 1 and info[0]["max_deviation"] == pytest.approx(0.0540055, rel=1e-5)


def test_crosscheck_fails_a_tolerance_it_cannot_meet(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        crosscheck.run(config(tmp_path, modelica_vs_fmu=1e-13))
    assert exit_info.value.code == 1
    assert "FAIL" in capsys.readouterr().out
    summary = json.loads((tmp_path / "summary.json").read_text())
    failed = [r for r in summary["rows"] if r["passed"] is False]
    assert {r["tool"] for r in failed} == {"rumoca Modelica vs C FMU"}
