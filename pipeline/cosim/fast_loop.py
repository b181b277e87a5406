"""`FastMaster`: the `Master` with its step loop in C (fast_loop.c, built by `make cosim` into
build/cosim/libfast_loop.so).

Everything but the steps is the Master's Python: `start` (reset, parameters, initialisation,
`keep`), the initial exchange and row 0, the result. The steps 1..n then run in one C call,
over the instances fmpy loaded: each component's fmi2SetReal/fmi2GetReal/fmi2DoStep (FMI 2)
or fmi3SetFloat64/fmi3GetFloat64/fmi3DoStep (FMI 3) called through their addresses with its
component pointer (`pipeline.fmi.fmu.Instance.raw`), so any FMU with the FMI interface can be a
component. The values travel on a bus of doubles, one slot per output a component reads;
each component's slots are contiguous, so a read lands where the others read it.

The result is bitwise the Master's: the same calls in the same order with the same values and
times (the C loop does the Master's arithmetic), the same rows before a failure, and the same
failure text, component and time. The FMU's logger (a Python callback) is still called from
inside the C loop (ctypes releases the GIL around the call, the callback takes it back);
before each call the loop notes how many lines the FMU had logged (`Instance.log_count`), so
the message quotes what the failing call logged, as `Instance._call` does.
"""

from __future__ import annotations

import ctypes
import functools
import time
from ctypes import POINTER, c_double, c_int64, c_uint, c_void_p
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException

from ..fmi.fmu import setting, stepping
from ..paths import ROOT
from .system import Master, System, _Failure

LIBRARY = ROOT / "build" / "cosim" / "libfast_loop.so"
_ORDER = {"gauss-seidel": 0, "jacobi": 1}
_SET, _STEP, _GET = 0, 1, 2
# the FMI function of each call, as fmpy's FMICallException names it
_FUNCTIONS = {
    2: ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal"),
    3: ("fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64"),
}


class _Component(ctypes.Structure):
    """fast_loop.c's fl_component."""

    _fields_ = [
        ("fmi_version", c_int64),
        ("set", c_void_p),
        ("get", c_void_p),
        ("do_step", c_void_p),
        ("instance", c_void_p),
        ("log_count", POINTER(c_int64)),
        ("time", c_double),
        ("n_inputs", c_int64),
        ("input_vrs", POINTER(c_uint)),
        ("input_slots", POINTER(c_int64)),
        ("input_values", POINTER(c_double)),
        ("n_reads", c_int64),
        ("read_vrs", POINTER(c_uint)),
        ("read_offset", c_int64),
    ]


class _Stop(ctypes.Structure):
    """fast_loop.c's fl_failure."""

    _fields_ = [
        ("step", c_int64),
        ("component", c_int64),
        ("call", c_int64),
        ("status", c_int64),
        ("time", c_double),
        ("component_time", c_double),
        ("log_mark", c_int64),
    ]


@functools.cache
def _library(path: Path) -> ctypes.CDLL:
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: build it with `make cosim`")
    lib = ctypes.CDLL(str(path))
    lib.fl_run.argtypes = [
        POINTER(_Component),
        c_int64,
        c_int64,
        c_int64,
        c_double,
        c_void_p,
        c_void_p,
        c_int64,
        c_void_p,
        POINTER(_Stop),
        c_void_p,
    ]
    lib.fl_run.restype = c_int64
    return lib


def _pointer(array: np.ndarray, ctype: type) -> object:
    return array.ctypes.data_as(POINTER(ctype))


class FastMaster(Master):
    """A drop-in `Master` (same arguments, start/run/simulate, SystemResult) whose steps run
    in C; FileNotFoundError saying how to build the library when it is not there.

    With `time_calls` set, each run also notes in `call_seconds` the wall time of every
    component's set, doStep and get calls (one row per component, in that order) and in
    `loop_seconds` that of the whole C loop: what the FMUs cost against what the loop adds.
    """

    time_calls = False

    def __init__(
        self, system: System, order: str = "gauss-seidel", raise_on_failure: bool = False
    ) -> None:
        lib = _library(LIBRARY)  # before the instances: nothing to close when it is missing
        super().__init__(system, order, raise_on_failure)
        self._lib = lib
        self._names = list(system.components)
        # the bus: each component's reads, one slot each, component after component
        self._slots: dict[tuple[str, str], int] = {}
        for name in self._names:
            for variable in self._reads[name]:
                self._slots[name, variable] = len(self._slots)
        self._column_slots = np.array([self._slots[c] for c in self._columns], dtype=np.int64)
        self._keep: list[np.ndarray] = []  # the arrays the structs point into
        self._components = (_Component * len(self._names))()
        self.call_seconds = np.zeros((len(self._names), 3))
        self.loop_seconds = 0.0
        for i, name in enumerate(self._names):
            self._describe(self._components[i], name)

    def _array(self, values: list[int] | list[float], dtype: type) -> np.ndarray:
        array = np.ascontiguousarray(np.array(values, dtype=dtype).reshape(-1))
        self._keep.append(array)
        return array

    def _describe(self, c: _Component, name: str) -> None:
        inst = self.instances[name]
        raw = inst.raw()
        fmu = self.system.components[name].fmu
        inputs, reads = self._inputs[name], self._reads[name]
        c.fmi_version = raw.fmi_version
        c.set, c.get, c.do_step, c.instance = raw.set, raw.get, raw.do_step, raw.instance
        c.log_count = ctypes.pointer(inst.log_count)
        c.n_inputs = len(inputs)
        c.input_vrs = _pointer(self._array(fmu.refs(inputs), np.uint32), c_uint)
        slots = [self._slots[src] for src in self._from[name]]
        c.input_slots = _pointer(self._array(slots, np.int64), c_int64)
        c.input_values = _pointer(self._array([0.0] * len(inputs), np.float64), c_double)
        c.n_reads = len(reads)
        c.read_vrs = _pointer(self._array(fmu.refs(reads), np.uint32), c_uint)
        c.read_offset = self._slots[name, reads[0]] if reads else 0

    def _steps(self, n: int, h: float, rows: list[list[float]]) -> np.ndarray | None:
        data = np.empty((n + 1, 1 + len(self._columns)))
        data[0] = rows[0]
        bus = np.empty(len(self._slots))
        for key, slot in self._slots.items():
            bus[slot] = self._bus[key]
        for i, name in enumerate(self._names):
            self._components[i].time = self.instances[name].time
        stop = _Stop()
        seconds = None
        if self.time_calls:
            self.call_seconds = np.zeros((len(self._names), 3))
            seconds = self.call_seconds.ctypes.data
        started = time.perf_counter()
        done = self._lib.fl_run(
            self._components,
            len(self._names),
            _ORDER[self.order],
            n,
            h,
            bus.ctypes.data,
            self._column_slots.ctypes.data,
            len(self._column_slots),
            data.ctypes.data,
            ctypes.byref(stop),
            seconds,
        )
        self.loop_seconds = time.perf_counter() - started
        for i, name in enumerate(self._names):
            self.instances[name].time = self._components[i].time
        if done < 0:
            raise RuntimeError(f"fast_loop.c refused its arguments ({done})")
        if done < n:
            raise self._stopped(stop, data[: done + 1].copy())
        return data

    def _stopped(self, stop: _Stop, rows: np.ndarray) -> _Failure:
        """The Master's failure of the call the C loop stopped at."""
        name = self._names[stop.component]
        inst = self.instances[name]
        what = (
            setting(self._inputs[name])
            if stop.call == _SET
            else stepping(stop.component_time)
            if stop.call == _STEP
            else "getReal"
        )
        function = _FUNCTIONS[inst.fmu.fmi_version][stop.call]
        inst.failed = True  # as Instance._call marks it
        err = inst.failure(what, stop.log_mark, FMICallException(function, stop.status))
        return _Failure(name, stop.time, str(err), rows)
