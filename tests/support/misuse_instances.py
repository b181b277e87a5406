"""Misuse cases (tests/fmus/test_misuse.py), classes token, tiny, parallel, cycles, logging and
random: instantiation arguments and a NULL instance; legal tiny steps; instances at once and
in threads; Reset cycles; debug logging; seeded random combinations of accepted values."""

from __future__ import annotations

import random
from typing import Any

from misuse_fmu import DENORMAL, Case, Fmu, Var, failing_design, init, op, run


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
