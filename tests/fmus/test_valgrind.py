"""Memory safety of the FMU binaries: the raw C FMI driver under valgrind (no errors, no leaks)."""

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_zero_dynamics_fmu_is_clean_under_valgrind():
    run = subprocess.run(
        ["bash", str(ROOT / "tools" / "valgrind_check.sh")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert "no errors, no leaks" in run.stdout
    seconds, j1, status = run.stdout.split()[:3]
    # the run it checked is a real one: the last design's J1 (docs/case_study.md sec. 7.5:
    # 0.02051507143558639)
    assert abs(float(j1) - 0.02051507143558639) < 1e-6 * 0.0205 and status == "0"


def test_mechanism_fmu_is_clean_under_valgrind():
    """The plant, FMI 2 and FMI 3: its default experiment, a refused parameter, Reset, the
    experiment again (the same rows), FreeInstance."""
    run = subprocess.run(
        ["bash", str(ROOT / "tools" / "valgrind_mechanism.sh")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert "no errors, no leaks" in run.stdout
    assert "fmi2: 1001 rows" in run.stdout and "fmi3: 1001 rows" in run.stdout


def test_closed_loop_is_clean_under_valgrind():
    """The raw C closed loop over the plant and the controller (fmus/tests/closed_loop.c):
    300 steps twice with Reset, without and with the delay compensation, the deferred
    outputs read, FreeInstance."""
    run = subprocess.run(
        ["bash", str(ROOT / "tools" / "valgrind_closed_loop.sh")],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert "no errors, no leaks" in run.stdout
    lines = run.stdout.splitlines()[:2]
    assert len(lines) == 2 and all(len(line.split()) == 5 for line in lines), run.stdout
