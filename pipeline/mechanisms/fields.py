"""Reading a description's fields: typed access to a TOML table with the file and the dotted
field in every error, expressions, parameters, units, angles."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from .model import STROKE_CENTRE, Angle, DescriptionError, Expr, Parameter

NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
ANGLE = re.compile(r"^(q|th)([1-9][0-9]*)$")
# the units the FMUs' model descriptions declare: the table of fmus/core/describe.c
DESCRIBE_C = Path(__file__).resolve().parents[2] / "fmus" / "core" / "describe.c"


def known_units() -> list[str]:
    text = DESCRIBE_C.read_text()
    table = text[text.index("static const Unit UNITS[]") :]
    table = table[: table.index("};")]
    return ["", *re.findall(r'\{"([^"]+)",', table)]


class Reader:
    """Typed access to a TOML table with the file and the dotted field in every error."""

    def __init__(self, path: Path, table: dict[str, Any], where: str) -> None:
        self.path, self.table, self.where = path, table, where
        self.used: set[str] = set()

    def fail(self, key: str, message: str) -> DescriptionError:
        dotted = f"{self.where}.{key}" if self.where else key
        sep = " " if message.startswith("= ") else ": "  # "length = 0.0 is ...", "length: missing"
        return DescriptionError(f"{self.path}: {dotted}{sep}{message}")

    def get(self, key: str, kind: type | tuple[type, ...], allowed: str, default: Any = ...) -> Any:
        self.used.add(key)
        if key not in self.table:
            if default is ...:
                raise self.fail(key, f"missing; expected {allowed}")
            return default
        value = self.table[key]
        ok = isinstance(value, kind) and not (isinstance(value, bool) and kind in (int, float))
        if kind == (int, float) and isinstance(value, bool):
            ok = False
        if not ok:
            raise self.fail(key, f"= {value!r} is not allowed; expected {allowed}")
        return value

    def number(self, key: str, allowed: str = "a number", default: Any = ...) -> float:
        return float(self.get(key, (int, float), allowed, default))

    def string(self, key: str, allowed: str = "a string", default: Any = ...) -> str:
        return str(self.get(key, str, allowed, default))

    def tables(self, key: str, allowed: str, default: Any = ...) -> list[Reader]:
        items = self.get(key, list, allowed, default)
        out = []
        for i, item in enumerate(items):
            if not isinstance(item, dict):
                raise self.fail(f"{key}[{i + 1}]", f"= {item!r} is not allowed; expected a table")
            prefix = f"{self.where}." if self.where else ""
            out.append(Reader(self.path, item, f"{prefix}{key}[{i + 1}]"))
        return out

    def sub(self, key: str, default: Any = ...) -> Reader:
        table = self.get(key, dict, "a table", default)
        prefix = f"{self.where}." if self.where else ""
        return Reader(self.path, table, f"{prefix}{key}")

    def no_unknown_keys(self) -> None:
        for key in self.table:
            if key not in self.used:
                allowed = ", ".join(sorted(self.used))
                raise self.fail(key, f"unknown key; allowed here: {allowed}")


def expr(r: Reader, key: str, names: set[str], default: Any = ...) -> Expr:
    """A number, or names and numbers joined by * and /, every name a declared parameter."""
    allowed = (
        "a number or a product/quotient of parameters and numbers, e.g. 'm_ref * delta / delta_ref'"
    )
    value = r.get(key, (int, float, str), allowed, default)
    if isinstance(value, (int, float)):
        return (("*", float(value)),)
    tokens = re.findall(r"[*/]|[^\s*/]+", value)
    if not tokens or len(tokens) % 2 == 0:
        raise r.fail(key, f"= {value!r} is not allowed; expected {allowed}")
    out: list[tuple[str, float | str]] = []
    for i in range(0, len(tokens), 2):
        op = "*" if i == 0 else tokens[i - 1]
        term = tokens[i]
        if op not in "*/" or (i > 0 and tokens[i - 1] not in ("*", "/")):
            raise r.fail(key, f"= {value!r} is not allowed; expected {allowed}")
        if NUMBER.match(term):
            out.append((op, float(term)))
        elif NAME.match(term):
            if term not in names:
                declared = ", ".join(sorted(names)) or "none"
                raise r.fail(
                    key,
                    f"= {value!r} references the parameter {term!r}, which is not declared "
                    f"(declared: {declared})",
                )
            out.append((op, term))
        else:
            raise r.fail(key, f"= {value!r} is not allowed; expected {allowed}")
    return tuple(out)


def parameter(r: Reader, centre_allowed: bool) -> tuple[Parameter, bool]:
    """A declared FMU parameter; its default may be 'stroke_centre' (a spring's rest angle)."""
    name = r.string("name", "a C identifier, e.g. 'k_1'")
    if not NAME.match(name):
        raise r.fail("name", f"= {name!r} is not allowed; expected a C identifier, e.g. 'k_1'")
    raw = r.get(
        "default",
        (int, float, str),
        f"a number{' or ' + repr(STROKE_CENTRE) if centre_allowed else ''}",
    )
    at_centre = raw == STROKE_CENTRE and centre_allowed
    if isinstance(raw, str) and not at_centre:
        raise r.fail(
            "default",
            f"= {raw!r} is not allowed; expected a number"
            + (f" or {STROKE_CENTRE!r}" if centre_allowed else ""),
        )
    lo, hi = r.number("min"), r.number("max")
    if not lo < hi:
        raise r.fail("max", f"= {hi!r} is not allowed; expected a number above min = {lo!r}")
    default = 0.0 if at_centre else float(raw)
    if not at_centre and not lo <= default <= hi:
        raise r.fail(
            "default",
            f"= {default!r} is not allowed; expected a number in [min, max] = [{lo!r}, {hi!r}]",
        )
    p = Parameter(
        name=name,
        default=default,
        min=lo,
        max=hi,
        unit=unit(r),
        description=r.string("description"),
        tunable=bool(r.get("tunable", bool, "true or false", False)),
    )
    r.no_unknown_keys()
    return p, at_centre


def unit(r: Reader) -> str:
    unit = r.string("unit", default="")
    units = known_units()
    if unit not in units:
        raise r.fail(
            "unit", f"= {unit!r} is not allowed; expected one of {units} (fmus/core/describe.c)"
        )
    return unit


def angle(r: Reader, key: str, n_links: int) -> Angle:
    text = r.string(key, "a joint angle q1..qN or a link's absolute angle th1..thN")
    m = ANGLE.match(text)
    allowed = f"q1..q{n_links} (joint angles) or th1..th{n_links} (absolute link angles)"
    if not m:
        raise r.fail(key, f"= {text!r} is not allowed; expected {allowed}")
    i = int(m.group(2))
    if i > n_links:
        raise r.fail(
            key,
            f"= {text!r}: the mechanism has no such joint ({n_links} links); expected {allowed}",
        )
    return Angle("th" if m.group(1) == "th" or i == 1 else "q", i - 1)
