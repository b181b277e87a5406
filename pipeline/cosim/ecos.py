"""A `pipeline.cosim.system.System` in a second co-simulation engine, Ecos (`ecospy`).

`structure` builds the Ecos structure from the System: one model per component (its FMU
file), one real connection per connection, and one parameter set named after the System
with every parameter value of every component (`Component.values`: the FMU's start values
and the component's, as the pipeline's `Master` sets them). `simulate` runs it and records
the System's recorded variables, named as in the System ("plant.x").

Ecos's fixed-step algorithm (ecos `simulation::step` + `fixed_step_algorithm`) is a Jacobi
scheme: every instance takes its inputs, steps from t_k to t_k + h and has its outputs read;
then the connections copy outputs to inputs and the inputs are written. A feedthrough
controller's output read at the end of its step was computed from the inputs it held over
the step, so in the closed loop the plant holds u_{k+1} = u(plant(t_k)) over
[t_{k+1}, t_{k+2}] (u_0 = u(plant(t_0)) after the initialisation exchange): one step more of
delay than the Gauss-Seidel loop (`pipeline.cosim.closed_loop`, u_k = u(plant(t_k))). The
pipeline's `Master(system, order="jacobi")` is that algorithm on fmpy, so Ecos and fmpy can be
compared at the same communication step to round-off.

ecospy facts used here (0.7.2): `EcosSimulationStructure.add_model(name, path)`,
`add_parameter_set(name, {"inst::var": float})`, `make_real_connection("a::y", "b::u")`;
`EcosSimulation(structure=..., step_size=h)`, `init(parameter_set=name)`, `step(n)`,
`get_real("inst::var")`, `terminate()`. Ecos sets no solver tolerance (the FMU uses its
default experiment's), so a component with another tolerance is refused. Ecos logs FMU
errors and carries on: a failed FMU shows as frozen or zero outputs, which the comparisons
against fmpy catch.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import ModuleType
from typing import Any

import numpy as np

from .system import System


def _ecospy() -> ModuleType:
    """ecospy, imported when an Ecos run is asked for (loading it loads Ecos's C++ library)."""
    try:
        import ecospy
    except ImportError as err:  # pragma: no cover - installed by `make setup` (dev extra)
        raise ImportError("Ecos is not installed: pip install ecospy (see pyproject dev)") from err
    return ecospy


def _ecos_name(name: str) -> str:
    """'plant.x' -> 'plant::x'."""
    component, _, variable = name.partition(".")
    return f"{component}::{variable}"


def parameter_set(system: System) -> dict[str, float]:
    """Every parameter value of every component, as Ecos names them ("plant::k_b")."""
    return {
        f"{name}::{k}": float(v)
        for name, c in system.components.items()
        for k, v in c.values().items()
    }


def structure(system: System) -> Any:
    """The Ecos simulation structure of `system` (free it with `.free()`); its parameter set
    is named `system.name`."""
    for c in system.components.values():
        if c.tolerance is not None and c.tolerance != c.fmu.default_tolerance:
            raise ValueError(
                f"{c.describe()}: Ecos cannot set the tolerance {c.tolerance:g} "
                f"(the FMU's default is {c.fmu.default_tolerance})"
            )
    ecospy = _ecospy()
    s = ecospy.EcosSimulationStructure()
    for name, c in system.components.items():
        s.add_model(name, str(c.fmu.path))
    for conn in system.connections:
        s.make_real_connection(f"{conn.source}::{conn.output}", f"{conn.target}::{conn.input}")
    s.add_parameter_set(system.name, parameter_set(system))
    return s


def simulate(
    system: System, t_end: float, step: float, record: Sequence[str] | None = None
) -> dict[str, np.ndarray]:
    """`system` in Ecos over [0, t_end] (the step rounded so that a whole number fits):
    "time" and the recorded variables (default: the System's) at every communication point."""
    names = list(record) if record is not None else [f"{c}.{v}" for c, v in system.record]
    n = max(1, round(t_end / step))
    s = structure(system)
    try:
        simulation = _ecospy().EcosSimulation(structure=s, step_size=t_end / n)
        return run(simulation, n, names, system.name)
    finally:
        s.free()


def run(
    simulation: Any, n: int, names: Sequence[str], parameter_set: str | None
) -> dict[str, np.ndarray]:
    """Initialise an `ecospy.EcosSimulation` (with `parameter_set`), take n steps, record
    `names` ("plant.x") and time at every communication point; the simulation is freed."""
    ecos_names = [_ecos_name(r) for r in names]
    with simulation as sim:
        if not sim.init(parameter_set=parameter_set):
            raise RuntimeError(f"Ecos could not initialise the simulation ({parameter_set})")
        rows = [[sim.get_time(), *(sim.get_real(r) for r in ecos_names)]]
        for _ in range(n):
            sim.step(1)
            rows.append([sim.get_time(), *(sim.get_real(r) for r in ecos_names)])
        sim.terminate()
    data = np.array(rows)
    return {"time": data[:, 0], **{r: data[:, i + 1] for i, r in enumerate(names)}}


def max_relative_deviation(
    a: Mapping[str, np.ndarray], b: Mapping[str, np.ndarray], names: Sequence[str]
) -> tuple[float, str]:
    """max over `names` of max_t |a - b| / max_t |a| (the signal's peak as the scale), and
    the name where it occurs. Both runs must have the same time grid."""
    np.testing.assert_allclose(a["time"], b["time"], rtol=0, atol=1e-12)
    worst, where = 0.0, ""
    for name in names:
        scale = float(np.max(np.abs(a[name])))
        dev = float(np.max(np.abs(np.asarray(a[name]) - np.asarray(b[name]))))
        rel = dev / scale if scale > 0 else dev
        if not np.isfinite(rel):
            return float("inf"), name
        if rel >= worst:
            worst, where = rel, name
    return worst, where
