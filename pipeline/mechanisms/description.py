"""Mechanism descriptions (configs/mechanisms/*.toml, docs/mechanisms.md): load and validate.

A description is a planar 2-DOF linkage whose end-effector chi = (x, y) is tied to the
ground by one or two two-link dyads. Its links are listed along the chain: from the first
ground pivot through dyad 1 to the end-effector, then (two dyads) through dyad 2 to its
pivot; a link's angle th_i is its direction along the chain, q1 = th1 and q_i = th_i -
th_{i-1} are its joints. `load_description` returns a `Description` or raises
`DescriptionError` naming the file, the field, the value and what is allowed, before
anything is generated or built: unknown or missing keys, lengths <= 0, negative masses or
inertias, springs or an actuator on a joint that does not exist, a parameter referenced but
not declared, a branch that is not +-1, a dyad that never closes on the task's stroke, a
stroke out of reach or through a dead point at the default parameters.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

# an expression: a number, or names and numbers joined by * and / (the five-bar's
# m_3 = m_3_ref * delta_t / delta_ref)
Expr = tuple[tuple[str, float | str], ...]  # ((op, term), ...), op in "*", "/"
NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
ANGLE = re.compile(r"^(q|th)([1-9][0-9]*)$")
STROKE_CENTRE = "stroke_centre"
STROKE_SAMPLES = 401
# the generic kernel's bounds (fmus/generic/generic.h: GEN_MAX_SPRINGS, GEN_MAX_STRUCTURE)
MAX_SPRINGS, MAX_STRUCTURE_OUTPUTS = 4, 8
# build/fmus/<name> sits beside the hand kernel's build folders: not one of their names
RESERVED_NAMES = ("bin", "fmi2", "fmi3", "obj", "obj-win64", "obj-macos", "obj-macos-x86_64",
                  "obj-macos-aarch64")  # fmt: skip
# the units the FMUs' model descriptions declare: the table of fmus/core/describe.c
DESCRIBE_C = Path(__file__).resolve().parents[2] / "fmus" / "core" / "describe.c"


def known_units() -> list[str]:
    text = DESCRIBE_C.read_text()
    table = text[text.index("static const Unit UNITS[]") :]
    table = table[: table.index("};")]
    return ["", *re.findall(r'\{"([^"]+)",', table)]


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


# ------------------------------------------------------------------ reading fields


class _Reader:
    """Typed access to a TOML table with the file and the dotted field in every error."""

    def __init__(self, path: Path, table: dict[str, Any], where: str) -> None:
        self.path, self.table, self.where = path, table, where
        self.used: set[str] = set()

    def fail(self, key: str, message: str) -> DescriptionError:
        dotted = f"{self.where}.{key}" if self.where else key
        sep = " " if message.startswith("= ") else ": "  # "length = 0.0 is ...", "length: missing"
        return DescriptionError(f"{self.path}: {dotted}{sep}{message}")

    def get(self, key: str, kind: type | tuple[type, ...], allowed: str, default: Any = ...) -> Any:
        self.used.add(key)
        if key not in self.table:
            if default is ...:
                raise self.fail(key, f"missing; expected {allowed}")
            return default
        value = self.table[key]
        ok = isinstance(value, kind) and not (isinstance(value, bool) and kind in (int, float))
        if kind == (int, float) and isinstance(value, bool):
            ok = False
        if not ok:
            raise self.fail(key, f"= {value!r} is not allowed; expected {allowed}")
        return value

    def number(self, key: str, allowed: str = "a number", default: Any = ...) -> float:
        return float(self.get(key, (int, float), allowed, default))

    def string(self, key: str, allowed: str = "a string", default: Any = ...) -> str:
        return str(self.get(key, str, allowed, default))

    def tables(self, key: str, allowed: str, default: Any = ...) -> list[_Reader]:
        items = self.get(key, list, allowed, default)
        out = []
        for i, item in enumerate(items):
            if not isinstance(item, dict):
                raise self.fail(f"{key}[{i + 1}]", f"= {item!r} is not allowed; expected a table")
            prefix = f"{self.where}." if self.where else ""
            out.append(_Reader(self.path, item, f"{prefix}{key}[{i + 1}]"))
        return out

    def sub(self, key: str, default: Any = ...) -> _Reader:
        table = self.get(key, dict, "a table", default)
        prefix = f"{self.where}." if self.where else ""
        return _Reader(self.path, table, f"{prefix}{key}")

    def no_unknown_keys(self) -> None:
        for key in self.table:
            if key not in self.used:
                allowed = ", ".join(sorted(self.used))
                raise self.fail(key, f"unknown key; allowed here: {allowed}")


def _expr(r: _Reader, key: str, names: set[str], default: Any = ...) -> Expr:
    """A number, or names and numbers joined by * and /, every name a declared parameter."""
    allowed = (
        "a number or a product/quotient of parameters and numbers, e.g. 'm_ref * delta / delta_ref'"
    )
    value = r.get(key, (int, float, str), allowed, default)
    if isinstance(value, (int, float)):
        return (("*", float(value)),)
    tokens = re.findall(r"[*/]|[^\s*/]+", value)
    if not tokens or len(tokens) % 2 == 0:
        raise r.fail(key, f"= {value!r} is not allowed; expected {allowed}")
    out: list[tuple[str, float | str]] = []
    for i in range(0, len(tokens), 2):
        op = "*" if i == 0 else tokens[i - 1]
        term = tokens[i]
        if op not in "*/" or (i > 0 and tokens[i - 1] not in ("*", "/")):
            raise r.fail(key, f"= {value!r} is not allowed; expected {allowed}")
        if NUMBER.match(term):
            out.append((op, float(term)))
        elif NAME.match(term):
            if term not in names:
                declared = ", ".join(sorted(names)) or "none"
                raise r.fail(
                    key,
                    f"= {value!r} references the parameter {term!r}, which is not declared "
                    f"(declared: {declared})",
                )
            out.append((op, term))
        else:
            raise r.fail(key, f"= {value!r} is not allowed; expected {allowed}")
    return tuple(out)


def evaluate(expr: Expr, values: dict[str, float]) -> float:
    acc = 1.0
    for op, term in expr:
        x = values[term] if isinstance(term, str) else term
        acc = acc * x if op == "*" else (acc / x if x != 0 else math.nan)
    return acc


def _parameter(r: _Reader, centre_allowed: bool) -> tuple[Parameter, bool]:
    """A declared FMU parameter; its default may be 'stroke_centre' (a spring's rest angle)."""
    name = r.string("name", "a C identifier, e.g. 'k_1'")
    if not NAME.match(name):
        raise r.fail("name", f"= {name!r} is not allowed; expected a C identifier, e.g. 'k_1'")
    raw = r.get(
        "default",
        (int, float, str),
        f"a number{' or ' + repr(STROKE_CENTRE) if centre_allowed else ''}",
    )
    at_centre = raw == STROKE_CENTRE and centre_allowed
    if isinstance(raw, str) and not at_centre:
        raise r.fail(
            "default",
            f"= {raw!r} is not allowed; expected a number"
            + (f" or {STROKE_CENTRE!r}" if centre_allowed else ""),
        )
    lo, hi = r.number("min"), r.number("max")
    if not lo < hi:
        raise r.fail("max", f"= {hi!r} is not allowed; expected a number above min = {lo!r}")
    default = 0.0 if at_centre else float(raw)
    if not at_centre and not lo <= default <= hi:
        raise r.fail(
            "default",
            f"= {default!r} is not allowed; expected a number in [min, max] = [{lo!r}, {hi!r}]",
        )
    p = Parameter(
        name=name,
        default=default,
        min=lo,
        max=hi,
        unit=_unit(r),
        description=r.string("description"),
        tunable=bool(r.get("tunable", bool, "true or false", False)),
    )
    r.no_unknown_keys()
    return p, at_centre


def _unit(r: _Reader) -> str:
    unit = r.string("unit", default="")
    units = known_units()
    if unit not in units:
        raise r.fail(
            "unit", f"= {unit!r} is not allowed; expected one of {units} (fmus/core/describe.c)"
        )
    return unit


def _angle(r: _Reader, key: str, n_links: int) -> Angle:
    text = r.string(key, "a joint angle q1..qN or a link's absolute angle th1..thN")
    m = ANGLE.match(text)
    allowed = f"q1..q{n_links} (joint angles) or th1..th{n_links} (absolute link angles)"
    if not m:
        raise r.fail(key, f"= {text!r} is not allowed; expected {allowed}")
    i = int(m.group(2))
    if i > n_links:
        raise r.fail(
            key,
            f"= {text!r}: the mechanism has no such joint ({n_links} links); expected {allowed}",
        )
    return Angle("th" if m.group(1) == "th" or i == 1 else "q", i - 1)


# ------------------------------------------------------------------ kinematics at the defaults


def dyad_points(
    desc: Description, values: dict[str, float]
) -> list[tuple[float, float, float, float]]:
    """(pivot x, pivot y, la, lb) of every dyad at the given parameter values."""
    out = []
    for d, dyad in enumerate(desc.dyads):
        la = evaluate(desc.links[2 * d].length, values)
        lb = evaluate(desc.links[2 * d + 1].length, values)
        out.append((evaluate(dyad.pivot[0], values), evaluate(dyad.pivot[1], values), la, lb))
    return out


def dyad_sin(rho: float, la: float, lb: float) -> float:
    """|sin| of the dyad's joint angle at distance rho, negative out of reach."""
    cq = (rho * rho - la * la - lb * lb) / (2.0 * la * lb)
    s2 = 1.0 - cq * cq
    return math.sqrt(s2) if s2 >= 0 else -math.sqrt(-s2)


def link_angles(desc: Description, values: dict[str, float], x: float, y: float) -> list[float]:
    """The absolute link angles th_i at chi = (x, y), as the kernel solves the dyads."""
    th: list[float] = []
    for d, (px, py, la, lb) in enumerate(dyad_points(desc, values)):
        branch = -desc.dyads[d].branch  # the kernel's sign of the turn from T - S
        S, T = ((px, py), (x, y)) if d == 0 else ((x, y), (px, py))
        dx, dy = T[0] - S[0], T[1] - S[1]
        rho = math.hypot(dx, dy)
        cb = (la * la + rho * rho - lb * lb) / (2 * la * rho)
        sb = branch * math.sqrt(1 - cb * cb)
        ca, sa = (dx * cb - dy * sb) / rho, (dy * cb + dx * sb) / rho
        ex, ey = S[0] + la * ca, S[1] + la * sa
        th += [math.atan2(sa, ca), math.atan2(T[1] - ey, T[0] - ex)]
    return th


def angle_value(angle: Angle, th: list[float]) -> float:
    if angle.kind == "th" or angle.link == 0:
        return th[angle.link]
    a = th[angle.link] - th[angle.link - 1]
    return math.atan2(math.sin(a), math.cos(a))


# ------------------------------------------------------------------ the description


def load_description(path: str | Path) -> Description:
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise DescriptionError(f"{path}: not valid TOML: {exc}") from exc
    except OSError as exc:
        raise DescriptionError(f"{path}: cannot be read: {exc}") from exc
    top = _Reader(path, data, "")
    if not re.match(r"^[A-Za-z0-9_-]+$", path.stem) or path.stem in RESERVED_NAMES:
        raise DescriptionError(
            f"{path}: the file name {path.name!r} is not allowed: its stem names "
            "build/fmus/<stem>; expected letters, digits, '_' or '-', none of "
            f"{', '.join(RESERVED_NAMES)}"
        )

    mech = top.sub("mechanism")
    title = mech.string("title", "the mechanism's name, e.g. 'spring pendubot'")
    texts = {
        "kernel_name": mech.string("kernel_name", default=title),
        "text": mech.string("description", "a sentence or two: what the mechanism is"),
        "effector": mech.string("effector", "the end-effector in words, e.g. 'tip D'"),
        "effector_point": mech.string("effector_point", "the end-effector's point name, e.g. 'D'"),
        "actuated_joint": mech.string(
            "actuated_joint", "the actuated joint in words, e.g. 'joint 1'"
        ),
        "actuator": mech.string("actuator", "the actuator in words, e.g. 'joint 1 at O'"),
        "mass_text": mech.string("mass_text", default=""),
    }
    gravity = mech.get("gravity", list, "a list of 2 numbers [g_x, g_y] in m/s2", [0.0, 0.0])
    if len(gravity) != 2 or not all(
        isinstance(g, (int, float)) and not isinstance(g, bool) for g in gravity
    ):
        raise mech.fail(
            "gravity",
            f"= {gravity!r} is not allowed; expected a list of 2 numbers [g_x, g_y] in m/s2",
        )
    singular_min = mech.number("singular_min", "a number in (0, 1)", 0.02)
    if not 0 < singular_min < 1:
        raise mech.fail(
            "singular_min", f"= {singular_min!r} is not allowed; expected a number in (0, 1)"
        )
    actuated_raw = mech  # read after the links are known

    # parameters
    params: list[Parameter] = []
    at_centre: set[str] = set()
    for r in top.tables("parameter", "a list of [[parameter]] tables"):
        p, centre = _parameter(r, centre_allowed=True)
        if any(q.name == p.name for q in params):
            raise r.fail("name", f"= {p.name!r} is declared twice; parameter names must be unique")
        params.append(p)
        if centre:
            at_centre.add(p.name)
    names = {p.name for p in params}

    # links and dyads
    link_tables = top.tables("link", "a list of 2 or 4 [[link]] tables, along the chain")
    dyad_tables = top.tables("dyad", "a list of 1 or 2 [[dyad]] tables")
    if len(dyad_tables) not in (1, 2):
        raise top.fail(
            "dyad", f"has {len(dyad_tables)} entries; expected 1 (a serial arm) or 2 (a five-bar)"
        )
    if len(link_tables) != 2 * len(dyad_tables):
        raise top.fail(
            "link",
            f"has {len(link_tables)} entries; expected {2 * len(dyad_tables)} "
            "(two per dyad, along the chain)",
        )
    links = []
    for r in link_tables:
        pms = []
        for pr in r.tables("point_mass", "a list of [[link.point_mass]] tables", []):
            pms.append(
                PointMass(
                    _expr(pr, "mass", names),
                    _expr(pr, "along", names),
                    _expr(pr, "across", names, 0.0),
                )
            )
            pr.no_unknown_keys()
        links.append(
            Link(
                name=r.string("name", "the link's name in texts, e.g. '1'"),
                length=_expr(r, "length", names),
                mass=_expr(r, "mass", names),
                inertia=_expr(r, "inertia", names),
                along=_expr(r, "com_along", names),
                across=_expr(r, "com_across", names, 0.0),
                point_masses=tuple(pms),
            )
        )
        r.no_unknown_keys()
    dyads = []
    for r in dyad_tables:
        pivot = r.get("pivot", list, "a list of 2 numbers or parameter names [x, y]")
        if len(pivot) != 2:
            raise r.fail(
                "pivot",
                f"= {pivot!r} is not allowed; expected a list of 2 numbers or parameter "
                "names [x, y]",
            )
        px = _expr(_Reader(path, {"x": pivot[0]}, f"{r.where}.pivot"), "x", names)
        py = _expr(_Reader(path, {"y": pivot[1]}, f"{r.where}.pivot"), "y", names)
        branch = r.get("branch", int, "-1 (sin of the dyad's joint angle < 0) or +1 (> 0)")
        if branch not in (-1, 1):
            raise r.fail(
                "branch",
                f"= {branch!r} is not allowed; expected -1 (sin of the dyad's joint angle "
                "< 0) or +1 (> 0)",
            )
        dyads.append(
            Dyad(
                (px, py),
                r.string("pivot_name", "the pivot's point name, e.g. 'O'"),
                r.string("elbow", "the elbow's point name, e.g. 'E'"),
                branch,
            )
        )
        r.no_unknown_keys()
    n_links = len(links)
    actuated = _angle(actuated_raw, "actuated", n_links)
    mech.no_unknown_keys()

    springs = []
    spring_tables = top.tables("spring", "a list of [[spring]] tables", [])
    if len(spring_tables) > MAX_SPRINGS:
        raise top.fail(
            "spring", f"has {len(spring_tables)} entries; expected at most {MAX_SPRINGS}"
        )
    for r in spring_tables:
        springs.append(
            Spring(
                _angle(r, "angle", n_links), _expr(r, "stiffness", names), _expr(r, "rest", names)
            )
        )
        r.no_unknown_keys()

    # J2's structure cost
    sc = top.sub("structure_cost")
    cost_params = []
    for r in sc.tables(
        "parameter", "a list of [[structure_cost.parameter]] tables (weights, offsets)"
    ):
        p, _ = _parameter(r, centre_allowed=False)
        if p.name in names or any(q.name == p.name for q in cost_params):
            raise r.fail("name", f"= {p.name!r} is declared twice; parameter names must be unique")
        cost_params.append(p)
    cost_names = {p.name for p in cost_params}
    terms = []
    for r in sc.tables(
        "term", "a list of [[structure_cost.term]] tables: weight * (parameter - offset)^2"
    ):
        pname = r.string("parameter", "a declared [[parameter]]")
        if pname not in names:
            raise r.fail(
                "parameter",
                f"= {pname!r} is not a declared [[parameter]] "
                f"(declared: {', '.join(sorted(names))})",
            )
        terms.append(
            CostTerm(pname, _expr(r, "weight", cost_names), _expr(r, "offset", cost_names, 0.0))
        )
        r.no_unknown_keys()
    if not terms:
        raise sc.fail(
            "term", "is empty; expected at least one term weight * (parameter - offset)^2"
        )
    cost_text = sc.string(
        "text", "J2's structure cost in words, e.g. 'L_tip (m_tip - m_tip_min)^2'"
    )
    sc.no_unknown_keys()

    outputs = []
    for r in top.tables("structure_output", "a list of at least one [[structure_output]] table"):
        oname = r.string("name", "an output name, e.g. 'tip_mass'")
        if not NAME.match(oname) or oname in names | cost_names:
            raise r.fail(
                "name",
                f"= {oname!r} is not allowed; expected a C identifier that is no parameter's name",
            )
        outputs.append(
            StructureOutput(
                oname,
                _expr(r, "value", names),
                r.string("unit", default=""),
                r.string("description"),
            )
        )
        r.no_unknown_keys()
    if len(outputs) > MAX_STRUCTURE_OUTPUTS:
        raise top.fail(
            "structure_output",
            f"has {len(outputs)} entries; expected at most {MAX_STRUCTURE_OUTPUTS}",
        )
    if not outputs:
        raise top.fail(
            "structure_output", "is empty; expected at least one output (e.g. a link mass)"
        )

    tr = top.sub("task")
    task = Task(tr.number("x_c"), tr.number("amplitude"), tr.number("T_r"), tr.number("r_y"))
    if not task.T_r > 0:
        raise tr.fail("T_r", f"= {task.T_r!r} is not allowed; expected a period > 0 s")
    if task.amplitude == 0:
        raise tr.fail("amplitude", "= 0 is not allowed; expected a nonzero stroke amplitude in m")
    tr.no_unknown_keys()
    top.no_unknown_keys()

    mass_text = texts.pop("mass_text") or " + ".join(_mass_terms(links))
    desc = Description(
        path=path,
        name=path.stem,
        title=title,
        actuated=actuated,
        gravity=(float(gravity[0]), float(gravity[1])),
        singular_min=singular_min,
        parameters=tuple(params),
        links=tuple(links),
        dyads=tuple(dyads),
        springs=tuple(springs),
        cost_parameters=tuple(cost_params),
        cost_terms=tuple(terms),
        cost_text=cost_text,
        structure_outputs=tuple(outputs),
        mass_text=mass_text,
        task=task,
        **texts,
    )
    _check_physics(desc, top, at_centre)
    return _with_rest_defaults(desc, at_centre, top)


def _mass_terms(links: list[Link]) -> list[str]:
    out = []
    for link in links:
        for e in (link.mass, *(pm.mass for pm in link.point_masses)):
            out.append(
                " ".join(
                    ("" if i == 0 else op + " ") + (t if isinstance(t, str) else f"{t:g}")
                    for i, (op, t) in enumerate(e)
                )
            )
    return out


def _check_physics(desc: Description, top: _Reader, at_centre: set[str]) -> None:
    """Lengths > 0, masses and inertias >= 0 at the defaults and over the bounds of the
    parameters they are; the stroke in reach and clear of the dead points."""
    by_name = {p.name: p for p in desc.parameters}
    values = {p.name: p.default for p in desc.parameters}

    def check(expr: Expr, where: str, key: str, positive: bool, what: str) -> None:
        v = evaluate(expr, values)
        ok = v > 0 if positive else v >= 0
        bound = ""
        if len(expr) == 1 and isinstance(expr[0][1], str):
            p = by_name[expr[0][1]]
            ok = ok and (p.min > 0 if positive else p.min >= 0)
            bound = f" (parameter {p.name} in [{p.min!r}, {p.max!r}])"
        if not ok:
            rel = "> 0" if positive else ">= 0"
            raise DescriptionError(
                f"{desc.path}: {where}.{key} = {v!r}{bound} is not allowed; expected {what} {rel}"
            )

    for i, link in enumerate(desc.links):
        w = f"link[{i + 1}]"
        check(link.length, w, "length", True, "a length in m")
        check(link.mass, w, "mass", False, "a mass in kg")
        check(link.inertia, w, "inertia", False, "an inertia in kg.m2")
        for j, pm in enumerate(link.point_masses):
            check(pm.mass, f"{w}.point_mass[{j + 1}]", "mass", False, "a mass in kg")
    for j, s in enumerate(desc.springs):
        for name in (t for _, t in s.rest if isinstance(t, str)):
            if name in at_centre and len(s.rest) != 1:
                raise DescriptionError(
                    f"{desc.path}: spring[{j + 1}].rest: a parameter whose default is "
                    f"{STROKE_CENTRE!r} must be the rest angle alone"
                )

    # the stroke x in x_c +- A on y = r_y, at the default parameters
    t = desc.task
    xs = [
        t.x_c - abs(t.amplitude) + 2 * abs(t.amplitude) * k / (STROKE_SAMPLES - 1)
        for k in range(STROKE_SAMPLES)
    ]
    for d, (px, py, la, lb) in enumerate(dyad_points(desc, values)):
        dyad = desc.dyads[d]
        part = f"dyad[{d + 1}] ({dyad.pivot_name}-{dyad.elbow}-{desc.effector_point})"
        rhos = [math.hypot(x - px, t.r_y - py) for x in xs]
        sins = [dyad_sin(rho, la, lb) for rho in rhos]
        reach = f"its links reach distances in [{abs(la - lb):.6g}, {la + lb:.6g}] m from the pivot"
        if all(s < 0 for s in sins):
            raise DescriptionError(
                f"{desc.path}: {part}: the branch never closes on the task's stroke: the "
                f"end-effector is {min(rhos):.6g}..{max(rhos):.6g} m from the pivot, {reach}; "
                "change task or the link lengths"
            )
        stroke = (
            f"{desc.path}: task: the stroke x_c +- |amplitude| = [{xs[0]:.6g}, {xs[-1]:.6g}] m "
            f"on y = r_y = {t.r_y:.6g} m"
        )
        for x, s in zip(xs, sins, strict=True):
            if s < 0:
                raise DescriptionError(
                    f"{stroke} is out of reach of {part} at x = {x:.6g} m ({reach}); "
                    "allowed: a stroke inside its reach"
                )
        measure = f"|sin q{2 * d + 2}|"
        for x, s in zip(xs, sins, strict=True):
            if s < desc.singular_min:
                raise DescriptionError(
                    f"{stroke} passes through a dead point of {part} at x = {x:.6g} m "
                    f"({measure} = {s:.3g} < singular_min = {desc.singular_min:g}); "
                    f"allowed: a stroke where {measure} >= singular_min"
                )


def _with_rest_defaults(desc: Description, at_centre: set[str], top: _Reader) -> Description:
    """The rest angles given as 'stroke_centre': the spring's angle at chi = (x_c, r_y) with
    the defaults (unloaded at the stroke centre)."""
    values = {p.name: p.default for p in desc.parameters}
    th = link_angles(desc, values, desc.task.x_c, desc.task.r_y)
    rest: dict[str, float] = {}
    for s in desc.springs:
        ((_, term),) = s.rest if len(s.rest) == 1 else ((None, None),)
        if isinstance(term, str) and term in at_centre:
            rest[term] = angle_value(s.angle, th)
    for name in at_centre - rest.keys():
        raise DescriptionError(
            f"{desc.path}: parameter {name}: default = {STROKE_CENTRE!r} is allowed only for "
            "a spring's rest angle"
        )
    params = []
    for p in desc.parameters:
        if p.name in rest:
            v = rest[p.name]
            if not p.min <= v <= p.max:
                raise DescriptionError(
                    f"{desc.path}: parameter {p.name}: the rest angle at the stroke centre "
                    f"{v!r} is outside [min, max] = [{p.min!r}, {p.max!r}]"
                )
            p = Parameter(p.name, v, p.min, p.max, p.unit, p.description, p.tunable)
        params.append(p)
    defaults = {p.name: p.default for p in params}
    return Description(**{**desc.__dict__, "parameters": tuple(params), "defaults": defaults})
