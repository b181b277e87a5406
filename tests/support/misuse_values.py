"""Misuse cases (tests/fmus/test_misuse.py), classes values and sequence: refused and accepted
values of every parameter and input; calls in the wrong state, fixed parameters after
initialisation, recovery."""

from __future__ import annotations

import math
from typing import Any

from misuse_fmu import (
    DENORMAL,
    AddCase,
    Case,
    Fmu,
    Var,
    accepted_values,
    failing_design,
    init,
    op,
    refused_values,
    run,
    set_category,
)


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
    c: list[Case] = []

    def case(name: str, ops: list[dict[str, Any]]) -> None:
        c.append(Case(f"sequence/{name}", "sequence", ops))

    wrong_mode_cases(fmu, case)
    life_cycle_cases(fmu, case)
    if fmu.model == "Mechanism":
        actuator_limit_cases(fmu, case)
        failed_step_case(fmu, case)
    unsupported_cases(fmu, case)
    return c


def wrong_mode_cases(fmu: Fmu, case: AddCase) -> None:
    """Calls in a mode that does not allow them: Instantiated, Initialization Mode, twice."""
    v = fmu.version
    p = f"fmi{v}"
    seq = "badCallSequence"
    fixed = fixed_parameter(fmu)
    out = fmu.outputs[:3]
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


def life_cycle_cases(fmu: Fmu, case: AddCase) -> None:
    """Fixed and tunable parameters after initialisation, Terminate, Reset and Free in every
    mode, and what a failed initialisation leaves."""
    v = fmu.version
    p = f"fmi{v}"
    seq = "badCallSequence"
    fixed = fixed_parameter(fmu)
    out = fmu.outputs[:3]
    inst = op("instantiate", "ok")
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


def actuator_limit_cases(fmu: Fmu, case: AddCase) -> None:
    """The Mechanism's actuator limit u_max (issue 21)."""
    seq = "badCallSequence"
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


def failed_step_case(fmu: Fmu, case: AddCase) -> None:
    """Leaving the domain in a step: Error, stale outputs readable (the Mechanism)."""
    v = fmu.version
    seq = "badCallSequence"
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


def unsupported_cases(fmu: Fmu, case: AddCase) -> None:
    """The functions the FMUs do not support: the FMI 3 modes, CancelStep, FMU states."""
    v = fmu.version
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
