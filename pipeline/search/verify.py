"""Re-verification of a front at a tighter solver tolerance before export.

Every front design is evaluated again with the FMU's relative tolerance divided by `factor`;
the difference to the search's values is the estimate of their error. Per objective,

    error = |f - f_tight| / max(|f_tight|, floor)

so that error <= 1e-6 means "1e-6 relative, or 1e-12 absolute" with the floor 1e-6 (an
energy near 0 is not held to a relative bound it cannot have). The front keeps the search's
values (they are what the front is the nondominated set of) and carries the worst error over
the objectives as a column. A design that fails at the tighter tolerance (it was resolved only
by the coarser steps) or whose error exceeds `max_error` is dropped from the front, with its
reason counted.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..fmi import evaluate
from ..fmi.backends import Backend
from ..fmi.evaluate import Evaluation, EvaluatorSpec

FLOOR = 1e-6


@dataclass
class Verification:
    tolerance: float  # the tighter tolerance used
    error: np.ndarray  # per design: worst estimated relative error over the objectives
    keep: np.ndarray  # per design: resolved (ran at the tighter tolerance, error <= max)
    reasons: dict[str, int]  # why designs were dropped

    def summary(self, max_error: float) -> dict[str, object]:
        ok = self.error[self.keep]
        return {
            "tolerance": self.tolerance,
            "max_error_allowed": max_error,
            "designs": int(len(self.error)),
            "dropped": int(np.count_nonzero(~self.keep)),
            "dropped_reasons": self.reasons,
            "error_median": float(np.median(ok)) if len(ok) else math.nan,
            "error_worst": float(np.max(ok)) if len(ok) else math.nan,
            "error_definition": "max over objectives of |f - f_tight| / max(|f_tight|, 1e-6)",
        }


def relative_errors(f: np.ndarray, f_tight: np.ndarray) -> np.ndarray:
    """The error of each objective (rows: designs), as the module docstring defines it."""
    err = np.abs(f - f_tight) / np.maximum(np.abs(f_tight), FLOOR)
    return np.where(np.isfinite(f_tight), err, math.inf)


def relative_error(f: np.ndarray, f_tight: np.ndarray) -> np.ndarray:
    """Worst error over the objectives (rows: designs)."""
    return np.max(relative_errors(f, f_tight), axis=1)


def verify(
    spec: EvaluatorSpec,
    designs: np.ndarray,
    f: np.ndarray,
    objectives: Sequence[str],
    *,
    tolerance: float,
    max_error: float,
    backend: Backend,
    progress: bool = False,
) -> Verification:
    """Evaluate `designs` (rows) at `tolerance` and compare their objectives with `f`."""
    tight = dataclasses.replace(spec, tolerance=tolerance)
    points = [tuple(float(v) for v in x) for x in designs]
    results: list[Evaluation] = evaluate.evaluate_on(
        backend, tight, points, "re-verification" if progress else ""
    )
    f_tight = np.array(
        [[e.values.get(o, math.nan) if e.ran else math.nan for o in objectives] for e in results],
        dtype=float,
    ).reshape(len(results), len(objectives))
    errors = relative_errors(f, f_tight)
    error = np.max(errors, axis=1)
    reasons: dict[str, int] = {}
    keep = np.ones(len(results), dtype=bool)
    for i, e in enumerate(results):
        why = ""
        if not e.ran:
            why = f"fails at tolerance {tolerance:g}: {e.kind or e.reason}"
        elif not e.feasible:
            why = f"infeasible at tolerance {tolerance:g}: {e.kind or e.reason}"
        elif not error[i] <= max_error:
            worst = objectives[int(np.argmax(errors[i]))]
            why = f"error above {max_error:g} in {worst} (not resolved at the study tolerance)"
        if why:
            keep[i] = False
            reasons[why] = reasons.get(why, 0) + 1
    return Verification(tolerance, error, keep, reasons)
