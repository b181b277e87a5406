"""The Modelica library's public interface as its parsers read it, for
tests/fmus/test_modelica_library.py: the declarations (causality, type, unit, bounds,
defaults) by pymoca and by rumoca, the defaults no tool folds (by simulating a probe), and
the dimensions of a Modelica unit string, to hold the library against the FMUs' model
descriptions. Compiling and simulating the library is pipeline/crosstools/modelica.py's."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.crosstools.modelica import (
    PACKAGE,
    find_class,
    library_tree,
    load_file,
    load_model,
    qualified,
    simulate,
)

# declarations: the public parameters, inputs and outputs of a model, for the comparison
# with the FMUs' model descriptions


@dataclass(frozen=True)
class Declaration:
    """One public variable of a model. ``start``: the default of a parameter, the start
    value of an input, None for an output (and for a value the tool does not evaluate);
    ``min``/``max``: +-inf when not declared; ``unit``: "" when not declared."""

    name: str
    causality: str
    type: str
    unit: str
    min: float
    max: float
    start: float | None


CAUSALITIES = ("parameter", "input", "output")


def _dotted(ref: Any) -> str:
    parts = []
    while ref is not None and getattr(ref, "name", ""):
        parts.append(ref.name)
        children = getattr(ref, "child", [])
        ref = children[0] if children else None
    return ".".join(parts)


def public_interface(name: str) -> dict[str, str]:
    """Public parameters, inputs and outputs of ``name`` -> causality, from pymoca's parse
    tree of the class and of its base classes (their names written in full, as the library
    does). ``final`` and ``constant`` declarations are not part of the interface."""
    out: dict[str, str] = {}

    def collect(cls: Any, qualified_name: str) -> None:
        for ext in cls.extends:
            base = _dotted(ext.component)
            if not base.startswith(PACKAGE + "."):
                raise ValueError(f"{qualified_name}: extends {base!r} is not a full name")
            if ext.visibility.name == "PUBLIC":
                collect(find_class(base), base)
        for sym_name, sym in cls.symbols.items():
            causal = [p for p in sym.prefixes if p in CAUSALITIES]
            if (
                sym.visibility.name != "PUBLIC"
                or not causal
                or {"final", "constant"} & set(sym.prefixes)
            ):
                out.pop(sym_name, None)
                continue
            out[sym_name] = causal[0]

    collect(find_class(name), qualified(name))
    return out


def _number(node: Any) -> float | None:
    """A literal number from pymoca (None for an expression pymoca did not fold)."""
    from pymoca import ast

    if isinstance(node, ast.Primary):
        return None if node.value is None else float(node.value)
    if isinstance(node, ast.Expression) and node.operator == "-" and len(node.operands) == 1:
        inner = _number(node.operands[0])
        return None if inner is None else -inner
    return None


def pymoca_declarations(name: str) -> dict[str, Declaration]:
    """The public interface of ``name`` as pymoca flattens it (literal values only)."""
    from pymoca import ast, tree

    flat = tree.flatten(library_tree(), ast.ComponentRef.from_string(qualified(name)))
    symbols = flat.classes[qualified(name)].symbols
    out = {}
    for var, causality in public_interface(name).items():
        sym = symbols[var]
        low, high = _number(sym.min), _number(sym.max)
        value = sym.value if causality == "parameter" else sym.start
        out[var] = Declaration(
            name=var,
            causality=causality,
            type=str(sym.type),
            unit=str(sym.unit.value or "") if isinstance(sym.unit, ast.Primary) else "",
            min=-np.inf if low is None else low,
            max=np.inf if high is None else high,
            start=None if causality == "output" else _number(value),
        )
    return out


def rumoca_declarations(name: str) -> dict[str, Declaration]:
    """The public interface of ``name`` (pymoca's list) with the attributes rumoca gives the
    flattened model: evaluated defaults, units, min, max. Input starts are pymoca's (rumoca
    does not report them); outputs that are states are read among the states."""
    compiled = load_model(name)
    literal = pymoca_declarations(name)
    groups = {
        "parameter": [compiled.parameters],
        "input": [compiled.inputs],
        "output": [compiled.outputs, compiled.states],
    }
    out = {}
    for var, causality in public_interface(name).items():
        info = next((g[var] for g in groups[causality] if var in g.names), None)
        if info is None:
            raise KeyError(f"rumoca has no {causality} {var!r} in {name}")
        if causality == "parameter":
            start = None if info.value is None else float(info.value)
        else:
            start = literal[var].start
        out[var] = Declaration(
            name=var,
            causality=causality,
            type=literal[var].type,
            unit=info.unit or "",
            min=-np.inf if info.min is None else float(info.min),
            max=np.inf if info.max is None else float(info.max),
            start=start if causality != "output" else None,
        )
    return out


def evaluate_defaults(name: str, names: Sequence[str], folder: Path) -> dict[str, float]:
    """The default values of parameters ``names`` of model ``name`` that no tool folds
    (bound to function calls), by simulating a probe that instantiates the model with its
    inputs at their start values (a partial model gets trivial equations for its outputs).
    ``folder`` must be empty (see the module docstring)."""
    interface = public_interface(name)
    starts = pymoca_declarations(name)
    inputs = [v for v, c in interface.items() if c == "input"]
    outputs = [v for v, c in interface.items() if c == "output"]
    binding = ", ".join(f"{v} = {starts[v].start or 0.0!r}" for v in inputs)
    lines = ["model DefaultsProbe"]
    if find_class(name).partial:
        lines += ["  block Implementation", f"    extends {qualified(name)};", "  equation"]
        lines += [f"    {v} = 0;" for v in outputs]
        lines += ["  end Implementation;", f"  Implementation probe({binding});"]
    else:
        lines += [f"  {qualified(name)} probe{f'({binding})' if binding else ''};"]
    lines += [f"  output Real value_{i} = probe.{v};" for i, v in enumerate(names)]
    lines += ["end DefaultsProbe;"]
    path = folder / "DefaultsProbe.mo"
    path.write_text("\n".join(lines) + "\n")
    run = simulate(load_file(path, "DefaultsProbe"), 1e-6, 1e-6, rtol=1e-10)
    return {v: float(run[f"value_{i}"][0]) for i, v in enumerate(names)}


# unit strings (Modelica Language Specification 19.1: unit_expression), as exponents of the
# base units FMI uses (kg, m, s, A, K, mol, cd, rad)
_UNIT_SYMBOLS: dict[str, dict[str, int]] = {
    "kg": {"kg": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "Hz": {"s": -1},
}


def unit_dimensions(unit: str) -> dict[str, int]:
    """Base-unit exponents of a Modelica unit string: "N.m/rad" -> {kg: 1, m: 2, s: -2,
    rad: -1}; "1/m2" and "m-2" -> {m: -2}; "" and "1" -> {}. Raises ValueError on a string
    outside the grammar or a unit symbol it does not know."""
    import re

    text = unit.strip()

    def expression(s: str) -> dict[str, int]:
        depth, split = 0, -1
        for i, ch in enumerate(s):
            depth += ch == "("
            depth -= ch == ")"
            if ch == "/" and depth == 0:
                if split >= 0:
                    raise ValueError(f"unit {unit!r}: more than one '/'")
                split = i
        if split < 0:
            return numerator(s)
        num, den = numerator(s[:split]), operand_group(s[split + 1 :])
        return _combine(num, den, -1)

    def numerator(s: str) -> dict[str, int]:
        if s == "1":
            return {}
        if s.startswith("(") and s.endswith(")"):
            return expression(s[1:-1])
        return factors(s)

    def operand_group(s: str) -> dict[str, int]:
        if s.startswith("(") and s.endswith(")"):
            return expression(s[1:-1])
        if "." in s:
            raise ValueError(f"unit {unit!r}: a product after '/' needs parentheses")
        return factors(s)

    def factors(s: str) -> dict[str, int]:
        total: dict[str, int] = {}
        for factor in s.split("."):
            match = re.fullmatch(r"([A-Za-z]+)([+-]?\d+)?", factor)
            if not match or match.group(1) not in _UNIT_SYMBOLS:
                raise ValueError(f"unit {unit!r}: cannot read {factor!r}")
            power = int(match.group(2) or 1)
            total = _combine(total, _UNIT_SYMBOLS[match.group(1)], power)
        return total

    return {} if text in ("", "1") else expression(text)


def _combine(a: Mapping[str, int], b: Mapping[str, int], power: int) -> dict[str, int]:
    out = dict(a)
    for key, exponent in b.items():
        out[key] = out.get(key, 0) + power * exponent
    return {k: v for k, v in out.items() if v}
