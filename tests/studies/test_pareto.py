"""The Pareto study (NSGA-II, local refinement, densification, over accuracy, energy, mass)
on a reduced config: the front is nondominated and reproducible through the FMU, re-verified
at a tighter tolerance and carrying each design's Pareto criticality, the hypervolume never
decreases through the phases, a run resumed in any phase ends with the same front, a Dask
LocalCluster gives the same front as the local pool, config errors name their key, and a
reduced run already reaches the J2 design's region.

The reduced run: population 60, 30 generations (1800 evaluations), then 2 refinement rounds
of 10 inner weights and 2 densification passes of 500 designs, seed 1, the default
config otherwise. The default run (100 x 40, 12 rounds of 40 inner weights, 3 passes up to
60 000 evaluations) is `make pareto`; tests/studies/test_pareto_reference.py holds it to the
best-known front.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from reduced_pareto import (
    DENSIFY,
    GENS,
    NSGA_EVALS,
    PASSES,
    POP,
    ROUNDS,
    read_front,
    reduced,
    write_config,
)

from pipeline import cli
from pipeline.config import ConfigError
from pipeline.fmi.evaluate import Evaluator
from pipeline.paths import CONFIGS, fmu_path
from pipeline.search import refine
from pipeline.search.archive import Archive
from pipeline.search.checkpoint import CheckpointError
from pipeline.studies import _pareto_phases, pareto

NAMES = ["k_b", "k_t", "delta_b", "delta_t"]
OBJ = ["accuracy", "energy", "mass"]
OUTPUTS = ["J1", "J2", "m3", "m4", "Omega", "tau_peak", "alpha_margin", "dyad_margin"]
OUTPUTS += ["estimated_error"]  # the FMU's own estimate of its costs' error
COLUMNS = [*NAMES, *OBJ, *OUTPUTS, "reverified_error", "criticality"]
M12 = 0.071 + 0.195  # links 1 and 2 [kg]: mass = M12 + m3 + m4
TOLERANCE = tomllib.loads((CONFIGS / "pareto.toml").read_text())["problem"]["tolerance"]
# what the reduced run reaches of the J2 design: a front design within this relative margin
# in every objective (measured +1.91 %; the full default run gets below +1 %, see
# docs/pareto.md sec. 5)
REDUCED_J2_MARGIN = 0.03


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    """The reduced run on the local fork pool (2 workers), uninterrupted."""
    root = tmp_path_factory.mktemp("pareto")
    out = root / "local"
    path = write_config(root / "local.toml", reduced(out))
    summary = pareto.run(path)
    return {"out": out, "summary": summary, "front": read_front(out), "config": path}


# ----------------------------------------------------------------------------- the front


def test_front_csv_is_readable_with_provenance(local_run):
    out, front, s = local_run["out"], local_run["front"], local_run["summary"]
    assert list(front.columns) == COLUMNS
    assert len(front) == s["front_size"] >= 20
    header = [ln for ln in (out / "front.csv").read_text().splitlines() if ln.startswith("# ")]
    text = "\n".join(header)
    assert "seed = 1" in text and f"generations = {GENS}" in text
    assert f"evaluations = {s['evaluations']}" in text and s["evaluations"] > NSGA_EVALS
    assert "accuracy: every design re-evaluated at tolerance 2e-12" in text
    assert "criticality: " in text
    sha = s["provenance"]["fmu_sha256"]["ZeroDynamics"]
    assert len(sha) == 64 and sha in text
    assert f"config hash = {s['provenance']['config_hash']}" in text
    assert "pymoo 0.6.2" in text and "date = " in text
    # sorted by accuracy; every design in the box and feasible (Omega > 0)
    assert np.all(np.diff(front["accuracy"].to_numpy()) >= 0)
    box = np.array([[0, 1], [0, 1], [0.01, 0.03], [0.01, 0.03]])
    x = front[NAMES].to_numpy()
    assert np.all((x >= box[:, 0]) & (x <= box[:, 1]))
    assert front["Omega"].min() > 0


def test_front_rows_are_mutually_nondominated(local_run):
    f = local_run["front"][OBJ].to_numpy()
    le = np.all(f[:, None, :] <= f[None, :, :], axis=2)
    lt = np.any(f[:, None, :] < f[None, :, :], axis=2)
    np.fill_diagonal(le, False)
    assert not np.any(le & lt), "a row dominates another"
    assert not np.any(le & le.T), "two rows have equal objectives"


def test_archive_equals_brute_force_nondominated_set():
    """Archive.add in batches == the nondominated set of everything added (with ties)."""
    rng = np.random.default_rng(7)
    n = 600
    f = rng.integers(0, 12, size=(n, 3)).astype(float)  # coarse grid: many ties
    rows = np.zeros((n, len(COLUMNS)))
    rows[:, 0] = np.arange(n)
    rows[:, 4:7] = f
    archive = Archive(tuple(COLUMNS), 4, 3)
    for i in range(0, n, 37):
        archive.add(rows[i : i + 37])
    dominated = np.array(
        [np.any(np.all(f <= f[i], axis=1) & np.any(f < f[i], axis=1)) for i in range(n)]
    )
    expected = {tuple(v) for v in f[~dominated]}
    got = [tuple(v) for v in archive.F]
    assert len(got) == len(set(got)) == len(expected)
    assert set(got) == expected


def test_rows_reproduce_through_the_fmu(local_run):
    """Re-evaluating every row through a fresh serial evaluator: 1e-9 relative."""
    front = local_run["front"]
    with Evaluator(fmu_path("ZeroDynamics"), NAMES, tolerance=TOLERANCE) as ev:
        results = ev.evaluate_many(front[NAMES].to_numpy(), workers=1)
    assert all(r.feasible for r in results)
    for name in [*OBJ, "J1", "J2", "m3", "m4", "Omega"]:
        again = np.array([r.values[name] for r in results])
        stored = front[name].to_numpy()
        np.testing.assert_allclose(again, stored, rtol=1e-9, atol=0, err_msg=name)
    np.testing.assert_allclose(front["mass"], M12 + front["m3"] + front["m4"], rtol=1e-12)


# ----------------------------------------------------------------------------- hypervolume


def hv2d(points: np.ndarray, ref: np.ndarray) -> float:
    """Area dominated by 2-D points (minimisation) up to ref."""
    p = points[np.all(points < ref, axis=1)]
    if len(p) == 0:
        return 0.0
    p = p[np.lexsort((p[:, 1], p[:, 0]))]
    area, best_y = 0.0, ref[1]
    for i, (x, y) in enumerate(p):
        x_next = p[i + 1, 0] if i + 1 < len(p) else ref[0]
        best_y = min(best_y, y)
        area += (x_next - x) * (ref[1] - best_y)
    return area


def hv3d(points: np.ndarray, ref: np.ndarray) -> float:
    """Volume dominated by 3-D points up to ref, by slicing along the third objective."""
    p = points[np.all(points < ref, axis=1)]
    p = p[np.argsort(p[:, 2])]
    volume = 0.0
    for i in range(len(p)):
        z_next = p[i + 1, 2] if i + 1 < len(p) else ref[2]
        volume += hv2d(p[: i + 1, :2], ref[:2]) * (z_next - p[i, 2])
    return volume


def test_hypervolume_never_decreases_and_matches_an_independent_count(local_run):
    s, front = local_run["summary"], local_run["front"]
    hv = np.array(s["hypervolume"]["history"])
    phases = s["hypervolume"]["phase_history"]
    assert phases == (
        ["NSGA-II"] * GENS
        + [f"refine {r + 1}" for r in range(ROUNDS)]
        + [f"densify {p + 1}" for p in range(PASSES)]
    )
    assert np.all(np.diff(hv) >= 0.0)
    assert hv[-1] > 1.5 * hv[0] > 0
    assert hv[GENS + ROUNDS - 1] > hv[GENS - 1]  # the refinement adds to what NSGA-II found
    assert hv[-1] > hv[GENS + ROUNDS - 1]  # ... and the densification to that
    evals = s["hypervolume"]["evaluations_history"]
    assert evals[GENS - 1] == NSGA_EVALS and evals[-1] == s["evaluations"]
    refined = sum(r["evaluations"] for r in s["refine"].values())
    densified = sum(p["designs"] for p in s["densify"].values())
    assert evals[GENS + ROUNDS - 1] == NSGA_EVALS + refined
    # the passes evaluate their designs, an equal share each
    assert s["evaluations"] == NSGA_EVALS + refined + densified
    assert [p["designs"] for p in s["densify"].values()] == [DENSIFY // 2] * 2
    # most of the interpolated designs land on the front (the paper's case: 90-97 %)
    assert all(p["on_front"] > 0.5 * p["designs"] for p in s["densify"].values())
    raw = np.array(s["hypervolume"]["raw_history"])
    assert np.all(np.diff(raw) >= 0.0)
    # the final values against a slicing hypervolume of front.csv (scaled and raw)
    config = tomllib.loads(local_run["config"].read_text())
    log_scale = np.array(config["problem"]["log_scale"])
    ref = np.array(config["hypervolume"]["reference"])

    def scaled(f):
        return np.where(log_scale > 0, np.log1p(f / np.where(log_scale > 0, log_scale, 1)), f)

    # front.csv: the archive less what the re-verification dropped
    f = front[OBJ].to_numpy()
    assert hv3d(scaled(f), scaled(ref)) == pytest.approx(s["hypervolume"]["exported"], rel=1e-9)
    assert hv3d(f, ref) == pytest.approx(s["hypervolume"]["exported_raw"], rel=1e-9)
    assert s["hypervolume"]["exported"] <= hv[-1] * (1 + 1e-12)
    if s["verification"]["dropped"] == 0:
        assert s["hypervolume"]["exported"] == pytest.approx(hv[-1], rel=1e-12)
        assert s["hypervolume"]["exported_raw"] == pytest.approx(raw[-1], rel=1e-12)


# ----------------------------------------------------------------------------- resume


def test_resume_after_an_interruption_gives_the_identical_front(local_run, tmp_path, monkeypatch):
    """Interrupted in generation 11 (after NSGA-II's ask advanced its random generator);
    the checkpoint of generation 8 (every 4) resumes to the uninterrupted front."""
    out = tmp_path / "resumed"
    path = write_config(tmp_path / "resumed.toml", reduced(out, workers=1))
    calls = {"n": 0}
    original = Evaluator.evaluate_many

    def interrupt(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 11:
            raise KeyboardInterrupt("simulated kill")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Evaluator, "evaluate_many", interrupt)
    with pytest.raises(KeyboardInterrupt):
        pareto.run(path)
    monkeypatch.setattr(Evaluator, "evaluate_many", original)
    assert not (out / "front.csv").exists()
    # data only: numeric arrays and a JSON text, nothing that needs pickle to load
    with np.load(out / "checkpoint.npz", allow_pickle=False) as npz:
        assert all(npz[name].dtype.kind in "biuf" for name in npz.files)
        meta = json.loads(npz["meta"].tobytes())
        assert npz["state.algorithm.pop.X"].shape == (POP, 4)
    assert meta["state"]["generation"] == 8 and meta["state"]["counts"]["evaluations"] == 8 * POP
    assert meta["state"]["algorithm"]["n_iter"] == 9  # pymoo's counter: the next generation

    summary = pareto.run(path, resume=True)
    assert summary["session"]["resumed_at_generation"] == 8
    assert summary["evaluations"] == local_run["summary"]["evaluations"]
    assert summary["session"]["evaluations"] == summary["evaluations"] - 8 * POP
    resumed = read_front(out)
    pd.testing.assert_frame_equal(resumed, local_run["front"], check_exact=True)
    assert summary["hypervolume"]["history"] == local_run["summary"]["hypervolume"]["history"]
    assert summary["infeasible_reasons"] == local_run["summary"]["infeasible_reasons"]


def killed_on_second_call(monkeypatch, owner, name: str, path: Path, out: Path) -> dict:
    """Run the study of `path` with owner.<name> raising KeyboardInterrupt on its second
    call (a simulated kill); the state of the checkpoint it left in `out`."""
    calls = {"n": 0}
    original = getattr(owner, name)

    def interrupt(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt("simulated kill")
        return original(*args, **kwargs)

    monkeypatch.setattr(owner, name, interrupt)
    with pytest.raises(KeyboardInterrupt):
        pareto.run(path)
    monkeypatch.setattr(owner, name, original)
    with np.load(out / "checkpoint.npz", allow_pickle=False) as npz:
        return json.loads(npz["meta"].tobytes())["state"]


def test_resume_in_the_refinement_gives_the_identical_front(local_run, tmp_path, monkeypatch):
    """Interrupted in refinement round 2: the checkpoint written after round 1 resumes
    (NSGA-II is not run again) to the uninterrupted front."""
    out = tmp_path / "resumed_refine"
    path = write_config(tmp_path / "resumed_refine.toml", reduced(out))
    state = killed_on_second_call(monkeypatch, refine, "run_tasks", path, out)
    assert state["generation"] == GENS and state["refine_rounds"] == 1
    summary = pareto.run(path, resume=True)
    assert summary["session"]["resumed_at_generation"] == GENS
    assert summary["evaluations"] == local_run["summary"]["evaluations"]
    pd.testing.assert_frame_equal(read_front(out), local_run["front"], check_exact=True)
    assert summary["hypervolume"]["history"] == local_run["summary"]["hypervolume"]["history"]
    assert summary["hypervolume"]["phase_history"][-ROUNDS - PASSES : -PASSES] == [
        "refine 1",
        "refine 2",
    ]


def test_resume_in_the_densification_gives_the_identical_front(local_run, tmp_path, monkeypatch):
    """Interrupted in densification pass 2: the checkpoint written after pass 1 resumes (no
    refinement round again) to the uninterrupted front."""
    out = tmp_path / "resumed_densify"
    path = write_config(tmp_path / "resumed_densify.toml", reduced(out))
    state = killed_on_second_call(monkeypatch, _pareto_phases, "evaluate_on", path, out)
    assert state["refine_rounds"] == ROUNDS and state["densify_passes"] == 1
    summary = pareto.run(path, resume=True)
    assert summary["evaluations"] == local_run["summary"]["evaluations"]
    assert summary["densify"] == local_run["summary"]["densify"]
    pd.testing.assert_frame_equal(read_front(out), local_run["front"], check_exact=True)
    assert summary["hypervolume"]["history"] == local_run["summary"]["hypervolume"]["history"]


def test_resume_refuses_a_checkpoint_of_another_config(local_run, tmp_path, capsys):
    """Another seed, same output folder: a CheckpointError with both hashes; the CLI prints
    it without a traceback and exits with 2; nothing in the folder changes."""
    config = tomllib.loads(local_run["config"].read_text())
    config["nsga2"]["seed"] = 2
    path = write_config(tmp_path / "other_seed.toml", config)  # same output folder
    theirs = pareto.search_hash(pareto.load(local_run["config"]))
    ours = pareto.search_hash(pareto.load(path))
    assert theirs != ours
    before = {p.name: p.stat().st_mtime_ns for p in local_run["out"].iterdir()}
    with pytest.raises(CheckpointError, match=f"different config hash: {theirs} .* {ours} "):
        pareto.run(path, resume=True)
    assert cli.main(["pareto", "--config", str(path), "--resume"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("checkpoint error: ") and "Traceback" not in err
    assert theirs in err and ours in err and "run without --resume" in err
    assert {p.name: p.stat().st_mtime_ns for p in local_run["out"].iterdir()} == before


# ----------------------------------------------------------------------------- Dask


def test_dask_local_cluster_gives_the_same_front(local_run, tmp_path, monkeypatch):
    """DASK_SCHEDULER=local: a LocalCluster of 2 workers, batches of 10; the same front,
    and nothing left in the temporary folder (no dask-scratch-space, no extracted FMUs)."""
    tmp = tmp_path / "tmpdir"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    monkeypatch.setenv("DASK_SCHEDULER", "local")
    out = tmp_path / "dask"
    config = reduced(out, dask={"scheduler": "", "local_workers": 2, "batch_size": 10})
    summary = pareto.run(write_config(tmp_path / "dask.toml", config))
    assert summary["evaluated_on"] == "dask local (2 workers)"
    pd.testing.assert_frame_equal(read_front(out), local_run["front"], check_exact=True)
    assert summary["hypervolume"]["history"] == local_run["summary"]["hypervolume"]["history"]
    assert sorted(os.listdir(tmp)) == []


def test_dask_backend_on_a_scheduler_address(tmp_path, monkeypatch):
    """DaskBackend(address): a client of a running cluster (here a LocalCluster started by
    the test) returns the batches in order, with the serial numbers."""
    import dask
    from distributed import LocalCluster

    from pipeline.fmi.backends import DaskBackend

    rng = np.random.default_rng(3)
    designs = rng.uniform([0, 0, 0.01, 0.01], [1, 1, 0.03, 0.03], size=(60, 4))
    with (
        dask.config.set({"temporary-directory": str(tmp_path)}),
        LocalCluster(
            n_workers=2, threads_per_worker=2, dashboard_address=None, local_directory=tmp_path
        ) as cluster,
    ):
        monkeypatch.setenv("DASK_SCHEDULER", cluster.scheduler_address)
        backend = DaskBackend()  # the address from DASK_SCHEDULER
        try:
            assert backend.address == cluster.scheduler_address and backend.workers == 2
            with Evaluator(fmu_path("ZeroDynamics"), NAMES, tolerance=TOLERANCE) as ev:
                serial = ev.evaluate_many(designs, workers=1)
                dask_results = ev.evaluate_many(designs, backend=backend, chunk_size=7)
        finally:
            backend.close()
    assert [r.design for r in dask_results] == [r.design for r in serial]
    assert [r.reason for r in dask_results] == [r.reason for r in serial]
    for name in ["J1", "accuracy", "energy", "mass", "Omega"]:
        a = np.array([r.values[name] for r in dask_results])
        b = np.array([r.values[name] for r in serial])
        np.testing.assert_array_equal(a, b, err_msg=name)  # NaN where infeasible, in both


# ----------------------------------------------------------------------------- config


@pytest.mark.parametrize(
    "change, key",
    [
        ({"nsga2": {"popsize": POP}}, "nsga2.popsize"),
        ({"termination": {"n_gen": "many"}}, "termination.n_gen"),
        ({"nsga2": {"pop_size": 2}}, "nsga2.pop_size"),
        (
            {"problem": {"variables": {"k_b": [0, 1], "delta_b": [0.03, 0.01]}}},
            "problem.variables.delta_b",
        ),
        ({"hypervolume": {"reference": [1.0, 100.0]}}, "hypervolume.reference"),
        ({"hypervolume": {"reference": [1.0, -1.0, 0.52]}}, "hypervolume.reference"),
        ({"decision": {"pseudo_weights": [0.5, -0.5, 0.5]}}, "decision.pseudo_weights"),
        ({"problem": {"objectives": ["accuracy"]}}, "problem.objectives"),
        (
            {"reference_designs": {"designs": {"J2": [0.1, 0.0, 0.005, 0.02]}}},
            "reference_designs.designs.J2",
        ),
        ({"dask": {"batch_size": 0}}, "dask.batch_size"),
        ({"checkpoint": {"every": -1}}, "checkpoint.every"),
        ({"checkpoint": {"file": "checkpoint.pkl"}}, "checkpoint.file"),
        ({"checkpoint": {"file": "../elsewhere/checkpoint.npz"}}, "checkpoint.file"),
        ({"workers": 1.5}, "workers"),
        ({"densify": {"passes": 2, "evaluations": 0}}, "densify.evaluations"),
        ({"densify": {"passes": -1}}, "densify.passes"),
    ],
)
def test_config_errors_name_the_key(tmp_path, change, key):
    path = write_config(tmp_path / "bad.toml", reduced(tmp_path / "out", **change))
    with pytest.raises(ConfigError, match=rf"\b{key.replace('.', '[.]')}\b"):
        pareto.load(path)
    assert not (tmp_path / "out").exists()


def test_cli_reports_a_config_error_with_exit_code_2(tmp_path, capsys):
    path = write_config(tmp_path / "bad.toml", reduced(tmp_path / "out", colour="blue"))
    assert cli.main(["pareto", "--config", str(path)]) == 2
    assert "unknown key 'colour'" in capsys.readouterr().err


def test_default_config_is_valid_and_is_the_full_run():
    config = pareto.load(CONFIGS / "pareto.toml")
    assert config["nsga2"]["pop_size"] == 100 and config["termination"]["n_gen"] == 40
    assert config["refine"]["rounds"] == 12 and config["refine"]["inside"] == 40
    assert config["nsga2"]["snap_prob"] == 0.1
    assert config["refine"]["max_evaluations"] == 48_000
    assert config["densify"] == {"passes": 3, "evaluations": 12_000}
    assert config["reference_designs"]["margin"] == 0.01


# ----------------------------------------------------------------------------- decisions


def test_reduced_run_reaches_the_j2_design_region(local_run, spec):
    """The paper's J2 design (docs/case_study.md sec. 7.6) against the front: the summary's
    margin is recomputed from front.csv, and a reduced run gets within REDUCED_J2_MARGIN."""
    opt = spec["optima"]["opt4_J2"]
    ref = local_run["summary"]["reference_designs"]["J2"]
    assert ref["feasible"] and ref["reason"] == ""
    assert ref["outputs"]["J1"] == pytest.approx(opt["J1"], rel=1e-6)
    assert ref["outputs"]["J2"] == pytest.approx(opt["J2"], rel=1e-6)
    assert ref["objectives"]["mass"] == pytest.approx(M12 + opt["m3"] + opt["m4"], rel=1e-6)
    target = np.array([ref["objectives"][o] for o in OBJ])
    f = local_run["front"][OBJ].to_numpy()
    margins = np.max(f / target - 1.0, axis=1)
    assert margins.min() == pytest.approx(ref["closest_margin"], rel=1e-12)
    assert ref["closest_margin"] < REDUCED_J2_MARGIN
    best = ref["closest_front_design"]
    assert all(best[o] <= (1 + REDUCED_J2_MARGIN) * target[i] for i, o in enumerate(OBJ))
    assert ref["within_margin"] == (ref["closest_margin"] <= 0.01)


def test_picks_are_front_designs_and_the_pseudo_weight_pick_is_the_closest(local_run):
    import json

    out, front = local_run["out"], local_run["front"]
    picks = json.loads((out / "picks.json").read_text())
    rows = {tuple(r) for r in front[NAMES].to_numpy()}
    assert 1 <= len(picks["knees"]) <= 10
    for knee in picks["knees"]:
        assert tuple(knee["p"][n] for n in NAMES) in rows
        assert knee["accuracy"] <= 0.05  # decision.max_accuracy: the designs that do the task
    # pseudo-weights recomputed here among the front designs with accuracy <= 0.05:
    # w_i = (nadir_i - f_i) / (nadir_i - ideal_i), normalized
    task = front[front["accuracy"] <= 0.05].reset_index(drop=True)
    assert picks["task"] == {
        "rule": "accuracy <= 0.05 (decision.max_accuracy)",
        "designs": len(task),
        "of": len(front),
        "applied": True,
    }
    s = np.log1p(task[OBJ].to_numpy() / np.array([1e-3, 1e-4, 1.0]))
    s[:, 2] = task["mass"].to_numpy()
    w = (s.max(0) - s) / (s.max(0) - s.min(0))
    w /= w.sum(axis=1, keepdims=True)
    wanted = np.array([0.4, 0.3, 0.3])
    i = int(np.argmin(np.abs(w - wanted).sum(axis=1)))
    pick = picks["pseudo_weights"]
    assert pick["requested"] == pytest.approx(wanted.tolist(), rel=1e-12)
    assert pick["design"]["p"] == dict(zip(NAMES, task.loc[i, NAMES], strict=True))
    np.testing.assert_allclose(pick["achieved"], w[i], rtol=1e-12)


def test_figures_and_summary(local_run):
    out, s = local_run["out"], local_run["summary"]
    for name in s["files"]:
        size = (out / name).stat().st_size
        assert size > (10_000 if name.endswith((".png", ".pdf")) else 1_000), name
    assert {"front_3d.png", "front_projections.png", "hypervolume.png"} <= set(s["files"])
    assert 0 < s["infeasible"] < s["evaluations"]
    assert sum(s["infeasible_reasons"].values()) == s["infeasible"]
    assert s["evaluated_on"] == "fork pool (2 workers)"
    # the rate is the session's evaluations over its time (how fast: make bench, not a test)
    session = s["session"]
    assert session["evaluations"] == s["evaluations"] and session["optimization_time_s"] > 0
    assert session["evaluations_per_s"] == session["evaluations"] / session["optimization_time_s"]
    assert math.isfinite(s["wall_time_s"]) and s["wall_time_s"] > s["optimization_time_s"]


# ----------------------------------------------------------------------------- front checks


def test_every_front_design_is_reverified_and_its_error_is_a_column(local_run):
    """Two error columns: the FMU's own estimate (estimated_error, <= its accept_error 1e-6),
    and the difference to the run at the tighter tolerance (reverified_error), within it:
    the FMU's estimate bounds what the re-verification measures (plus a floor of 1e-8 for
    the tighter run's own error)."""
    s, front = local_run["summary"], local_run["front"]
    v = s["verification"]
    assert v["tolerance"] == pytest.approx(TOLERANCE / 100, rel=1e-12)
    assert v["designs"] - v["dropped"] == len(front) == s["front_size"]
    own = front["estimated_error"].to_numpy()
    assert np.all((own > 0) & (own <= 1e-6))
    err = front["reverified_error"].to_numpy()
    assert np.all(err <= own + 1e-8)
    assert v["max_error_allowed"] == 1e-6
    assert np.all(np.isfinite(err)) and np.all(err <= 1e-6)
    assert v["error_worst"] == pytest.approx(err.max(), rel=1e-12)
    assert v["error_median"] == pytest.approx(np.median(err), rel=1e-12)
    assert sum(v["dropped_reasons"].values()) == v["dropped"]


def test_criticality_column_against_an_independent_computation(local_run):
    """For 6 front designs (seeded pick): central differences recomputed here through a fresh
    evaluator, and the minimum over the simplex by SLSQP instead of NNLS: same measure.
    The summary's median and worst are those of the column."""
    from scipy.optimize import minimize

    s, front = local_run["summary"], local_run["front"]
    c = front["criticality"].to_numpy()
    crit = s["criticality"]
    finite = c[np.isfinite(c)]
    assert crit["designs"] == len(front) and crit["not_computed"] == len(c) - len(finite)
    assert crit["median"] == pytest.approx(np.median(finite), rel=1e-12)
    assert crit["worst"] == pytest.approx(finite.max(), rel=1e-12)
    assert np.all(finite >= 0.0)

    log_scale = np.array([1e-3, 1e-4, 0.0])

    def scaled(f):
        return np.where(log_scale > 0, np.log1p(f / np.where(log_scale > 0, log_scale, 1)), f)

    s_all = scaled(front[OBJ].to_numpy())
    lo_f, span_f = s_all.min(axis=0), np.ptp(s_all, axis=0)
    box = np.array([[0, 1], [0, 1], [0.01, 0.03], [0.01, 0.03]], dtype=float)
    h = crit["step"]
    rng = np.random.default_rng(1)
    picks = rng.choice(np.flatnonzero(np.isfinite(c)), size=6, replace=False)
    with Evaluator(fmu_path("ZeroDynamics"), NAMES, tolerance=TOLERANCE) as ev:
        for i in picks:
            u = (front.loc[i, NAMES].to_numpy(float) - box[:, 0]) / np.ptp(box, axis=1)
            s0 = (s_all[i] - lo_f) / span_f
            grad = np.empty((3, 4))
            for k in range(4):

                def at(du, k=k, u=u):
                    v = u.copy()
                    v[k] += du
                    e = ev(box[:, 0] + v * np.ptp(box, axis=1))
                    return (scaled(np.array([e.values[o] for o in OBJ])) - lo_f) / span_f

                if u[k] - h < 0:
                    grad[:, k] = (4 * at(h) - at(2 * h) - 3 * s0) / (2 * h)
                elif u[k] + h > 1:
                    grad[:, k] = -(4 * at(-h) - at(-2 * h) - 3 * s0) / (2 * h)
                else:
                    grad[:, k] = (at(h) - at(-h)) / (2 * h)
            low, high = u <= h, u >= 1 - h

            def norm2(w, g=grad, low=low, high=high):
                v = w @ g
                p = np.where(low, np.minimum(v, 0), np.where(high, np.maximum(v, 0), v))
                return float(p @ p)

            best = min(
                minimize(norm2, w0, method="SLSQP", bounds=[(0, 1)] * 3,
                         constraints=[{"type": "eq", "fun": lambda w: w.sum() - 1}],
                         options={"ftol": 1e-14}).fun
                for w0 in np.eye(3) * 0.98 + 0.01 / 1.0
            )  # fmt: skip
            # SLSQP's minimum is itself only good to ~1e-12 in c^2, hence abs 1e-5 in c
            assert c[i] == pytest.approx(np.sqrt(max(best, 0.0)), rel=1e-3, abs=1e-5), i
