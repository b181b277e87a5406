"""The Modelica library modelica/SynergisticDesign: compile and simulate it with rumoca, read
its declarations and annotations with pymoca, and compare its simulations with the C FMUs.

The independent reference for the C FMUs (`make crosscheck`, tests/fmus/test_modelica*.py);
rumoca and pymoca are dev dependencies, imported when first needed.

The library is a directory package (``SynergisticDesign/package.mo`` with ``package.order``,
one file per top-level class, ``Examples/`` a directory of its own). rumoca facts this module
relies on (rumoca 0.10.2):

* ``rumoca.Session(roots=[...]).load(path, model="Pkg.Model")`` compiles one model and
  raises ``rumoca.CompileError`` (message in ``str(err)``) on name errors or an
  unbalanced model; with the library folder as a root it reads the directory package. A
  Session also reads the other ``.mo`` files of the folder of ``path``: put scratch models in
  a folder of their own, and use a new Session per model (a second ``load`` in the same
  Session reports the library's classes as duplicates).
* ``Model.simulate(t=(0, t_end), dt=..., config=rumoca.SimConfig(solver="bdf", rtol=...,
  atol=...), params={...})`` returns a ``Result`` sampled at exactly ``0, dt, ..., t_end``;
  ``Result[name]`` is a list, ``Result.time`` a numpy array. Parameter overrides are
  applied without recompiling, and parameters bound to them are recomputed. A failed
  ``assert`` ends the run with ``rumoca.SimulationError`` carrying the assert's message.
* Models with a top-level ``input`` cannot be simulated (``inputs=`` is not implemented):
  the examples bind ``u`` inside a component ``mechanism``; pass ``component="mechanism"``
  to address its variables by the FMU names.
* rumoca does not read annotations: the experiment annotations are read with pymoca's
  parser (``experiment``).
"""

from __future__ import annotations

import functools
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..paths import ROOT

if TYPE_CHECKING:
    import rumoca

MODELICA_DIR = ROOT / "modelica"
PACKAGE = "SynergisticDesign"
PACKAGE_DIR = MODELICA_DIR / PACKAGE
PACKAGE_FILE = PACKAGE_DIR / "package.mo"

DEFAULT_SOLVER = "bdf"
DEFAULT_RTOL = 1e-12
DEFAULT_ATOL = 1e-14
# the FMU holds u over a communication step: the test torque is fed at the midpoint of steps
# of this length (the hold error is O(h^2): 1.7e-7 of E's peak at 1e-4 s)
TORQUE_HOLD_STEP = 1e-4


@dataclass(frozen=True)
class Trajectory:
    """Simulation output: ``time`` and one array per variable, indexed by name."""

    model: str
    time: np.ndarray
    values: Mapping[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            return self.values[name]
        except KeyError:
            raise KeyError(f"{self.model} has no variable {name!r}") from None

    def __contains__(self, name: object) -> bool:
        return name in self.values

    def __iter__(self) -> Iterator[str]:
        return iter(self.values)

    def final(self, name: str) -> float:
        """Value of ``name`` at the end of the run."""
        return float(self[name][-1])


def qualified(name: str) -> str:
    """``"ZeroDynamics"`` -> ``"SynergisticDesign.ZeroDynamics"`` (full names pass through)."""
    return name if name.startswith(PACKAGE + ".") else f"{PACKAGE}.{name}"


def load_model(name: str) -> rumoca.Model:
    """Compile a model of the package; raises ``rumoca.CompileError`` if it does not compile."""
    import rumoca

    return rumoca.Session(roots=[str(MODELICA_DIR)]).load(str(PACKAGE_FILE), model=qualified(name))


def load_file(path: Path, model: str) -> rumoca.Model:
    """Compile ``model`` from ``path`` with the package on the library path.

    ``path`` must be alone in its folder (see the module docstring)."""
    import rumoca

    return rumoca.Session(roots=[str(MODELICA_DIR)]).load(str(path), model=model)


def simulate(
    model: rumoca.Model | str,
    t_end: float,
    dt: float,
    params: Mapping[str, float] | None = None,
    *,
    component: str = "",
    top_params: Mapping[str, float] | None = None,
    solver: str = DEFAULT_SOLVER,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
) -> Trajectory:
    """Simulate over ``[0, t_end]`` with output every ``dt``.

    With ``component="mechanism"`` the parameters are given and the results returned
    under the names of that component (``k_b`` for ``mechanism.k_b``); other variables
    are dropped. ``top_params`` are set on the model itself (``u_amplitude`` of an
    example). Raises ``RuntimeError`` if the run stops before ``t_end``."""
    import rumoca

    compiled = load_model(model) if isinstance(model, str) else model
    prefix = f"{component}." if component else ""
    overrides = {prefix + key: float(value) for key, value in (params or {}).items()}
    overrides.update({key: float(value) for key, value in (top_params or {}).items()})
    config = rumoca.SimConfig(solver=solver, rtol=rtol, atol=atol)
    result = compiled.simulate(t=(0.0, t_end), dt=dt, config=config, params=overrides)
    time = np.asarray(result.time, dtype=float)
    if time.size == 0 or abs(time[-1] - t_end) > 1e-9 * max(1.0, abs(t_end)):
        stop = time[-1] if time.size else None
        raise RuntimeError(
            f"{compiled.name} stopped at t = {stop} before {t_end}: {result.termination}"
        )
    values = {
        name[len(prefix) :]: np.asarray(result[name], dtype=float)
        for name in result.names
        if name.startswith(prefix) and not name.startswith("$")
    }
    return Trajectory(model=compiled.name, time=time, values=values)


# ---------------------------------------------------------------------------------------
# the library read with pymoca: classes and annotations


@functools.lru_cache(maxsize=1)
def library_tree() -> Any:
    """pymoca's tree of the library folder (classes are parsed when first looked at)."""
    from pymoca.parser import modelicapath_to_tree

    return modelicapath_to_tree([str(MODELICA_DIR)])


def find_class(name: str) -> Any:
    """The pymoca class ``name`` (``"Examples.MechanismUnforced"`` or a full name)."""
    node = library_tree()
    for part in (name if name == PACKAGE else qualified(name)).split("."):
        try:
            node = node.classes[part]
        except KeyError:
            raise KeyError(f"the library has no class {qualified(name)!r}") from None
    return node


def classes(kinds: Sequence[str] = ("model", "block")) -> dict[str, Any]:
    """Every class of the given kinds in the library, by its name within the package."""
    found: dict[str, Any] = {}

    def walk(node: Any, path: str) -> None:
        for child_name, child in node.classes.items():
            name = f"{path}.{child_name}" if path else child_name
            if child.type in kinds:
                found[name] = child
            walk(child, name)

    walk(find_class(PACKAGE), "")
    return found


def _annotation_value(node: Any) -> Any:
    """A Python value from a pymoca annotation modification (numbers, strings, nesting)."""
    from pymoca import ast

    if isinstance(node, ast.Primary):
        return node.value
    if isinstance(node, ast.ClassModification):
        return annotation(node)
    if isinstance(node, ast.Expression) and node.operator == "-" and len(node.operands) == 1:
        return -_annotation_value(node.operands[0])
    return node


def annotation(modification: Any) -> dict[str, Any]:
    """A class annotation (pymoca ``ClassModification``) as nested dicts."""
    from pymoca import ast

    out: dict[str, Any] = {}
    for argument in getattr(modification, "arguments", []) or []:
        element = argument.value
        if not isinstance(element, ast.ElementModification):
            continue
        key = element.component.name if hasattr(element.component, "name") else str(element)
        values = [_annotation_value(m) for m in element.modifications]
        out[key] = values[0] if len(values) == 1 else values
    return out


@dataclass(frozen=True)
class Experiment:
    """The ``experiment`` annotation of a model."""

    start: float
    stop: float
    interval: float | None
    tolerance: float | None


def experiment(name: str) -> Experiment | None:
    """The experiment annotation of model ``name``, or None if it has none."""
    entry = annotation(find_class(name).annotation).get("experiment")
    if not isinstance(entry, dict):
        return None

    def number(key: str) -> float | None:
        value = entry.get(key)
        return None if value is None else float(value)

    return Experiment(
        start=number("StartTime") or 0.0,
        stop=number("StopTime") or 1.0,
        interval=number("Interval"),
        tolerance=number("Tolerance"),
    )


# ---------------------------------------------------------------------------------------
# the simulable models against the C FMUs


@dataclass(frozen=True)
class FmuComparison:
    """A simulable model of the library and the FMU that implements the same model.

    ``component``: where the FMU's variables are in the model; ``torque``: the model drives
    the plant with u = u_amplitude sin(2 pi t / u_period), which the FMU is given as an input
    held over steps of TORQUE_HOLD_STEP at their midpoint values."""

    model: str
    fmu: str
    component: str = ""
    torque: bool = False


# FMU outputs that are the held input itself (the Mechanism's u_applied, the torque over the
# last communication step): against the model's continuous input they differ by the hold, not
# by the model, so the runs under the test torque do not compare them sample by sample (the
# integral u_energy is compared: the midpoint hold makes it O(h^2), ~1e-7 of its peak)
HELD_OUTPUTS = ("u_applied",)

FMU_COMPARISONS = (
    FmuComparison("Examples.MechanismUnforced", "Mechanism", "mechanism"),
    FmuComparison("Examples.MechanismTestTorque", "Mechanism", "mechanism", torque=True),
    FmuComparison("Examples.MechanismMinimalFormUnforced", "Mechanism", "mechanism"),
    FmuComparison("Examples.MechanismMinimalFormTestTorque", "Mechanism", "mechanism", True),
    FmuComparison("ZeroDynamics", "ZeroDynamics"),
    FmuComparison("Examples.ZeroDynamicsOptimum", "ZeroDynamics"),
    FmuComparison("Examples.ZeroDynamicsJ2Design", "ZeroDynamics"),
)


@dataclass(frozen=True)
class ComparisonResult:
    """Per signal: max_t |fmu - modelica| / max_t |fmu| (the signal's peak as the scale)."""

    model: str
    deviations: Mapping[str, float]
    fmu_parameters: Mapping[str, float]
    modelica: Trajectory
    fmu: Mapping[str, np.ndarray]

    @property
    def worst(self) -> tuple[float, str]:
        name = max(self.deviations, key=self.deviations.__getitem__)
        return self.deviations[name], name


def relative_deviations(
    reference: Mapping[str, np.ndarray], other: Mapping[str, np.ndarray], names: Sequence[str]
) -> dict[str, float]:
    """max_t |reference - other| / max_t |reference| per name (the absolute deviation where
    the reference is identically 0); inf where a value is not finite."""
    out = {}
    for name in names:
        ref, got = np.asarray(reference[name], float), np.asarray(other[name], float)
        scale = float(np.max(np.abs(ref)))
        dev = float(np.max(np.abs(ref - got)))
        rel = dev / scale if scale > 0 else dev
        out[name] = rel if np.isfinite(rel) else float("inf")
    return out


def compare_with_fmu(
    comparison: FmuComparison,
    fmu_file: Path,
    params: Mapping[str, float] | None = None,
    *,
    t_end: float | None = None,
    dt: float | None = None,
    rtol: float = DEFAULT_RTOL,
    hold_step: float = TORQUE_HOLD_STEP,
) -> ComparisonResult:
    """Simulate ``comparison.model`` (over its experiment unless ``t_end``, ``dt`` are given)
    and the FMU with the same parameters: every FMU parameter the model declares gets the
    model's value (its defaults and the example's modifications), then ``params`` on both.
    The signals compared are the FMU's outputs the model has."""
    from ..fmi.fmu import FMU

    compiled = load_model(comparison.model)
    exp = experiment(comparison.model)
    t_end = t_end if t_end is not None else (exp.stop if exp else None)
    dt = dt if dt is not None else (exp.interval if exp else None)
    if t_end is None or dt is None:
        raise ValueError(f"{comparison.model} has no experiment: give t_end and dt")
    params = dict(params or {})
    prefix = f"{comparison.component}." if comparison.component else ""
    modelica = simulate(compiled, t_end, dt, params, component=comparison.component, rtol=rtol)

    fmu = FMU(fmu_file)
    declared = set(compiled.parameters.names)
    fmu_params: dict[str, float] = {}
    for name in fmu.parameters:
        if prefix + name in declared:
            value = compiled.parameters[prefix + name].value
            if value is not None:  # bound to an expression rumoca does not fold: the default
                fmu_params[name] = float(value)
    fmu_params.update({k: float(v) for k, v in params.items()})
    signals = [
        n for n in fmu.outputs if n in modelica and not (comparison.torque and n in HELD_OUTPUTS)
    ]
    inst = fmu.instantiate()
    try:
        if comparison.torque:
            amplitude = float(compiled.parameters["u_amplitude"].value)
            period = float(compiled.parameters["u_period"].value)
            reference = _held_torque_run(
                inst, fmu_params, t_end, dt, signals, amplitude, period, hold_step, rtol
            )
        else:
            reference = inst.trajectory(fmu_params, t_end, dt, signals, tolerance=rtol)
    finally:
        inst.close()
    np.testing.assert_allclose(modelica.time, reference["time"], rtol=0, atol=1e-12)
    return ComparisonResult(
        model=comparison.model,
        deviations=relative_deviations(reference, modelica, signals),
        fmu_parameters=fmu_params,
        modelica=modelica,
        fmu=reference,
    )


def _held_torque_run(
    inst: Any,
    params: Mapping[str, float],
    t_end: float,
    dt: float,
    names: Sequence[str],
    amplitude: float,
    period: float,
    hold_step: float,
    rtol: float,
) -> dict[str, np.ndarray]:
    """The FMU driven by u = amplitude sin(2 pi t / period), held over steps of about
    ``hold_step`` at the midpoint value, sampled every ``dt``."""
    n_out = max(1, round(t_end / dt))
    per_out = max(1, round((t_end / n_out) / hold_step))
    h = t_end / (n_out * per_out)
    inst.start(params, rtol)
    rows = [inst.get(names)]
    for k in range(n_out * per_out):
        inst.set(["u"], [amplitude * np.sin(2 * np.pi * (k + 0.5) * h / period)])
        inst.step(h)
        if (k + 1) % per_out == 0:
            rows.append(inst.get(names))
    data = np.array(rows)
    out = {"time": np.linspace(0.0, t_end, n_out + 1)}
    out.update({name: data[:, i] for i, name in enumerate(names)})
    return out


# ---------------------------------------------------------------------------------------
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
