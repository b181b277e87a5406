"""The data of a mechanism description (pipeline/mechanisms/description.py reads it,
codegen.py writes C from it): parameters, links with their point masses, dyads, springs,
J2's structure cost and outputs, the task. Lengths in m, masses in kg, angles in rad."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

# an expression: a number, or names and numbers joined by * and / (the five-bar's
# m_3 = m_3_ref * delta_t / delta_ref)
Expr = tuple[tuple[str, float | str], ...]  # ((op, term), ...), op in "*", "/"
# a rest angle's default "at the stroke centre": the spring's angle at (x_c, r_y)
STROKE_CENTRE = "stroke_centre"


class DescriptionError(ValueError):
    """A mechanism description is missing a field, has an unknown one, or a value not allowed."""


@dataclass(frozen=True)
class Parameter:
    name: str
    default: float
    min: float
    max: float
    unit: str
    description: str
    tunable: bool = False


@dataclass(frozen=True)
class PointMass:
    mass: Expr
    along: Expr
    across: Expr


@dataclass(frozen=True)
class Link:
    name: str
    length: Expr
    mass: Expr
    inertia: Expr
    along: Expr
    across: Expr
    point_masses: tuple[PointMass, ...]


@dataclass(frozen=True)
class Dyad:
    pivot: tuple[Expr, Expr]
    pivot_name: str
    elbow: str
    branch: int  # the sign of sin of the dyad's joint angle


@dataclass(frozen=True)
class Angle:
    kind: str  # "q" (joint angle) or "th" (absolute angle of a link)
    link: int  # 0-based chain index

    def __str__(self) -> str:
        return f"{self.kind}{self.link + 1}"


@dataclass(frozen=True)
class Spring:
    angle: Angle
    stiffness: Expr
    rest: Expr


@dataclass(frozen=True)
class CostTerm:
    parameter: str
    weight: Expr
    offset: Expr


@dataclass(frozen=True)
class StructureOutput:
    name: str
    value: Expr
    unit: str
    description: str


@dataclass(frozen=True)
class Task:
    x_c: float
    amplitude: float
    T_r: float
    r_y: float

    @property
    def x_start(self) -> float:
        return self.x_c + self.amplitude


@dataclass(frozen=True)
class Description:
    path: Path
    name: str  # the file's stem: build/mechanisms/<name>, build/fmus/<name>
    title: str
    kernel_name: str
    text: str
    effector: str
    effector_point: str
    actuated_joint: str
    actuator: str
    actuated: Angle
    gravity: tuple[float, float]
    singular_min: float
    parameters: tuple[Parameter, ...]
    links: tuple[Link, ...]
    dyads: tuple[Dyad, ...]
    springs: tuple[Spring, ...]
    cost_parameters: tuple[Parameter, ...]
    cost_terms: tuple[CostTerm, ...]
    cost_text: str
    structure_outputs: tuple[StructureOutput, ...]
    mass_text: str
    task: Task
    defaults: dict[str, float] = field(default_factory=dict)


def evaluate(expr: Expr, values: dict[str, float]) -> float:
    acc = 1.0
    for op, term in expr:
        x = values[term] if isinstance(term, str) else term
        acc = acc * x if op == "*" else (acc / x if x != 0 else math.nan)
    return acc
