"""Data-only checkpoints (pipeline/search/checkpoint.py): the NSGA-II state restored from arrays and
JSON continues bitwise like the uninterrupted algorithm (for each kind of termination), the
file needs no pickle, and every kind of bad file - truncated, corrupt, another program's,
a pickle, another config, another FMU, another version - is a CheckpointError that says
so, never another exception and never code run from the file.

The algorithm runs on a cheap analytic stand-in for the FMU (same problem shape: 4
variables, 3 objectives, 1 constraint), so these tests take a second or two.
"""

from __future__ import annotations

import io
import json
import math
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest
from pymoo.problems.static import StaticProblem

from pipeline import cli
from pipeline.fmi.fmu import sha256
from pipeline.paths import CONFIGS, fmu_path
from pipeline.search import checkpoint
from pipeline.search.checkpoint import CheckpointError
from pipeline.studies import pareto
from pipeline.studies._common import problem_of


def fake_objectives(x: np.ndarray, limit: float, n_constr: int) -> tuple[np.ndarray, np.ndarray]:
    """Three objectives and the constraint x0 + x1 >= limit (for each of n_constr)."""
    f = np.column_stack(
        [x[:, 0] ** 2 + x[:, 2], (1 - x[:, 0]) ** 2 + x[:, 1], 10 * x[:, 3] + x[:, 1]]
    )
    g = (limit - x[:, 0] - x[:, 1])[:, None] * np.linspace(1.0, 2.0, n_constr)[None, :]
    return f, g


def generation(state: pareto.State, limit: float = 0.1) -> None:
    """One ask/tell generation as `pareto.optimize` does it, plus the archive and counters."""
    alg = state.algorithm
    pop = alg.ask()
    x = pop.get("X")
    f, g = fake_objectives(x, limit, alg.problem.n_ieq_constr)
    alg.evaluator.eval(StaticProblem(alg.problem, F=f, G=g), pop)
    alg.tell(infills=pop)
    feasible = g[:, 0] <= 0
    rows = np.zeros((int(feasible.sum()), len(state.archive.columns)))
    rows[:, :4], rows[:, 4:7] = x[feasible], f[feasible]
    state.archive.add(rows)
    state.counts.evaluations += len(x)
    state.counts.infeasible += int((~feasible).sum())
    state.counts.reasons["Omega <= 0"] = state.counts.infeasible
    state.generation += 1
    h = state.history
    h.hypervolume.append(0.5 + 0.01 * state.generation)
    h.hypervolume_raw.append(0.1 * state.generation)
    h.front_size.append(len(state.archive.rows))
    h.evaluations.append(state.counts.evaluations)
    h.phase.append("NSGA-II")
    state.optimization_time_s += 0.125


def save(path: Path, state: pareto.State, config: dict) -> None:
    """pareto.save_checkpoint with this config's identity (as `pareto.run` saves)."""
    identity = pareto.checkpoint_identity(config, problem_of(config))
    pareto.save_checkpoint(path, state, identity)


def config(**termination) -> dict:
    c = pareto.load(CONFIGS / "pareto.toml")
    c["nsga2"]["pop_size"] = 24
    c["nsga2"]["snap_prob"] = 0.0  # the runs these tests know (where the front stalls)
    c["termination"].update({"n_gen": 40, **termination})
    return c


def individuals(state: pareto.State) -> list[dict]:
    """Everything each design of the population holds (arrays as lists, exactly)."""
    return [
        {k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in vars(i).items()}
        for i in state.algorithm.pop
    ]


def run_out(state: pareto.State) -> int:
    n = 0
    while state.algorithm.has_next():
        generation(state)
        n += 1
    return n


@pytest.fixture
def saved(tmp_path):
    """A checkpoint after 6 generations (and the config and state it came from)."""
    c = config()
    state = pareto.new_state(c)
    for _ in range(6):
        generation(state)
    state.refined = True  # what a refinement phase leaves: JSON-like data
    state.refine_summary = {"rounds": 2, "gain": [0.5, float("inf")], "why": None}
    path = tmp_path / "checkpoint.npz"
    save(path, state, c)
    return {"path": path, "config": c, "state": state}


# ----------------------------------------------------------------------------- restoring


@pytest.mark.parametrize(
    "termination",
    [{}, {"n_eval": 500}, {"ftol": 0.05, "period": 4, "n_gen": 80}],
    ids=["n_gen", "n_eval", "ftol"],
)
def test_restored_algorithm_continues_bitwise(tmp_path, termination):
    """Save after 7 generations, restore into a fresh algorithm of the same config, run
    both to their termination: the same number of generations and bitwise the same
    population, counters, random generator and termination memory at the end."""
    c = config(**termination)
    a = pareto.new_state(c)
    for _ in range(7):
        generation(a)
    path = tmp_path / "c.npz"
    save(path, a, c)
    b = pareto.load_checkpoint(path, c)
    assert individuals(b) == individuals(a)
    assert b.sessions == 2 and a.sessions == 1
    assert b.archive.rows.tobytes() == a.archive.rows.tobytes()
    n = run_out(a)
    assert run_out(b) == n > 0
    assert individuals(b) == individuals(a)
    alg_a, alg_b = a.algorithm, b.algorithm
    assert alg_b.n_iter == alg_a.n_iter and alg_b.evaluator.n_eval == alg_a.evaluator.n_eval
    assert alg_b.random_state.bit_generator.state == alg_a.random_state.bit_generator.state
    arrays_a: dict = {}
    arrays_b: dict = {}
    term_a = checkpoint._encode_node(alg_a.termination, "t", arrays_a)
    assert checkpoint._encode_node(alg_b.termination, "t", arrays_b) == term_a
    assert all(np.array_equal(arrays_a[k], arrays_b[k]) for k in arrays_a)
    assert (b.generation, b.history, b.counts) == (a.generation, a.history, a.counts)
    if termination.get("ftol"):
        assert a.generation < 80  # the front-stall criterion ended the run, not n_gen


def test_infeasible_designs_in_the_population_are_restored(tmp_path):
    """After the first generation of a hard constraint most of the population is
    infeasible: NSGA-II gave those no rank and no crowding. They come back without them,
    and the run continues bitwise."""
    c = config()
    a = pareto.new_state(c)
    generation(a, limit=1.6)
    unranked = [ind for ind in a.algorithm.pop if "rank" not in ind.data]
    assert 0 < len(unranked) < len(a.algorithm.pop)
    path = tmp_path / "c.npz"
    save(path, a, c)
    b = pareto.load_checkpoint(path, c)
    assert individuals(b) == individuals(a)
    for _ in range(5):
        generation(a, limit=1.6)
        generation(b, limit=1.6)
    assert individuals(b) == individuals(a)


def test_ftol_resume_needs_the_termination_memory(tmp_path):
    """Without the sliding windows and previous fronts the ftol criterion remembers, a
    resumed run stops at another generation: the checkpoint must (and does) carry them."""
    c = config(ftol=0.05, period=4, n_gen=80)
    a = pareto.new_state(c)
    for _ in range(50):  # the front stalls at generation 65
        generation(a)
    path = tmp_path / "c.npz"
    save(path, a, c)
    b = pareto.load_checkpoint(path, c)
    forgetful = pareto.load_checkpoint(path, c)
    forgetful.algorithm.termination = pareto.new_state(c).algorithm.termination
    assert run_out(a) == run_out(b) == 65 - 50
    assert run_out(forgetful) == 80 - 50  # the window starts again: it runs to n_gen


def test_checkpoint_is_arrays_and_json_only(saved):
    with np.load(saved["path"], allow_pickle=False) as npz:
        kinds = {name: npz[name].dtype.kind for name in npz.files}
        meta = json.loads(npz["meta"].tobytes())
        x = npz["state.algorithm.pop.X"]
    assert set(kinds.values()) <= set("biuf")
    assert meta["format"] == checkpoint.FORMAT and meta["version"] == checkpoint.FORMAT_VERSION
    identity = meta["identity"]
    assert identity["config hash"] == pareto.search_hash(saved["config"])
    assert identity["FMU SHA-256"] == sha256(fmu_path("ZeroDynamics"))
    assert identity["Pareto state version"] == str(pareto.CHECKPOINT_VERSION)
    assert identity["pymoo version"] == "0.6.2"
    assert meta["state"]["generation"] == 6
    assert meta["state"]["refine_summary"] == {"rounds": 2, "gain": [0.5, math.inf], "why": None}
    assert meta["state"]["history"]["phase"] == ["NSGA-II"] * 6
    restored = pareto.load_checkpoint(saved["path"], saved["config"])
    assert restored.refined and restored.refine_summary == saved["state"].refine_summary
    assert restored.archive.columns == saved["state"].archive.columns
    assert (
        isinstance(restored.archive.columns, tuple) and restored.history == saved["state"].history
    )
    assert meta["state"]["algorithm"]["random_state"]["bit_generator"] == "PCG64"
    np.testing.assert_array_equal(x, saved["state"].algorithm.pop.get("X"))


# ----------------------------------------------------------------------------- bad files


def members(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as npz:
        return {name: npz[name] for name in npz.files}


def rewrite(path: Path, arrays: dict, **kwargs) -> Path:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays, **kwargs)
    path.write_bytes(buffer.getvalue())
    return path


def with_meta(path: Path, change) -> Path:
    arrays = members(path)
    meta = json.loads(arrays["meta"].tobytes())
    change(meta)
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    return rewrite(path, arrays)


class Payload:
    """A pickle that, if loaded, would write a file (what a hostile checkpoint could do)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (self.marker, "code ran"))


def corrupt_truncated(path, tmp_path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def corrupt_empty(path, tmp_path):
    path.write_bytes(b"")


def corrupt_bit_flip(path, tmp_path):
    arrays = members(path)
    rewrite(path, arrays)  # uncompressed: flip a byte inside the X array's data
    data = bytearray(path.read_bytes())
    offset = bytes(data).index(arrays["state.algorithm.pop.X"].tobytes()[:16])
    data[offset + 3] ^= 0x40
    path.write_bytes(bytes(data))


def corrupt_pickle(path, tmp_path):
    path.write_bytes(pickle.dumps(Payload(tmp_path / "pwned")))


def corrupt_npz_with_object_array(path, tmp_path):
    arrays = members(path)
    arrays["state.archive.rows"] = np.array([Payload(tmp_path / "pwned")], dtype=object)
    rewrite(path, arrays, allow_pickle=True)


def corrupt_bad_json(path, tmp_path):
    arrays = members(path)
    arrays["meta"] = np.frombuffer(b'{"format": "synergistic-design checkpoint", ', np.uint8)
    rewrite(path, arrays)


def corrupt_no_meta(path, tmp_path):
    arrays = members(path)
    del arrays["meta"]
    rewrite(path, arrays)


def corrupt_missing_array(path, tmp_path):
    arrays = members(path)
    del arrays["state.algorithm.pop.F"]
    rewrite(path, arrays)


def corrupt_wrong_dtype(path, tmp_path):
    arrays = members(path)
    arrays["state.algorithm.pop.X"] = arrays["state.algorithm.pop.X"].astype(np.float32)
    rewrite(path, arrays)


def corrupt_wrong_shape(path, tmp_path):
    arrays = members(path)
    arrays["state.archive.rows"] = arrays["state.archive.rows"][:, :5]
    rewrite(path, arrays)


def corrupt_extra_member(path, tmp_path):
    rewrite(path, {**members(path), "surprise": np.zeros(3)})


def corrupt_missing_key(path, tmp_path):
    with_meta(path, lambda m: m["state"]["algorithm"].pop("random_state"))


def corrupt_bad_rng_state(path, tmp_path):
    def change(m):
        m["state"]["algorithm"]["random_state"]["state"]["inc"] = "zero"

    with_meta(path, change)


def corrupt_wrong_type(path, tmp_path):
    with_meta(path, lambda m: m["state"].update(generation="six"))


def corrupt_npy(path, tmp_path):
    np.save(path.with_suffix(".npy"), np.zeros(3))
    shutil.move(path.with_suffix(".npy"), path)


BAD_FILES = [
    (corrupt_truncated, "is not a readable checkpoint"),
    (corrupt_empty, "is not a readable checkpoint"),
    (corrupt_bit_flip, "is not a readable checkpoint .*CRC"),
    (corrupt_pickle, "is not a readable checkpoint .*pickled"),
    (corrupt_npz_with_object_array, "is not a readable checkpoint .*[Oo]bject arrays"),
    (corrupt_bad_json, "is not a readable checkpoint .*JSONDecodeError"),
    (corrupt_no_meta, "is not a checkpoint of this program"),
    (corrupt_missing_array, "is corrupt: member state.algorithm.pop.F is missing"),
    (corrupt_wrong_dtype, "is corrupt: state.algorithm.pop.X has dtype float32"),
    (corrupt_wrong_shape, r"is corrupt: state.archive.rows has shape \(\d+, 5\)"),
    (corrupt_extra_member, r"is corrupt: unexpected members \['surprise'\]"),
    (corrupt_missing_key, "is corrupt: KeyError: 'random_state'"),
    (corrupt_bad_rng_state, "is corrupt: .*Error"),
    (corrupt_wrong_type, "is corrupt: state.generation must be int, found 'six'"),
    (corrupt_npy, "is not a readable checkpoint"),
]


@pytest.mark.parametrize("spoil, message", BAD_FILES, ids=[f.__name__ for f, _ in BAD_FILES])
def test_a_bad_file_is_a_clear_error_and_runs_no_code(saved, tmp_path, spoil, message):
    path = saved["path"]
    spoil(path, tmp_path)
    with pytest.raises(CheckpointError, match=message) as info:
        pareto.load_checkpoint(path, saved["config"])
    assert str(path) in str(info.value)
    assert not (tmp_path / "pwned").exists()


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda m: m.update(format="someone else's"), "is not a checkpoint of this program"),
        (lambda m: m.update(version=1), "format version 1; this program reads version 2"),
        (
            lambda m: m["identity"].update({"FMU SHA-256": "0" * 64}),
            "different FMU SHA-256: 0{64} in the checkpoint, [0-9a-f]{64} for "
            "this run .the problem's FMU was rebuilt",
        ),
        (
            lambda m: m["identity"].update({"pymoo version": "0.6.1"}),
            "different pymoo version: 0.6.1 in the checkpoint, 0.6.2 for this run",
        ),
        (
            lambda m: m["identity"].update({"Pareto state version": "2"}),
            "different Pareto state version: 2 in the checkpoint, 5 for this run",
        ),
    ],
    ids=["format", "format-version", "fmu", "pymoo", "state-version"],
)
def test_a_foreign_checkpoint_is_refused(saved, change, message):
    with_meta(saved["path"], change)
    with pytest.raises(CheckpointError, match=message):
        pareto.load_checkpoint(saved["path"], saved["config"])


def test_a_checkpoint_of_another_config_names_both_hashes(saved):
    other = config()
    other["search"]["penalty"] = 1e5
    theirs, ours = pareto.search_hash(saved["config"]), pareto.search_hash(other)
    with pytest.raises(CheckpointError) as info:
        pareto.load_checkpoint(saved["path"], other)
    text = str(info.value)
    assert f"different config hash: {theirs} in the checkpoint, {ours} for this run" in text
    assert "run without --resume" in text
    # where and how a run happens is not part of the hash: those may change on resume
    same = config()
    same.update(workers=1, progress=False)
    same["checkpoint"]["every"] = 3
    assert pareto.load_checkpoint(saved["path"], same).generation == 6


def test_cli_reports_a_corrupt_checkpoint_with_exit_code_2_and_no_fresh_start(tmp_path, capsys):
    """RESUME=1 on a truncated checkpoint: one line on stderr, exit code 2, no traceback,
    no evaluation, the file left as it was for whoever wants to look at it."""
    from reduced_pareto import reduced, write_config

    out = tmp_path / "out"
    out.mkdir()
    path = write_config(tmp_path / "c.toml", reduced(out))
    (out / "checkpoint.npz").write_bytes(b"PK\x03\x04 truncated")
    assert cli.main(["pareto", "--config", str(path), "--resume"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"checkpoint error: {out / 'checkpoint.npz'} is not a readable")
    assert "Traceback" not in err and "run without --resume" in err
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint.npz"]
    assert (out / "checkpoint.npz").read_bytes() == b"PK\x03\x04 truncated"


def test_resume_with_only_an_old_pickled_checkpoint_is_an_error(tmp_path, capsys):
    """The checkpoint.pkl of an older version is never unpickled: resuming says so (exit
    code 2) instead of running its code or silently starting over."""
    from reduced_pareto import reduced, write_config

    out = tmp_path / "out"
    out.mkdir()
    path = write_config(tmp_path / "c.toml", reduced(out))
    (out / "checkpoint.pkl").write_bytes(pickle.dumps(Payload(tmp_path / "pwned")))
    assert cli.main(["pareto", "--config", str(path), "--resume"]) == 2
    err = capsys.readouterr().err
    assert f"only {out / 'checkpoint.pkl'}, a checkpoint of an older version" in err
    assert "run without --resume" in err and "Traceback" not in err
    assert not (tmp_path / "pwned").exists()
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint.pkl"]


def test_saving_unknown_state_fails_loudly(tmp_path, saved):
    """A State field or algorithm attribute that is not plain data is a TypeError when
    saving (not a checkpoint that resumes to different numbers)."""
    state = saved["state"]
    state.counts.reasons["bad"] = object()  # type: ignore[assignment]
    with pytest.raises(TypeError, match=r"state\.counts\.reasons"):
        save(tmp_path / "x.npz", state, saved["config"])
    del state.counts.reasons["bad"]
    state.algorithm.termination.extra = object()
    with pytest.raises(TypeError, match=r"termination\.extra .* is not plain data"):
        save(tmp_path / "x.npz", state, saved["config"])
    assert not (tmp_path / "x.npz").exists()
