"""Checkpoints as plain data: one `.npz` file, read with `allow_pickle=False`.

A checkpoint holds numeric arrays (the NSGA-II population's X, F, G, H, CV and its per-design
rank and crowding, the archive's rows, the hypervolume history) and one JSON text (the
member `meta`: format version, identity, counters, the random generator's state, the
termination criteria's memory). Loading it never runs code: a pickle would run whatever its
author put in it, and a results folder is often shared.

`save(path, state, identity)` writes a run state (a dataclass: the Pareto study's `State`)
atomically. `load(path, template, identity)` fills `template` (a fresh state built from the
config, so everything that is configuration - the problem, the operators, the termination
criteria - comes from the config, never from the file) with the checkpoint's data, after
checking the format version and that every `identity` entry (config hash, FMU SHA-256, ...)
equals the checkpoint's. Anything else - a truncated or corrupt file, bad JSON, a missing
or extra member, a wrong dtype or shape, another program's file - is a `CheckpointError`
that says what is wrong; never a crash, never a silent fresh start.

How a dataclass field is stored follows its type annotation: int, float, str, bool (or a
union of them), list[str], tuple[str, ...], dict[str, <scalar>] and dict[str, Any] (JSON-like
values only: None, bool, int, float, str, lists and str-keyed dicts of those) go to the
JSON text; np.ndarray, list[float] and list[int] to arrays; a nested dataclass field by
field; a pymoo `GeneticAlgorithm` (NSGA-II) as

* the population, individual by individual (X, F, G, H, CV, the `evaluated` keys and the
  `data` entries: n_gen, n_iter, and the rank and crowding that the survival gives the
  feasible designs only),
* `n_iter`, `evaluator.n_eval`, `is_initialized`, `start_time`,
* its numpy Generator's bit-generator state (PCG64: two 128-bit integers, exact in JSON),
* the termination criteria's attributes (their sliding windows and the previous ideal,
  nadir and front of pymoo's ftol criterion), node by node.

Restored into an algorithm set up from the same config, the next `ask()` draws the same
random numbers from the same population, so a resumed run is bitwise the uninterrupted one.
Not stored: `opt` (recomputed from the population exactly as pymoo does after `tell`) and
`off` (the last offspring, already merged into the population; `ask` does not read it).
A field or attribute of any other type is a `TypeError` when saving, so a pymoo change that
adds state fails loudly at the first checkpoint instead of resuming to different numbers.
"""

from __future__ import annotations

import dataclasses
import io
import json
import typing
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
from pymoo.algorithms.base.genetic import GeneticAlgorithm
from pymoo.core.individual import Individual
from pymoo.core.population import Population
from pymoo.core.termination import Termination

from ..files import write_bytes_atomic

FORMAT = "synergistic-design checkpoint"
FORMAT_VERSION = 2  # version 1 was a pickle of the whole state: no longer read
META = "meta"
_DERIVATIVES = ("dF", "dG", "dH", "ddF", "ddG", "ddH")
_POPULATION_ARRAYS = ("X", "F", "G", "H", "CV")
_NUMERIC_KINDS = "biuf"


class CheckpointError(ValueError):
    """A checkpoint cannot be resumed from: unreadable, corrupt, of another format version,
    or written for another config or FMU. The message names the file and the reason."""


def identity_defaults() -> dict[str, str]:
    """Identity entries every checkpoint carries: the algorithm's state is restored
    attribute by attribute, which is exact for the pymoo version that wrote it."""
    return {"pymoo version": metadata.version("pymoo")}


# ----------------------------------------------------------------------------- save


def save(path: str | Path, state: Any, identity: Mapping[str, str]) -> None:
    """Write `state` (a dataclass) as a data-only checkpoint, atomically."""
    arrays: dict[str, np.ndarray] = {}
    meta = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "identity": {**identity_defaults(), **identity},
        "state": _encode_dataclass(state, "state", arrays),
    }
    text = json.dumps(meta, sort_keys=True, allow_nan=True)
    arrays[META] = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
    buffer = io.BytesIO()
    np.savez(buffer, allow_pickle=False, **arrays)
    write_bytes_atomic(path, buffer.getvalue())


def _encode_dataclass(obj: Any, key: str, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    hints = typing.get_type_hints(type(obj))
    return {
        f.name: _encode_field(getattr(obj, f.name), hints[f.name], f"{key}.{f.name}", arrays)
        for f in dataclasses.fields(obj)
    }


def _encode_field(value: Any, hint: Any, key: str, arrays: dict[str, np.ndarray]) -> Any:
    if isinstance(value, GeneticAlgorithm):
        return _encode_algorithm(value, key, arrays)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return _encode_dataclass(value, key, arrays)
    if hint is np.ndarray:
        arrays[key] = _numeric(np.asarray(value), key)
        return key
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is list and args in ((float,), (int,)):
        arrays[key] = np.asarray(value, dtype=np.float64 if args[0] is float else np.int64)
        if arrays[key].ndim != 1:
            raise TypeError(f"checkpoint: {key} must be a flat list of numbers")
        return key
    if _string_sequence(hint):
        if isinstance(value, list | tuple) and all(isinstance(v, str) for v in value):
            return list(value)
    elif origin is dict and len(args) == 2 and args[0] is str and args[1] is Any:
        if isinstance(value, dict):
            return _json_like(value, key)
    elif origin is dict and len(args) == 2 and args[0] is str:
        if all(isinstance(k, str) and _is_scalar(v, args[1]) for k, v in value.items()):
            return dict(value)
    elif _scalar_hint(hint) and _is_scalar(value, hint):
        return value
    raise TypeError(f"checkpoint: {key} = {value!r} ({hint}) cannot be stored as plain data")


def _string_sequence(hint: Any) -> bool:
    """list[str] or tuple[str, ...]."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    return (origin is list and args == (str,)) or (origin is tuple and args == (str, ...))


def _json_like(value: Any, key: str) -> Any:
    """`value` if it is JSON-like (numpy scalars become Python numbers), else a TypeError."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, np.bool_ | np.integer | np.floating):
        return value.item()
    if isinstance(value, list | tuple):
        return [_json_like(v, f"{key}.{i}") for i, v in enumerate(value)]
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        return {k: _json_like(v, f"{key}.{k}") for k, v in value.items()}
    raise TypeError(f"checkpoint: {key} = {value!r} ({type(value).__name__}) is not JSON-like")


def _scalar_hint(hint: Any) -> bool:
    """int, float, str, bool, or a union of them (e.g. int | float)."""
    return hint in (int, float, str, bool) or bool(
        typing.get_args(hint) and all(_scalar_hint(h) for h in typing.get_args(hint))
    )


def _is_scalar(value: Any, hint: Any) -> bool:
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    return any(_is_scalar(value, h) for h in typing.get_args(hint))  # a union


def _numeric(a: np.ndarray, key: str) -> np.ndarray:
    if a.dtype.kind not in _NUMERIC_KINDS:
        raise TypeError(f"checkpoint: {key} has dtype {a.dtype}, not a number type")
    return a


def _encode_algorithm(
    alg: GeneticAlgorithm, key: str, arrays: dict[str, np.ndarray]
) -> dict[str, Any]:
    if alg.history or alg.archive is not None or alg.data or alg.save_history:
        raise TypeError(f"checkpoint: {key} keeps a history, an archive or data: not stored")
    if not alg.is_initialized and alg.n_iter is not None:
        raise TypeError(f"checkpoint: {key} is between its first ask and tell")
    enc: dict[str, Any] = {
        "class": type(alg).__name__,
        "seed": alg.seed,
        "n_iter": alg.n_iter,
        "n_eval": int(alg.evaluator.n_eval),
        "is_initialized": bool(alg.is_initialized),
        "start_time": alg.start_time,
        "random_state": alg.random_state.bit_generator.state,
        "termination": _encode_node(alg.termination, f"{key}.termination", arrays),
    }
    if alg.is_initialized:
        enc["pop"] = _encode_population(alg.pop, f"{key}.pop", arrays)
    return enc


def _encode_population(pop: Population, key: str, arrays: dict[str, np.ndarray]) -> dict:
    inds: list[Individual] = list(pop)
    if not inds:
        raise TypeError(f"checkpoint: {key} is empty")
    default = Individual.default_config()
    evaluated = inds[0].evaluated
    data_keys: dict[str, None] = {}  # every data name, in order of appearance
    for i, ind in enumerate(inds):
        if ind.config != default or ind.evaluated != evaluated:
            raise TypeError(f"checkpoint: {key}[{i}] differs in config or evaluated keys")
        if any(np.asarray(getattr(ind, d)).size for d in _DERIVATIVES):
            raise TypeError(f"checkpoint: {key}[{i}] has derivatives: not stored")
        data_keys.update(dict.fromkeys(ind.data))
    for name in _POPULATION_ARRAYS:
        arrays[f"{key}.{name}"] = _numeric(
            np.array([np.asarray(getattr(ind, name), dtype=float) for ind in inds]), key
        )
    # [name, kind]; a name that some designs lack (NSGA-II ranks and crowds only the
    # feasible ones) also gets a boolean member <name>.present
    kinds: list[list[str]] = []
    for name in data_keys:
        present = np.array([name in ind.data for ind in inds])
        values = [ind.data[name] for ind in inds if name in ind.data]
        if all(isinstance(v, bool | np.bool_) for v in values):
            kind, dtype = "bool", np.bool_
        elif all(isinstance(v, int | np.integer) and not isinstance(v, bool) for v in values):
            kind, dtype = "int", np.int64
        elif all(isinstance(v, float | np.floating) for v in values):
            kind, dtype = "float", np.float64
        else:
            raise TypeError(f"checkpoint: {key} data {name!r} is not a number per design")
        kinds.append([name, kind])
        column = np.zeros(len(inds), dtype=dtype)
        column[present] = values
        arrays[f"{key}.data.{name}"] = column
        if not present.all():
            arrays[f"{key}.data.{name}.present"] = present
    return {"size": len(inds), "evaluated": sorted(evaluated), "data": kinds}


def _encode_node(node: Termination, key: str, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """A termination criterion: its class and its attributes (sub-criteria recursively)."""
    attrs: dict[str, Any] = {}
    for name, v in vars(node).items():
        k = f"{key}.{name}"
        if isinstance(v, Termination):
            attrs[name] = ["node", _encode_node(v, k, arrays)]
        elif isinstance(v, list | tuple) and v and all(isinstance(t, Termination) for t in v):
            attrs[name] = ["nodes", [_encode_node(t, f"{k}.{i}", arrays) for i, t in enumerate(v)]]
        else:
            attrs[name] = ["value", _encode_plain(v, k, arrays)]
    return {"class": type(node).__name__, "attrs": attrs}


def _encode_plain(v: Any, key: str, arrays: dict[str, np.ndarray]) -> list[Any]:
    """A value as a tagged JSON list: ["none"], ["bool", b], ["int", i], ["float", x],
    ["str", s], ["array", member], ["list", [...]], ["dict", {...}]."""
    if v is None:
        return ["none"]
    if isinstance(v, bool | np.bool_):
        return ["bool", bool(v)]
    if isinstance(v, int | np.integer):
        return ["int", int(v)]
    if isinstance(v, float | np.floating):
        return ["float", float(v)]
    if isinstance(v, str):
        return ["str", v]
    if isinstance(v, np.ndarray):
        arrays[key] = _numeric(v, key)
        return ["array", key]
    if isinstance(v, list | tuple):
        return ["list", [_encode_plain(x, f"{key}.{i}", arrays) for i, x in enumerate(v)]]
    if isinstance(v, dict) and all(isinstance(k, str) for k in v):
        return ["dict", {k: _encode_plain(x, f"{key}.{k}", arrays) for k, x in v.items()}]
    raise TypeError(f"checkpoint: {key} = {v!r} ({type(v).__name__}) is not plain data")


# ----------------------------------------------------------------------------- load


def load(
    path: str | Path,
    template: Any,
    identity: Mapping[str, str],
    hints: Mapping[str, str] | None = None,
) -> Any:
    """The checkpoint at `path` restored into `template` (a fresh state of this config).

    Raises `CheckpointError` if the file is unreadable or corrupt, of another format
    version, or if any `identity` entry differs from the checkpoint's (the message gives
    both values and `hints[name]`, what such a difference means).
    """
    hints = {**_HINTS, **(hints or {})}
    path = Path(path)
    meta, arrays = _read(path)
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a checkpoint of this program")
    version = meta.get("version")
    if version != FORMAT_VERSION:
        raise CheckpointError(
            f"{path} is a checkpoint of format version {version!r}; this program reads "
            f"version {FORMAT_VERSION}: run without --resume to start over"
        )
    theirs = meta.get("identity")
    if not isinstance(theirs, dict):
        raise CheckpointError(f"{path} is corrupt: its identity is missing")
    for name, ours in {**identity_defaults(), **identity}.items():
        if theirs.get(name) != ours:
            raise CheckpointError(
                f"{path} belongs to a different {name}: {theirs.get(name)} in the checkpoint, "
                f"{ours} for this run ({hints.get(name, 'written by another run')}): "
                "run without --resume to start over, or give this run its own output folder"
            )
    used: set[str] = set()
    try:
        state = _decode_dataclass(template, meta.get("state"), "state", _Arrays(arrays, used))
    except CheckpointError as err:
        raise CheckpointError(f"{path} is corrupt: {err}") from None
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError) as err:
        raise CheckpointError(f"{path} is corrupt: {type(err).__name__}: {err}") from None
    extra = sorted(set(arrays) - used)
    if extra:
        raise CheckpointError(f"{path} is corrupt: unexpected members {extra}")
    return state


_HINTS = {
    "pymoo version": "the algorithm's state is restored for the pymoo version that wrote it",
}


def _read(path: Path) -> tuple[Any, dict[str, np.ndarray]]:
    """The JSON text and the arrays of a checkpoint file; any failure is a CheckpointError."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            names = list(npz.files)
            if META not in names:
                raise CheckpointError(f"{path} is not a checkpoint of this program (no {META})")
            raw = npz[META]
            if raw.dtype != np.uint8 or raw.ndim != 1:
                raise CheckpointError(f"{path} is corrupt: {META} is not UTF-8 text")
            meta = json.loads(raw.tobytes().decode("utf-8"))
            arrays = {n: npz[n] for n in names if n != META}
    except CheckpointError:
        raise
    except Exception as err:  # whatever the parsers met (zip, npy, UTF-8, JSON): a bad file
        raise CheckpointError(
            f"{path} is not a readable checkpoint ({type(err).__name__}: {err}): it is "
            "truncated, corrupt or not a checkpoint; run without --resume to start over"
        ) from None
    return meta, arrays


class _Arrays:
    """The checkpoint's arrays by member name, remembering which were read."""

    def __init__(self, arrays: dict[str, np.ndarray], used: set[str]) -> None:
        self.arrays, self.used = arrays, used

    def get(
        self, key: str, dtype: Any, ndim: int | None = None, shape: tuple[int | None, ...] = ()
    ) -> np.ndarray:
        if key not in self.arrays:
            raise CheckpointError(f"member {key} is missing")
        a = self.arrays[key]
        self.used.add(key)
        if dtype is not None and a.dtype != np.dtype(dtype):
            raise CheckpointError(f"{key} has dtype {a.dtype}, expected {np.dtype(dtype)}")
        if dtype is None and a.dtype.kind not in _NUMERIC_KINDS:
            raise CheckpointError(f"{key} has dtype {a.dtype}, not a number type")
        if ndim is not None and a.ndim != ndim:
            raise CheckpointError(f"{key} has shape {a.shape}, expected {ndim} dimensions")
        for axis, n in enumerate(shape):
            if n is not None and a.shape[axis] != n:
                raise CheckpointError(f"{key} has shape {a.shape}, expected {shape}")
        return a


def _expect(ok: bool, key: str, what: str, value: Any) -> None:
    if not ok:
        raise CheckpointError(f"{key} must be {what}, found {value!r}"[:300])


def _decode_dataclass(template: Any, enc: Any, key: str, arrays: _Arrays) -> Any:
    names = [f.name for f in dataclasses.fields(template)]
    _expect(isinstance(enc, dict), key, "a table", enc)
    if sorted(enc) != sorted(names):
        raise CheckpointError(f"{key} has fields {sorted(enc)}, expected {sorted(names)}")
    hints = typing.get_type_hints(type(template))
    for name in names:
        current = getattr(template, name)
        value = _decode_field(current, hints[name], enc[name], f"{key}.{name}", arrays)
        setattr(template, name, value)
    return template


def _decode_field(current: Any, hint: Any, enc: Any, key: str, arrays: _Arrays) -> Any:
    if isinstance(current, GeneticAlgorithm):
        _decode_algorithm(current, enc, key, arrays)
        return current
    if dataclasses.is_dataclass(current) and not isinstance(current, type):
        return _decode_dataclass(current, enc, key, arrays)
    if hint is np.ndarray:
        _expect(enc == key, key, f"the member {key!r}", enc)
        a = np.asarray(current)
        return arrays.get(key, a.dtype, a.ndim, (None, *a.shape[1:])).copy()
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is list and args in ((float,), (int,)):
        _expect(enc == key, key, f"the member {key!r}", enc)
        a = arrays.get(key, np.float64 if args[0] is float else np.int64, 1)
        return [args[0](v) for v in a.tolist()]
    if _string_sequence(hint):
        ok = isinstance(enc, list) and all(isinstance(v, str) for v in enc)
        _expect(ok, key, "a list of strings", enc)
        return tuple(enc) if origin is tuple else list(enc)
    if origin is dict and args[1] is Any:
        _expect(isinstance(enc, dict), key, "a table", enc)
        return enc
    if origin is dict:
        _expect(isinstance(enc, dict), key, "a table", enc)
        for k, v in enc.items():
            _expect(_is_scalar(v, args[1]), f"{key}.{k}", f"{args[1]}", v)
        return dict(enc)
    _expect(_is_scalar(enc, hint), key, f"{getattr(hint, '__name__', hint)}", enc)
    return float(enc) if hint is float else enc


def _decode_algorithm(alg: GeneticAlgorithm, enc: Any, key: str, arrays: _Arrays) -> None:
    _expect(isinstance(enc, dict), key, "a table", enc)
    _expect(enc.get("class") == type(alg).__name__, f"{key}.class", type(alg).__name__, enc)
    _expect(enc.get("seed") == alg.seed, f"{key}.seed", f"{alg.seed}", enc.get("seed"))
    initialized = enc["is_initialized"]
    _expect(isinstance(initialized, bool), f"{key}.is_initialized", "true or false", initialized)
    n_eval = enc["n_eval"]
    _expect(_is_scalar(n_eval, int) and n_eval >= 0, f"{key}.n_eval", "a count", n_eval)
    start = enc["start_time"]
    _expect(start is None or _is_scalar(start, float), f"{key}.start_time", "a time", start)
    n_iter = enc["n_iter"]
    if initialized:
        _expect(_is_scalar(n_iter, int) and n_iter >= 1, f"{key}.n_iter", "a count", n_iter)
        alg.pop = _decode_population(alg, enc["pop"], f"{key}.pop", arrays)
    else:
        _expect(n_iter is None, f"{key}.n_iter", "null before the first generation", n_iter)
    _decode_node(alg.termination, enc["termination"], f"{key}.termination", arrays)
    state = enc["random_state"]
    bit_generator = alg.random_state.bit_generator
    _expect(
        isinstance(state, dict) and state.get("bit_generator") == type(bit_generator).__name__,
        f"{key}.random_state",
        f"a {type(bit_generator).__name__} state",
        state,
    )
    bit_generator.state = state  # numpy validates the rest (ValueError, TypeError)
    alg.n_iter = n_iter
    alg.is_initialized = initialized
    alg.evaluator.n_eval = n_eval
    alg.start_time = None if start is None else float(start)
    if initialized:
        alg._set_optimum()  # what pymoo does at the end of every tell


def _decode_population(alg: GeneticAlgorithm, enc: Any, key: str, arrays: _Arrays) -> Population:
    _expect(isinstance(enc, dict), key, "a table", enc)
    n = enc["size"]
    _expect(_is_scalar(n, int) and n >= 1, f"{key}.size", "a positive count", n)
    evaluated = enc["evaluated"]
    _expect(
        isinstance(evaluated, list) and all(isinstance(e, str) for e in evaluated),
        f"{key}.evaluated",
        "a list of names",
        evaluated,
    )
    kinds = enc["data"]
    _expect(
        isinstance(kinds, list)
        and all(isinstance(k, list) and len(k) == 2 and isinstance(k[0], str) for k in kinds),
        f"{key}.data",
        "a list of [name, kind] pairs",
        kinds,
    )
    problem = alg.problem
    widths = {
        "X": problem.n_var,
        "F": problem.n_obj,
        "G": problem.n_ieq_constr,
        "H": problem.n_eq_constr,
        "CV": 1,
    }
    values = {
        name: arrays.get(f"{key}.{name}", np.float64, 2, (n, width))
        for name, width in widths.items()
    }
    pop = Population.new(X=values["X"].copy())
    for name in ("F", "G", "H", "CV"):
        pop.set(name, values[name].copy())
    types = {"bool": (np.bool_, bool), "int": (np.int64, int), "float": (np.float64, float)}
    for name, kind in kinds:
        _expect(kind in types, f"{key}.data.{name}", f"one of {list(types)}", kind)
        dtype, convert = types[kind]
        column = arrays.get(f"{key}.data.{name}", dtype, 1, (n,)).tolist()
        mask = f"{key}.data.{name}.present"
        if mask in arrays.arrays:
            present = arrays.get(mask, np.bool_, 1, (n,)).tolist()
        else:
            present = [True] * n
        for ind, v, here in zip(pop, column, present, strict=True):
            if here:
                ind.set(name, convert(v))
    for ind in pop:
        ind.evaluated = set(evaluated)
    return pop


def _decode_node(node: Termination, enc: Any, key: str, arrays: _Arrays) -> None:
    _expect(isinstance(enc, dict), key, "a table", enc)
    _expect(enc.get("class") == type(node).__name__, f"{key}.class", type(node).__name__, enc)
    attrs = enc.get("attrs")
    _expect(isinstance(attrs, dict), f"{key}.attrs", "a table", attrs)
    expected = sorted(vars(node))
    if sorted(attrs) != expected:
        raise CheckpointError(f"{key} has attributes {sorted(attrs)}, expected {expected}")
    for name, tagged in attrs.items():
        k = f"{key}.{name}"
        _expect(isinstance(tagged, list) and len(tagged) == 2, k, "a [kind, value] pair", tagged)
        kind, value = tagged
        current = getattr(node, name)
        if kind == "node":
            _expect(isinstance(current, Termination), k, "a criterion here", kind)
            _decode_node(current, value, k, arrays)
        elif kind == "nodes":
            _expect(
                isinstance(current, list | tuple) and isinstance(value, list),
                k,
                "a list of criteria",
                kind,
            )
            _expect(len(value) == len(current), k, f"{len(current)} criteria", len(value))
            for i, (sub, sub_enc) in enumerate(zip(current, value, strict=True)):
                _decode_node(sub, sub_enc, f"{k}.{i}", arrays)
        elif kind == "value":
            decoded = _decode_plain(value, k, arrays)
            if isinstance(current, list) and type(current) is not list:  # a SlidingWindow
                _expect(isinstance(decoded, list), k, "a list", decoded)
                current[:] = decoded
            else:
                setattr(node, name, decoded)
        else:
            raise CheckpointError(f"{k}: unknown kind {kind!r}")


def _decode_plain(tagged: Any, key: str, arrays: _Arrays) -> Any:
    _expect(isinstance(tagged, list) and len(tagged) in (1, 2), key, "a tagged value", tagged)
    tag = tagged[0]
    if tag == "none" and len(tagged) == 1:
        return None
    _expect(len(tagged) == 2, key, "a tagged value", tagged)
    value = tagged[1]
    checks = {"bool": bool, "int": int, "float": float, "str": str}
    if tag in checks:
        _expect(_is_scalar(value, checks[tag]), key, tag, value)
        return float(value) if tag == "float" else value
    if tag == "array":
        _expect(value == key, key, f"the member {key!r}", value)
        return arrays.get(key, None).copy()
    if tag == "list":
        _expect(isinstance(value, list), key, "a list", value)
        return [_decode_plain(x, f"{key}.{i}", arrays) for i, x in enumerate(value)]
    if tag == "dict":
        _expect(isinstance(value, dict), key, "a table", value)
        return {k: _decode_plain(x, f"{key}.{k}", arrays) for k, x in value.items()}
    raise CheckpointError(f"{key}: unknown tag {tag!r}")
