"""Misuse cases (tests/fmus/test_misuse.py), classes vr, step and stoptime: value references
that do not exist or cannot be set, NULL arrays; bad doStep arguments; stop times, start
times and tolerances."""

from __future__ import annotations

import math
from typing import Any

from misuse_fmu import DENORMAL, AddCase, Case, Fmu, init, op, run


def vr_cases(fmu: Fmu) -> list[Case]:
    c: list[Case] = []

    def case(name: str, ops: list[dict[str, Any]]) -> None:
        c.append(Case(f"vr/{name}", "vr", ops))

    reference_cases(fmu, case)
    array_cases(fmu, case)
    return c


def reference_cases(fmu: Fmu, case: AddCase) -> None:
    """Value references that do not exist, or that cannot be set (an output, the time)."""
    n = max(v.vr for v in fmu.variables.values()) + 1
    bad = "badValueReference"
    out = fmu.outputs[0]
    output_name = next(v.name for v in fmu.variables.values() if v.vr == out)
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


def array_cases(fmu: Fmu, case: AddCase) -> None:
    """Empty and NULL arrays, a wrong nValues, variables of a type the FMUs do not have."""
    bad = "badValueReference"
    out = fmu.outputs[0]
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

    def case(name: str, ops: list[dict[str, Any]], **kw: Any) -> None:
        c.append(Case(f"stoptime/{name}", "stoptime", ops, **kw))

    experiment_argument_cases(fmu, case)
    stop_time_cases(fmu, case)
    return c


def experiment_argument_cases(fmu: Fmu, case: AddCase) -> None:
    """Start and stop times and tolerances the experiment refuses (or ignores: undefined)."""
    arg = "badArgument"
    p = f"fmi{fmu.version}"
    fn = "SetupExperiment" if fmu.version == 2 else "EnterInitializationMode"
    h = fmu.step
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


def stop_time_cases(fmu: Fmu, case: AddCase) -> None:
    """Stepping up to a defined stop time and past it, odd start times, Reset forgetting it."""
    arg = "badArgument"
    p = f"fmi{fmu.version}"
    h = fmu.step
    inst = op("instantiate", "ok")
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
