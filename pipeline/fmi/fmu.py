"""FMUs as the pipeline uses them: extract once, one instance per process, reset between runs.

`FMU` is an extracted FMU (its model description, value references by name, the SHA-256
of the file). `Instance` is one live Co-Simulation instance of it (FMI 2, or FMI 3 through
`_Slave3`, which offers the FMI 2 calls the instance makes) that is reused:
`start()` resets it (CVODE's memory stays allocated), sets parameters and initialises;
`step()` advances it; `get()` reads variables. Every FMI error becomes an `FMUError` whose
message is what the FMU logged, so the caller learns *why* (the offending variable, the
condition that failed) and can carry on with the next design.
"""

from __future__ import annotations

import atexit
import ctypes
import hashlib
import itertools
import os
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave

_STATUS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]


class FMUError(RuntimeError):
    """An FMI call failed; the message carries what the FMU logged, `category` the log
    category of its last error (the FMU's class of the cause, e.g. "domainLeft")."""

    def __init__(self, message: str, category: str = "") -> None:
        super().__init__(message)
        self.category = category


class RawFMI(NamedTuple):
    """The C entry points of one live instance, as fmpy loaded them: for a caller that makes
    the step's FMI calls itself (pipeline.cosim.fast_loop). `set`/`get`/`do_step` are the
    addresses of fmi2SetReal/fmi2GetReal/fmi2DoStep (FMI 2) or fmi3SetFloat64/fmi3GetFloat64/
    fmi3DoStep (FMI 3), `instance` the fmi2Component / fmi3Instance."""

    fmi_version: int
    set: int
    get: int
    do_step: int
    instance: int


def _address(function: object) -> int:
    address = ctypes.cast(function, ctypes.c_void_p).value  # type: ignore[call-overload]
    if not address:
        raise FMUError(f"{function} has no address")
    return int(address)


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 16), b""):
            digest.update(block)
    return digest.hexdigest()


class FMU:
    """An FMU file extracted once into a private folder that is removed at exit."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path).resolve()
        if not self.path.is_file():
            raise FileNotFoundError(f"FMU {self.path} does not exist (build it with `make fmus`)")
        self.sha256 = sha256(self.path)
        self.model_description = read_model_description(str(self.path))
        self.fmi_version = int(self.model_description.fmiVersion.split(".")[0])
        if self.model_description.coSimulation is None:
            raise FMUError(f"{self.path.name} has no Co-Simulation interface")
        self.unzip_dir = Path(tempfile.mkdtemp(prefix=f"{self.path.stem}-"))
        extract(str(self.path), unzipdir=str(self.unzip_dir))
        atexit.register(shutil.rmtree, self.unzip_dir, True)
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self.value_references = {n: v.valueReference for n, v in self.variables.items()}
        self.parameters = {
            n: float(v.start) for n, v in self.variables.items() if v.causality == "parameter"
        }
        self.inputs = [n for n, v in self.variables.items() if v.causality == "input"]
        self.outputs = [n for n, v in self.variables.items() if v.causality == "output"]
        experiment = self.model_description.defaultExperiment
        self.default_stop = float(experiment.stopTime) if experiment else 1.0
        self.default_tolerance = float(experiment.tolerance) if experiment else None

    @property
    def name(self) -> str:
        return self.model_description.coSimulation.modelIdentifier

    def refs(self, names: Sequence[str]) -> list[int]:
        """Value references of `names`; an unknown name is an error that lists the known ones."""
        try:
            return [self.value_references[n] for n in names]
        except KeyError as err:
            known = ", ".join(sorted(self.value_references))
            raise KeyError(
                f"{self.name} has no variable {err.args[0]!r}; it has: {known}"
            ) from None

    def instantiate(self, instance_name: str | None = None) -> Instance:
        return Instance(self, instance_name or self.name)


class _Slave3:
    """An FMI 3 Co-Simulation instance (fmpy's FMU3Slave) behind the FMI 2 calls `Instance`
    makes: setupExperiment's tolerance and start time go to fmi3EnterInitializationMode,
    Real is Float64. The FMI 3 logger has no instance name, so each instance has its own."""

    def __init__(
        self,
        fmu: FMU,
        instance_name: str,
        log: list[str],
        categories: list[str],
        log_count: ctypes.c_int64,
    ) -> None:
        self._slave = FMU3Slave(
            guid=fmu.model_description.guid,
            unzipDirectory=str(fmu.unzip_dir),
            modelIdentifier=fmu.name,
            instanceName=instance_name,
        )

        def on_log(env: object, status: int, category: bytes, message: bytes) -> None:
            log.append(f"[{_STATUS[status]}] {message.decode(errors='replace')}")
            categories.append(category.decode(errors="replace") if status >= 3 else "")
            log_count.value = len(log)

        self._slave.instantiate(logMessage=on_log)
        self._experiment: tuple[float | None, float, float | None] = (None, 0.0, None)

    def setupExperiment(
        self, tolerance: float | None, startTime: float, stopTime: float | None = None
    ) -> None:
        self._experiment = (tolerance, startTime, stopTime)

    def enterInitializationMode(self) -> None:
        tolerance, start_time, stop_time = self._experiment
        self._slave.enterInitializationMode(
            tolerance=tolerance, startTime=start_time, stopTime=stop_time
        )

    def exitInitializationMode(self) -> None:
        self._slave.exitInitializationMode()

    def setReal(self, vr: Sequence[int], values: Sequence[float]) -> None:
        self._slave.setFloat64(vr, values)

    def getReal(self, vr: Sequence[int]) -> list[float]:
        return self._slave.getFloat64(vr)

    def doStep(self, t: float, h: float) -> None:
        self._slave.doStep(t, h)

    def reset(self) -> None:
        self._slave.reset()

    def raw(self) -> RawFMI:
        dll, instance = self._slave.dll, self._slave.component
        return RawFMI(
            3,
            _address(dll.fmi3SetFloat64),
            _address(dll.fmi3GetFloat64),
            _address(dll.fmi3DoStep),
            int(instance),
        )

    def freeInstance(self) -> None:
        self._slave.freeInstance()


class Instance:
    """One Co-Simulation instance (FMI 2 or 3), reused across runs through Reset."""

    def __init__(self, fmu: FMU, instance_name: str) -> None:
        self.fmu = fmu
        self.log: list[str] = []
        self.categories: list[str] = []  # the log category of each error line ("" otherwise)
        # len(log), kept by the logger where C code can read it: a caller making the FMI calls
        # in C (pipeline.cosim.fast_loop) notes it before each call to quote what that call logged
        self.log_count = ctypes.c_int64(0)
        self._key = f"{instance_name}#{next(_instance_ids)}"
        self._started = False
        self.failed = False  # a call failed since the last start: the FMU is in its error state
        self.time = 0.0
        if fmu.fmi_version == 3:
            self._slave = _Slave3(  # type: ignore[assignment]
                fmu, self._key, self.log, self.categories, self.log_count
            )
            return
        self._slave = FMU2Slave(
            guid=fmu.model_description.guid,
            unzipDirectory=str(fmu.unzip_dir),
            modelIdentifier=fmu.name,
            instanceName=self._key,
        )
        # fmpy's C logger proxy (which formats the variadic message) keeps one Python logger
        # for the whole process, so every instance logs through one dispatcher, keyed by a
        # unique instance name
        _logs[self._key] = (self.log, self.categories, self.log_count)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = _dispatch_logger
        self._callbacks.allocateMemory = _allocate
        self._callbacks.freeMemory = _free
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(self._callbacks))
        except ImportError:  # fmpy without its C logger proxy: messages arrive unformatted
            pass
        self._slave.instantiate(callbacks=self._callbacks)
        self._started = False
        self.time = 0.0

    def _call(self, what: str, fn: object, *args: object) -> object:
        mark = len(self.log)
        try:
            return fn(*args)  # type: ignore[operator]
        except FMICallException as err:
            self.failed = True
            raise self.failure(what, mark, err) from None

    def failure(self, what: str, mark: int, err: FMICallException) -> FMUError:
        """The FMUError of call `what` that failed with `err` after the log had `mark` lines:
        what the FMU logged since, else fmpy's status message."""
        said = " | ".join(line for line in self.log[mark:]) or str(err)
        category = next((c for c in reversed(self.categories[mark:]) if c), "")
        return FMUError(f"{self.fmu.name}: {what} failed: {said}", category)

    def start(
        self,
        parameters: Mapping[str, float] | None = None,
        tolerance: float | None = None,
        start_time: float = 0.0,
        stop_time: float | None = None,
    ) -> None:
        """Reset (unless fresh), set parameters, initialise at `start_time`. A `stop_time`
        tells the FMU where the run ends (FMI's stopTime): the ZeroDynamics FMU then steps to
        it whatever the communication points in between."""
        parameters = parameters or {}
        refs = self.fmu.refs(list(parameters))
        self.failed = False
        if self._started:
            self._call("reset", self._slave.reset)
        self._started = True
        self.log.clear()
        self.categories.clear()
        self.log_count.value = 0
        tol = self.fmu.default_tolerance if tolerance is None else tolerance
        self._call("setupExperiment", self._slave.setupExperiment, tol, start_time, stop_time)
        self._call("enterInitializationMode", self._slave.enterInitializationMode)
        if refs:
            values = [float(v) for v in parameters.values()]
            self._call("setting " + ", ".join(parameters), self._slave.setReal, refs, values)
        self._call("exitInitializationMode", self._slave.exitInitializationMode)
        self.time = start_time

    def set(self, names: Sequence[str], values: Sequence[float]) -> None:
        self._call(
            setting(names),
            self._slave.setReal,
            self.fmu.refs(names),
            [float(v) for v in values],
        )

    def get(self, names: Sequence[str]) -> np.ndarray:
        return np.array(self._call("getReal", self._slave.getReal, self.fmu.refs(names)))

    def step(self, h: float) -> None:
        self._call(stepping(self.time), self._slave.doStep, self.time, h)
        self.time += h

    def run(
        self,
        parameters: Mapping[str, float],
        stop_time: float,
        outputs: Sequence[str],
        tolerance: float | None = None,
    ) -> np.ndarray:
        """The end values of `outputs` after one doStep over [0, stop_time]."""
        self.start(parameters, tolerance, stop_time=stop_time)
        self.step(stop_time)
        return self.get(outputs)

    def trajectory(
        self,
        parameters: Mapping[str, float],
        stop_time: float,
        step: float,
        outputs: Sequence[str],
        tolerance: float | None = None,
    ) -> dict[str, np.ndarray]:
        """`outputs` at every communication point of a fixed step (and `time`)."""
        n = max(1, round(stop_time / step))
        h = stop_time / n
        self.start(parameters, tolerance, stop_time=stop_time)
        rows = [self.get(outputs)]
        for _ in range(n):
            self.step(h)
            rows.append(self.get(outputs))
        data = np.array(rows)
        result = {"time": np.linspace(0.0, n * h, n + 1)}
        result.update({name: data[:, i] for i, name in enumerate(outputs)})
        return result

    def raw(self) -> RawFMI:
        """The C entry points of this instance (see RawFMI); valid until `close`."""
        if self._slave is None:
            raise RuntimeError(f"{self.fmu.name}: the instance is closed")
        if isinstance(self._slave, _Slave3):
            return self._slave.raw()
        dll, component = self._slave.dll, self._slave.component
        return RawFMI(
            2,
            _address(dll.fmi2SetReal),
            _address(dll.fmi2GetReal),
            _address(dll.fmi2DoStep),
            int(component),
        )

    def close(self) -> None:
        if self._slave is not None:
            self._slave.freeInstance()
            self._slave = None  # type: ignore[assignment]
            _logs.pop(self._key, None)


def setting(names: Sequence[str]) -> str:
    """How an FMUError names a set call of `names`."""
    return "setting " + ", ".join(names)


def stepping(time: float) -> str:
    """How an FMUError names a doStep from `time`."""
    return f"doStep from t = {time:.9g}"


_logs: dict[str, tuple[list[str], list[str], ctypes.c_int64]] = {}
_instance_ids = itertools.count()


def _on_log(env: object, name: bytes, status: int, category: bytes, message: bytes) -> None:
    entry = _logs.get(name.decode(errors="replace"))
    if entry is not None:
        entry[0].append(f"[{_STATUS[status]}] {message.decode(errors='replace')}")
        entry[1].append(category.decode(errors="replace") if status >= 3 else "")
        entry[2].value = len(entry[0])


_dispatch_logger = fmi2CallbackLoggerTYPE(_on_log)
_allocate = fmi2CallbackAllocateMemoryTYPE(calloc)
_free = fmi2CallbackFreeMemoryTYPE(free)

# One instance per (process, FMU file): FMU2Slave cannot be pickled, so worker processes
# build their own on first use and keep it; the pid check makes forked children do the same.
_instances: dict[tuple[int, str], Instance] = {}
# Extracted FMUs of this process. A forked child inherits them and instantiates from the
# parent's folder instead of extracting again (pool workers exit without running atexit,
# so their own extraction would be left behind in the temp directory).
_extracted: dict[str, FMU] = {}


def extracted(path: str | Path) -> FMU:
    """The FMU at `path`, extracted once per process tree (forked children share it)."""
    key = str(Path(path).resolve())
    fmu = _extracted.get(key)
    if fmu is None or not fmu.unzip_dir.is_dir():
        fmu = _extracted[key] = FMU(path)
    return fmu


def process_instance(path: str | Path) -> Instance:
    """This process's instance of the FMU at `path` (looked up by the path as given first:
    resolving it costs more than a short evaluation's Python side)."""
    fast = (os.getpid(), str(path))
    inst = _instances.get(fast)
    if inst is None:
        key = (os.getpid(), str(Path(path).resolve()))
        inst = _instances.get(key)
        if inst is None:
            inst = extracted(path).instantiate()
            _instances[key] = inst
        _instances[fast] = inst
    return inst
