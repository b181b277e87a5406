"""A raw ctypes FMI 2 / FMI 3 importer for the misuse suite (tests/fmus/test_misuse.py).

    python misuse_driver.py HEADER_JSON CASES_JSONL

It loads the FMU's shared object itself, so it can make the calls that fmpy's wrappers
would refuse before the FMU sees them (a NULL token, NULL arrays, a NULL instance). It runs
the cases one after the other, each on fresh instances, and prints one JSON line before
(`{"start": id}`) and one after (`{"done": id, "calls": [...]}`) every case, so that the
parent can tell which case a crash or a hang happened in. Every FMI call is timed.

A case is {"id": str, "ops": [op, ...]}; an op is a dict with "op" and its arguments (see
`Runner.run_op`). The record of a call: op, slot, status (0 OK ... 4 Fatal; a NULL from an
instantiate function is recorded as 3), dt (seconds), log (status, category, message of
every message logged during the call), values (for gets), cpu (the CPU time of the call,
in seconds: unlike dt it does not grow when other processes load the machine) and, for the
composite ops, the largest dt and cpu of the FMI calls inside.

Only the standard library: the driver starts in ~30 ms.
"""

from __future__ import annotations

import ctypes as C
import json
import math
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

OK, ERROR = 0, 3
_LOGS: dict[int, list[list[Any]]] = {}
_BAD_FORMAT: list[str] = []


def _log_of(env: int | None) -> list[list[Any]]:
    return _LOGS.setdefault(env or 0, [])


def _text(b: bytes | None) -> str:
    return "" if b is None else b.decode(errors="replace")


# FMI 2: void logger(env, instanceName, status, category, message, ...). The FMUs always
# call it with the format "%s" and the message as the one variadic argument, which the
# x86-64 calling convention passes like a sixth fixed argument.
LOGGER2 = C.CFUNCTYPE(None, C.c_void_p, C.c_char_p, C.c_int, C.c_char_p, C.c_char_p, C.c_char_p)
ALLOC2 = C.CFUNCTYPE(C.c_void_p, C.c_size_t, C.c_size_t)
FREE2 = C.CFUNCTYPE(None, C.c_void_p)
STEPFIN2 = C.CFUNCTYPE(None, C.c_void_p, C.c_int)
LOGGER3 = C.CFUNCTYPE(None, C.c_void_p, C.c_int, C.c_char_p, C.c_char_p)


@LOGGER2
def _logger2(env, name, status, category, fmt, arg):  # noqa: ANN001, ANN202
    if fmt != b"%s":  # a message that is a format string: record it, do not format it
        _BAD_FORMAT.append(_text(fmt))
        message = _text(fmt)
    else:
        message = _text(arg)
    _log_of(env).append([int(status), _text(category), message])


@LOGGER3
def _logger3(env, status, category, message):  # noqa: ANN001, ANN202
    _log_of(env).append([int(status), _text(category), _text(message)])


_libc = C.CDLL(None)
_libc.calloc.restype = C.c_void_p
_libc.calloc.argtypes = [C.c_size_t, C.c_size_t]
_libc.free.argtypes = [C.c_void_p]
_alloc = ALLOC2(lambda n, size: _libc.calloc(n, size))
_free = FREE2(lambda p: _libc.free(p))


class Callbacks2(C.Structure):
    _fields_ = [
        ("logger", LOGGER2),
        ("allocateMemory", ALLOC2),
        ("freeMemory", FREE2),
        ("stepFinished", STEPFIN2),
        ("componentEnvironment", C.c_void_p),
    ]


def _vrs(values: list[int]) -> Any:
    return (C.c_uint * max(1, len(values)))(*values)


def _reals(values: list[float]) -> Any:
    return (C.c_double * max(1, len(values)))(*[float(v) for v in values])


class Library:
    """The FMU's functions with their C signatures."""

    def __init__(self, path: str, version: int) -> None:
        self.lib = C.CDLL(path, mode=C.RTLD_LOCAL)
        self.version = version
        p, d, u, b, s, i = C.c_void_p, C.c_double, C.c_uint, C.c_bool, C.c_size_t, C.c_int
        v = f"fmi{version}"
        pu, pd = C.POINTER(u), C.POINTER(d)
        if version == 2:
            sig: dict[str, tuple[Any, list[Any]]] = {
                "Instantiate": (
                    p,
                    [C.c_char_p, i, C.c_char_p, C.c_char_p, C.POINTER(Callbacks2), i, i],
                ),
                "SetupExperiment": (i, [p, i, d, d, i, d]),
                "EnterInitializationMode": (i, [p]),
                "SetDebugLogging": (i, [p, i, s, C.POINTER(C.c_char_p)]),
                "GetReal": (i, [p, pu, s, pd]),
                "SetReal": (i, [p, pu, s, pd]),
                "GetInteger": (i, [p, pu, s, C.POINTER(i)]),
                "SetInteger": (i, [p, pu, s, C.POINTER(i)]),
                "DoStep": (i, [p, d, d, i]),
                "GetRealStatus": (i, [p, i, pd]),
                "GetFMUstate": (i, [p, C.POINTER(p)]),
                "CancelStep": (i, [p]),
            }
        else:
            sig = {
                "InstantiateCoSimulation": (
                    p,
                    [C.c_char_p, C.c_char_p, C.c_char_p, b, b, b, b, pu, s, p, LOGGER3, p],
                ),
                "InstantiateModelExchange": (
                    p,
                    [C.c_char_p, C.c_char_p, C.c_char_p, b, b, p, LOGGER3],
                ),
                "EnterInitializationMode": (i, [p, b, d, d, b, d]),
                "SetDebugLogging": (i, [p, b, s, C.POINTER(C.c_char_p)]),
                "GetFloat64": (i, [p, pu, s, pd, s]),
                "SetFloat64": (i, [p, pu, s, pd, s]),
                "GetInt32": (i, [p, pu, s, C.POINTER(C.c_int32), s]),
                "SetInt32": (i, [p, pu, s, C.POINTER(C.c_int32), s]),
                "DoStep": (i, [p, d, d, b, C.POINTER(b), C.POINTER(b), C.POINTER(b), pd]),
                "GetFMUState": (i, [p, C.POINTER(p)]),
                "EnterEventMode": (i, [p]),
                "EnterStepMode": (i, [p]),
                "EnterConfigurationMode": (i, [p]),
            }
        for name in ("ExitInitializationMode", "Terminate", "Reset"):
            sig[name] = (i, [p])
        sig["FreeInstance"] = (None, [p])
        for name, (restype, argtypes) in sig.items():
            fn = getattr(self.lib, v + name)
            fn.restype, fn.argtypes = restype, argtypes
            setattr(self, name, fn)


class Runner:
    """Runs the ops of one case; slots hold instances (several at once)."""

    def __init__(self, lib: Library, header: dict[str, Any]) -> None:
        self.lib = lib
        self.h = header
        self.v = header["version"]
        self.slots: dict[int, int | None] = {}
        self.time: dict[int, float] = {}
        self.setup: dict[int, list[Any]] = {}
        self.envs: dict[int, int] = {}
        self.callbacks: dict[int, Any] = {}
        self.cpu = 0.0  # the largest CPU time of a call since run_op began (this thread's)

    # ------------------------------------------------------------------ one FMI call
    def call(self, env: int, fn: Callable[..., Any], *args: Any) -> tuple[Any, float, list[Any]]:
        log = _log_of(env)
        mark = len(log)
        c0, t0 = time.thread_time(), time.perf_counter()
        result = fn(*args)
        dt = time.perf_counter() - t0
        self.cpu = max(self.cpu, time.thread_time() - c0)
        return result, dt, log[mark:]

    def env(self, slot: int) -> int:
        return self.envs.setdefault(slot, 1000 * (self.h.get("worker", 0) + 1) + slot + 1)

    def instance(self, slot: int) -> int | None:
        return self.slots.get(slot)

    # ------------------------------------------------------------------ ops
    def run_op(self, op: dict[str, Any]) -> dict[str, Any]:
        outer, self.cpu = self.cpu, 0.0  # ops nest (the composite ones instantiate)
        rec = self._run_op(op)
        rec["cpu"] = self.cpu
        self.cpu = max(outer, self.cpu)
        return rec

    def _run_op(self, op: dict[str, Any]) -> dict[str, Any]:
        kind = op["op"]
        slot = int(op.get("slot", 0))
        c = self.instance(slot)
        env = self.env(slot)
        rec: dict[str, Any] = {"op": kind, "slot": slot}
        if kind == "cycles":
            return self.cycles(op, rec)
        if kind == "threads":
            return self.threads(op, rec)
        if kind not in self.OPS:
            raise ValueError(f"unknown op {kind}")
        status, dt, log = getattr(self, self.OPS[kind])(op, slot, c, env, rec)
        rec.update(status=status, dt=dt, log=log)
        return rec

    # the method that makes each op's FMI call(s): (status, dt, log), the record's extras
    OPS = {
        "instantiate": "_op_instantiate",
        "free": "_op_free",
        "setup": "_op_setup",
        "enter": "_op_enter",
        "exit": "_op_transition",
        "terminate": "_op_transition",
        "reset": "_op_transition",
        "enter_event": "_op_transition",
        "enter_step": "_op_transition",
        "enter_config": "_op_transition",
        "cancel": "_op_transition",
        "get": "_op_get",
        "set": "_op_set",
        "step": "_op_step",
        "debug": "_op_debug",
        "other_type": "_op_other_type",
        "fmu_state": "_op_fmu_state",
        "real_status": "_op_real_status",
        "null_instance": "_op_null_instance",
    }

    def _op_instantiate(
        self, op: dict[str, Any], slot: int, c: Any, env: int, rec: dict[str, Any]
    ) -> tuple[Any, float, list[Any]]:
        lib, v = self.lib, self.v
        name = op.get("name", "misuse")
        token = self.h["token"] if op.get("token", "<good>") == "<good>" else op.get("token")
        bname = None if name is None else name.encode()
        btoken = None if token is None else token.encode()
        if v == 2:
            cb = Callbacks2(_logger2, _alloc, _free, STEPFIN2(), C.c_void_p(env))
            if op.get("callbacks") == "null_logger":
                cb = Callbacks2(LOGGER2(), _alloc, _free, STEPFIN2(), C.c_void_p(env))
            self.callbacks[slot] = cb
            pcb = None if op.get("callbacks") == "null" else C.byref(cb)
            res, dt, log = self.call(
                env,
                lib.Instantiate,
                bname,
                int(op.get("type", 1)),
                btoken,
                b"file:///nowhere",
                pcb,
                0,
                int(op.get("logging", 0)),
            )
        else:
            logger = LOGGER3() if op.get("callbacks") == "null_logger" else _logger3
            n_req = int(op.get("required", 0))
            fn = lib.InstantiateModelExchange if op.get("me") else lib.InstantiateCoSimulation
            if op.get("me"):
                args: tuple[Any, ...] = (
                    bname,
                    btoken,
                    None,
                    False,
                    False,
                    C.c_void_p(env),
                    logger,
                )
            else:
                args = (
                    bname,
                    btoken,
                    None,
                    False,
                    bool(op.get("logging", 0)),
                    bool(op.get("event_mode", 0)),
                    False,
                    _vrs([1] * n_req) if n_req else None,
                    n_req,
                    C.c_void_p(env),
                    logger,
                    None,
                )
            res, dt, log = self.call(env, fn, *args)
        self.slots[slot] = res
        self.time[slot] = 0.0
        status = OK if res else ERROR
        return status, dt, log

    def _op_free(
        self, op: dict[str, Any], slot: int, c: Any, env: int, rec: dict[str, Any]
    ) -> tuple[Any, float, list[Any]]:
        lib = self.lib
        res, dt, log = self.call(env, lib.FreeInstance, c)
        self.slots[slot] = None
        status = OK
        return status, dt, log

    def _op_setup(
        self, op: dict[str, Any], slot: int, c: Any, env: int, rec: dict[str, Any]
    ) -> tuple[Any, float, list[Any]]:
        """FMI 2 only"""
        lib = self.lib
        a = op["args"]
        status, dt, log = self.call(
            env, lib.SetupExperiment, c, int(a[0]), a[1], a[2], int(a[3]), a[4]
        )
        if status == OK:
            self.time[slot] = float(a[2])
        return status, dt, log

    def _op_enter(
        self, op: dict[str, Any], slot: int, c: Any, env: int, rec: dict[str, Any]
    ) -> tuple[Any, float, list[Any]]:
        lib, v = self.lib, self.v
        if v == 2:
            status, dt, log = self.call(env, lib.EnterInitializationMode, c)
        else:
            a = op.get("args", [0, 0.0, 0.0, 0, 0.0])
            status, dt, log = self.call(
                env, lib.EnterInitializationMode, c, bool(a[0]), a[1], a[2], bool(a[3]), a[4]
            )
            if status == OK:
                self.time[slot] = float(a[2])
        return status, dt, log

    def _op_transition(
        self, op: dict[str, Any], slot: int, c: Any, env: int, rec: dict[str, Any]
    ) -> tuple[Any, float, list[Any]]:
        kind = op["op"]
        lib = self.lib
        fn = {
            "exit": "ExitInitializationMode",
            "terminate": "Terminate",
            "reset": "Reset",
            "enter_event": "EnterEventMode",
            "enter_step": "EnterStepMode",
            "enter_config": "EnterConfigurationMode",
            "cancel": "CancelStep",
        }[kind]
        status, dt, log = self.call(env, getattr(lib, fn), c)
        if kind == "reset" and status == OK:
            self.time[slot] = 0.0
        return status, dt, log

    def _op_get(
        self, op: dict[str, Any], slot: int, c: Any, env: int, rec: dict[str, Any]
    ) -> tuple[Any, float, list[Any]]:
        lib, v = self.lib, self.v
        vrs = self.h["outputs"] if op["vr"] == "outputs" else op["vr"]
        n_values = op.get("n_values", len(vrs))
        buf = (C.c_double * max(1, len(vrs), n_values))(*([math.nan] * max(1, len(vrs), n_values)))
        vr = None if op.get("null_vr") else _vrs(vrs)
        out = None if op.get("null_values") else buf
        if v == 2:
            status, dt, log = self.call(env, lib.GetReal, c, vr, len(vrs), out)
        else:
            status, dt, log = self.call(env, lib.GetFloat64, c, vr, len(vrs), out, n_values)
        rec["values"] = [buf[k] for k in range(len(vrs))]
        return status, dt, log

    def _op_set(
        self, op: dict[str, Any], slot: int, c: Any, env: int, rec: dict[str, Any]
    ) -> tuple[Any, float, list[Any]]:
        lib, v = self.lib, self.v
        vrs, vals = op["vr"], op["values"]
        n_values = op.get("n_values", len(vrs))
        vr = None if op.get("null_vr") else _vrs(vrs)
        vv = None if op.get("null_values") else _reals(vals + [0.0] * max(0, n_values - len(vals)))
        if v == 2:
            status, dt, log = self.call(env, lib.SetReal, c, vr, len(vrs), vv)
        else:
            status, dt, log = self.call(env, lib.SetFloat64, c, vr, len(vrs), vv, n_values)
        return status, dt, log

    def _op_step(
        self, op: dict[str, Any], slot: int, c: Any, env: int, rec: dict[str, Any]
    ) -> tuple[Any, float, list[Any]]:
        lib, v = self.lib, self.v
        t = self.time.get(slot, 0.0) if op.get("t", "now") == "now" else float(op["t"])
        h = float(op["h"])
        if v == 2:
            status, dt, log = self.call(env, lib.DoStep, c, t, h, 1)
        else:
            flags = [C.c_bool(), C.c_bool(), C.c_bool()]
            last = C.c_double(math.nan)
            null_out = op.get("null_out")
            refs = [None] * 4 if null_out else [C.byref(f) for f in flags] + [C.byref(last)]
            status, dt, log = self.call(env, lib.DoStep, c, t, h, True, *refs)
            if not null_out:
                rec["values"] = [last.value]
                rec["terminate"] = bool(flags[1].value)
        if status == OK:
            self.time[slot] = t + h
        return status, dt, log

    def _op_debug(
        self, op: dict[str, Any], slot: int, c: Any, env: int, rec: dict[str, Any]
    ) -> tuple[Any, float, list[Any]]:
        lib = self.lib
        cats = op.get("categories")
        n = int(op.get("n", 0 if cats is None else len(cats)))
        arr = None
        if cats is not None:
            arr = (C.c_char_p * max(1, len(cats)))(
                *[None if x is None else x.encode() for x in cats]
            )
        status, dt, log = self.call(env, lib.SetDebugLogging, c, op.get("on", 1), n, arr)
        return status, dt, log

    def _op_other_type(
        self, op: dict[str, Any], slot: int, c: Any, env: int, rec: dict[str, Any]
    ) -> tuple[Any, float, list[Any]]:
        """Integer / Int32 access: the models have none"""
        lib, v = self.lib, self.v
        n = int(op.get("n", 1))
        ints = (C.c_int32 * max(1, n))()
        name = (
            ("GetInteger" if v == 2 else "GetInt32")
            if op.get("get", 1)
            else ("SetInteger" if v == 2 else "SetInt32")
        )
        args = (c, _vrs(list(range(n))), n, ints) + (() if v == 2 else (n,))
        status, dt, log = self.call(env, getattr(lib, name), *args)
        return status, dt, log

    def _op_fmu_state(
        self, op: dict[str, Any], slot: int, c: Any, env: int, rec: dict[str, Any]
    ) -> tuple[Any, float, list[Any]]:
        lib, v = self.lib, self.v
        state = C.c_void_p()
        name = "GetFMUstate" if v == 2 else "GetFMUState"
        status, dt, log = self.call(env, getattr(lib, name), c, C.byref(state))
        return status, dt, log

    def _op_real_status(
        self, op: dict[str, Any], slot: int, c: Any, env: int, rec: dict[str, Any]
    ) -> tuple[Any, float, list[Any]]:
        """FMI 2 fmi2GetRealStatus(fmi2LastSuccessfulTime)"""
        lib = self.lib
        value = C.c_double(math.nan)
        status, dt, log = self.call(env, lib.GetRealStatus, c, 2, C.byref(value))
        rec["values"] = [value.value]
        return status, dt, log

    def _op_null_instance(
        self, op: dict[str, Any], slot: int, c: Any, env: int, rec: dict[str, Any]
    ) -> tuple[Any, float, list[Any]]:
        """every function with a NULL instance"""
        lib = self.lib
        results = []
        dt, log = 0.0, []
        for name, args in self.null_calls():
            st, d, lg = self.call(env, getattr(lib, name), None, *args)
            results.append([name, st])
            dt = max(dt, d)
            log += lg
        rec["results"] = results
        status = OK if all(st == ERROR or name == "FreeInstance" for name, st in results) else 1
        return status, dt, log

    def null_calls(self) -> list[tuple[str, tuple[Any, ...]]]:
        vr, val = _vrs([0]), _reals([0.0])
        common: list[tuple[str, tuple[Any, ...]]] = [
            ("ExitInitializationMode", ()),
            ("Terminate", ()),
            ("Reset", ()),
            ("FreeInstance", ()),
            ("SetDebugLogging", (1, 0, None)),
        ]
        if self.v == 2:
            return common + [
                ("SetupExperiment", (0, 0.0, 0.0, 0, 0.0)),
                ("EnterInitializationMode", ()),
                ("GetReal", (vr, 1, val)),
                ("SetReal", (vr, 1, val)),
                ("DoStep", (0.0, 1e-3, 1)),
                ("GetRealStatus", (2, C.byref(C.c_double()))),
            ]
        b = C.c_bool()
        return common + [
            ("EnterInitializationMode", (False, 0.0, 0.0, False, 0.0)),
            ("GetFloat64", (vr, 1, val, 1)),
            ("SetFloat64", (vr, 1, val, 1)),
            (
                "DoStep",
                (0.0, 1e-3, True, C.byref(b), C.byref(b), C.byref(b), C.byref(C.c_double())),
            ),
            ("EnterEventMode", ()),
            ("EnterStepMode", ()),
        ]

    # ------------------------------------------------------------------ composite ops
    def one_run(
        self, slot: int, params: dict[str, float], steps: int, h: float, stop: float | None = None
    ) -> tuple[list[float], list[int], float, list[Any]]:
        """Reset (if the slot exists) or instantiate, initialise with params, `steps` steps of
        h, get the outputs: (outputs, statuses, largest dt, error log)."""
        lib, v = self.lib, self.v
        env = self.env(slot)
        statuses: list[int] = []
        worst = 0.0
        errors: list[Any] = []

        def do(fn: Callable[..., Any], *args: Any) -> int:
            nonlocal worst
            st, dt, log = self.call(env, fn, *args)
            worst = max(worst, dt)
            statuses.append(st)
            errors.extend(e for e in log if e[0] >= ERROR)
            return st

        c = self.instance(slot)
        if c is None:
            self.run_op({"op": "instantiate", "slot": slot})
            c = self.instance(slot)
        else:
            do(lib.Reset, c)
        stop_defined = stop is not None
        if v == 2:
            do(lib.SetupExperiment, c, 0, 0.0, 0.0, int(stop_defined), stop or 0.0)
            do(lib.EnterInitializationMode, c)
        else:
            do(lib.EnterInitializationMode, c, False, 0.0, 0.0, stop_defined, stop or 0.0)
        names = list(params)
        if names:
            vrs = [self.h["vr"][n] for n in names]
            vals = [params[n] for n in names]
            if v == 2:
                do(lib.SetReal, c, _vrs(vrs), len(vrs), _reals(vals))
            else:
                do(lib.SetFloat64, c, _vrs(vrs), len(vrs), _reals(vals), len(vrs))
        do(lib.ExitInitializationMode, c)
        t = 0.0
        for _ in range(steps):
            if v == 2:
                st = do(lib.DoStep, c, t, h, 1)
            else:
                b, last = C.c_bool(), C.c_double()
                st = do(
                    lib.DoStep, c, t, h, True, C.byref(b), C.byref(b), C.byref(b), C.byref(last)
                )
            if st != OK:
                break
            t += h
        outs = self.h["outputs"]
        buf = (C.c_double * len(outs))()
        if v == 2:
            do(lib.GetReal, c, _vrs(outs), len(outs), buf)
        else:
            do(lib.GetFloat64, c, _vrs(outs), len(outs), buf, len(outs))
        return list(buf), statuses, worst, errors

    def cycles(self, op: dict[str, Any], rec: dict[str, Any]) -> dict[str, Any]:
        """n Reset cycles on one instance; every `fail_every`-th with a failing design. The
        good runs must all give the first good run's outputs, bit for bit."""
        slot = int(op.get("slot", 0))
        first: list[float] | None = None
        worst, mismatches, bad_good, failing_ok, n_errors = 0.0, 0, 0, 0, 0
        t0 = time.perf_counter()
        for k in range(int(op["n"])):
            failing = op.get("fail_every") and k % int(op["fail_every"]) == 1
            params = op["fail_params"] if failing else op["params"]
            outs, statuses, dt, errors = self.one_run(
                slot, params, int(op["steps"]), float(op["h"])
            )
            worst = max(worst, dt)
            n_errors += len(errors)
            if failing:
                failing_ok += all(s == OK for s in statuses)
                continue
            if any(s != OK for s in statuses):
                bad_good += 1
                rec.setdefault("first_error", errors[:1])
                continue
            if first is None:
                first = outs
            elif outs != first:
                mismatches += 1
        rec.update(
            status=OK,
            dt=worst,
            log=[],
            mismatches=mismatches,
            good_failed=bad_good,
            failing_accepted=failing_ok,
            errors=n_errors,
            values=first or [],
            wall=time.perf_counter() - t0,
        )
        return rec

    def threads(self, op: dict[str, Any], rec: dict[str, Any]) -> dict[str, Any]:
        """n_threads threads, each with its own instance, each doing `runs` runs of the same
        designs; every result must equal the one computed before on a single thread."""
        designs = op["designs"]
        steps, h = int(op["steps"]), float(op["h"])
        reference = [self.one_run(99, d, steps, h)[0] for d in designs]
        results: dict[int, list[Any]] = {}

        def work(tid: int) -> None:
            out = []
            for r in range(int(op["runs"])):
                k = (r + tid) % len(designs)
                outs, statuses, dt, errors = self.one_run(100 + tid, designs[k], steps, h)
                out.append((k, outs, statuses, dt, errors))
            results[tid] = out

        threads = [threading.Thread(target=work, args=(t,)) for t in range(int(op["n_threads"]))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        worst, mismatches, failed = 0.0, 0, 0
        for out in results.values():
            for k, outs, statuses, dt, _errors in out:
                worst = max(worst, dt)
                failed += any(s != OK for s in statuses)
                mismatches += outs != reference[k]
        for tid in range(int(op["n_threads"])):
            self.run_op({"op": "free", "slot": 100 + tid})
        self.run_op({"op": "free", "slot": 99})
        rec.update(
            status=OK,
            dt=worst,
            log=[],
            mismatches=mismatches,
            failed=failed,
            runs=sum(len(o) for o in results.values()),
            values=reference[0],
        )
        return rec

    def finish(self) -> None:
        """Free whatever the case left instantiated."""
        for c in list(self.slots.values()):
            if c:
                self.lib.FreeInstance(c)
        self.slots.clear()


def main() -> None:
    header = json.loads(open(sys.argv[1]).read())
    lib = Library(header["so"], header["version"])
    out = sys.stdout
    with open(sys.argv[2]) as cases:
        for line in cases:
            case = json.loads(line)
            out.write(json.dumps({"start": case["id"]}) + "\n")
            out.flush()
            runner = Runner(lib, header)
            calls = []
            for op in case["ops"]:
                calls.append(runner.run_op(op))
            runner.finish()
            _LOGS.clear()
            bad = list(_BAD_FORMAT)
            _BAD_FORMAT.clear()
            out.write(json.dumps({"done": case["id"], "calls": calls, "bad_format": bad}) + "\n")
            out.flush()


if __name__ == "__main__":
    main()
