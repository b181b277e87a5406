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
import re
import sys
import tempfile
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "support"))  # run as a script too (under pytest: conftest)
from misuse_fmu import Case, Fmu, refused_values  # noqa: E402
from misuse_suite import CLASSES, MODELS, VERSIONS, Outcome, Suite, run_suite  # noqa: E402

CALL_LIMIT = 2.0  # seconds, every FMI call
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
            problems += ok_call_problems(where, spec, call, errors, text)
            continue
        problems += error_call_problems(fmu, where, spec, errors, text)
        if case.cause and not first_failure_checked:
            first_failure_checked = True
            if not names(text, case.cause):
                problems.append(f"{where}: the first error does not name {case.cause!r}: {text}")
        if case.causes and not first_failure_checked:
            first_failure_checked = True
            if not any(names(text, c) for c in case.causes):
                problems.append(f"{where}: the first error names none of {case.causes}: {text}")
    return problems + across_calls_problems(case, outcome)


def ok_call_problems(
    where: str, spec: dict[str, Any], call: dict[str, Any], errors: list[list[Any]], text: str
) -> list[str]:
    """A call that returned OK: no error logged, finite values, the expected values and
    fields."""
    problems = []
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
    return problems


def error_call_problems(
    fmu: Fmu, where: str, spec: dict[str, Any], errors: list[list[Any]], text: str
) -> list[str]:
    """A call that returned Error: logged, in a declared and specific category, in this FMI
    version's words, naming what the op expects."""
    own = f"fmi{fmu.version}"
    other = f"fmi{5 - fmu.version}"
    problems = []
    if not errors and not spec.get("silent"):
        problems.append(f"{where} returned Error without an error message")
    for e in errors:
        category, message = e[1], e[2]
        if category not in fmu.categories:
            problems.append(f"{where}: category {category!r} is not declared: {message}")
        if category == "logStatusError":
            problems.append(f"{where}: an error without a specific category: {message}")
        if not message.startswith(own):
            problems.append(f"{where}: message does not start with the {own} function: {message}")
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
    return problems


def across_calls_problems(case: Case, outcome: Outcome) -> list[str]:
    """The case's relations between calls: outputs conserved, values compared."""
    problems = []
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
