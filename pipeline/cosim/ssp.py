"""A `pipeline.cosim.system.System` as an SSP 1.0 file (System Structure and Parameterization), and
an SSP file run by the pipeline's `Master`.

`export` writes SystemStructure.ssd from the System: a component per component (its FMU in
resources/), its connectors (every connected or recorded variable, with its causality and
unit; the FMUs' unit definitions in ssd:Units), the connections, the default experiment,
and the parameter set named after the System: one .ssv per component
(resources/<component>.ssv, every parameter value the Master sets: the FMU's start values
and the component's), bound to its component, so both fmpy's reader and Ecos's SSP loader
apply it. SSP 1.0 has no place for a solver tolerance: a component with another tolerance
than its FMU's default is refused.

`load` reads a file back with fmpy's SSP support (`fmpy.ssp.ssd.read_ssd`, validated against
the SSP schema) and returns the parameter set in the form fmpy's simulation functions take
(`<component>.<variable>` names; fmpy does not apply an SSD's parameter bindings by
itself). `read_system` turns it into a System (a flat system of FMU components), which
records every connector.

`simulate` runs it through the same `Master` as the closed loop, by default in Jacobi order
(the scheme of `fmpy.ssp.simulation.simulate_ssp` and of Ecos), with the Master's initial
exchange, which simulate_ssp lacks: it starts every connector at 0.0, so the controller's
first step would see the plant at (x, y) = (0, 0), outside the workspace, and fail (measured
with fmpy 0.3.32: "fmi2DoStep failed", "(x, y) = (0, 0) is outside the workspace"). Here the
connectors start from the outputs after initialisation, the controller's u evaluated at the
plant's initial state; then u held over [t_{k+1}, t_{k+2}] is u(plant(t_k)), as in Ecos.
"""

from __future__ import annotations

import atexit
import io
import re
import shutil
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np

from ..files import write_bytes_atomic
from ..fmi.fmu import FMU
from .system import Component, Master, System, component

SSD_NS = (
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
)
FMU_TYPE = "application/x-fmu-sharedlibrary"


def _resources(system: System) -> dict[str, str]:
    """Component -> its FMU's path in the SSP: resources/<file name>, shared by components
    with the same file, prefixed by the component where two different files share a name."""
    by_sha: dict[str, str] = {}
    taken: set[str] = set()
    out = {}
    for name, c in system.components.items():
        resource = by_sha.get(c.fmu.sha256)
        if resource is None:
            resource = f"resources/{c.fmu.path.name}"
            if resource in taken:
                resource = f"resources/{name}_{c.fmu.path.name}"
            by_sha[c.fmu.sha256] = resource
            taken.add(resource)
        out[name] = resource
    return out


def _connectors(system: System, name: str) -> str:
    variables = system.components[name].fmu.variables
    lines = []
    for variable in system.connectors(name):
        v = variables[variable]
        unit = f" unit={quoteattr(v.unit)}" if v.unit else ""
        lines.append(
            f"          <ssd:Connector name={quoteattr(variable)} kind={quoteattr(v.causality)}>"
            f"<ssc:Real{unit}/></ssd:Connector>"
        )
    return "\n".join(lines)


def _units(fmus: list[FMU]) -> str:
    units: dict[str, Any] = {}
    for fmu in fmus:
        for unit in fmu.model_description.unitDefinitions:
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


def _component(system: System, name: str, resource: str) -> str:
    source = quoteattr(resource)
    return f"""      <ssd:Component name={quoteattr(name)} type="{FMU_TYPE}" source={source}>
        <ssd:Connectors>
{_connectors(system, name)}
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="resources/{name}.ssv"/>
        </ssd:ParameterBindings>
      </ssd:Component>"""


def _ssd(system: System, stop_time: float, step: float, description: str) -> str:
    resources = _resources(system)
    components = "\n".join(_component(system, n, resources[n]) for n in system.components)
    conns = "\n".join(
        f'      <ssd:Connection startElement="{c.source}" startConnector="{c.output}" '
        f'endElement="{c.target}" endConnector="{c.input}"/>'
        for c in system.connections
    )
    text = description or ", ".join(c.describe() for c in system.components.values())
    text += f"; fixed communication step {step:g} s"
    fmus = [c.fmu for c in system.components.values()]
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {SSD_NS} version="1.0" name={quoteattr(system.name)}
  generationTool="synergistic-design pipeline/cosim/ssp.py">
  <ssd:System name={quoteattr(system.name)} description={quoteattr(text)}>
    <ssd:Elements>
{components}
    </ssd:Elements>
    <ssd:Connections>
{conns}
    </ssd:Connections>
  </ssd:System>
  <ssd:Units>
{_units(fmus)}
  </ssd:Units>
  <ssd:DefaultExperiment startTime="0" stopTime="{stop_time!r}"/>
</ssd:SystemStructureDescription>
"""


def _ssv(name: str, values: Mapping[str, float]) -> str:
    rows = "\n".join(
        f'    <ssv:Parameter name={quoteattr(k)}><ssv:Real value="{float(v)!r}"/></ssv:Parameter>'
        for k, v in values.items()
    )
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet {SSD_NS} version="1.0" name={quoteattr(name)}>
  <ssv:Parameters>
{rows}
  </ssv:Parameters>
</ssv:ParameterSet>
"""


def export(
    path: str | Path,
    system: System,
    stop_time: float = 1.0,
    step: float = 1e-3,
    description: str = "",
) -> Path:
    """Write `system` as the SSP file `path` (default experiment [0, stop_time]; the
    communication step goes into the system's description)."""
    for c in system.components.values():
        if c.tolerance is not None and c.tolerance != c.fmu.default_tolerance:
            raise ValueError(
                f"{c.describe()}: SSP 1.0 cannot carry the tolerance {c.tolerance:g} "
                f"(the FMU's default is {c.fmu.default_tolerance})"
            )
    path = Path(path)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", _ssd(system, stop_time, step, description))
        for name, c in system.components.items():
            z.writestr(f"resources/{name}.ssv", _ssv(system.name, c.values()))
        written: set[str] = set()
        for name, resource in _resources(system).items():
            if resource not in written:
                z.write(system.components[name].fmu.path, resource)
                written.add(resource)
    write_bytes_atomic(path, buffer.getvalue())
    return path


def _bound_parameters(element: Any) -> dict[str, float]:
    """The Real parameter values bound to an SSD element (its .ssv files and inline sets; a
    binding's prefix selects the names that start with it and is stripped from them)."""
    values = {}
    for binding in element.parameterBindings:
        prefix = binding.prefix or ""
        for parameter_set in binding.parameterValues:
            for p in parameter_set.parameters:
                if not p.name.startswith(prefix):
                    continue
                if p.type != "Real":
                    raise ValueError(f"{element.name}: parameter {p.name} is {p.type}, not Real")
                values[p.name[len(prefix) :]] = float(p.value)
    return values


def load(path: str | Path) -> tuple[Any, Any]:
    """The SSD as fmpy reads it (schema-validated) and the components' parameter set, with
    the names prefixed by the component (`plant.k_b`) as fmpy's `set_parameters` wants."""
    from fmpy.ssp.ssd import Parameter, ParameterSet, find_components, read_ssd

    ssd = read_ssd(str(path), validate=True)
    merged = ParameterSet(name=ssd.name)
    for c in find_components(ssd.system):
        for name, value in _bound_parameters(c).items():
            merged.parameters.append(
                Parameter(name=f"{c.name}.{name}", type="Real", value=repr(value))
            )
    return ssd, merged


def read_system(path: str | Path) -> System:
    """The SSP file as a System: its FMU components with their bound parameters, its
    connections, every connector recorded. The FMUs are extracted for the process's life."""
    from fmpy.ssp.ssd import Component as SsdComponent

    ssd, _ = load(path)
    folder = Path(tempfile.mkdtemp(prefix="ssp-"))
    atexit.register(shutil.rmtree, folder, True)
    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    components: list[Component] = []
    record = []
    for element in ssd.system.elements:
        if not isinstance(element, SsdComponent) or element.type not in (None, FMU_TYPE):
            raise ValueError(
                f"{path}: {element.name} is not an FMU component (nested systems and other "
                "elements are not supported)"
            )
        parameters = _bound_parameters(element)
        components.append(component(element.name, folder / element.source, parameters))
        record += [f"{element.name}.{c.name}" for c in element.connectors]
    connections = [
        f"{c.startElement}.{c.startConnector} -> {c.endElement}.{c.endConnector}"
        for c in ssd.system.connections
    ]
    return System(ssd.system.name, components, connections, record)


def simulate(
    path: str | Path, stop_time: float | None = None, step: float = 1e-3, order: str = "jacobi"
) -> dict[str, np.ndarray]:
    """Simulate the SSP file over [0, stop_time] (default: its default experiment) with the
    communication step `step`; every connector at every communication point, named
    `<component>.<connector>`, and `time`. An FMU error raises `FMUError`."""
    system = read_system(path)
    if stop_time is None:
        stop_time = _default_stop_time(path)
    with Master(system, order, raise_on_failure=True) as master:
        return master.run(stop_time, step).series


def _default_stop_time(path: str | Path) -> float:
    with zipfile.ZipFile(path) as z:
        text = z.read("SystemStructure.ssd").decode()
    match = re.search(r'<ssd:DefaultExperiment[^>]*stopTime="([^"]+)"', text)
    if not match:
        raise ValueError(f"{path}: no default experiment stop time")
    return float(match.group(1))
