"""One co-simulation system and the master that runs it.

A `System` is named components (an FMU and parameter values), connections "a.y -> b.u"
(an output of one component to an input of another) and the variables to record
("a.y"). It is checked when it is built: every connected or recorded variable must exist
with the right causality (an error names the variable and lists what the FMU has), every
input is fed at most once, connected variables carry the same unit. The closed loop
(`pipeline.cosim.closed_loop`), the SSP file (`pipeline.cosim.ssp`) and the Ecos structure
(`pipeline.cosim.ecos`) are all built from one.

A component's parameter values are its FMU's start values (modelDescription.xml) updated by
the component's own; the `Master` sets all of them, so an FMU whose XML defaults differ from
another build of the same model runs with its own defaults.

`Master` runs a System with a fixed communication step h and a zero-order hold (inputs are
constant over a step):

* initial exchange: after initialisation, in the order of the components, each input is set
  from its source output as soon as that was read, and the outputs are read; the passes
  repeat until no input changes (a feedthrough component, like the controller, is then
  evaluated at the initial outputs of the components before it);
* "gauss-seidel": each step, in the order of the components, a component's inputs are set
  from the latest outputs, it steps from t_k to t_k + h and its outputs are read, so the
  next component already sees them (the plant first: the controller's u(t_k) is the
  plant's u over [t_k, t_k + h]);
* "jacobi": every component steps with the inputs of t_k, then all outputs are read and all
  inputs set (Ecos's and fmpy.ssp's scheme: a feedthrough controller's output read after its
  step comes from the inputs it held, one step of delay more).

Recorded at every communication point t_k (k = 0..n): outputs as read there, a connected
input as the value of its source output at t_k. An FMU error during the exchange or a step
ends the run: the result keeps the rows before it and says which component failed, at which
time and what the FMU logged (`raise_on_failure=True` raises it instead). An FMU that rejects
its parameters at initialisation raises: nothing has run. `Master.start(keep=...)` leaves
stateless components as the last run left them (a controller designed once, run against many
plants). `pipeline.cosim.fast_loop.FastMaster` is this Master with its steps in C.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy.model_description import ScalarVariable

from ..fmi.fmu import FMU, FMUError, Instance, extracted

ORDERS = ("gauss-seidel", "jacobi")
_CONNECTION = re.compile(r"\s*([^.\s]+)\.(\S+)\s*->\s*([^.\s]+)\.(\S+)\s*")


class InvalidSystem(ValueError):
    """A component, connection, parameter or recorded variable that does not fit the FMUs;
    `component` names the component it is about ("" when it is about the system)."""

    def __init__(self, message: str, component: str = "") -> None:
        super().__init__(message)
        self.component = component


def load_fmu(path: str | Path) -> FMU:
    """The FMU at `path` (extracted once per process), or InvalidSystem saying what is wrong
    with the file: missing, not an FMU (a zip with a modelDescription.xml), no Co-Simulation."""
    path = Path(path)
    if not path.is_file():
        raise InvalidSystem(f"{path} does not exist")
    try:
        return extracted(path)
    except FMUError as err:
        raise InvalidSystem(f"{path}: {err}") from None
    except Exception as err:  # fmpy: not a zip, no or bad modelDescription.xml
        raise InvalidSystem(
            f"{path} is not an FMU (a zip archive with a modelDescription.xml): "
            f"{type(err).__name__}: {err}"
        ) from None


@dataclass(frozen=True)
class Connection:
    """Output `output` of component `source` feeds input `input` of component `target`."""

    source: str
    output: str
    target: str
    input: str

    @classmethod
    def parse(cls, text: str | Connection) -> Connection:
        if isinstance(text, Connection):
            return text
        match = _CONNECTION.fullmatch(text)
        if not match:
            raise InvalidSystem(f"connection {text!r} is not of the form 'a.y -> b.u'")
        return cls(*match.groups())

    def __str__(self) -> str:
        return f"{self.source}.{self.output} -> {self.target}.{self.input}"


@dataclass(frozen=True)
class Component:
    """An FMU with parameter values (over its start values) and, optionally, the relative
    tolerance of its solver (None: the FMU's default experiment's)."""

    name: str
    fmu: FMU
    parameters: Mapping[str, float] = field(default_factory=dict)
    tolerance: float | None = None

    def values(self, overrides: Mapping[str, float] | None = None) -> dict[str, float]:
        """Every parameter value: the FMU's start values, the component's, `overrides`."""
        return {**self.fmu.parameters, **self.parameters, **(overrides or {})}

    def describe(self) -> str:
        return f"{self.name} ({self.fmu.path.name})"


def component(
    name: str,
    fmu: FMU | str | Path,
    parameters: Mapping[str, float] | None = None,
    tolerance: float | None = None,
) -> Component:
    """A Component from an FMU or the path of one (see `load_fmu`)."""
    loaded = fmu if isinstance(fmu, FMU) else load_fmu(fmu)
    return Component(name, loaded, {k: float(v) for k, v in (parameters or {}).items()}, tolerance)


def _names(names: Sequence[str]) -> str:
    return ", ".join(names) if names else "none"


class System:
    """Components (in the order the master visits them), connections, recorded variables.

    `record` holds "component.variable" names; None records every connector (each
    component's connected inputs and outputs).
    """

    def __init__(
        self,
        name: str,
        components: Sequence[Component],
        connections: Sequence[str | Connection],
        record: Sequence[str] | None = None,
    ) -> None:
        self.name = name
        self.components: dict[str, Component] = {}
        for c in components:
            if not c.name or "." in c.name or c.name in self.components:
                raise InvalidSystem(
                    f"component name {c.name!r} is empty, has a '.' or is used twice", c.name
                )
            self.components[c.name] = c
            self.check_parameters(c.name, c.parameters)
        self.connections = tuple(Connection.parse(c) for c in connections)
        fed: dict[tuple[str, str], Connection] = {}
        for conn in self.connections:
            out = self._variable(conn.source, conn.output, ("output",), f"connection {conn}")
            inp = self._variable(conn.target, conn.input, ("input",), f"connection {conn}")
            if (conn.target, conn.input) in fed:
                raise InvalidSystem(
                    f"{conn.target}.{conn.input} is fed twice: {fed[conn.target, conn.input]} "
                    f"and {conn}",
                    conn.target,
                )
            fed[conn.target, conn.input] = conn
            if out.unit and inp.unit and out.unit != inp.unit:
                raise InvalidSystem(
                    f"connection {conn}: unit {out.unit!r} to unit {inp.unit!r}", conn.target
                )
        self._sources = {target: (c.source, c.output) for target, c in fed.items()}
        self.record: tuple[tuple[str, str], ...] = ()
        if record is None:
            record = [f"{c}.{v}" for c in self.components for v in self.connectors(c)]
        self.record = tuple(self._recorded(r) for r in record)

    # ------------------------------------------------------------------ checks

    def _component(self, name: str, what: str) -> Component:
        try:
            return self.components[name]
        except KeyError:
            known = _names(list(self.components))
            raise InvalidSystem(f"{what}: no component {name!r}; the system has: {known}") from None

    def _variable(
        self, name: str, variable: str, causalities: Sequence[str], what: str
    ) -> ScalarVariable:
        c = self._component(name, what)
        v = c.fmu.variables.get(variable)
        if v is None or v.causality not in causalities:
            kind = " or ".join(causalities)
            have = [n for n, w in c.fmu.variables.items() if w.causality in causalities]
            raise InvalidSystem(
                f"{what}: {c.describe()} has no {kind} {variable!r}; its {kind}s: {_names(have)}",
                name,
            )
        if v.type not in ("Real", "Float64"):
            raise InvalidSystem(f"{what}: {name}.{variable} is {v.type}, not Real", name)
        return v

    def _recorded(self, text: str) -> tuple[str, str]:
        name, dot, variable = text.partition(".")
        if not dot:
            raise InvalidSystem(f"recorded variable {text!r} is not of the form 'a.y'")
        self._variable(name, variable, ("output", "input", "parameter"), f"record {text}")
        return name, variable

    def check_parameters(self, name: str, names: Mapping[str, float] | Sequence[str]) -> None:
        """InvalidSystem unless every one of `names` is a parameter of component `name`."""
        c = self._component(name, "parameters")
        missing = [n for n in names if n not in c.fmu.parameters]
        if missing:
            raise InvalidSystem(
                f"{c.describe()} has no parameter {missing[0]!r}; its parameters: "
                f"{_names(list(c.fmu.parameters))}",
                name,
            )

    # ------------------------------------------------------------------ structure

    def source(self, name: str, variable: str) -> tuple[str, str] | None:
        """(component, output) feeding input `variable` of `name`, None if it is not fed."""
        return self._sources.get((name, variable))

    def inputs(self, name: str) -> list[str]:
        """The connected inputs of component `name`, in the order of the connections."""
        return list(dict.fromkeys(c.input for c in self.connections if c.target == name))

    def outputs(self, name: str) -> list[str]:
        """The connected outputs of component `name`, in the order of the connections."""
        return list(dict.fromkeys(c.output for c in self.connections if c.source == name))

    def connectors(self, name: str) -> list[str]:
        """The variables of `name` the system shows: connected inputs, connected outputs, then
        the other recorded ones (an SSP component's connectors)."""
        recorded = [v for c, v in self.record if c == name]
        return list(dict.fromkeys([*self.inputs(name), *self.outputs(name), *recorded]))

    def recording(self, record: Sequence[str] | None) -> System:
        """A copy that records `record` instead (None: every connector)."""
        return System(self.name, list(self.components.values()), self.connections, record)

    def __repr__(self) -> str:
        comps = ", ".join(c.describe() for c in self.components.values())
        return f"System({self.name!r}: {comps}; {len(self.connections)} connections)"


@dataclass
class SystemResult:
    """Time series at the communication points: "time" and "component.variable"."""

    series: dict[str, np.ndarray]
    step: float
    order: str
    failure: str = ""
    failed_component: str = ""
    failure_time: float = math.nan

    @property
    def ok(self) -> bool:
        return not self.failure

    def __getitem__(self, name: str) -> np.ndarray:
        return self.series[name]


class _Failure(Exception):
    def __init__(
        self, component: str, time: float, message: str, rows: np.ndarray | None = None
    ) -> None:
        super().__init__(message)
        self.component, self.time = component, time
        self.rows = rows  # the rows before the failure, when the step loop kept them itself


class Master:
    """Runs a System: one instance per component, reused (Reset) from run to run."""

    def __init__(
        self, system: System, order: str = "gauss-seidel", raise_on_failure: bool = False
    ) -> None:
        if order not in ORDERS:
            raise ValueError(f"order {order!r} is not one of {ORDERS}")
        self.system, self.order, self.raise_on_failure = system, order, raise_on_failure
        self.instances: dict[str, Instance] = {}
        for name, c in system.components.items():
            self.instances[name] = c.fmu.instantiate(name)
        self._plan()
        self._started = False

    def _plan(self) -> None:
        """What each component sets and reads, and where each recorded value comes from."""
        s = self.system
        self._inputs = {n: s.inputs(n) for n in s.components}
        self._from = {n: [s._sources[n, i] for i in self._inputs[n]] for n in s.components}
        self._reads: dict[str, list[str]] = {}
        for n in s.components:
            extra = [v for c, v in s.record if c == n and s.source(n, v) is None]
            self._reads[n] = list(dict.fromkeys([*s.outputs(n), *extra]))
        # a connected input is recorded as its source output; everything else is read
        self._columns = [s.source(c, v) or (c, v) for c, v in s.record]

    def close(self) -> None:
        for inst in self.instances.values():
            inst.close()
        self.instances.clear()

    def __enter__(self) -> Master:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(
        self,
        parameters: Mapping[str, Mapping[str, float]] | None = None,
        tolerances: Mapping[str, float | None] | None = None,
        keep: Sequence[str] = (),
    ) -> None:
        """Reset and initialise every component with its parameter values updated by
        `parameters[name]` and its tolerance (`tolerances[name]` if given).

        The components named in `keep` are neither reset nor initialised: they go on from
        where the last run left them, their steps from their own current time (e.g. a
        controller whose initialisation designs it, started once and run against many
        plants). Only valid for a component without internal state, whose outputs depend
        on its inputs and parameters alone: it then gives bitwise the results of a restarted
        one. A kept component must have been started, takes no parameters or tolerance
        here, and cannot be kept after one of its calls failed (start it again first)."""
        parameters, tolerances = parameters or {}, tolerances or {}
        unknown = sorted(set(parameters) - set(self.system.components))
        if unknown:
            raise InvalidSystem(f"parameters for {unknown[0]!r}, which is not a component")
        for name in keep:
            self._check_kept(name, parameters, tolerances)
        for name, c in self.system.components.items():
            if name in keep:
                continue
            overrides = parameters.get(name, {})
            self.system.check_parameters(name, overrides)
            tol = tolerances.get(name, c.tolerance)
            self.instances[name].start(c.values(overrides), tol)
        self._started = True

    def _check_kept(
        self,
        name: str,
        parameters: Mapping[str, Mapping[str, float]],
        tolerances: Mapping[str, float | None],
    ) -> None:
        if name not in self.system.components:
            known = _names(list(self.system.components))
            raise InvalidSystem(f"keep: no component {name!r}; the system has: {known}")
        if not self.instances[name]._started:
            raise RuntimeError(f"keep: component {name!r} has not been started")
        if name in parameters or name in tolerances:
            raise ValueError(f"keep: component {name!r} is kept, it takes no parameters")
        if self.instances[name].failed:
            raise RuntimeError(f"keep: component {name!r} failed in the last run; start it again")

    def run(
        self,
        t_end: float,
        step: float,
        parameters: Mapping[str, Mapping[str, float]] | None = None,
        tolerances: Mapping[str, float | None] | None = None,
        keep: Sequence[str] = (),
    ) -> SystemResult:
        """`start`, then `simulate`."""
        self.start(parameters, tolerances, keep)
        return self.simulate(t_end, step)

    def simulate(self, t_end: float, step: float) -> SystemResult:
        """From the state `start` left, over [0, t_end] with `step` rounded so that a whole
        number of steps fits."""
        if not self._started:
            raise RuntimeError("Master.simulate needs a start() first")
        self._started = False
        n = max(1, round(t_end / step))
        h = t_end / n
        self._bus: dict[tuple[str, str], float] = {}
        rows: list[list[float]] = []
        data: np.ndarray | None = None
        failure, failed, when = "", "", math.nan
        try:
            self._initial_exchange()
            rows.append(self._row(0.0))
            data = self._steps(n, h, rows)
        except _Failure as err:
            if self.raise_on_failure:
                raise FMUError(str(err)) from None
            failure, failed, when = str(err), err.component, err.time
            data = err.rows
        if data is None:
            data = np.array(rows, dtype=float).reshape(len(rows), 1 + len(self._columns))
        keys = ["time", *(f"{c}.{v}" for c, v in self.system.record)]
        series = {key: data[:, i] for i, key in enumerate(keys)}
        return SystemResult(series, h, self.order, failure, failed, when)

    def _steps(self, n: int, h: float, rows: list[list[float]]) -> np.ndarray | None:
        """Steps 1..n after the initial exchange (row 0 in `rows`): each row appended to
        `rows` (None returned), or all of them as one array (a faster loop's)."""
        names = list(self.system.components)
        for k in range(1, n + 1):
            t = (k - 1) * h
            if self.order == "gauss-seidel":
                for name in names:
                    self._set_inputs(name, t)
                    self._step(name, t, h)
                    self._read(name, t)
            else:
                for name in names:
                    self._step(name, t, h)
                for name in names:
                    self._read(name, t + h)
                for name in names:
                    self._set_inputs(name, t + h)
            rows.append(self._row(k * h))
        return None

    # ------------------------------------------------------------------ one component

    def _call(self, name: str, t: float, fn: Callable[..., Any], *args: object) -> Any:
        try:
            return fn(*args)
        except FMUError as err:
            raise _Failure(name, t, str(err)) from None

    def _step(self, name: str, t: float, h: float) -> None:
        self._call(name, t, self.instances[name].step, h)

    def _read(self, name: str, t: float) -> None:
        reads = self._reads[name]
        if reads:
            values: list[float] = self._call(name, t, self.instances[name].get, reads).tolist()
            for variable, value in zip(reads, values, strict=True):
                self._bus[name, variable] = value

    def _set_inputs(self, name: str, t: float) -> None:
        inputs = self._inputs[name]
        if inputs:
            values = [self._bus[src] for src in self._from[name]]
            self._call(name, t, self.instances[name].set, inputs, values)

    def _initial_exchange(self) -> None:
        """Set each input once its source was read (and only when its value changes), read
        the outputs; repeat until a pass changes nothing."""
        names = list(self.system.components)
        held: dict[tuple[str, str], float] = {}
        for _ in range(len(names) + 1):
            changed = False
            for name in names:
                todo = {
                    (name, v): self._bus[src]
                    for v, src in zip(self._inputs[name], self._from[name], strict=True)
                    if src in self._bus and held.get((name, v)) != self._bus[src]
                }
                if todo:
                    variables = [v for _, v in todo]
                    self._call(name, 0.0, self.instances[name].set, variables, list(todo.values()))
                    held.update(todo)
                    changed = True
                self._read(name, 0.0)
            if not changed:
                return
        loop = ", ".join(str(c) for c in self.system.connections)
        raise _Failure(
            "",
            0.0,
            f"the initial exchange did not settle in {len(names) + 1} passes: an algebraic loop "
            f"through feedthrough outputs? ({loop})",
        )

    def _row(self, t: float) -> list[float]:
        return [t, *(self._bus[key] for key in self._columns)]
