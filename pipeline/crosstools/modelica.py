"""The Modelica library modelica/SynergisticDesign: compile and simulate it with rumoca, read
its annotations with pymoca, and compare its simulations with the C FMUs (its declarations,
read for the library test, are tests/support/modelica_interface.py's).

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
