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

import re
import tomllib
from pathlib import Path

from .checks import check_physics, with_rest_defaults
from .fields import NAME, Reader, angle, expr, parameter, unit
from .model import (
    CostTerm,
    Description,
    DescriptionError,
    Dyad,
    Link,
    Parameter,
    PointMass,
    Spring,
    StructureOutput,
    Task,
)

__all__ = ["Description", "DescriptionError", "load_description"]

# the generic kernel's bounds (fmus/generic/generic.h: GEN_MAX_SPRINGS, GEN_MAX_STRUCTURE)
MAX_SPRINGS, MAX_STRUCTURE_OUTPUTS = 4, 8
# build/fmus/<name> sits beside the hand kernel's build folders: not one of their names
RESERVED_NAMES = ("bin", "fmi2", "fmi3", "obj", "obj-win64", "obj-macos", "obj-macos-x86_64",
                  "obj-macos-aarch64")  # fmt: skip


def load_description(path: str | Path) -> Description:
    """The description in `path`, validated; `DescriptionError` on the first fault."""
    path = Path(path)
    top = Reader(path, _read(path), "")
    mech = top.sub("mechanism")
    texts, gravity, singular_min = _mechanism(mech)
    params, at_centre = _parameters(top)
    names = {p.name for p in params}
    links, dyads = _chain(top, names)
    actuated = angle(mech, "actuated", len(links))
    mech.no_unknown_keys()
    springs = _springs(top, names, len(links))
    cost_params, terms, cost_text = _structure_cost(top, names)
    outputs = _structure_outputs(top, names, {p.name for p in cost_params})
    task = _task(top)
    top.no_unknown_keys()
    desc = Description(
        path=path,
        name=path.stem,
        actuated=actuated,
        gravity=gravity,
        singular_min=singular_min,
        parameters=params,
        links=links,
        dyads=dyads,
        springs=springs,
        cost_parameters=cost_params,
        cost_terms=terms,
        cost_text=cost_text,
        structure_outputs=outputs,
        mass_text=texts.pop("mass_text") or " + ".join(_mass_terms(links)),
        task=task,
        **texts,
    )
    check_physics(desc, at_centre)
    return with_rest_defaults(desc, at_centre)


def _read(path: Path) -> dict:
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise DescriptionError(f"{path}: not valid TOML: {exc}") from exc
    except OSError as exc:
        raise DescriptionError(f"{path}: cannot be read: {exc}") from exc
    if not re.match(r"^[A-Za-z0-9_-]+$", path.stem) or path.stem in RESERVED_NAMES:
        raise DescriptionError(
            f"{path}: the file name {path.name!r} is not allowed: its stem names "
            "build/fmus/<stem>; expected letters, digits, '_' or '-', none of "
            f"{', '.join(RESERVED_NAMES)}"
        )
    return data


def _mechanism(mech: Reader) -> tuple[dict[str, str], tuple[float, float], float]:
    """[mechanism]: its texts, gravity and singular_min (the actuated angle is read once the
    links are known)."""
    title = mech.string("title", "the mechanism's name, e.g. 'spring pendubot'")
    texts = {
        "title": title,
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
    return texts, (float(gravity[0]), float(gravity[1])), singular_min


def _parameters(top: Reader) -> tuple[tuple[Parameter, ...], set[str]]:
    """[[parameter]], in value-reference order, and those whose default is the stroke centre."""
    params: list[Parameter] = []
    at_centre: set[str] = set()
    for r in top.tables("parameter", "a list of [[parameter]] tables"):
        p, centre = parameter(r, centre_allowed=True)
        if any(q.name == p.name for q in params):
            raise r.fail("name", f"= {p.name!r} is declared twice; parameter names must be unique")
        params.append(p)
        if centre:
            at_centre.add(p.name)
    return tuple(params), at_centre


def _chain(top: Reader, names: set[str]) -> tuple[tuple[Link, ...], tuple[Dyad, ...]]:
    """[[link]] along the chain, two per [[dyad]]."""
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
    return tuple(_link(r, names) for r in link_tables), tuple(_dyad(r, names) for r in dyad_tables)


def _link(r: Reader, names: set[str]) -> Link:
    pms = []
    for pr in r.tables("point_mass", "a list of [[link.point_mass]] tables", []):
        pms.append(
            PointMass(
                expr(pr, "mass", names), expr(pr, "along", names), expr(pr, "across", names, 0.0)
            )
        )
        pr.no_unknown_keys()
    link = Link(
        name=r.string("name", "the link's name in texts, e.g. '1'"),
        length=expr(r, "length", names),
        mass=expr(r, "mass", names),
        inertia=expr(r, "inertia", names),
        along=expr(r, "com_along", names),
        across=expr(r, "com_across", names, 0.0),
        point_masses=tuple(pms),
    )
    r.no_unknown_keys()
    return link


def _dyad(r: Reader, names: set[str]) -> Dyad:
    pivot = r.get("pivot", list, "a list of 2 numbers or parameter names [x, y]")
    if len(pivot) != 2:
        raise r.fail(
            "pivot",
            f"= {pivot!r} is not allowed; expected a list of 2 numbers or parameter names [x, y]",
        )
    px = expr(Reader(r.path, {"x": pivot[0]}, f"{r.where}.pivot"), "x", names)
    py = expr(Reader(r.path, {"y": pivot[1]}, f"{r.where}.pivot"), "y", names)
    branch = r.get("branch", int, "-1 (sin of the dyad's joint angle < 0) or +1 (> 0)")
    if branch not in (-1, 1):
        raise r.fail(
            "branch",
            f"= {branch!r} is not allowed; expected -1 (sin of the dyad's joint angle "
            "< 0) or +1 (> 0)",
        )
    dyad = Dyad(
        (px, py),
        r.string("pivot_name", "the pivot's point name, e.g. 'O'"),
        r.string("elbow", "the elbow's point name, e.g. 'E'"),
        branch,
    )
    r.no_unknown_keys()
    return dyad


def _springs(top: Reader, names: set[str], n_links: int) -> tuple[Spring, ...]:
    tables = top.tables("spring", "a list of [[spring]] tables", [])
    if len(tables) > MAX_SPRINGS:
        raise top.fail("spring", f"has {len(tables)} entries; expected at most {MAX_SPRINGS}")
    springs = []
    for r in tables:
        springs.append(
            Spring(angle(r, "angle", n_links), expr(r, "stiffness", names), expr(r, "rest", names))
        )
        r.no_unknown_keys()
    return tuple(springs)


def _structure_cost(
    top: Reader, names: set[str]
) -> tuple[tuple[Parameter, ...], tuple[CostTerm, ...], str]:
    """J2 = J1 + sum weight (parameter - offset)^2: its own parameters, terms and text."""
    sc = top.sub("structure_cost")
    cost_params: list[Parameter] = []
    for r in sc.tables(
        "parameter", "a list of [[structure_cost.parameter]] tables (weights, offsets)"
    ):
        p, _ = parameter(r, centre_allowed=False)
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
            CostTerm(pname, expr(r, "weight", cost_names), expr(r, "offset", cost_names, 0.0))
        )
        r.no_unknown_keys()
    if not terms:
        raise sc.fail(
            "term", "is empty; expected at least one term weight * (parameter - offset)^2"
        )
    text = sc.string("text", "J2's structure cost in words, e.g. 'L_tip (m_tip - m_tip_min)^2'")
    sc.no_unknown_keys()
    return tuple(cost_params), tuple(terms), text


def _structure_outputs(
    top: Reader, names: set[str], cost_names: set[str]
) -> tuple[StructureOutput, ...]:
    """[[structure_output]]: expressions of the FMU parameters, named like no parameter."""
    outputs = []
    for r in top.tables("structure_output", "a list of at least one [[structure_output]] table"):
        oname = r.string("name", "an output name, e.g. 'tip_mass'")
        if not NAME.match(oname) or oname in names | cost_names:
            raise r.fail(
                "name",
                f"= {oname!r} is not allowed; expected a C identifier that is no parameter's name",
            )
        value = expr(r, "value", names)
        outputs.append(StructureOutput(oname, value, unit(r), r.string("description")))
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
    return tuple(outputs)


def _task(top: Reader) -> Task:
    tr = top.sub("task")
    task = Task(tr.number("x_c"), tr.number("amplitude"), tr.number("T_r"), tr.number("r_y"))
    if not task.T_r > 0:
        raise tr.fail("T_r", f"= {task.T_r!r} is not allowed; expected a period > 0 s")
    if task.amplitude == 0:
        raise tr.fail("amplitude", "= 0 is not allowed; expected a nonzero stroke amplitude in m")
    tr.no_unknown_keys()
    return task


def _mass_terms(links: tuple[Link, ...]) -> list[str]:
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
