"""The closed loop as an SSP 1.0 file (System Structure and Parameterization): the two FMUs
(resources/Mechanism.fmu, resources/OrbitalStabilizer.fmu), their connections (plant x, y,
xdot, ydot -> controller inputs of the same names; controller u -> plant u) in
SystemStructure.ssd, with the default experiment, and the parameter set "ClosedLoop": one
.ssv per component (resources/plant.ssv, resources/controller.ssv, the FMU variable names),
bound to its component, so both fmpy's reader and Ecos's SSP loader apply it.

`export` writes it; `load` reads it back with fmpy's SSP support (`fmpy.ssp.ssd.read_ssd`,
validated against the SSP schema) and returns the parameter set in the form fmpy's
simulation functions take (`<component>.<variable>` names; fmpy does not apply an SSD's
parameter bindings by itself).

`simulate` runs it with fmpy's SSP machinery (`fmpy.ssp.simulation`: its FMU instantiation
with the parameter set, its `do_step` per component, its connection transfer after every
step) and adds the one thing the closed loop needs that `fmpy.ssp.simulation.simulate_ssp`
lacks: an initial exchange. simulate_ssp starts every connector at 0.0, so the controller's
first step would see the plant at (x, y) = (0, 0), outside the workspace, and fail (measured
with fmpy 0.3.32: "fmi2DoStep failed", "(x, y) = (0, 0) is outside the workspace"). Here the
connectors start from the outputs after initialisation, the controller's u evaluated at the
plant's initial state. The exchange is then the same Jacobi scheme as Ecos's
(`pipeline.ecos`): u held over [t_{k+1}, t_{k+2}] is u(plant(t_k)).
"""

from __future__ import annotations

import io
import re
import shutil
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
from fmpy import read_model_description

from .io import write_bytes_atomic

SSD_NS = (
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
)
MEASURED = ("x", "y", "xdot", "ydot")
CONNECTIONS = [
    *(("plant", m, "controller", m) for m in MEASURED),
    ("controller", "u", "plant", "u"),
]
PARAMETER_SET = "ClosedLoop"


def _connectors(fmu: Path, names: list[str]) -> str:
    md = read_model_description(str(fmu))
    variables = {v.name: v for v in md.modelVariables}
    lines = []
    for name in names:
        v = variables[name]
        unit = f" unit={quoteattr(v.unit)}" if v.unit else ""
        lines.append(
            f'          <ssd:Connector name="{name}" kind="{v.causality}">'
            f"<ssc:Real{unit}/></ssd:Connector>"
        )
    return "\n".join(lines)


def _units(fmus: list[Path]) -> str:
    units: dict[str, Any] = {}
    for fmu in fmus:
        for unit in read_model_description(str(fmu)).unitDefinitions:
            units[unit.name] = unit.baseUnit
    lines = []
    for name, base in sorted(units.items()):
        exps = " ".join(
            f'{k}="{getattr(base, k)}"'
            for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
            if base is not None and getattr(base, k, 0)
        )
        lines.append(f"    <ssc:Unit name={quoteattr(name)}><ssc:BaseUnit {exps}/></ssc:Unit>")
    return "\n".join(lines)


def _ssd(plant: Path, controller: Path, stop_time: float, step: float) -> str:
    conns = "\n".join(
        f'      <ssd:Connection startElement="{a}" startConnector="{b}" '
        f'endElement="{c}" endConnector="{d}"/>'
        for a, b, c, d in CONNECTIONS
    )
    plant_connectors = _connectors(plant, ["u", *MEASURED])
    controller_connectors = _connectors(controller, [*MEASURED, "u"])
    fmu_type = "application/x-fmu-sharedlibrary"
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {SSD_NS} version="1.0" name="ClosedLoop"
  generationTool="synergistic-design pipeline/ssp.py">
  <ssd:System name="ClosedLoop" description="Five-bar mechanism (plant) under the orbital
    stabilizer (controller), fixed communication step {step:g} s">
    <ssd:Elements>
      <ssd:Component name="plant" type="{fmu_type}" source="resources/{plant.name}">
        <ssd:Connectors>
{plant_connectors}
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="resources/plant.ssv"/>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="controller" type="{fmu_type}" source="resources/{controller.name}">
        <ssd:Connectors>
{controller_connectors}
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="resources/controller.ssv"/>
        </ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
{conns}
    </ssd:Connections>
  </ssd:System>
  <ssd:Units>
{_units([plant, controller])}
  </ssd:Units>
  <ssd:DefaultExperiment startTime="0" stopTime="{stop_time!r}"/>
</ssd:SystemStructureDescription>
"""


def _ssv(values: Mapping[str, float]) -> str:
    rows = "\n".join(
        f'    <ssv:Parameter name="{name}"><ssv:Real value="{float(value)!r}"/></ssv:Parameter>'
        for name, value in values.items()
    )
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet {SSD_NS} version="1.0" name="{PARAMETER_SET}">
  <ssv:Parameters>
{rows}
  </ssv:Parameters>
</ssv:ParameterSet>
"""


def export(
    path: str | Path,
    plant: str | Path,
    controller: str | Path,
    plant_parameters: Mapping[str, float],
    controller_parameters: Mapping[str, float],
    stop_time: float = 1.0,
    step: float = 1e-3,
) -> Path:
    """Write the closed loop of the FMI 2 FMUs `plant` (Mechanism) and `controller`
    (OrbitalStabilizer) with their parameters as the SSP file `path`."""
    plant, controller, path = Path(plant), Path(controller), Path(path)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", _ssd(plant, controller, stop_time, step))
        z.writestr("resources/plant.ssv", _ssv(plant_parameters))
        z.writestr("resources/controller.ssv", _ssv(controller_parameters))
        z.write(plant, f"resources/{plant.name}")
        z.write(controller, f"resources/{controller.name}")
    write_bytes_atomic(path, buffer.getvalue())
    return path


def simulate(
    path: str | Path, stop_time: float | None = None, step: float = 1e-3
) -> dict[str, np.ndarray]:
    """Simulate the SSP file over [0, stop_time] (default: its default experiment) with the
    communication step `step`; every connector at every communication point, named
    `<component>.<connector>`, and `time`."""
    from fmpy import extract
    from fmpy.ssp.simulation import (
        add_path,
        do_step,
        find_components,
        find_connectors,
        free_fmu,
        get_connections,
        get_value,
        instantiate_fmu,
        set_value,
    )

    ssd, parameter_set = load(path)
    if stop_time is None:
        stop_time = _default_stop_time(path)
    n = max(1, round(stop_time / step))
    h = stop_time / n
    add_path(ssd.system)
    components = find_components(ssd.system)
    connectors = find_connectors(ssd.system)
    connections = get_connections(ssd.system)
    unzipdir = extract(str(path))
    try:
        for component in components:
            instantiate_fmu(component, unzipdir, 0.0, stop_time, parameter_set)
        try:
            # initial exchange: outputs after initialisation, then the feedthrough
            # controller's u at the plant's initial state (two passes)
            for _ in range(2):
                for component in components:
                    for c in component.connectors:
                        if c.kind == "input" and hasattr(c, "value"):
                            set_value(component, c.name, c.value)
                    for c in component.connectors:
                        if c.kind == "output":
                            c.value = get_value(component, c.name)
                for start, end in connections:
                    end.value = start.value
            rows = [[0.0, *(c.value for c in connectors)]]
            t = 0.0
            for _ in range(n):
                for component in components:
                    do_step(component, t, h)
                for start, end in connections:
                    end.value = start.value
                t += h
                rows.append([t, *(c.value for c in connectors)])
        finally:
            for component in components:
                free_fmu(component)
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
    data = np.array(rows, dtype=float)
    names = ["time", *(c.path for c in connectors)]
    return {name: data[:, i] for i, name in enumerate(names)}


def _default_stop_time(path: str | Path) -> float:
    with zipfile.ZipFile(path) as z:
        text = z.read("SystemStructure.ssd").decode()
    match = re.search(r'<ssd:DefaultExperiment[^>]*stopTime="([^"]+)"', text)
    if not match:
        raise ValueError(f"{path}: no default experiment stop time")
    return float(match.group(1))


def load(path: str | Path) -> tuple[Any, Any]:
    """The SSD as fmpy reads it (schema-validated) and the components' parameter set, with
    the names prefixed by the component (`plant.k_b`) as fmpy's `set_parameters` wants."""
    from fmpy.ssp.ssd import ParameterSet, find_components, read_ssd

    ssd = read_ssd(str(path), validate=True)
    merged = ParameterSet(name=PARAMETER_SET)
    for component in find_components(ssd.system):
        for binding in component.parameterBindings:
            for parameter_set in binding.parameterValues:
                for parameter in parameter_set.parameters:
                    parameter.name = f"{component.name}.{parameter.name}"
                    merged.parameters.append(parameter)
    return ssd, merged
