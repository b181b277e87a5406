"""Misuse of every FMU, as a demanding FMI importer would try it (issue 12).

Every FMU (Mechanism, ZeroDynamics, OrbitalStabilizer), FMI 2 and FMI 3, through the raw
ctypes importer tests/support/misuse_driver.py (it makes the calls fmpy would refuse: NULL tokens,
NULL arrays, a NULL instance). Classes of cases:

  values     NaN, +-inf, +-1e300, just outside the range, denormals for every parameter and
             input (refused at set time, naming it); the range ends, denormals and interior
             points inside the range (accepted, then initialisation and steps either work or
             fail naming the value that caused it)
  sequence   calls in the wrong state, fixed parameters after initialisation, recovery
  vr         value references that do not exist or cannot be set, NULL arrays, other types
  step       non-finite, zero, negative and mismatched doStep arguments, huge steps
  stoptime   stopTime before startTime, stepping past a defined stopTime, non-finite times
             and tolerances
  token      NULL, empty and wrong GUID / instantiationToken, NULL or blank instance names,
             other interface types, a NULL instance passed to every function
  tiny       legal tiny steps (down to 5e-324) from t = 0 and from t = 1e6: OK, and the
             same result as without them
  parallel   8 instances at once, interleaved, and 4 threads: the same results as alone
  cycles     thousands of Reset cycles with failing designs in between
  logging    fmiXSetDebugLogging with known, unknown and NULL categories
  random     seeded random combinations of 2 to 8 accepted values: the first error names at
             least one of them

Each batch of cases runs in its own process; a watchdog kills a case that does not finish
and the batch goes on in a fresh process. Asserted for every FMI call: the process does not
crash, the call returns within 2 s, its status is OK or Error, an Error comes with a log
line in a declared, specific category that starts with the function's own name (FMI 3
names in FMI 3) and names the variable or argument that caused it, and an OK returns no
non-finite value. Run this file directly for the counts and the longest call.
"""

from __future__ import annotations

import json
import math
import queue
import random
import re
import subprocess
import sys
import tempfile
import threading
import time
import xml.etree.ElementTree as ET
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from pipeline.paths import fmu_path  # noqa: E402

DRIVER = Path(__file__).parents[1] / "support" / "misuse_driver.py"
MODELS = ("Mechanism", "ZeroDynamics", "OrbitalStabilizer")
VERSIONS = (2, 3)
BINARY_DIR = {2: "linux64", 3: "x86_64-linux"}
CALL_LIMIT = 2.0  # seconds, every FMI call
CLASSES = (
    "values",
    "sequence",
    "vr",
    "step",
    "stoptime",
    "token",
    "tiny",
    "parallel",
    "cycles",
    "logging",
    "random",
)
# the FMI function names whose FMI 2 and FMI 3 forms differ only by the prefix
FMI_WORDS = (
    "Instantiate",
    "SetupExperiment",
    "EnterInitializationMode",
    "ExitInitializationMode",
    "Terminate",
    "Reset",
    "GetReal",
    "SetReal",
    "DoStep",
    "FreeInstance",
    "SetDebugLogging",
)
DENORMAL = 5e-324


# ------------------------------------------------------------------ the FMU, as described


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


# ------------------------------------------------------------------ the cases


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


def value_cases(fmu: Fmu) -> list[Case]:
    cases = []
    for var in fmu.settable():
        ops = [op("instantiate", "ok"), *init(fmu)]
        for x in refused_values(var):
            ops.append(
                op(
                    "set",
                    "error",
                    vr=[var.vr],
                    values=[x],
                    names=[var.name],
                    category=set_category(var),
                )
            )
        # nothing of it stuck: the value is still the start value, and the defaults work
        ops.append(op("get", "ok", vr=[var.vr], equals=[var.start]))
        ops += [op("exit", "ok"), op("get", "ok", vr="outputs")]
        if var.causality == "input" or var.variability == "tunable":
            for x in refused_values(var)[:4]:
                ops.append(op("set", "error", vr=[var.vr], values=[x], names=[var.name]))
            ops.append(op("step", "ok", h=fmu.step))
        cases.append(Case(f"values/{var.name}/refused", "values", ops))
        # three default steps, then one to the default stop time (one period of ZeroDynamics)
        steps = [op("step", h=fmu.step) for _ in range(3)]
        steps += [op("step", h=fmu.stop - 3 * fmu.step), op("get", vr="outputs")]
        for x in accepted_values(var):
            ops = [
                op("instantiate", "ok"),
                *init(fmu),
                op("set", "ok", vr=[var.vr], values=[x]),
                op("exit"),
                op("get", vr="outputs"),
                *steps,
            ]
            case = Case(f"values/{var.name}/{x!r}", "values", ops, cause=var.name)
            if fmu.model == "Mechanism" and var.causality != "input":
                # unforced, the plant conserves its energy whatever the (accepted) parameters
                energy = fmu.outputs.index(fmu.vr("E"))
                case.conserved.append((len(ops) - 6, len(ops) - 1, energy, 1e-5))
            cases.append(case)
            if var.causality == "input" or var.variability == "tunable":  # set between steps
                ops = [
                    op("instantiate", "ok"),
                    *init(fmu),
                    op("exit", "ok"),
                    op("step", "ok", h=fmu.step),
                    op("set", "ok", vr=[var.vr], values=[x]),
                    op("get", vr="outputs"),
                    *steps,
                ]
                cases.append(
                    Case(f"values/{var.name}/{x!r}/in-step", "values", ops, cause=var.name)
                )
    return cases


def fixed_parameter(fmu: Fmu) -> Var:
    return next(v for v in fmu.settable() if v.variability == "fixed")


def sequence_cases(fmu: Fmu) -> list[Case]:
    v = fmu.version
    p = f"fmi{v}"
    seq = "badCallSequence"
    fixed = fixed_parameter(fmu)
    out = fmu.outputs[:3]
    c: list[Case] = []

    def case(name: str, ops: list[dict[str, Any]]) -> None:
        c.append(Case(f"sequence/{name}", "sequence", ops))

    inst = op("instantiate", "ok")
    case(
        "doStep in Instantiated",
        [inst, op("step", "error", h=fmu.step, names=[f"{p}DoStep"], category=seq)],
    )
    case(
        "exit in Instantiated",
        [inst, op("exit", "error", names=[f"{p}ExitInitializationMode"], category=seq)],
    )
    case("terminate in Instantiated", [inst, op("terminate", "error", category=seq)])
    if v == 2:
        case(
            "getReal of outputs in Instantiated",
            [inst, op("get", "error", vr=out, names=["fmi2GetReal"], category=seq)],
        )
    else:
        case(
            "getFloat64 of a parameter in Instantiated is its start value",
            [inst, op("get", "ok", vr=[fixed.vr], equals=[fixed.start])],
        )
        case(
            "getFloat64 of an output in Instantiated",
            [
                inst,
                op("get", "error", vr=out, names=["fmi3GetFloat64", "has no value"], category=seq),
            ],
        )
    case(
        "doStep in Initialization Mode",
        [inst, *init(fmu), op("step", "error", h=fmu.step, names=[f"{p}DoStep"], category=seq)],
    )
    case(
        "enter twice",
        [
            inst,
            *init(fmu),
            op("enter", "error", names=[f"{p}EnterInitializationMode"], category=seq),
        ],
    )
    if v == 2:
        case(
            "setupExperiment in Initialization Mode",
            [
                inst,
                *init(fmu),
                op(
                    "setup",
                    "error",
                    args=[0, 0.0, 0.0, 0, 0.0],
                    names=["fmi2SetupExperiment"],
                    category=seq,
                ),
            ],
        )
    case(
        "outputs in Initialization Mode are finite",
        [inst, *init(fmu), op("get", "ok", vr="outputs"), op("exit", "ok")],
    )
    case("exit twice", [*run(fmu, steps=0), op("exit", "error", category=seq)])
    case(
        "fixed parameter after initialisation",
        [
            *run(fmu, steps=1),
            op(
                "set",
                "error",
                vr=[fixed.vr],
                values=[fixed.start],
                names=[fixed.name, "fixed parameter", f"{p}Reset"],
                category=seq,
            ),
            op("step", "ok", h=fmu.step),
        ],
    )
    tunable = [x for x in fmu.settable() if x.variability == "tunable"]
    if tunable:
        t = tunable[0]
        new = t.start + 0.01 * (t.max - t.start)
        case(
            "tunable parameter between steps",
            [
                *run(fmu, steps=1),
                op("set", "ok", vr=[t.vr], values=[new]),
                op("step", "ok", h=fmu.step),
                op("get", "ok", vr=[t.vr], equals=[new]),
            ],
        )
    case(
        "after terminate",
        [
            *run(fmu, steps=2),
            op("terminate", "ok"),
            op("step", "error", h=fmu.step, names=[f"{p}Reset"], category=seq),
            op("set", "error", vr=[fixed.vr], values=[fixed.start], category=seq),
            op("get", "ok", vr="outputs"),
            op("terminate", "error", category=seq),
            op("reset", "ok"),
            *init(fmu),
            op("exit", "ok"),
            op("step", "ok", h=fmu.step),
        ],
    )
    for state, ops in (
        ("Instantiated", [inst]),
        ("Initialization Mode", [inst, *init(fmu)]),
        ("Step Mode", run(fmu, steps=1)),
        ("Terminated", [*run(fmu, steps=1), op("terminate", "ok")]),
    ):
        case(f"reset in {state}", [*ops, op("reset", "ok"), *run(fmu, steps=2)[1:]])
        case(f"free in {state}", [*ops, op("free")])
    # a failing step: Error; only Reset (and reading) help
    fail = failing_design(fmu)
    case(
        "after a failed initialisation",
        [
            inst,
            *init(fmu),
            op("set", "ok", vr=[fmu.vr(n) for n in fail], values=list(fail.values())),
            op("exit", "error"),
            op("get", "error", vr=out, names=["has no value"], category=seq),
            op("step", "error", h=fmu.step, category=seq),
            op("exit", "error", category=seq),
            op("set", "error", vr=[fixed.vr], values=[fixed.start], category=seq),
            op("reset", "ok"),
            *run(fmu, steps=2)[1:],
        ],
    )
    if fmu.model == "Mechanism":  # the actuator limit u_max (issue 21)
        u_max, u = fmu.vr("u_max"), fmu.vr("u")
        limit_out = [fmu.vr("u_applied"), fmu.vr("t_saturated"), fmu.vr("u_energy")]
        bad = {-1.0: "outside the allowed range [0, 10000] N.m", -DENORMAL: "outside the allowed "
               "range", math.nan: "not a finite number", math.inf: "not a finite number",
               -math.inf: "not a finite number", 2e4: "outside the allowed range"}  # fmt: skip
        case(
            "u_max: refused values, then fixed after initialisation",
            [
                op("instantiate", "ok"),
                *init(fmu),
                *[
                    op(
                        "set",
                        "error",
                        vr=[u_max],
                        values=[x],
                        names=["u_max", why],
                        category="badParameter",
                    )  # fmt: skip
                    for x, why in bad.items()
                ],
                op("get", "ok", vr=[u_max], equals=[0.0]),
                op("exit", "ok"),
                op("set", "error", vr=[u_max], values=[0.01], names=["u_max"], category=seq),
                op("step", "ok", h=fmu.step),
            ],
        )
        # the torque that drives the plant out of its domain (the case below) is harmless
        # when limited: 20 steps of 10 ms at the limit, the sums exact
        case(
            "u_max: a binding limit keeps the plant in its domain",
            [
                op("instantiate", "ok"),
                *init(fmu),
                op("set", "ok", vr=[u_max], values=[0.005]),
                op("exit", "ok"),
                op("set", "ok", vr=[u], values=[1.0]),
                *[op("step", "ok", h=0.01) for _ in range(20)],
                op("get", "ok", vr=limit_out, equals=[0.005, 0.2, 0.005**2 * 0.2], rtol=1e-12),
                op("reset", "ok"),
                *run(fmu, steps=2)[1:],
                op("get", "ok", vr=limit_out[1:], equals=[0.0, 0.0]),
            ],
        )
    if fmu.model == "Mechanism":  # leaving the domain in a step: Error, stale outputs readable
        case(
            "after a failed step",
            [
                *run(fmu, steps=0),
                op("set", "ok", vr=[fmu.vr("u")], values=[1.0]),
                *[op("step", h=0.01) for _ in range(100)],
                op("step", "error", h=0.01, names=[f"fmi{v}DoStep"], category=seq),
                op("get", "ok", vr="outputs"),
                op("reset", "ok"),
                *run(fmu, steps=2)[1:],
            ],
        )
    if v == 3:
        for kind, fn in (
            ("enter_event", "fmi3EnterEventMode"),
            ("enter_step", "fmi3EnterStepMode"),
            ("enter_config", "fmi3EnterConfigurationMode"),
        ):
            case(
                fn,
                [
                    *run(fmu, steps=1),
                    op(kind, "error", names=[fn], category="unsupported"),
                    op("step", "ok", h=fmu.step),
                ],
            )
    else:
        case(
            "fmi2CancelStep",
            [
                *run(fmu, steps=1),
                op("cancel", "error", names=["fmi2CancelStep"], category="unsupported"),
            ],
        )
        case(
            "fmi2GetRealStatus(fmi2LastSuccessfulTime)",
            [*run(fmu, steps=4), op("real_status", "ok", equals=[4 * fmu.step], rtol=1e-12)],
        )
    case("FMU state", [*run(fmu, steps=1), op("fmu_state", "error", category="unsupported")])
    return c


def failing_design(fmu: Fmu) -> dict[str, float]:
    """Parameters that make ExitInitializationMode fail."""
    if fmu.model == "Mechanism":
        return {"x_start": 0.2}  # out of reach
    if fmu.model == "ZeroDynamics":
        return {"amplitude": -0.2}  # start outside the domain
    return {"k_b": 0.0, "k_t": 0.0}  # no centre


def vr_cases(fmu: Fmu) -> list[Case]:
    n = max(v.vr for v in fmu.variables.values()) + 1
    bad = "badValueReference"
    out = fmu.outputs[0]
    output_name = next(v.name for v in fmu.variables.values() if v.vr == out)
    c: list[Case] = []

    def case(name: str, ops: list[dict[str, Any]]) -> None:
        c.append(Case(f"vr/{name}", "vr", ops))

    for vr in (n, n + 1, 2**31, 2**32 - 1):
        case(
            f"get {vr}",
            [*run(fmu, steps=0), op("get", "error", vr=[vr], names=[str(vr)], category=bad)],
        )
        case(
            f"set {vr}",
            [
                *run(fmu, steps=0),
                op("set", "error", vr=[vr], values=[0.0], names=[str(vr)], category=bad),
                op("step", "ok", h=fmu.step),
            ],
        )
    case(
        "get valid and invalid",
        [*run(fmu, steps=0), op("get", "error", vr=[out, n], names=[f"[1] = {n}"], category=bad)],
    )
    case(
        "set an output",
        [
            *run(fmu, steps=0),
            op("set", "error", vr=[out], values=[0.0], names=[output_name, "output"], category=bad),
        ],
    )
    case(
        "set the time",
        [
            *run(fmu, steps=0),
            op("set", "error", vr=[0], values=[0.0], names=["time"], category=bad),
        ],
    )
    case(
        "set in Initialization Mode, invalid",
        [
            op("instantiate", "ok"),
            *init(fmu),
            op("set", "error", vr=[n], values=[1.0], category=bad),
            op("exit", "ok"),
        ],
    )
    case(
        "nothing to get or set",
        [*run(fmu, steps=0), op("get", "ok", vr=[]), op("set", "ok", vr=[], values=[])],
    )
    case(
        "NULL value references",
        [
            *run(fmu, steps=0),
            op(
                "get",
                "error",
                vr=[out],
                null_vr=True,
                names=["valueReferences is NULL"],
                category="badArgument",
            ),
            op("set", "error", vr=[out], values=[0.0], null_vr=True, category="badArgument"),
        ],
    )
    case(
        "NULL values",
        [
            *run(fmu, steps=0),
            op(
                "get",
                "error",
                vr=[out],
                null_values=True,
                names=["values is NULL"],
                category="badArgument",
            ),
            op("set", "error", vr=[out], values=[0.0], null_values=True, category="badArgument"),
        ],
    )
    case(
        "NULL arrays with no values",
        [*run(fmu, steps=0), op("get", "ok", vr=[], null_vr=True, null_values=True)],
    )
    if fmu.version == 3:
        case(
            "nValues differs",
            [
                *run(fmu, steps=0),
                op(
                    "get",
                    "error",
                    vr=[out],
                    n_values=2,
                    names=["nValues = 2"],
                    category="badArgument",
                ),
            ],
        )
    t = "Integer" if fmu.version == 2 else "Int32"
    case(
        f"{t} variables",
        [
            *run(fmu, steps=0),
            op("other_type", "error", n=1, names=[f"no {t} variables"], category=bad),
            op("other_type", "error", n=1, get=0, category=bad),
            op("other_type", "ok", n=0),
        ],
    )
    return c


def step_cases(fmu: Fmu) -> list[Case]:
    c: list[Case] = []
    arg = "badArgument"
    p = f"fmi{fmu.version}DoStep"
    h = fmu.step

    def case(name: str, ops: list[dict[str, Any]]) -> None:
        c.append(Case(f"step/{name}", "step", ops))

    for bad_h in (0.0, -0.0, -1e-3, -math.inf, math.inf, math.nan, -DENORMAL):
        case(
            f"h = {bad_h!r}",
            [
                *run(fmu, steps=1),
                op("step", "error", h=bad_h, names=[p, "communicationStepSize"], category=arg),
                op("step", "ok", h=h),
                op("get", "ok", vr="outputs"),
            ],
        )
    for bad_t in (math.nan, math.inf, -math.inf, 1.0, -1.0, 1e300):
        case(
            f"t = {bad_t!r}",
            [
                *run(fmu, steps=1),
                op(
                    "step",
                    "error",
                    t=bad_t,
                    h=h,
                    names=[p, "currentCommunicationPoint"],
                    category=arg,
                ),
                op("step", "ok", h=h),
                op("get", "ok", vr="outputs"),
            ],
        )
    case(
        "t + h overflows",
        [
            op("instantiate", "ok"),
            *init(fmu, start=1e308),
            op("exit", "ok"),
            op("step", "error", h=1e308, names=["communicationStepSize"], category=arg),
        ],
    )
    case("huge step", [*run(fmu, steps=0), op("step", h=1e6), op("get", vr="outputs")])
    case("long step", [*run(fmu, steps=0), op("step", h=100.0), op("get", vr="outputs")])
    if fmu.version == 3:
        case(
            "NULL output arguments",
            [*run(fmu, steps=0), op("step", "ok", h=h, null_out=True), op("step", "ok", h=h)],
        )
    return c


def stoptime_cases(fmu: Fmu) -> list[Case]:
    c: list[Case] = []
    arg = "badArgument"
    p = f"fmi{fmu.version}"
    fn = "SetupExperiment" if fmu.version == 2 else "EnterInitializationMode"
    h = fmu.step

    def case(name: str, ops: list[dict[str, Any]], **kw: Any) -> None:
        c.append(Case(f"stoptime/{name}", "stoptime", ops, **kw))

    inst = op("instantiate", "ok")
    case(
        "stopTime before startTime",
        [
            inst,
            *init(
                fmu,
                "error",
                start=1.0,
                stop=(1, 0.5),
                names=[p + fn, "stopTime = 0.5", "startTime = 1"],
                category=arg,
            ),
        ],
    )
    for bad in (math.nan, math.inf, -math.inf):
        case(
            f"stopTime = {bad!r}",
            [inst, *init(fmu, "error", stop=(1, bad), names=["stopTime"], category=arg)],
        )
        case(
            f"startTime = {bad!r}",
            [inst, *init(fmu, "error", start=bad, names=["startTime"], category=arg)],
        )
        case(
            f"tolerance = {bad!r}",
            [inst, *init(fmu, "error", tol=(1, bad), names=["tolerance"], category=arg)],
        )
        case(
            f"undefined stopTime, tolerance = {bad!r}",
            [
                inst,
                *init(fmu, tol=(0, bad), stop=(0, bad)),
                op("exit", "ok"),
                op("step", "ok", h=h),
                op("get", "ok", vr="outputs"),
            ],
        )
    for tol in (0.0, -1e-6, 1e-15, 0.5, 1.0):
        case(
            f"tolerance = {tol!r}",
            [inst, *init(fmu, "error", tol=(1, tol), names=["tolerance"], category=arg)],
        )
    stop = 10 * h
    steps = [op("step", "ok", h=h) for _ in range(10)]  # the time adds up with rounding
    case(
        "up to stopTime, then past it",
        [
            inst,
            *init(fmu, stop=(1, stop)),
            op("exit", "ok"),
            *steps,
            op("step", "error", h=h, names=[p + "DoStep", "stopTime"], category=arg),
            op("get", "ok", vr="outputs"),
        ],
    )
    case(
        "one step past stopTime",
        [
            inst,
            *init(fmu, stop=(1, stop)),
            op("exit", "ok"),
            op("step", "error", h=stop * 1.01, names=["stopTime"], category=arg),
            op("step", "ok", h=stop),
        ],
    )
    case(
        "stopTime = startTime",
        [
            inst,
            *init(fmu, start=0.5, stop=(1, 0.5)),
            op("exit", "ok"),
            op("step", "error", t=0.5, h=h, names=["stopTime"], category=arg),
            op("get", "ok", vr="outputs"),
        ],
    )
    case(
        "negative times",
        [
            inst,
            *init(fmu, start=-5.0, stop=(1, -5.0 + 5 * h)),
            op("exit", "ok"),
            *[op("step", "ok", h=h) for _ in range(5)],
            op("step", "error", h=h, names=["stopTime"]),
        ],
    )
    case(
        "start at 1e300",
        [
            inst,
            *init(fmu, start=1e300),
            op("exit", "ok"),
            op("step", "ok", h=1.0),
            op("get", "ok", vr="outputs"),
        ],
    )
    case(
        "reset forgets stopTime",
        [
            inst,
            *init(fmu, stop=(1, h)),
            op("exit", "ok"),
            op("step", "ok", h=h),
            op("reset", "ok"),
            *init(fmu),
            op("exit", "ok"),
            op("step", "ok", h=h),
            op("step", "ok", h=h),
        ],
    )
    return c


def token_cases(fmu: Fmu) -> list[Case]:
    c: list[Case] = []
    arg = "badArgument"
    token_arg = "fmuGUID" if fmu.version == 2 else "instantiationToken"

    def case(name: str, ops: list[dict[str, Any]]) -> None:
        # a refused instantiation leaves the library usable
        c.append(Case(f"token/{name}", "token", [*ops, *run(fmu, steps=2)]))

    for token in (
        None,
        "",
        "{00000000-0000-0000-0000-000000000000}",
        fmu.token + " ",
        fmu.token.upper() if fmu.token.upper() != fmu.token else fmu.token[1:],
    ):
        case(
            f"token {token!r}",
            [op("instantiate", "error", token=token, names=[token_arg], category=arg)],
        )
    for name in (None, "", "   ", "\t\n"):
        case(
            f"instance name {name!r}",
            [op("instantiate", "error", name=name, names=["instanceName"], category=arg)],
        )
    case("NULL logger", [op("instantiate", "error", callbacks="null_logger", silent=True)])
    if fmu.version == 2:
        case("NULL callbacks", [op("instantiate", "error", callbacks="null", silent=True)])
        case(
            "Model Exchange",
            [op("instantiate", "error", type=0, names=["fmuType"], category="unsupported")],
        )
    else:
        case(
            "eventModeUsed",
            [
                op(
                    "instantiate",
                    "error",
                    event_mode=1,
                    names=["eventModeUsed"],
                    category="unsupported",
                )
            ],
        )
        case(
            "required intermediate variables",
            [
                op(
                    "instantiate",
                    "error",
                    required=1,
                    names=["nRequiredIntermediateVariables"],
                    category="unsupported",
                )
            ],
        )
        case(
            "Model Exchange",
            [
                op(
                    "instantiate",
                    "error",
                    me=True,
                    names=["fmi3InstantiateModelExchange"],
                    category="unsupported",
                )
            ],
        )
    c.append(
        Case(
            "token/NULL instance to every function",
            "token",
            [op("null_instance", "ok", silent=True), *run(fmu, steps=1)],
        )
    )
    return c


def tiny_cases(fmu: Fmu) -> list[Case]:
    c: list[Case] = []
    h = fmu.step
    for tiny in (DENORMAL, 1e-300, 1e-200, 1e-100, 1e-20, 1e-15, 1e-13, 1e-12, 1e-11):
        a = [
            op("instantiate", "ok", slot=0),
            *[dict(x, slot=0) for x in init(fmu)],
            op("exit", "ok", slot=0),
            *[op("step", "ok", slot=0, h=tiny) for _ in range(3)],
            op("get", "ok", slot=0, vr="outputs"),
            op("step", "ok", slot=0, h=h),
            op("get", "ok", slot=0, vr="outputs"),
        ]
        b = [
            op("instantiate", "ok", slot=1),
            *[dict(x, slot=1) for x in init(fmu)],
            op("exit", "ok", slot=1),
            op("step", "ok", slot=1, h=h),
            op("get", "ok", slot=1, vr="outputs"),
        ]
        ops = a + b
        # after three tiny steps and a step of h, the outputs are those of one step of h
        c.append(
            Case(f"tiny/h = {tiny!r}", "tiny", ops, compare=[(len(a) - 1, len(ops) - 1, 1e-7)])
        )
    c.append(
        Case(
            "tiny/from t = 1e6",
            "tiny",
            [
                op("instantiate", "ok"),
                *init(fmu, start=1e6),
                op("exit", "ok"),
                *[op("step", "ok", h=1e-10) for _ in range(3)],
                op("step", "ok", h=h),
                op("get", "ok", vr="outputs"),
            ],
        )
    )
    return c


def designs(fmu: Fmu, n: int) -> list[dict[str, float]]:
    if fmu.model == "OrbitalStabilizer":
        return [{"k_b": 0.11 + 0.04 * k / max(1, n - 1)} for k in range(n)]
    return [{"k_b": 0.1 + 0.05 * k, "k_t": 0.01 * k} for k in range(n)]


def parallel_cases(fmu: Fmu) -> list[Case]:
    ds = designs(fmu, 8)
    h = fmu.step
    steps = 5
    ops: list[dict[str, Any]] = []
    # each design alone, on slot 9 (Reset in between)
    alone = []
    for k, d in enumerate(ds):
        if k == 0:
            ops.append(op("instantiate", "ok", slot=9))
        else:
            ops.append(op("reset", "ok", slot=9))
        ops += [dict(x, slot=9) for x in init(fmu)]
        ops += [
            op("set", "ok", slot=9, vr=[fmu.vr(n) for n in d], values=list(d.values())),
            op("exit", "ok", slot=9),
        ]
        ops += [op("step", "ok", slot=9, h=h) for _ in range(steps)]
        ops.append(op("get", "ok", slot=9, vr="outputs"))
        alone.append(len(ops) - 1)
    # eight instances at once, every call interleaved
    for k in range(8):
        ops.append(op("instantiate", "ok", slot=k))
    for stage in range(len(init(fmu))):
        for k in range(8):
            ops.append(dict(init(fmu)[stage], slot=k))
    for k, d in enumerate(ds):
        ops.append(op("set", "ok", slot=k, vr=[fmu.vr(n) for n in d], values=list(d.values())))
    for k in range(8):
        ops.append(op("exit", "ok", slot=k))
    for _ in range(steps):
        for k in range(8):
            ops.append(op("step", "ok", slot=k, h=h))
    compare = []
    for k in range(8):
        ops.append(op("get", "ok", slot=k, vr="outputs"))
        compare.append((alone[k], len(ops) - 1, 0.0))
    cases = [Case("parallel/8 instances interleaved", "parallel", ops, compare=compare)]
    runs = 10 if fmu.model == "OrbitalStabilizer" else 100
    cases.append(
        Case(
            "parallel/4 threads",
            "parallel",
            [
                op(
                    "threads",
                    "ok",
                    n_threads=4,
                    runs=runs,
                    designs=designs(fmu, 4),
                    steps=steps,
                    h=h,
                    fields={"mismatches": 0, "failed": 0},
                )
            ],
            timeout=120.0,
        )
    )
    return cases


def cycle_cases(fmu: Fmu) -> list[Case]:
    if fmu.model == "ZeroDynamics":
        n, steps, h = 5000, 1, 0.4579
    elif fmu.model == "Mechanism":
        n, steps, h = 5000, 5, fmu.step
    else:  # each cycle builds the orbit and solves the Riccati equation (~20 ms)
        n, steps, h = 50, 5, fmu.step
    fields = {"mismatches": 0, "good_failed": 0, "failing_accepted": 0}
    return [
        Case(
            f"cycles/{n} resets",
            "cycles",
            [
                op(
                    "cycles",
                    "ok",
                    n=n,
                    steps=steps,
                    h=h,
                    params=designs(fmu, 1)[0],
                    fail_every=10,
                    fail_params=failing_design(fmu),
                    fields=fields,
                )
            ],
            timeout=180.0,
        )
    ]


def logging_cases(fmu: Fmu) -> list[Case]:
    p = f"fmi{fmu.version}SetDebugLogging"
    c = [
        Case(
            "logging/all categories",
            "logging",
            [
                *run(fmu, steps=0),
                op("debug", "ok", on=1),
                op("debug", "ok", on=0),
                op("step", "ok", h=fmu.step),
            ],
        ),
        Case(
            "logging/declared categories",
            "logging",
            [*run(fmu, steps=0), op("debug", "ok", categories=sorted(fmu.categories))],
        ),
        Case(
            "logging/unknown category",
            "logging",
            [
                *run(fmu, steps=0),
                op(
                    "debug",
                    "error",
                    categories=["logAll", "noSuchCategory"],
                    names=[p, "noSuchCategory"],
                    category="badArgument",
                ),
                op("step", "ok", h=fmu.step),
            ],
        ),
        Case(
            "logging/NULL categories",
            "logging",
            [
                *run(fmu, steps=0),
                op("debug", "error", n=2, names=[p, "NULL"], category="badArgument"),
                op("debug", "error", categories=[None], names=[p, "NULL"], category="badArgument"),
            ],
        ),
        Case(
            "logging/on at instantiation",
            "logging",
            [
                op("instantiate", "ok", logging=1),
                *init(fmu),
                op("exit", "ok"),
                op("step", "ok", h=fmu.step),
            ],
        ),
    ]
    return c


def random_value(rng: random.Random, var: Var) -> float:
    """An accepted value: anywhere in the range, near the start, or log-uniform to an end."""
    kind = rng.randrange(4)
    if kind == 0:
        x = rng.uniform(var.min, var.max)
    elif kind == 1:
        x = var.start + rng.uniform(-0.1, 0.1) * (abs(var.start) or 1e-3)
    elif kind == 2:
        x = rng.choice([var.min, var.max])
    else:  # log-uniform between the start and an end
        end = rng.choice([var.min, var.max])
        span = end - var.start
        x = var.start + span * 10 ** rng.uniform(-6, 0) if span else var.start
    return min(var.max, max(var.min, x))


def random_cases(fmu: Fmu, n: int = 30) -> list[Case]:
    rng = random.Random(f"{fmu.model}-{fmu.version}")
    settable = fmu.settable()
    cases = []
    for k in range(n):
        chosen = rng.sample(settable, rng.randint(2, 8))
        values = {v.name: random_value(rng, v) for v in chosen}
        ops = [
            op("instantiate", "ok"),
            *init(fmu),
            op("set", "ok", vr=[fmu.vr(x) for x in values], values=list(values.values())),
            op("exit"),
            op("get", vr="outputs"),
            *[op("step", h=fmu.step) for _ in range(3)],
            op("step", h=fmu.stop - 3 * fmu.step),
            op("get", vr="outputs"),
        ]
        cases.append(Case(f"random/{k}: {values}", "random", ops, causes=list(values)))
    return cases


BUILDERS = {
    "values": value_cases,
    "sequence": sequence_cases,
    "vr": vr_cases,
    "step": step_cases,
    "stoptime": stoptime_cases,
    "token": token_cases,
    "tiny": tiny_cases,
    "parallel": parallel_cases,
    "cycles": cycle_cases,
    "logging": logging_cases,
    "random": random_cases,
}


def all_cases(fmu: Fmu) -> list[Case]:
    cases = [c for cls in CLASSES for c in BUILDERS[cls](fmu)]
    ids = [c.id for c in cases]
    assert len(ids) == len(set(ids)), "case ids must be unique"
    return cases


# ------------------------------------------------------------------ running them


@dataclass
class Outcome:
    calls: list[dict[str, Any]] = field(default_factory=list)
    crash: str = ""  # the driver died in this case: its return code and stderr
    hang: bool = False
    bad_format: list[str] = field(default_factory=list)


def run_batch(fmu: Fmu, cases: list[Case], folder: Path, worker: int) -> dict[str, Outcome]:
    """All cases in as few driver processes as possible: a crash or hang ends the process
    and the rest continue in a new one."""
    results: dict[str, Outcome] = {}
    header = folder / f"header-{fmu.model}{fmu.version}-{worker}.json"
    header.write_text(json.dumps({**fmu.header(), "worker": worker}))
    pending = list(cases)
    while pending:
        batch = folder / f"cases-{fmu.model}{fmu.version}-{worker}-{len(results)}.jsonl"
        batch.write_text("".join(c.json() + "\n" for c in pending))
        by_id = {c.id: c for c in pending}
        proc = subprocess.Popen(
            [sys.executable, str(DRIVER), str(header), str(batch)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        lines: queue.Queue[str | None] = queue.Queue()

        def pump(stream: Any = proc.stdout, out: queue.Queue[str | None] = lines) -> None:
            for line in stream:
                out.put(line)
            out.put(None)

        threading.Thread(target=pump, daemon=True).start()
        current: str | None = None
        while True:
            limit = by_id[current].timeout if current else 30.0
            try:
                line = lines.get(timeout=limit)
            except queue.Empty:  # a hang: kill it, record it, go on with the rest
                proc.kill()
                proc.wait()
                if current is None:
                    raise RuntimeError(f"the misuse driver did not start: {proc.stderr}") from None
                results[current] = Outcome(hang=True)
                break
            if line is None:  # the driver ended
                rc = proc.wait()
                if current is not None:  # ... in the middle of a case: a crash
                    stderr = proc.stderr.read() if proc.stderr else ""
                    results[current] = Outcome(crash=f"return code {rc}: {stderr[-2000:]}")
                elif rc != 0:
                    stderr = proc.stderr.read() if proc.stderr else ""
                    raise RuntimeError(f"misuse driver failed ({rc}): {stderr[-2000:]}")
                break
            msg = json.loads(line)
            if "start" in msg:
                current = msg["start"]
            else:
                results[msg["done"]] = Outcome(msg["calls"], bad_format=msg["bad_format"])
                current = None
        if proc.stderr:
            proc.stderr.close()
        pending = [c for c in pending if c.id not in results]
    return results


@dataclass
class Suite:
    fmus: dict[tuple[str, int], Fmu]
    cases: dict[tuple[str, int], list[Case]]
    outcomes: dict[tuple[str, int], dict[str, Outcome]]
    seconds: float


def run_suite(folder: Path) -> Suite:
    fmus = {(m, v): load(m, v, folder) for m in MODELS for v in VERSIONS}
    cases = {key: all_cases(f) for key, f in fmus.items()}
    t0 = time.perf_counter()
    # the two cores: the slowest batches (the controller's) first
    order = sorted(fmus, key=lambda k: (k[0] != "OrbitalStabilizer", k))
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {
            k: pool.submit(run_batch, fmus[k], cases[k], folder, i) for i, k in enumerate(order)
        }
        outcomes = {k: f.result() for k, f in futures.items()}
    return Suite(fmus, cases, outcomes, time.perf_counter() - t0)


# ------------------------------------------------------------------ what must hold


def errors_of(call: dict[str, Any]) -> list[list[Any]]:
    return [e for e in call.get("log", []) if e[0] >= 3]


def names(text: str, name: str) -> bool:
    """name appears in text, as a whole word where it is an identifier"""
    if not re.fullmatch(r"\w+", name):
        return name in text
    return re.search(rf"(?<![\w]){re.escape(name)}(?![\w])", text) is not None


def finite(values: list[float]) -> bool:
    return all(isinstance(x, float | int) and math.isfinite(x) for x in values)


def check(fmu: Fmu, case: Case, outcome: Outcome) -> list[str]:
    """Everything wrong with one case's outcome."""
    if outcome.crash:
        return [f"crashed: {outcome.crash}"]
    if outcome.hang:
        return [f"did not finish within {case.timeout} s (hang)"]
    problems = [f"a logger call with a format string {f!r}" for f in outcome.bad_format]
    if len(outcome.calls) != len(case.ops):
        return [f"{len(outcome.calls)} calls recorded for {len(case.ops)} ops"]
    own = f"fmi{fmu.version}"
    other = f"fmi{5 - fmu.version}"
    first_failure_checked = False
    for k, (spec, call) in enumerate(zip(case.ops, outcome.calls, strict=True)):
        where = f"op {k} ({spec['op']})"
        status, dt = call.get("status"), call.get("dt", 0.0)
        cpu = call.get("cpu", dt)
        # slow: more than CALL_LIMIT of CPU time, or of wall time not explained by the load
        # of other processes (a call that waits without computing ends up in the watchdog)
        if cpu > CALL_LIMIT or (dt > CALL_LIMIT and cpu > 0.5 * dt):
            problems.append(f"{where} took {dt:.2f} s ({cpu:.2f} s CPU) > {CALL_LIMIT} s")
        if status not in (0, 3):
            problems.append(f"{where} returned status {status} (only OK or Error are expected)")
            continue
        errors = errors_of(call)
        text = " | ".join(e[2] for e in errors)
        if spec["expect"] == "ok" and status != 0:
            problems.append(f"{where} failed, but should succeed: {text}")
        if spec["expect"] == "error" and status == 0:
            problems.append(f"{where} returned OK, but must be refused")
        if status == 0:
            if errors:
                problems.append(f"{where} returned OK but logged an error: {text}")
            if spec["op"] in ("get", "step", "real_status") and not finite(call.get("values", [])):
                problems.append(f"{where} returned OK with non-finite values {call.get('values')}")
            if "equals" in spec:
                got, want = call.get("values", []), spec["equals"]
                rtol = spec.get("rtol", 0.0)
                if len(got) != len(want) or any(
                    abs(g - w) > rtol * abs(w) for g, w in zip(got, want, strict=False)
                ):
                    problems.append(f"{where} returned {got}, expected {want}")
            for key, want in spec.get("fields", {}).items():
                if call.get(key) != want:
                    problems.append(
                        f"{where}: {key} = {call.get(key)}, expected {want} "
                        f"({ {k: v for k, v in call.items() if k != 'values'} })"
                    )
            continue
        # an error: logged, in a declared and specific category, in this FMI version's words
        if not errors and not spec.get("silent"):
            problems.append(f"{where} returned Error without an error message")
        for e in errors:
            category, message = e[1], e[2]
            if category not in fmu.categories:
                problems.append(f"{where}: category {category!r} is not declared: {message}")
            if category == "logStatusError":
                problems.append(f"{where}: an error without a specific category: {message}")
            if not message.startswith(own):
                problems.append(
                    f"{where}: message does not start with the {own} function: {message}"
                )
            if other in message:
                problems.append(f"{where}: an {other} name in an {own} message: {message}")
            for word in FMI_WORDS:
                for m in re.finditer(rf"(\w*){word}\b", message):
                    if not m.group(0).startswith(own):
                        problems.append(f"{where}: {m.group(0)!r} is not an {own} name: {message}")
        if "category" in spec and spec["category"] not in {e[1] for e in errors}:
            problems.append(
                f"{where}: category {spec['category']!r} expected: {[e[1] for e in errors]} {text}"
            )
        for name in spec.get("names", []):
            if name not in text:
                problems.append(f"{where}: the message does not name {name!r}: {text}")
        if case.cause and not first_failure_checked:
            first_failure_checked = True
            if not names(text, case.cause):
                problems.append(f"{where}: the first error does not name {case.cause!r}: {text}")
        if case.causes and not first_failure_checked:
            first_failure_checked = True
            if not any(names(text, c) for c in case.causes):
                problems.append(f"{where}: the first error names none of {case.causes}: {text}")
    for a, b, index, rtol in case.conserved:
        ca, cb = outcome.calls[a], outcome.calls[b]
        assert ca["op"] == cb["op"] == "get", "conserved compares two gets"
        if ca["status"] == cb["status"] == 0:
            va, vb = ca["values"][index], cb["values"][index]
            if abs(va - vb) > rtol * abs(va):
                problems.append(f"output {index} not conserved: {va!r} -> {vb!r} (rtol {rtol})")
    for a, b, rtol in case.compare:
        va, vb = outcome.calls[a].get("values", []), outcome.calls[b].get("values", [])
        scale = max([abs(x) for x in va] + [1e-300])
        if len(va) != len(vb) or any(
            abs(x - y) > rtol * max(abs(x), 1e-6 * scale) for x, y in zip(va, vb, strict=False)
        ):
            problems.append(f"op {a} and op {b} differ (rtol {rtol}): {va} vs {vb}")
    return problems


@pytest.fixture(scope="module")
def suite(tmp_path_factory: pytest.TempPathFactory) -> Suite:
    return run_suite(tmp_path_factory.mktemp("misuse"))


@pytest.mark.parametrize("cls", CLASSES)
@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("model", MODELS)
def test_misuse(suite, model, version, cls):
    fmu = suite.fmus[(model, version)]
    cases = [c for c in suite.cases[(model, version)] if c.cls == cls]
    assert cases, f"no {cls} cases for {model}"
    outcomes = suite.outcomes[(model, version)]
    problems = [f"{c.id}: {p}" for c in cases for p in check(fmu, c, outcomes[c.id])]
    assert not problems, f"{len(problems)} problems:\n" + "\n".join(problems[:40])


def test_misuse_covers_every_settable_variable_and_refuses_by_name(suite):
    """Every parameter and input has its refusal case, and every refused value was refused
    by a set call that named the variable (the cases above assert the message)."""
    for key, fmu in suite.fmus.items():
        ids = {c.id for c in suite.cases[key]}
        for var in fmu.settable():
            assert f"values/{var.name}/refused" in ids
            assert refused_values(var), f"{var.name} has no value outside its range"
            assert math.isfinite(var.min) and math.isfinite(var.max), (
                f"{fmu.model}.{var.name} has no finite declared range"
            )
        assert len(suite.cases[key]) > 150


def summary(s: Suite) -> dict[str, Any]:
    rows = {}
    for key, cases in s.cases.items():
        out = s.outcomes[key]
        calls = [call for c in cases for call in out[c.id].calls]
        worst = max(calls, key=lambda call: call.get("dt", 0.0))
        rows[f"{key[0]} FMI {key[1]}"] = {
            "cases": len(cases),
            "calls": len(calls) + sum(call.get("runs", 0) for call in calls),
            "crashes": sum(bool(out[c.id].crash) for c in cases),
            "hangs": sum(out[c.id].hang for c in cases),
            "problems": sum(len(check(s.fmus[key], c, out[c.id])) for c in cases),
            "max_call_s": round(worst.get("dt", 0.0), 4),
            "max_call_cpu_s": round(max(call.get("cpu", 0.0) for call in calls), 4),
            "slowest": worst.get("op"),
        }
    return {"seconds": round(s.seconds, 1), "fmus": rows}


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        print(json.dumps(summary(run_suite(Path(tmp))), indent=1))
