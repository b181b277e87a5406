"""Study configs: TOML files in configs/, validated against a schema before anything runs.

A schema is a dict of key -> `Field` (or a nested dict for a TOML table). `load_config`
returns plain dicts with defaults filled in, or raises `ConfigError` naming the file, the
dotted key, the value and what is allowed: an unknown key, a wrong type, a value out of
range, or an empty bound box never reach a simulation.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REQUIRED = object()


class ConfigError(ValueError):
    """A config value is missing, unknown, of the wrong type or out of range."""


@dataclass(frozen=True)
class Field:
    # "number", "integer", "string", "choice_list" (names from `choices`), "boolean", "vector",
    # "bounds", "string_list" (strings of the user's choosing), and tables whose keys are the
    # user's names (FMU variables, kept in the order written): "number_table" (name = number),
    # "bound_table" (name = [low, high]), "vector_table" (name = [numbers])
    kind: str
    default: Any = REQUIRED
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] | None = None
    length: int | None = None  # vector length; bounds: number of (lo, hi) pairs
    doc: str = ""

    def allowed(self) -> str:
        if self.kind in ("number", "integer"):
            lo = "-inf" if self.min is None else f"{self.min:g}"
            hi = "inf" if self.max is None else f"{self.max:g}"
            return f"a{'n integer' if self.kind == 'integer' else ' number'} in [{lo}, {hi}]"
        if self.kind == "string":
            return f"one of {list(self.choices)}" if self.choices else "a string"
        if self.kind == "boolean":
            return "true or false"
        if self.kind == "choice_list":
            return f"a list of names from {list(self.choices or ())}"
        if self.kind == "vector":
            n = f"{self.length} " if self.length else ""
            return f"a list of {n}numbers"
        if self.kind == "string_list":
            return "a non-empty list of strings"
        if self.kind == "number_table":
            return "a table of name = number"
        if self.kind == "bound_table":
            return "a table of name = [low, high] with low < high"
        if self.kind == "vector_table":
            return "a table of name = [numbers]"
        return f"a list of {self.length} [low, high] pairs with low < high"


def number(
    default: Any = REQUIRED, min: float | None = None, max: float | None = None, doc: str = ""
) -> Field:
    return Field("number", default, min, max, doc=doc)


def integer(
    default: Any = REQUIRED, min: float | None = None, max: float | None = None, doc: str = ""
) -> Field:
    return Field("integer", default, min, max, doc=doc)


def string(default: Any = REQUIRED, choices: tuple[str, ...] | None = None, doc: str = "") -> Field:
    return Field("string", default, choices=choices, doc=doc)


def choice_list(choices: tuple[str, ...], default: Any = REQUIRED, doc: str = "") -> Field:
    """A list of names, each one of `choices`."""
    return Field("choice_list", default, choices=choices, doc=doc)


def string_list(default: Any = REQUIRED, doc: str = "") -> Field:
    """A list of strings of the user's choosing (names, expressions), at least one."""
    return Field("string_list", default, doc=doc)


def boolean(default: Any = REQUIRED, doc: str = "") -> Field:
    return Field("boolean", default, doc=doc)


def vector(length: int | None = None, default: Any = REQUIRED, doc: str = "") -> Field:
    return Field("vector", default, length=length, doc=doc)


def bounds(length: int, default: Any = REQUIRED, doc: str = "") -> Field:
    """A box: `length` [low, high] pairs, each non-empty (low < high)."""
    return Field("bounds", default, length=length, doc=doc)


def number_table(default: Any = REQUIRED, doc: str = "") -> Field:
    """A table name = number (e.g. FMU parameters held fixed)."""
    return Field("number_table", default, doc=doc)


def vector_table(default: Any = REQUIRED, doc: str = "") -> Field:
    """A table name = [numbers] (e.g. named designs)."""
    return Field("vector_table", default, doc=doc)


def bound_table(default: Any = REQUIRED, doc: str = "") -> Field:
    """A table name = [low, high] (e.g. design variables and their box), at least one entry."""
    return Field("bound_table", default, doc=doc)


Schema = Mapping[str, "Field | Schema"]


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _check(f: Field, key: str, v: Any) -> Any:
    """`v` as the field's kind (numbers as float or int, lists and tables copied), or a
    ConfigError naming the key, the value and what is allowed."""

    def bad(why: str = "") -> ConfigError:
        return ConfigError(f"{key} = {v!r} is not allowed: expected {f.allowed()}{why}")

    for kinds, check in _CHECKS:
        if f.kind in kinds:
            return check(f, key, v, bad)
    raise AssertionError(f.kind)


_Bad = Callable[..., ConfigError]


def _check_scalar(f: Field, key: str, v: Any, bad: _Bad) -> Any:
    if f.kind in ("number", "integer"):
        if not _is_number(v) or (f.kind == "integer" and not isinstance(v, int)):
            raise bad()
        if (f.min is not None and v < f.min) or (f.max is not None and v > f.max):
            raise bad()
        return float(v) if f.kind == "number" else int(v)
    if f.kind == "string":
        if not isinstance(v, str) or (f.choices and v not in f.choices):
            raise bad()
        return v
    if not isinstance(v, bool):  # boolean
        raise bad()
    return v


def _check_list(f: Field, key: str, v: Any, bad: _Bad) -> Any:
    if f.kind == "choice_list":
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise bad()
        unknown = [x for x in v if x not in (f.choices or ())]
        if unknown:
            raise bad(f" ({unknown[0]!r} is not one)")
        return list(v)
    if f.kind == "vector":
        if not isinstance(v, list) or not all(_is_number(x) for x in v):
            raise bad()
        if f.length is not None and len(v) != f.length:
            raise bad(f" (got {len(v)} numbers)")
        return [float(x) for x in v]
    if f.kind == "bounds":
        ok = (
            isinstance(v, list)
            and len(v) == f.length
            and all(
                isinstance(p, list) and len(p) == 2 and all(_is_number(x) for x in p) for p in v
            )
        )
        if not ok:
            raise bad()
        for i, (lo, hi) in enumerate(v):
            if not lo < hi:
                raise bad(f" (pair {i} is empty: low {lo:g} is not below high {hi:g})")
        return [[float(lo), float(hi)] for lo, hi in v]
    if not isinstance(v, list) or not v or not all(isinstance(x, str) and x for x in v):
        raise bad()  # string_list
    return list(v)


def _check_table(f: Field, key: str, v: Any, bad: _Bad) -> Any:
    if not isinstance(v, Mapping):
        raise bad()
    if f.kind == "vector_table":
        vectors: dict[str, list[float]] = {}
        for name, x in v.items():
            if not (isinstance(x, list) and x and all(_is_number(b) for b in x)):
                raise ConfigError(f"{key}.{name} = {x!r} is not allowed: expected [numbers]")
            vectors[name] = [float(b) for b in x]
        return vectors
    out: dict[str, Any] = {}
    for name, x in v.items():
        if f.kind == "number_table":
            if not _is_number(x):
                raise ConfigError(f"{key}.{name} = {x!r} is not allowed: expected a number")
            out[name] = float(x)
            continue
        if not (isinstance(x, list) and len(x) == 2 and all(_is_number(b) for b in x)):
            raise ConfigError(f"{key}.{name} = {x!r} is not allowed: expected [low, high]")
        if not x[0] < x[1]:
            raise ConfigError(
                f"{key}.{name} = {x!r} is an empty box: low {x[0]:g} is not below high {x[1]:g}"
            )
        out[name] = [float(x[0]), float(x[1])]
    if f.kind == "bound_table" and not out:
        raise ConfigError(f"{key} is empty: name at least one design variable")
    return out


# each field kind and the check of its values
_CHECKS: tuple[tuple[tuple[str, ...], Callable[[Field, str, Any, _Bad], Any]], ...] = (
    (("number", "integer", "string", "boolean"), _check_scalar),
    (("choice_list", "vector", "bounds", "string_list"), _check_list),
    (("vector_table", "number_table", "bound_table"), _check_table),
)


def validate(data: Mapping[str, Any], schema: Schema, prefix: str = "") -> dict[str, Any]:
    """Check `data` against `schema`; fill defaults; raise ConfigError on the first problem."""
    unknown = sorted(set(data) - set(schema))
    if unknown:
        raise ConfigError(
            f"unknown key {prefix + unknown[0]!r}; allowed here: {', '.join(sorted(schema))}"
        )
    out: dict[str, Any] = {}
    for name, spec in schema.items():
        key = prefix + name
        if isinstance(spec, Mapping):
            sub = data.get(name, {})
            if not isinstance(sub, Mapping):
                raise ConfigError(f"{key} must be a table ([{key}])")
            out[name] = validate(sub, spec, key + ".")
        elif name in data:
            out[name] = _check(spec, key, data[name])
        elif spec.default is REQUIRED:
            raise ConfigError(f"missing key {key!r}: expected {spec.allowed()}")
        else:
            out[name] = spec.default
    return out


def load_config(
    path: str | Path, schema: Schema, extra_check: Callable[[dict[str, Any]], None] | None = None
) -> dict[str, Any]:
    """Read and validate a TOML config; `extra_check` may raise ConfigError for relations."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"config file {path} does not exist") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML: {err}") from None
    try:
        config = validate(data, schema)
        if extra_check:
            extra_check(config)
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None
    return config
