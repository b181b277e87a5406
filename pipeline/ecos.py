"""The project's FMUs in a second co-simulation engine, Ecos (`ecospy`), and the fmpy loop
that uses the same master algorithm.

Ecos's fixed-step algorithm (ecos `simulation::step` + `fixed_step_algorithm`) is a Jacobi
scheme: every instance takes its inputs, steps from t_k to t_k + h and has its outputs read;
then the connections copy outputs to inputs and the inputs are written. A feedthrough
controller's output read at the end of its step was computed from the inputs it held over
the step, so in the closed loop the plant holds u_{k+1} = u(plant(t_k)) over
[t_{k+1}, t_{k+2}] (u_0 = u(plant(t_0)) after the initialisation exchange): one step more of
delay than the pipeline's Gauss-Seidel loop (`pipeline.closed_loop`, u_k = u(plant(t_k))).
`fmpy_jacobi_loop` is that algorithm written on the pipeline's fmpy instances, so Ecos and
fmpy can be compared at the same communication step to round-off.

ecospy facts used here (0.7.2): `EcosSimulationStructure.add_model(name, path)`,
`add_parameter_set(name, {"inst::var": float})`, `make_real_connection("a::y", "b::u")`;
`EcosSimulation(structure=..., step_size=h)`, `init(parameter_set=name)`, `step(n)`,
`get_real("inst::var")`, `terminate()`. Ecos logs FMU errors and carries on: a failed FMU
shows as frozen or zero outputs, which the comparisons against fmpy catch.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from types import ModuleType

import numpy as np

from .fmu import FMU

MEASURED = ("x", "y", "xdot", "ydot")
PLANT_START = ("x_start", "y_start", "xdot_start", "ydot_start")


def _ecospy() -> ModuleType:
    """ecospy, imported when an Ecos run is asked for (loading it loads Ecos's C++ library)."""
    try:
        import ecospy
    except ImportError as err:  # pragma: no cover - installed by `make setup` (dev extra)
        raise ImportError("Ecos is not installed: pip install ecospy (see pyproject dev)") from err
    return ecospy


def _parameter_set(instances: Mapping[str, Mapping[str, float]]) -> dict[str, float]:
    return {
        f"{inst}::{k}": float(v) for inst, params in instances.items() for k, v in params.items()
    }


def _run(
    structure: object, step: float, n: int, record: Sequence[str], parameter_set: str | None
) -> dict[str, np.ndarray]:
    ecospy = _ecospy()
    with ecospy.EcosSimulation(structure=structure, step_size=step) as sim:
        sim.init(parameter_set=parameter_set)
        rows = [[sim.get_time(), *(sim.get_real(r) for r in record)]]
        for _ in range(n):
            sim.step(1)
            rows.append([sim.get_time(), *(sim.get_real(r) for r in record)])
        sim.terminate()
    data = np.array(rows)
    return {"time": data[:, 0], **{r: data[:, i + 1] for i, r in enumerate(record)}}


def ecos_single(
    path: str | Path,
    parameters: Mapping[str, float],
    t_end: float,
    step: float,
    outputs: Sequence[str],
    instance: str = "model",
) -> dict[str, np.ndarray]:
    """One FMU in Ecos: `outputs` at every communication point of [0, t_end] (and time)."""
    ecospy = _ecospy()
    n = max(1, round(t_end / step))
    structure = ecospy.EcosSimulationStructure()
    structure.add_model(instance, str(Path(path).resolve()))
    pset = None
    if parameters:
        structure.add_parameter_set("parameters", _parameter_set({instance: parameters}))
        pset = "parameters"
    result = _run(structure, t_end / n, n, [f"{instance}::{o}" for o in outputs], pset)
    structure.free()
    return {"time": result["time"], **{o: result[f"{instance}::{o}"] for o in outputs}}


def ecos_closed_loop(
    plant: str | Path,
    controller: str | Path,
    plant_parameters: Mapping[str, float],
    controller_parameters: Mapping[str, float],
    t_end: float,
    step: float,
    record: Sequence[str] = ("plant::x", "plant::y", "plant::xdot", "plant::ydot", "plant::u"),
) -> dict[str, np.ndarray]:
    """Mechanism (`plant`) + OrbitalStabilizer (`controller`) coupled in Ecos:
    plant x, y, xdot, ydot -> controller inputs of the same names; controller u -> plant u."""
    ecospy = _ecospy()
    n = max(1, round(t_end / step))
    structure = ecospy.EcosSimulationStructure()
    structure.add_model("plant", str(Path(plant).resolve()))
    structure.add_model("controller", str(Path(controller).resolve()))
    for name in MEASURED:
        structure.make_real_connection(f"plant::{name}", f"controller::{name}")
    structure.make_real_connection("controller::u", "plant::u")
    values = _parameter_set({"plant": plant_parameters, "controller": controller_parameters})
    structure.add_parameter_set("parameters", values)
    result = _run(structure, t_end / n, n, list(record), "parameters")
    structure.free()
    return result


def fmpy_jacobi_loop(
    plant: FMU,
    controller: FMU,
    plant_parameters: Mapping[str, float],
    controller_parameters: Mapping[str, float],
    t_end: float,
    step: float,
) -> dict[str, np.ndarray]:
    """The closed loop with Ecos's fixed-step algorithm (see the module docstring), on the
    pipeline's fmpy instances; recorded like `ecos_closed_loop`'s default `record`."""
    n = max(1, round(t_end / step))
    h = t_end / n
    p = plant.instantiate("plant")
    c = controller.instantiate("controller")
    try:
        p.start(plant_parameters)
        c.start(controller_parameters)
        c.set(MEASURED, p.get(MEASURED))
        u = float(c.get(["u"])[0])
        p.set(["u"], [u])
        rows = [[0.0, *p.get(MEASURED), u]]
        t = 0.0
        for _ in range(n):
            p.step(h)
            c.step(h)
            t += h
            u = float(c.get(["u"])[0])  # from the inputs the controller held over the step
            measured = p.get(MEASURED)
            c.set(MEASURED, measured)
            p.set(["u"], [u])
            rows.append([t, *measured, u])
    finally:
        p.close()
        c.close()
    data = np.array(rows)
    names = ["time", *(f"plant::{m}" for m in MEASURED), "plant::u"]
    return {name: data[:, i] for i, name in enumerate(names)}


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
