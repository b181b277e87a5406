"""A co-design problem as a study config declares it, checked against the FMU's model
description before anything runs.

    [problem]
    fmu = "ZeroDynamics"                 # a built FMU by name, or a path to an .fmu file
    objectives = ["accuracy", "energy"]  # outputs to minimise
    log_scale = [1e-3, 1e-4]             # optional: searches rank log(1 + f/s) (s = 0: f)
    constraints = ["Omega >= 1e-9", "tau_peak <= 0.5"]
    constraint_scale = [100.0, 1.0]      # optional: G of each constraint is divided by it
    horizon = 0.0                        # stop time; 0: T_r if the FMU has it, else its default
    tolerance = 0.0                      # relative tolerance; 0: the FMU's default
    [problem.variables]                  # design variables: FMU parameter = [low, high]
    k_b = [0.0, 1.0]
    [problem.fixed]                      # other FMU parameters for every evaluation
    delta_b = 0.02

The feasibility rule is pipeline/fmi/rule.py's, applied where the FMU runs.
`ProblemSpec.pymoo()` is the same problem as a pymoo `Problem` (imported as `PymooProblem`) with
named variables (pymoo's `vars`), for the map, GA, PSO, NSGA-II and the local solvers alike.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pymoo.core.problem import Problem as PymooProblem
from pymoo.core.variable import Real

from ..config import ConfigError, bound_table, number, number_table, string, string_list, vector
from ..fmi.evaluate import Evaluation, Evaluator
from ..fmi.fmu import FMU, extracted
from ..fmi.rule import Constraint, Rule, parse_constraints
from ..paths import fmu_path

SCHEMA: dict[str, Any] = {
    "fmu": string("ZeroDynamics", doc="a built FMU by name, or a path to an .fmu file"),
    "variables": bound_table(doc="design variables: FMU parameter = [low, high]"),
    "fixed": number_table({}, doc="FMU parameters held at these values"),
    "objectives": string_list(doc="outputs to minimise"),
    "log_scale": vector(default=[], doc="per objective: rank log(1 + f/s); 0: f"),
    "constraints": string_list(default=[], doc="'output <= number' or 'output >= number'"),
    "constraint_scale": vector(default=[], doc="per constraint: G is divided by it"),
    "horizon": number(0.0, min=0.0, doc="stop time; 0: T_r if the FMU has it, else its default"),
    "tolerance": number(0.0, min=0.0, max=1e-3, doc="relative tolerance; 0: the FMU's default"),
}

_REAL = ("Real", "Float64")


def resolve_fmu(name: str) -> Path:
    """A built FMU by name (build/fmus/fmi2/<name>.fmu) or a path to an .fmu file."""
    path = Path(name)
    if path.suffix == ".fmu" or path.parent != Path("."):
        return path
    return fmu_path(name)


@dataclass(frozen=True)
class Variable:
    name: str
    low: float
    high: float


class ProblemSpec:
    """A problem from a validated [problem] table (see `from_config`)."""

    def __init__(
        self,
        fmu: FMU,
        variables: Sequence[Variable],
        fixed: Mapping[str, float],
        objectives: Sequence[str],
        log_scale: Sequence[float],
        constraints: Sequence[Constraint],
        horizon: float,
        tolerance: float | None,
    ) -> None:
        self.fmu = fmu
        self.variables = tuple(variables)
        self.fixed = dict(fixed)
        self.objectives = tuple(objectives)
        self.log_scale = tuple(log_scale) if log_scale else (0.0,) * len(self.objectives)
        self.constraints = tuple(constraints)
        self.horizon = horizon
        self.tolerance = tolerance
        self.rule = Rule(self.objectives, self.constraints)

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_config(cls, table: Mapping[str, Any], key: str = "problem") -> ProblemSpec:
        """Check every name against the FMU's model description; ConfigError names the key."""
        path = resolve_fmu(table["fmu"])
        if not path.is_file():
            raise ConfigError(
                f"{key}.fmu = {table['fmu']!r}: no FMU at {path} (build it with `make fmus`)"
            )
        fmu = extracted(path)
        names = _ModelNames(fmu, key)
        chosen = names.design_variables(table)
        names.check_fixed(table)
        scale = names.check_objectives(table)
        constraints = names.constraints(table)
        horizon = table["horizon"] or float(
            table["fixed"].get("T_r", fmu.parameters.get("T_r", fmu.default_stop))
        )
        return cls(
            fmu,
            chosen,
            table["fixed"],
            table["objectives"],
            scale,
            constraints,
            horizon,
            table["tolerance"] or None,
        )

    # ------------------------------------------------------------------ the pieces

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.variables)

    @property
    def bounds(self) -> np.ndarray:
        """(n_var, 2) array of [low, high]."""
        return np.array([[v.low, v.high] for v in self.variables], dtype=float)

    def evaluator(
        self,
        workers: int = 1,
        *,
        outputs: Sequence[str] | None = None,
        chunk_size: int | None = None,
        fixed: Mapping[str, float] | None = None,
    ) -> Evaluator:
        """An evaluator of this problem (outputs: the FMU's outputs unless given; `fixed`
        adds to the problem's fixed parameters, e.g. to hold a variable at a value)."""
        return Evaluator(
            self.fmu.path,
            self.names if fixed is None else [n for n in self.names if n not in fixed],
            self.fixed | dict(fixed or {}),
            stop_time=self.horizon,
            tolerance=self.tolerance,
            workers=workers,
            chunk_size=chunk_size,
            outputs=outputs,
            rule=self.rule,
        )

    def objective_values(self, e: Evaluation) -> np.ndarray:
        return np.array([e.values.get(n, math.nan) for n in self.objectives], dtype=float)

    def scaled(self, f: np.ndarray) -> np.ndarray:
        """The objective space the searches see: log(1 + f/s) for s > 0 (increasing)."""
        out = np.array(f, dtype=float, copy=True)
        for i, s in enumerate(self.log_scale):
            if s > 0.0:
                out[..., i] = np.log1p(out[..., i] / s)
        return out

    def violations(self, e: Evaluation, rejected: float = 1.0) -> np.ndarray:
        """pymoo's G of a design (<= 0 feasible): each constraint's scaled violation; where
        the FMU did not run, the violation known at the start, else `rejected`."""
        g = np.empty(len(self.constraints))
        for i, c in enumerate(self.constraints):
            v = e.values.get(c.output, math.nan) if e.ran else e.initial.get(c.output, math.nan)
            gi = c.violation(v)
            if e.ran:
                g[i] = gi if math.isfinite(gi) else rejected
            else:
                g[i] = gi if math.isfinite(gi) and gi > 0.0 else rejected
        return g

    def describe(self) -> dict[str, Any]:
        """The problem as JSON (for summaries)."""
        return {
            "fmu": self.fmu.name,
            "variables": {v.name: [v.low, v.high] for v in self.variables},
            "fixed": self.fixed,
            "objectives": list(self.objectives),
            "log_scale": list(self.log_scale),
            "constraints": [str(c) for c in self.constraints],
            "horizon": self.horizon,
            "tolerance": self.tolerance,
        }

    def pymoo(self, n_obj: int | None = None, n_constr: int | None = None) -> PymooProblem:
        """The problem for pymoo's ask/tell loop: named real variables over the box."""
        lo, hi = self.bounds.T
        return PymooProblem(
            vars={v.name: Real(bounds=(v.low, v.high)) for v in self.variables},
            xl=lo,
            xu=hi,
            n_obj=len(self.objectives) if n_obj is None else n_obj,
            n_ieq_constr=len(self.constraints) if n_constr is None else n_constr,
        )


class _ModelNames:
    """The checks of a [problem] table's names and values against the FMU's model
    description; every ConfigError names the key under `key` and what the FMU has."""

    def __init__(self, fmu: FMU, key: str) -> None:
        self.fmu, self.key = fmu, key
        self.variables = fmu.variables
        self.params = [n for n, v in self.variables.items() if v.causality == "parameter"]
        self.outputs = [n for n, v in self.variables.items() if v.causality == "output"]

    def parameter(self, name: str, where: str) -> Any:
        v = self.variables.get(name)
        if v is None or v.causality != "parameter" or v.type not in _REAL:
            raise ConfigError(
                f"{self.key}.{where}.{name}: {self.fmu.name} has no real parameter {name!r}; "
                f"its parameters are: {', '.join(self.params)}"
            )
        return v

    def output(self, name: str, where: str) -> None:
        if name not in self.outputs:
            raise ConfigError(
                f"{self.key}.{where}: {self.fmu.name} has no output {name!r}; its outputs are: "
                f"{', '.join(self.outputs)}"
            )

    def design_variables(self, table: Mapping[str, Any]) -> list[Variable]:
        """[variables]: real parameters, each box inside the range the FMU declares."""
        chosen = []
        for name, (lo, hi) in table["variables"].items():
            v = self.parameter(name, "variables")
            vmin = -math.inf if v.min is None else float(v.min)
            vmax = math.inf if v.max is None else float(v.max)
            if lo < vmin or hi > vmax:
                raise ConfigError(
                    f"{self.key}.variables.{name} = [{lo:g}, {hi:g}] leaves the range "
                    f"{self.fmu.name} declares for it, [{vmin:g}, {vmax:g}]"
                )
            chosen.append(Variable(name, lo, hi))
        return chosen

    def check_fixed(self, table: Mapping[str, Any]) -> None:
        """[fixed]: real parameters that are not design variables, inside their range."""
        for name, value in table["fixed"].items():
            v = self.parameter(name, "fixed")
            if name in table["variables"]:
                raise ConfigError(f"{self.key}.fixed.{name}: {name} is also a design variable")
            vmin = -math.inf if v.min is None else float(v.min)
            vmax = math.inf if v.max is None else float(v.max)
            if not vmin <= value <= vmax:
                raise ConfigError(
                    f"{self.key}.fixed.{name} = {value:g} is outside [{vmin:g}, {vmax:g}]"
                )

    def check_objectives(self, table: Mapping[str, Any]) -> list[float]:
        """objectives: distinct outputs; log_scale: one value >= 0 per objective, or none.
        Returns log_scale."""
        key = self.key
        for name in table["objectives"]:
            self.output(name, f"objectives ({name})")
        if len(set(table["objectives"])) != len(table["objectives"]):
            raise ConfigError(f"{key}.objectives = {table['objectives']} names one twice")
        scale = table["log_scale"]
        if scale and len(scale) != len(table["objectives"]):
            raise ConfigError(
                f"{key}.log_scale has {len(scale)} entries for {len(table['objectives'])} "
                "objectives"
            )
        if any(s < 0.0 for s in scale):
            raise ConfigError(f"{key}.log_scale = {scale} must be >= 0")
        return scale

    def constraints(self, table: Mapping[str, Any]) -> tuple[Constraint, ...]:
        """constraints: parsed (with constraint_scale), each on an output."""
        try:
            constraints = parse_constraints(table["constraints"], table["constraint_scale"])
        except ValueError as err:
            raise ConfigError(f"{self.key}.constraints: {err}") from None
        for c in constraints:
            self.output(c.output, f"constraints ({c})")
        return constraints
