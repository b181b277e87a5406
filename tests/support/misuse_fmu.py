"""The misuse suite's view of an FMU (tests/fmus/test_misuse.py): its variables, categories and
default experiment as the model description declares them, and the vocabulary the cases are
written in (a case, an op, the calls that instantiate, initialise and run)."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pipeline.paths import fmu_path

BINARY_DIR = {2: "linux64", 3: "x86_64-linux"}
DENORMAL = 5e-324


@dataclass
class Var:
    name: str
    vr: int
    causality: str
    variability: str
    start: float
    min: float
    max: float


@dataclass
class Fmu:
    model: str
    version: int
    so: str
    token: str
    variables: dict[str, Var]
    categories: set[str]
    step: float
    stop: float

    @property
    def outputs(self) -> list[int]:
        return [v.vr for v in self.variables.values() if v.causality == "output"]

    def settable(self) -> list[Var]:
        return [v for v in self.variables.values() if v.causality in ("parameter", "input")]

    def vr(self, name: str) -> int:
        return self.variables[name].vr

    def header(self) -> dict[str, Any]:
        return {
            "so": self.so,
            "version": self.version,
            "token": self.token,
            "outputs": self.outputs,
            "vr": {n: v.vr for n, v in self.variables.items()},
        }


def load(model: str, version: int, folder: Path) -> Fmu:
    path = fmu_path(model, version)
    assert path.is_file(), f"{path} is missing: build the FMUs with `make fmus`"
    target = folder / f"{model}{version}"
    with zipfile.ZipFile(path) as z:
        z.extractall(target)
    root = ET.parse(target / "modelDescription.xml").getroot()
    token = root.get("guid" if version == 2 else "instantiationToken", "")
    variables: dict[str, Var] = {}
    elements = root.iter("ScalarVariable") if version == 2 else root.find("ModelVariables")
    for el in elements:  # type: ignore[union-attr]
        real = el.find("Real") if version == 2 else el
        assert real is not None

        def num(key: str, default: float, real: ET.Element = real) -> float:
            text = real.get(key)
            return default if text is None else float(text)

        variables[el.get("name", "")] = Var(
            el.get("name", ""),
            int(el.get("valueReference", "0")),
            el.get("causality", ""),
            el.get("variability", ""),
            num("start", 0.0),
            num("min", -math.inf),
            num("max", math.inf),
        )
    categories = {c.get("name", "") for c in root.iter("Category")}
    experiment = root.find("DefaultExperiment")
    assert experiment is not None
    so = target / "binaries" / BINARY_DIR[version] / f"{model}.so"
    return Fmu(
        model,
        version,
        str(so),
        token,
        variables,
        categories,
        float(experiment.get("stepSize", "1e-3")),
        float(experiment.get("stopTime", "1")),
    )


@dataclass
class Case:
    id: str
    cls: str
    ops: list[dict[str, Any]]
    cause: str | None = None  # the first failing call must name it
    causes: list[str] = field(default_factory=list)  # ... or at least one of these
    compare: list[tuple[int, int, float]] = field(default_factory=list)  # (op, op, rtol)
    # (op, op, output, rtol): the output is the same in both gets when both succeeded
    conserved: list[tuple[int, int, int, float]] = field(default_factory=list)
    timeout: float = 20.0

    def json(self) -> str:
        return json.dumps({"id": self.id, "ops": self.ops})


# adds a case of the builder's class: its name and its ops
AddCase = Callable[[str, list[dict[str, Any]]], None]


def op(kind: str, expect: str = "any", **kw: Any) -> dict[str, Any]:
    return {"op": kind, "expect": expect, **kw}


def init(
    fmu: Fmu,
    expect: str = "ok",
    tol: tuple[int, float] = (0, 0.0),
    start: float = 0.0,
    stop: tuple[int, float] = (0, 0.0),
    **kw: Any,
) -> list[dict[str, Any]]:
    """Instantiated -> Initialization Mode: setup + enter (FMI 2) or enter (FMI 3); the
    expectation (and names) belong to the call that checks the arguments."""
    args = [tol[0], tol[1], start, stop[0], stop[1]]
    if fmu.version == 2:
        return [
            op("setup", expect, args=args, **kw),
            op("enter", "any" if expect != "ok" else "ok"),
        ]
    return [op("enter", expect, args=args, **kw)]


def run(fmu: Fmu, params: dict[str, float] | None = None, steps: int = 3) -> list[dict[str, Any]]:
    """A fresh instance with the default experiment, params set, `steps` default steps."""
    ops = [op("instantiate", "ok"), *init(fmu)]
    if params:
        ops.append(op("set", "ok", vr=[fmu.vr(n) for n in params], values=list(params.values())))
    ops += [op("exit", "ok"), op("get", "ok", vr="outputs")]
    ops += [op("step", "ok", h=fmu.step) for _ in range(steps)]
    return ops


def set_category(var: Var) -> str:
    return "badInput" if var.causality == "input" else "badParameter"


def refused_values(var: Var) -> list[float]:
    values = [
        math.nan,
        math.inf,
        -math.inf,
        1e300,
        -1e300,
        DENORMAL,
        -DENORMAL,
        math.nextafter(var.min, -math.inf),
        math.nextafter(var.max, math.inf),
        var.min - max(1.0, abs(var.min)),
        var.max + max(1.0, abs(var.max)),
    ]
    return [x for x in values if not (var.min <= x <= var.max)]


def accepted_values(var: Var) -> list[float]:
    values = [
        var.min,
        var.max,
        DENORMAL,
        -DENORMAL,
        0.5 * (var.min + var.max),
        var.start + 0.1 * (var.max - var.start),
    ]
    out: list[float] = []
    for x in values:
        if var.min <= x <= var.max and x != var.start and x not in out:
            out.append(x)
    return out


def failing_design(fmu: Fmu) -> dict[str, float]:
    """Parameters that make ExitInitializationMode fail."""
    if fmu.model == "Mechanism":
        return {"x_start": 0.2}  # out of reach
    if fmu.model == "ZeroDynamics":
        return {"amplitude": -0.2}  # start outside the domain
    return {"k_b": 0.0, "k_t": 0.0}  # no centre
