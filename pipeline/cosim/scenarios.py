"""Model-uncertainty scenarios for closed-loop runs: perturbed plants and a start off the orbit.

Every design of a robust search is run against the same scenarios (common random numbers:
the draws depend only on the seed), so two designs differ by what they are, not by the luck
of their plants. A scenario scales each perturbed plant parameter by a factor drawn
uniformly from [1 - spread, 1 + spread]; parameters the design itself sets (e.g. the spring
stiffnesses) are scaled at the design's value, the others at the plant FMU's own default.
Which parameters are perturbed is the study's to say (a mechanism names its own); the
controller is never perturbed: it knows only the nominal model.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

#: the five-bar Mechanism's masses, inertias and spring stiffnesses: the default of the
#: studies' lists of perturbed parameters (codesign's `[scenarios] perturbed`, stabilize's
#: `[robustness] perturbed`); another mechanism's config names its own
PERTURBED = (
    "m_1",
    "m_2",
    "m_3_ref",
    "m_4_ref",
    "Jc_1",
    "Jc_2",
    "Jc_3_ref",
    "Jc_4_ref",
    "k_b",
    "k_t",
)


@dataclass(frozen=True)
class Scenario:
    """Multiplicative factors of plant parameters (empty: the nominal plant)."""

    factors: tuple[tuple[str, float], ...] = ()

    def plant(self, design: Mapping[str, float], defaults: Mapping[str, float]) -> dict[str, float]:
        """The design's plant parameters with this scenario's factors applied: a factor
        scales the design's value where the design sets the parameter, else `defaults`'."""
        params = {k: float(v) for k, v in design.items()}
        for name, f in self.factors:
            params[name] = float(params[name] if name in params else defaults[name]) * f
        return params

    def as_dict(self) -> dict[str, float]:
        return dict(self.factors)


def draw(count: int, seed: int, spread: float, parameters: Sequence[str]) -> tuple[Scenario, ...]:
    """`count` scenarios, each factor uniform in [1 - spread, 1 + spread], from `seed`."""
    rng = np.random.default_rng(seed)
    factors = rng.uniform(1.0 - spread, 1.0 + spread, (count, len(parameters)))
    return tuple(
        Scenario(tuple(zip(parameters, (float(f) for f in row), strict=True))) for row in factors
    )
