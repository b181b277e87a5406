"""The feasibility rule, stated once: a design is feasible when the FMU computed it, every
constraint on its outputs holds and every objective is finite.

Constraints are comparisons on outputs, written as text in a config:
"Omega >= 1e-9", "tau_peak <= 0.5". `Rule` is small and picklable, so the worker processes
that run the FMU apply the same rule the optimizer sees.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

_COMPARISON = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_.\[\]]*)\s*(<=|>=)\s*(\S+)\s*$")


@dataclass(frozen=True)
class Constraint:
    output: str
    op: str  # "<=" or ">="
    bound: float
    scale: float = 1.0  # G is divided by it

    @classmethod
    def parse(cls, text: str, scale: float = 1.0) -> Constraint:
        """'name <= number' or 'name >= number'; ValueError naming what is wrong."""
        m = _COMPARISON.match(text)
        if not m:
            raise ValueError(
                f"constraint {text!r} is not of the form 'output <= number' or 'output >= number'"
            )
        try:
            bound = float(m.group(3))
        except ValueError:
            raise ValueError(f"constraint {text!r}: {m.group(3)!r} is not a number") from None
        if not math.isfinite(bound):
            raise ValueError(f"constraint {text!r}: the bound must be finite")
        if not (scale > 0.0 and math.isfinite(scale)):
            raise ValueError(f"constraint {text!r}: its scale {scale!r} must be > 0")
        return cls(m.group(1), m.group(2), bound, scale)

    def violation(self, value: float) -> float:
        """pymoo's G: <= 0 when the constraint holds; NaN where the output is unknown."""
        g = (self.bound - value) if self.op == ">=" else (value - self.bound)
        return g / self.scale

    def holds(self, value: float) -> bool:
        return value >= self.bound if self.op == ">=" else value <= self.bound

    def __str__(self) -> str:
        return f"{self.output} {self.op} {self.bound:g}"


@dataclass(frozen=True)
class Rule:
    objectives: tuple[str, ...]
    constraints: tuple[Constraint, ...] = ()

    def outputs(self) -> tuple[str, ...]:
        """The outputs the rule reads."""
        names = [*self.objectives, *(c.output for c in self.constraints)]
        return tuple(dict.fromkeys(names))

    def verdict(self, values: Mapping[str, float]) -> tuple[bool, str, str]:
        """(feasible, kind, why not) for the outputs of a design the FMU computed; the kind
        names the rule that failed, without the numbers (for counting)."""
        for c in self.constraints:
            v = values.get(c.output, math.nan)
            if not (math.isfinite(v) and c.holds(v)):
                return (
                    False,
                    f"constraint {c} violated",
                    f"constraint {c} violated: {c.output} = {v:.6g}",
                )
        for name in self.objectives:
            if not math.isfinite(values.get(name, math.nan)):
                return False, f"objective {name} not finite", f"objective {name} is not finite"
        return True, "", ""


def parse_constraints(texts: Sequence[str], scales: Sequence[float] = ()) -> tuple[Constraint, ...]:
    if scales and len(scales) != len(texts):
        raise ValueError(f"constraint_scale has {len(scales)} entries for {len(texts)} constraints")
    return tuple(Constraint.parse(t, scales[i] if scales else 1.0) for i, t in enumerate(texts))
