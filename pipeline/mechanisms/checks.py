"""What a description must satisfy at its default parameters: lengths > 0, masses and
inertias >= 0, the task's stroke in reach of every dyad and clear of its dead points; and the
rest angles given as 'stroke_centre' (the springs' angles at (x_c, r_y)). The dyads are
solved as the generic kernel solves them (fmus/generic/generic_kernel.h)."""

from __future__ import annotations

import math

from .model import STROKE_CENTRE, Angle, Description, DescriptionError, Expr, Parameter, evaluate

STROKE_SAMPLES = 401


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


def check_physics(desc: Description, at_centre: set[str]) -> None:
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


def with_rest_defaults(desc: Description, at_centre: set[str]) -> Description:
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
